// Bake pass (paper §2.2–2.3): renders the ε-offset body with one of the two orthographic body
// cameras of BodyFrame into an R32Float linear depth target (plus the depth buffer for the
// nearest-surface test) and an Rgba16Float world-normal target.
// Clip space reproduces BodyFrame::to_side_image exactly:
//   x_ndc = 2 q.x / φ (front), -2 q.x / φ (back, mirrored);  y_ndc = 2 q.y / φ;
//   depth = (W/2 - q.z) / W (front), (W/2 + q.z) / W (back);  q = p - C.

// Keep in sync with BakeUniforms in src/gpu/gpu_data.rs.
struct BakeUniforms {
    center: vec4<f32>,
    // x: φ, y: W, z: ε, w: +1 front / -1 back
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: BakeUniforms;

// Keep in sync with BakeVertex in src/gpu/gpu_data.rs.
struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let p = v.position + u.params.z * v.normal;
    let q = p - u.center.xyz;
    let phi = u.params.x;
    let w = u.params.y;
    let s = u.params.w;
    var out: VertexOut;
    out.clip = vec4<f32>(s * 2.0 * q.x / phi, 2.0 * q.y / phi, (0.5 * w - s * q.z) / w, 1.0);
    out.normal = v.normal;
    return out;
}

struct FragmentOut {
    @location(0) normal: vec4<f32>,
    @location(1) depth: vec4<f32>,
};

@fragment
fn fs_main(in: VertexOut) -> FragmentOut {
    var out: FragmentOut;
    let n = in.normal;
    let l = length(n);
    out.normal = vec4<f32>(select(vec3<f32>(0.0, 0.0, 1.0), n / l, l > 0.0), 1.0);
    out.depth = vec4<f32>(in.clip.z, 0.0, 0.0, 1.0);
    return out;
}

// Depth peeling (issue 17, layered maps): pass k keeps, per pixel, the nearest fragment behind
// the one pass k-1 kept (its linear depth in prev_depth, in framebuffer order; -1 before the
// first pass, FAR where pass k-1 found nothing), with the triangle's facing in normal.w (+1 for
// a front-facing triangle, -1 otherwise). The CPU turns the peeled layers into inside intervals
// (bake::layers::layered_from_crossings), the same code as for its own rasteriser.
@group(0) @binding(1) var prev_depth: texture_2d<f32>;

@fragment
fn fs_peel(in: VertexOut, @builtin(front_facing) front: bool) -> FragmentOut {
    let prev = textureLoad(prev_depth, vec2<i32>(in.clip.xy), 0).x;
    if (in.clip.z <= prev) {
        discard;
    }
    var out: FragmentOut;
    let n = in.normal;
    let l = length(n);
    out.normal = vec4<f32>(select(vec3<f32>(0.0, 0.0, 1.0), n / l, l > 0.0), select(-1.0, 1.0, front));
    out.depth = vec4<f32>(in.clip.z, 0.0, 0.0, 1.0);
    return out;
}
