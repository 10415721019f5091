// Particle pass: every cloth particle as a small screen-aligned round dot, drawn as an instanced
// quad (6 vertices per instance, corners from vertex_index); radius in pixels from the view.
// `View` and its binding (group 0) come from include/view.wgsl, prepended at load.

// Keep in sync with PointInstance in src/gpu/gpu_data.rs.
struct InstanceIn {
    @location(0) position: vec3<f32>,
    @location(1) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
    @location(1) corner: vec2<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) vi: u32, inst: InstanceIn) -> VertexOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let c = corners[vi % 6u];
    var clip = view.clip_from_world * vec4<f32>(inst.position, 1.0);
    let radius_px = view.viewport.z;
    clip.x = clip.x + c.x * radius_px * 2.0 / view.viewport.x * clip.w;
    clip.y = clip.y + c.y * radius_px * 2.0 / view.viewport.y * clip.w;
    clip.z = clip.z - 5e-4 * clip.w;
    var out: VertexOut;
    out.clip = clip;
    out.color = inst.color;
    out.corner = c;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let r2 = dot(in.corner, in.corner);
    if (r2 > 1.0) {
        discard;
    }
    return in.color;
}
