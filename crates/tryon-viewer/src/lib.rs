//! tryon-viewer: the wgpu device, GPU baker and scene renderer (`gpu`) and the winit + egui
//! desktop app (`app`), on top of `tryon-core`. They drive the core; they do not re-implement it.

pub mod app;
pub mod gpu;

// The core's modules under this crate's root, so the app and renderer name them as `crate::sim`,
// `crate::collide`, ... exactly as the `tryon` facade crate does.
pub use tryon_core::{
    bake, body, cloth, collide, export, garment, mesh, params, report, scene, sim, Aabb,
    CollisionMode, SimParams, TriMesh,
};
