//! tryon-core: the simulation core of tryon, image-space continuous collision detection between
//! cloth and a human body (Lin, Zhang, Pan, Qiu, Journal of Software 2015).
//!
//! Meshes and their loaders (`mesh`), bodies (`body`), the CPU baker (`bake`), the body maps and
//! the collision kernel (`collide`), the cloth and its integrators (`cloth`), GarmentCode garments
//! (`garment`), the frame pipeline (`sim`), the drape report (`report`) and the export
//! (`export`). It depends on no GPU, UI or CLI crate (CI checks this with
//! `cargo tree -p tryon-core -e normal`), so everything here is tested and benchmarked headless.

pub mod bake;
pub mod body;
pub mod cloth;
pub mod collide;
pub mod export;
pub mod garment;
pub mod mesh;
pub mod params;
pub mod report;
pub mod scene;
pub mod sim;

pub use mesh::{Aabb, TriMesh};
pub use params::{CollisionMode, SimParams};
