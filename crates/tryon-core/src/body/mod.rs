//! Avatars: the body the cloth collides with, and our own parametric default mannequin.
pub mod shapes;

pub mod mannequin;
pub mod measure;
