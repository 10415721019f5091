// Shared snippet, prepended to mesh.wgsl, lines.wgsl and points.wgsl when they are loaded
// (src/gpu/shaders.rs): the per-view uniforms of every scene pass, written once.
// Mirrors ViewUniforms in src/gpu/gpu_data.rs; tests/shaders.rs checks size and offsets.
struct View {
    clip_from_world: mat4x4<f32>,
    eye: vec4<f32>,
    light_dir: vec4<f32>,
    viewport: vec4<f32>,
};

@group(0) @binding(0) var<uniform> view: View;
