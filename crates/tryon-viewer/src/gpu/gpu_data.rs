//! `#[repr(C)]` structs uploaded to the GPU. Each one says which WGSL struct it mirrors: keep the
//! two in sync (field order, types, and 16-byte alignment of `vec3`/`vec4`/`mat4x4`).

use bytemuck::{Pod, Zeroable};

/// A body vertex for the bake pass: position and unit normal, metres.
/// Keep in sync with `VertexIn` in shaders/bake.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct BakeVertex {
    /// World position, metres.
    pub position: [f32; 3],
    /// Unit vertex normal.
    pub normal: [f32; 3],
}

/// One bake camera. Keep in sync with `BakeUniforms` in shaders/bake.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct BakeUniforms {
    /// Box centre `C` (xyz), metres; w unused.
    pub center: [f32; 4],
    /// x: window side φ, y: depth range W, z: ε offset (metres), w: +1 front camera, -1 back.
    pub params: [f32; 4],
}

/// A lit-mesh vertex (avatar and cloth). Keep in sync with `VertexIn` in shaders/mesh.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct MeshVertex {
    /// World position, metres.
    pub position: [f32; 3],
    /// Unit normal (front side).
    pub normal: [f32; 3],
}

/// Per-view uniforms shared by every scene pass.
/// Keep in sync with `View` in shaders/mesh.wgsl, shaders/lines.wgsl and shaders/points.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct ViewUniforms {
    /// Clip from world, column major.
    pub clip_from_world: [[f32; 4]; 4],
    /// Camera position (xyz), w unused.
    pub eye: [f32; 4],
    /// Direction *towards* the key light (xyz, unit), w unused.
    pub light_dir: [f32; 4],
    /// Viewport width, height in pixels; z: point radius in pixels; w unused.
    pub viewport: [f32; 4],
}

/// Per-draw material of a lit mesh. Keep in sync with `Material` in shaders/mesh.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct MaterialUniforms {
    /// Linear RGB of front faces; a = 1.
    pub front_color: [f32; 4],
    /// Linear RGB of back faces; a = 1.
    pub back_color: [f32; 4],
}

/// A coloured line vertex (wireframe, grid). Keep in sync with `VertexIn` in shaders/lines.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct LineVertex {
    /// World position, metres.
    pub position: [f32; 3],
    /// Linear RGBA.
    pub color: [f32; 4],
}

/// One particle point drawn as a screen-aligned quad.
/// Keep in sync with `InstanceIn` in shaders/points.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct PointInstance {
    /// World position, metres.
    pub position: [f32; 3],
    /// Linear RGBA.
    pub color: [f32; 4],
}

/// Uniforms of the panel pass. Keep in sync with `UiUniforms` in shaders/ui.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct UiUniforms {
    /// x, y: screen size in points (egui's logical pixels); z, w unused.
    pub screen_size: [f32; 4],
}
