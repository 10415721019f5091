//! Baking the body maps of §2.2–2.3. The CPU baker here is the reference (and the fallback of
//! every headless command); the GPU baker in `gpu::bake` must agree with it.

pub mod cpu;

pub use cpu::{bake_cpu, body_frame, BakeError};
