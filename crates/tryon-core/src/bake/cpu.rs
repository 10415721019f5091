//! CPU baker: rasterises the ε-offset body orthographically into the four maps, fast.
//!
//! Rasterisation rule (the GPU's, so both bakers agree): a pixel is covered by a triangle when
//! its centre `(i + 0.5, j + 0.5)` is strictly inside, or on a top or left edge (top-left fill
//! rule, evaluated in the y-up image frame after orienting every triangle counter-clockwise).
//! Depth and normal are interpolated linearly (exact for an orthographic camera); the nearest
//! surface wins, the first triangle in mesh order on an exact tie. No culling: the back camera
//! is mirrored, and open scans show their inside.
//!
//! How it is fast, while producing the reference's maps ([`reference::bake_cpu_reference`]:
//! the same depths bit for bit, normals within one encoding step):
//! triangles are binned into bands of rows small enough to stay in L2 (the reference's cost
//! was cache misses: mesh order jumps around the 4 MiB maps), and the bands of both sides are
//! baked in parallel with rayon, each in mesh order; the offset vertices are computed once;
//! the box rows of a triangle are scanned branch-free; a depth-only pass keeps the
//! nearest depth and the winning triangle's index per pixel, with each edge function's
//! row-constant half hoisted out of the pixel loop (the same float operations in the same
//! order, so coverage and depth are bit-identical); a second pass computes and encodes the
//! interpolated normal only for the pixels that ended up covered, straight into the `i16` map
//! without normalising it first (no full-size `Vec3` buffer, no per-pixel allocation).

pub mod reference;

use crate::collide::frame::{BodyFrame, Side};
use crate::collide::maps::BodyMaps;
use crate::mesh::{Aabb, TriMesh};
use crate::params::MAP_SIZE_RANGE;
use glam::Vec3;
use rayon::prelude::*;

/// Why a bake was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BakeError {
    /// Map size outside 16..=8192.
    #[error("map size {0} is outside {min}..={max} pixels", min = MAP_SIZE_RANGE.0, max = MAP_SIZE_RANGE.1)]
    MapSize(u32),
    /// ε not finite or negative.
    #[error("epsilon {0} m must be a finite number >= 0")]
    Epsilon(f32),
    /// The body has no triangles, a non-finite vertex, or indices/normals that do not match
    /// its vertices.
    #[error("the body mesh is empty, has non-finite vertices, or has triangle indices or normals that do not match its vertices")]
    BadMesh,
}

/// The camera frame of §2.1 for `body` offset by `epsilon_m`: the box of the offset surface.
pub fn body_frame(body: &TriMesh, epsilon_m: f32) -> BodyFrame {
    let offset = body.offset(epsilon_m);
    // pad by a tiny margin so that the extreme vertices sit strictly inside near/far/window
    let b = offset.aabb().padded(1e-5);
    BodyFrame::from_box(&b)
}

/// Checks the inputs of a bake (shared by the optimised and the reference baker).
pub(super) fn validate(body: &TriMesh, epsilon_m: f32, map_size: u32) -> Result<(), BakeError> {
    if map_size < MAP_SIZE_RANGE.0 || map_size > MAP_SIZE_RANGE.1 {
        return Err(BakeError::MapSize(map_size));
    }
    if !epsilon_m.is_finite() || epsilon_m < 0.0 {
        return Err(BakeError::Epsilon(epsilon_m));
    }
    if body.triangles.is_empty() || body.positions.iter().any(|p| !p.is_finite()) {
        return Err(BakeError::BadMesh);
    }
    Ok(())
}

/// "No triangle" in the winning-triangle buffer.
const NO_TRIANGLE: u32 = u32::MAX;

