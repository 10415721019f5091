//! tryon: interactive virtual try-on with image-space continuous collision detection between
//! cloth and a human body (Lin, Zhang, Pan, Qiu, Journal of Software 2015).
//!
//! This crate is the facade and the tools: it re-exports the simulation core (`tryon-core`:
//! `mesh`, `body`, `bake`, `collide`, `cloth`, `garment`, `sim`, `report`, `export`) and, with
//! the `viewer` feature (on by default), the renderer and desktop app (`tryon-viewer`: `gpu`,
//! `app`), and holds the tools the `tryon` binary runs: the run-time-vs-error benchmark and
//! `tryon perf` (`bench`) and the stability suite (`stress`).

pub use tryon_core::{
    bake, body, cloth, collide, export, garment, mesh, params, report, scene, sim, Aabb,
    CollisionMode, SimParams, TriMesh,
};
#[cfg(feature = "viewer")]
pub use tryon_viewer::{app, gpu};

pub mod bench;
pub mod stress;
pub mod write;
