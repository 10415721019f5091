//! Baking the body maps of §2.2–2.3. The CPU baker here is the reference for the GPU baker in
//! `gpu::bake` (which must agree with it) and the fallback of every headless command;
//! `cpu::reference` keeps the original straightforward CPU baker for benchmarks and
//! equivalence tests.

pub mod cpu;
pub mod layers;
pub mod side;

pub use cpu::{bake_cpu, body_frame, reference::bake_cpu_reference, BakeError};
pub use layers::{bake_for_collision, bake_layered, LayeredMaps};