/// Bakes front and back depth and normal maps of `body` offset by `epsilon_m` metres.
///
/// Output equals [`reference::bake_cpu_reference`]'s: the same covered pixels and depths bit for
/// bit, normals within one `i16` step of the encoding (< 0.01°). Runs on the current
/// rayon pool: both sides, and bands of rows of each side, in parallel.
pub fn bake_cpu(body: &TriMesh, epsilon_m: f32, map_size: u32) -> Result<BodyMaps, BakeError> {
    validate(body, epsilon_m, map_size)?;
    if body.normals.len() != body.positions.len()
        || body
            .triangles
            .iter()
            .any(|t| t.iter().any(|&i| i as usize >= body.positions.len()))
    {
        return Err(BakeError::BadMesh);
    }
    // the same offset vertices and frame as `body.offset` + `body_frame`, computed once
    let offset: Vec<Vec3> = body
        .positions
        .iter()
        .zip(&body.normals)
        .map(|(p, n)| *p + epsilon_m * *n)
        .collect();
    let mut b = Aabb::EMPTY;
    for t in &body.triangles {
        for &i in t {
            b.grow(offset[i as usize]);
        }
    }
    let frame = BodyFrame::from_box(&b.padded(1e-5));
    let mut maps = BodyMaps::empty(frame, map_size, epsilon_m);
    let size = map_size as usize;
    let img = |side: Side| -> Vec<Vec3> {
        offset
            .par_iter()
            .with_min_len(4096)
            .map(|&p| frame.to_side_image(p, side, map_size))
            .collect()
    };
    let (img_front, img_back) = rayon::join(|| img(Side::Front), || img(Side::Back));
    // Bands of rows small enough that a band's depth and winner rows stay in L2 while its
    // triangles are drawn; triangles are binned by the rows they may cover (image y is the
    // same on both sides), each band keeping mesh order so depth ties resolve as before.
    let band_rows = (BAND_BYTES / (8 * size)).clamp(4, 64).min(size);
    let bins = Bins::new(&body.triangles, &img_front, size, band_rows);
    let bake_side = |img: &[Vec3], out: &mut crate::collide::maps::SideMaps| {
        let mut winner = vec![NO_TRIANGLE; size * size];
        out.depth
            .par_chunks_mut(band_rows * size)
            .zip(out.normal.par_chunks_mut(band_rows * size))
            .zip(winner.par_chunks_mut(band_rows * size))
            .enumerate()
            .for_each(|(k, ((depth, normal), win))| {
                let row0 = k * band_rows;
                let band = Band {
                    size,
                    row0,
                    row1: row0 + depth.len() / size,
                };
                for &ti in bins.band(k) {
                    let t = body.triangles[ti as usize];
                    depth_triangle(&band, ti, t.map(|i| img[i as usize]), depth, win);
                }
                resolve_normals(&band, &body.triangles, img, &body.normals, win, normal);
            });
    };
    let (front, back) = (&mut maps.front, &mut maps.back);
    rayon::join(
        || bake_side(&img_front, front),
        || bake_side(&img_back, back),
    );
    Ok(maps)
}

/// Target bytes of one band's depth + winner rows (a quarter of a 512 KiB L2).
const BAND_BYTES: usize = 128 * 1024;

/// Triangle indices per band of rows, each band's list in mesh order.
struct Bins {
    /// `start[k]..start[k + 1]` indexes `tris` for band `k`.
    start: Vec<u32>,
    tris: Vec<u32>,
}

