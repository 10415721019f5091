// Line pass: the ground grid and the cloth wireframe overlay (LineList, per-vertex colour with
// alpha blending). Lines are pulled a little towards the camera so they win against the
// surface they lie on (depth bias does not apply to lines).
// `View` and its binding (group 0) come from include/view.wgsl, prepended at load.

// Keep in sync with LineVertex in src/gpu/gpu_data.rs.
struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    var clip = view.clip_from_world * vec4<f32>(v.position, 1.0);
    clip.z = clip.z - 2e-4 * clip.w;
    out.clip = clip;
    out.color = v.color;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    return in.color;
}
