// Lit mesh pass: the avatar and the cloth. Soft two-sided shading: hemispheric ambient, a
// Lambert key light, a weak headlight fill and a faint rim. Back faces (front_facing false) use
// the material's back colour and the flipped normal, so both sides of the cloth read clearly.
// The cloth is drawn through vs_tinted, whose per-vertex tint (sRGB, alpha = weight; the
// garment colour and the strain colouring) replaces the material colour by its weight, a
// little darker on back faces; vs_main (the avatar) has no tint.
// `View` and its binding (group 0) come from include/view.wgsl, prepended at load.

// Keep in sync with MaterialUniforms in src/gpu/gpu_data.rs.
struct Material {
    front_color: vec4<f32>,
    back_color: vec4<f32>,
};

@group(1) @binding(0) var<uniform> material: Material;

// Keep in sync with MeshVertex in src/gpu/gpu_data.rs.
struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // linear rgb, a = weight
    @location(2) tint: vec4<f32>,
};

fn vertex_out(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = view.clip_from_world * vec4<f32>(v.position, 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.tint = vec4<f32>(0.0);
    return out;
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    return vertex_out(v);
}

// Keep in sync with the tint buffer of SceneRenderer::set_cloth_tints (Unorm8x4, sRGB + weight).
@vertex
fn vs_tinted(v: VertexIn, @location(2) tint: vec4<f32>) -> VertexOut {
    var out = vertex_out(v);
    out.tint = vec4<f32>(pow(tint.rgb, vec3<f32>(2.2)), tint.a);
    return out;
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let len = length(in.normal);
    var n = select(vec3<f32>(0.0, 1.0, 0.0), in.normal / len, len > 1e-8);
    n = select(-n, n, front);
    let tinted = select(0.8 * in.tint.rgb, in.tint.rgb, front);
    let base = mix(select(material.back_color.rgb, material.front_color.rgb, front), tinted, in.tint.a);
    let l = normalize(view.light_dir.xyz);
    let v = normalize(view.eye.xyz - in.world);
    let key = max(dot(n, l), 0.0);
    let sky = vec3<f32>(0.62, 0.68, 0.78);
    let ground = vec3<f32>(0.30, 0.27, 0.25);
    let hemi = mix(ground, sky, 0.5 * n.y + 0.5);
    let fill = 0.15 * max(dot(n, v), 0.0);
    let rim = 0.08 * pow(1.0 - max(dot(n, v), 0.0), 3.0);
    let c = base * (0.5 * hemi + 0.55 * key + fill) + vec3<f32>(rim);
    return vec4<f32>(c, 1.0);
}