impl Bins {
    /// Bins every triangle into the bands its pixel-centre rows `y0..=y1` touch (the same row
    /// range [`depth_triangle`] computes), skipping triangles that cover no row.
    fn new(triangles: &[[u32; 3]], img: &[Vec3], size: usize, band_rows: usize) -> Bins {
        let nb = size.div_ceil(band_rows);
        let s = size as f32;
        let span = |t: &[u32; 3]| -> Option<(usize, usize)> {
            let [a, b, c] = t.map(|i| img[i as usize].y);
            let y0 = (a.min(b).min(c) - 0.5).ceil().max(0.0);
            let y1 = (a.max(b).max(c) - 0.5).floor().min(s - 1.0);
            // NaN-safe: a triangle covering no row is dropped
            (y0 <= y1).then(|| (y0 as usize / band_rows, y1 as usize / band_rows))
        };
        let spans: Vec<Option<(usize, usize)>> = triangles.iter().map(span).collect();
        let mut count = vec![0u32; nb + 1];
        for &(b0, b1) in spans.iter().flatten() {
            for c in &mut count[b0 + 1..=b1 + 1] {
                *c += 1;
            }
        }
        for k in 0..nb {
            count[k + 1] += count[k];
        }
        let mut fill = count.clone();
        let mut tris = vec![0u32; count[nb] as usize];
        for (ti, sp) in spans.iter().enumerate() {
            if let Some((b0, b1)) = *sp {
                for f in &mut fill[b0..=b1] {
                    tris[*f as usize] = ti as u32;
                    *f += 1;
                }
            }
        }
        Bins { start: count, tris }
    }

    /// The triangles of band `k`, in mesh order.
    fn band(&self, k: usize) -> &[u32] {
        &self.tris[self.start[k] as usize..self.start[k + 1] as usize]
    }
}

/// Rows `row0..row1` of a `size × size` map, the part one task owns.
struct Band {
    size: usize,
    row0: usize,
    row1: usize,
}

/// Edge function: twice the signed area of (a, b, p); > 0 when p is left of a→b (y up).
#[inline]
pub(super) fn edge(a: Vec3, b: Vec3, px: f32, py: f32) -> f32 {
    (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x)
}

/// Top-left rule for a counter-clockwise triangle in a y-up frame: left edges run downward,
/// top edges are horizontal and run right-to-left.
#[inline]
pub(super) fn is_top_left(a: Vec3, b: Vec3) -> bool {
    let d = b - a;
    d.y < 0.0 || (d.y == 0.0 && d.x < 0.0)
}

/// A triangle oriented counter-clockwise in image space, with `1 / (2 × area)`, or None when
/// it is degenerate in this view (seen edge-on: it covers no pixel centre).
#[inline]
pub(super) fn orient(v: [Vec3; 3], n: [Vec3; 3]) -> Option<([Vec3; 3], [Vec3; 3], f32)> {
    let [a, mut b, mut c] = v;
    let [na, mut nb, mut nc] = n;
    let mut area = edge(a, b, c.x, c.y);
    if area == 0.0 || !area.is_finite() {
        return None;
    }
    if area < 0.0 {
        std::mem::swap(&mut b, &mut c);
        std::mem::swap(&mut nb, &mut nc);
        area = -area;
    }
    Some(([a, b, c], [na, nb, nc], 1.0 / area))
}

