//! tryon: interactive virtual try-on with image-space continuous collision detection between
//! cloth and a human body (Lin, Zhang, Pan, Qiu, Journal of Software 2015).
//!
//! The simulation core (`mesh`, `body`, `bake`, `collide`, `cloth`, `garment`, `sim`) depends on
//! no GPU or GUI crate; `gpu` and `app` (feature `viewer`) sit on top.

pub mod bake;
pub mod body;
pub mod cloth;
pub mod collide;
pub mod mesh;
pub mod params;
pub mod report;
pub mod scene;
pub mod sim;
pub mod stress;

pub use mesh::{Aabb, TriMesh};
pub use params::{CollisionMode, SimParams};
#[cfg(feature = "viewer")]
pub mod app;
pub mod bench;
pub mod export;
pub mod garment;
#[cfg(feature = "viewer")]
pub mod gpu;
