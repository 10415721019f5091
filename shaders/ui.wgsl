// Panel pass: egui's triangles (src/gpu/ui_paint.rs). The cheapest shader that draws them as
// egui does: texture × vertex colour, both premultiplied and gamma-encoded, written to a gamma
// (non-sRGB) target with premultiplied-alpha blending. Software rasterisers run every
// instruction of a fragment shader for every fragment, branches included, so this shader has
// none: no dithering, no manual filtering (egui-wgpu's shader carries both).

// Keep in sync with UiUniforms in src/gpu/gpu_data.rs.
struct UiUniforms {
    // x, y: screen size in points; z, w unused.
    screen_size: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: UiUniforms;
@group(1) @binding(0) var tex: texture_2d<f32>;
@group(1) @binding(1) var tex_sampler: sampler;

// egui's epaint::Vertex: position in points, uv, sRGBA colour (premultiplied) as 4 bytes.
struct VertexIn {
    @location(0) pos: vec2<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = vec4<f32>(
        2.0 * v.pos.x / u.screen_size.x - 1.0,
        1.0 - 2.0 * v.pos.y / u.screen_size.y,
        0.0,
        1.0,
    );
    out.uv = v.uv;
    out.color = v.color;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    return in.color * textureSample(tex, tex_sampler, in.uv);
}

// For an sRGB target (the hardware encodes on write): the colour decoded to linear first.
@fragment
fn fs_main_srgb_target(in: VertexOut) -> @location(0) vec4<f32> {
    let c = in.color * textureSample(tex, tex_sampler, in.uv);
    let cutoff = c.rgb < vec3<f32>(0.04045);
    let lower = c.rgb / vec3<f32>(12.92);
    let higher = pow((c.rgb + vec3<f32>(0.055)) / vec3<f32>(1.055), vec3<f32>(2.4));
    return vec4<f32>(select(higher, lower, cutoff), c.a);
}