/// Depth-only pass of one triangle over one band: keeps the nearest depth and its triangle.
#[inline]
fn depth_triangle(band: &Band, ti: u32, v: [Vec3; 3], depth: &mut [f32], win: &mut [u32]) {
    let Some(([a, b, c], _, inv)) = orient(v, [Vec3::ZERO; 3]) else {
        return;
    };
    let s = band.size as f32;
    let y0 = (a.y.min(b.y).min(c.y) - 0.5).ceil().max(band.row0 as f32) as i32;
    let y1 = (a.y.max(b.y).max(c.y) - 0.5)
        .floor()
        .min(s - 1.0)
        .min(band.row1 as f32 - 1.0) as i32;
    if y0 > y1 {
        return;
    }
    let x0 = (a.x.min(b.x).min(c.x) - 0.5).ceil().max(0.0) as i32;
    let x1 = (a.x.max(b.x).max(c.x) - 0.5).floor().min(s - 1.0) as i32;
    if x0 > x1 {
        return;
    }
    let tl = [is_top_left(b, c), is_top_left(c, a), is_top_left(a, b)];
    // edge(p, q, x, y) = (q.x - p.x) * (y - p.y) - (q.y - p.y) * (x - p.x): the first product
    // is constant along a row; the same operations as `edge`, so the same bits
    let (p0, q0, p1, q1, p2, q2) = (b, c, c, a, a, b);
    let (dx0, dy0) = (q0.x - p0.x, q0.y - p0.y);
    let (dx1, dy1) = (q1.x - p1.x, q1.y - p1.y);
    let (dx2, dy2) = (q2.x - p2.x, q2.y - p2.y);
    for py in y0..=y1 {
        let cy = py as f32 + 0.5;
        let (r0, r1, r2) = (dx0 * (cy - p0.y), dx1 * (cy - p1.y), dx2 * (cy - p2.y));
        let row = (py as usize - band.row0) * band.size;
        let (x0, x1) = (x0 as usize, x1 as usize);
        let drow = &mut depth[row + x0..=row + x1];
        let wrow = &mut win[row + x0..=row + x1];
        // branch-free so that it vectorises: every pixel of the box row is evaluated and
        // written back, unchanged where the triangle misses it or is farther
        for (k, (d, w)) in drow.iter_mut().zip(wrow.iter_mut()).enumerate() {
            let cx = (x0 + k) as i32 as f32 + 0.5;
            let w0 = r0 - dy0 * (cx - p0.x);
            let w1 = r1 - dy1 * (cx - p1.x);
            let w2 = r2 - dy2 * (cx - p2.x);
            let inside = ((w0 > 0.0) | ((w0 == 0.0) & tl[0]))
                & ((w1 > 0.0) | ((w1 == 0.0) & tl[1]))
                & ((w2 > 0.0) | ((w2 == 0.0) & tl[2]));
            let z = (w0 * inv) * a.z + (w1 * inv) * b.z + (w2 * inv) * c.z;
            let take = inside & (z < *d);
            *d = if take { z } else { *d };
            *w = if take { ti } else { *w };
        }
    }
}

/// Normal pass over one band: the interpolated normal of each pixel's winning triangle,
/// encoded; the triangle's setup is reused along runs of pixels it wins.
fn resolve_normals(
    band: &Band,
    triangles: &[[u32; 3]],
    img: &[Vec3],
    normals: &[Vec3],
    win: &[u32],
    out: &mut [[i16; 2]],
) {
    let mut cached = NO_TRIANGLE;
    let mut setup = ([Vec3::ZERO; 3], [Vec3::ZERO; 3], 0.0f32);
    for (r, (wrow, orow)) in win
        .chunks_exact(band.size)
        .zip(out.chunks_exact_mut(band.size))
        .enumerate()
    {
        let cy = (band.row0 + r) as f32 + 0.5;
        for (px, (&ti, e)) in wrow.iter().zip(orow.iter_mut()).enumerate() {
            if ti == NO_TRIANGLE {
                continue;
            }
            if ti != cached {
                let t = triangles[ti as usize];
                // a winner was oriented successfully in the depth pass
                if let Some(s) = orient(t.map(|i| img[i as usize]), t.map(|i| normals[i as usize]))
                {
                    setup = s;
                }
                cached = ti;
            }
            let ([a, b, c], [na, nb, nc], inv) = setup;
            let cx = px as i32 as f32 + 0.5;
            let (wa, wb, wc) = (
                edge(b, c, cx, cy) * inv,
                edge(c, a, cx, cy) * inv,
                edge(a, b, cx, cy) * inv,
            );
            if let Some(q) = encode_unnormalised(wa * na + wb * nb + wc * nc) {
                *e = q;
            }
        }
    }
}

/// [`encode_normal`] of `m.normalize()` without normalising: the octahedral projection
/// divides by the L1 norm, which is scale-invariant, so one division replaces the reference's
/// two square roots and four divisions. Rounding can differ from the reference by one `i16`
/// step (about 0.003°). `x.round()` is computed as `sign(x) * trunc(|x| + 0.5)`, exact for
/// `|x| <= 32767`, to avoid the `roundf` call. None when `m` is zero or not finite (the
/// reference's `normalize_or_zero` case: the pixel keeps "no normal").
#[inline]
fn encode_unnormalised(m: Vec3) -> Option<[i16; 2]> {
    let l1 = m.x.abs() + m.y.abs() + m.z.abs();
    if !(l1 > 0.0 && l1.is_finite()) {
        return None;
    }
    let r = 1.0 / l1;
    let (mut px, mut py) = (m.x * r, m.y * r);
    if m.z < 0.0 {
        let sx = if px >= 0.0 { 1.0 } else { -1.0 };
        let sy = if py >= 0.0 { 1.0 } else { -1.0 };
        (px, py) = ((1.0 - py.abs()) * sx, (1.0 - px.abs()) * sy);
    }
    let q = |v: f32| {
        let x = v.clamp(-1.0, 1.0) * 32767.0;
        let r = (x.abs() + 0.5) as i16;
        if x < 0.0 {
            -r
        } else {
            r
        }
    };
    let e = [q(px), q(py)];
    Some(if e == [0, 0] { [0, 1] } else { e })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collide::maps::{decode_normal, encode_normal, FAR};

    /// Angle between two encoded normals, degrees.
    fn angle_deg(a: [i16; 2], b: [i16; 2]) -> f32 {
        let (a, b) = (decode_normal(a).as_dvec3(), decode_normal(b).as_dvec3());
        a.cross(b).length().atan2(a.dot(b)).to_degrees() as f32
    }

    /// Axis-aligned unit cube centred at the origin, outward CCW faces.
    pub(crate) fn cube() -> TriMesh {
        let p: Vec<Vec3> = (0..8)
            .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32) - 0.5)
            .collect();
        let t = vec![
            [0, 2, 1],
            [1, 2, 3], // -z
            [4, 5, 6],
            [5, 7, 6], // +z
            [0, 1, 4],
            [1, 5, 4], // -y
            [2, 6, 3],
            [3, 6, 7], // +y
            [0, 4, 2],
            [2, 4, 6], // -x
            [1, 3, 5],
            [3, 7, 5], // +x
        ];
        // flat faces: keep per-face normals by not welding (corners shared, so use the
        // geometric normal of the face the pixel hits via a fresh mesh per face is overkill;
        // the tests below only look at depth and the centre normal).
        TriMesh::new(p, t)
    }

    #[test]
    fn cube_front_and_back_depth_are_zero_and_coverage_is_exact() {
        let m = cube();
        let maps = bake_cpu(&m, 0.0, 64).expect("bake");
        // window side = 1 (+ 2e-5 pad), cube covers nearly the whole window
        let centre = maps.depth_at(Side::Front, 32, 32);
        assert!(
            centre < 1e-3,
            "front face is at the near plane, got {centre}"
        );
        assert!(maps.depth_at(Side::Back, 32, 32) < 1e-3);
        assert!(maps.coverage(Side::Front) > 0.99);
        // every pixel centre is inside the window-filling square exactly once; tiles meet
        // without gaps thanks to the fill rule
        assert!(maps.front.depth.iter().all(|&z| z < FAR));
    }

    #[test]
    fn rejects_bad_sizes_and_epsilon() {
        let m = cube();
        assert_eq!(bake_cpu(&m, 0.0, 8), Err(BakeError::MapSize(8)));
        assert!(matches!(
            bake_cpu(&m, f32::NAN, 64),
            Err(BakeError::Epsilon(_))
        ));
    }

    /// Asserts that the optimised baker reproduces the reference on `body` (depth bit for bit,
    /// normals within 0.01°), on a
    /// pool of `threads` workers.
    fn assert_matches_reference(label: &str, body: &TriMesh, eps: f32, size: u32, threads: usize) {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let fast = pool.install(|| bake_cpu(body, eps, size)).expect("bake");
        let slow = reference::bake_cpu_reference(body, eps, size).expect("reference bake");
        assert_eq!(fast.frame, slow.frame, "{label} {size}: frame");
        for side in [Side::Front, Side::Back] {
            let (f, r) = (fast.side(side), slow.side(side));
            let bad_depth: Vec<usize> = (0..f.depth.len())
                .filter(|&i| f.depth[i].to_bits() != r.depth[i].to_bits())
                .collect();
            // normals: the same pixels have one, within 0.01° (one i16 step is ~0.003°)
            let bad_normal: Vec<usize> = (0..f.normal.len())
                .filter(|&i| {
                    (f.normal[i] == [0, 0]) != (r.normal[i] == [0, 0])
                        || angle_deg(f.normal[i], r.normal[i]) > 0.01
                })
                .collect();
            assert!(
                bad_depth.is_empty() && bad_normal.is_empty(),
                "{label} {size}² {side:?} ({threads} threads): {} depth and {} normal pixels differ, first depth {:?}, first normal {:?}",
                bad_depth.len(),
                bad_normal.len(),
                bad_depth.first().map(|&i| (i, f.depth[i], r.depth[i])),
                bad_normal.first().map(|&i| (i, f.normal[i], r.normal[i])),
            );
            assert!(fast.coverage(side) > 0.05, "{label} {size}: body visible");
        }
    }

    #[test]
    fn optimised_bake_equals_the_reference_on_a_sphere() {
        let s = crate::body::shapes::uv_sphere(Vec3::new(0.1, 1.0, -0.2), 0.3, 24, 48);
        for size in [16, 257, 1024] {
            for threads in [1, 3] {
                assert_matches_reference("sphere", &s, 0.004, size, threads);
            }
        }
    }

    #[test]
    fn optimised_bake_equals_the_reference_on_the_mannequin() {
        let path = crate::scene::default_avatar_path();
        let m = crate::mesh::import::load_mesh(&path, crate::mesh::import::Units::M)
            .expect("bundled mannequin")
            .mesh;
        for size in [16, 257, 1024] {
            for threads in [1, 3] {
                assert_matches_reference("mannequin", &m, 0.005, size, threads);
            }
        }
    }

    #[test]
    fn optimised_bake_equals_the_reference_on_the_bunny() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../../shared/data/objects/stanford-bunny.obj");
        if !path.exists() {
            eprintln!("skipping: {} not found", path.display());
            return;
        }
        let m = crate::mesh::import::load_mesh(&path, crate::mesh::import::Units::M)
            .expect("bunny")
            .mesh;
        for (size, threads) in [(257, 1), (1024, 2), (1024, 3)] {
            assert_matches_reference("bunny", &m, 0.002, size, threads);
        }
    }

    #[test]
    fn bad_indices_are_an_error_not_a_panic() {
        let mut m = cube();
        m.triangles.push([0, 1, 99]);
        assert_eq!(bake_cpu(&m, 0.0, 64), Err(BakeError::BadMesh));
    }

    #[test]
    fn unnormalised_encoding_is_within_a_hundredth_of_a_degree_of_encode_normal() {
        let mut x = 0x2545_f491_u32;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            x as f32 / u32::MAX as f32 * 2.0 - 1.0
        };
        let mut worst = 0.0f32;
        for _ in 0..200_000 {
            let m = Vec3::new(next(), next(), next()) * (0.1 + 3.0 * next().abs());
            let Some(fast) = encode_unnormalised(m) else {
                panic!("{m} is encodable");
            };
            let reference = encode_normal(m.normalize());
            worst = worst.max(angle_deg(fast, reference));
        }
        assert!(worst < 0.01, "worst {worst}°");
        for n in [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z] {
            assert_eq!(encode_unnormalised(n), Some(encode_normal(n)), "{n}");
        }
        assert_eq!(encode_unnormalised(Vec3::ZERO), None);
        assert_eq!(encode_unnormalised(Vec3::NAN), None);
    }
}
