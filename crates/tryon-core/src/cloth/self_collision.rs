//! Cloth self-collision, a stage of the frame pipeline (`sim::Pipeline`): every awake particle is
//! kept `self_thickness_m` away from the cloth's own triangles that it does not belong to, and the
//! exact count of intersecting triangle pairs the drape report quotes. One hashed uniform grid of
//! triangle boxes ([`TriangleGrid`]) serves both.
//!
//! A pass runs on each particle's motion since its anchor (the position of its last test,
//! kept in the frame of the cloth's mean step so that a cloth falling as one moves nothing): a
//! grid holds each triangle's swept box (its corners at their anchors and now) grown by the
//! thickness; a particle's candidates are the triangles whose box meets its own swept box, found
//! in parallel (in particle order, so the result does not depend on the thread count) and
//! resolved one after the other, Gauss–Seidel: a symmetric, mass-weighted position correction
//! along the contact normal, then a velocity filter that stops the approaching normal motion and
//! applies Coulomb friction (`friction`) to the tangential one. The side a particle must stay on
//! is the side it was on at the anchors, so a particle that crossed a triangle since then is
//! pushed back, not through; a particle behind a face by more than the pair's motions since the
//! anchors (plus the thickness) did not cross it and is left alone, and so is one that was not
//! over the face at the anchors (it came round the triangle's edge: cloth sliding over a fold)
//! or whose triangle turned over. Without those two checks, Projective Dynamics' steps of
//! several millimetres read sliding layers at the armholes as crossings and pushed them through
//! each other: on the default t-shirt, 90 frames, the strain p99 was 0.371 without
//! self-collision and 0.743 with it at 3 mm, and crossing triangle pairs 2,028 and 7,274; with
//! the checks, 0.368 and 2,246 (explicit Euler: 0 pairs either way).
//!
//! Tunnelling: the pipeline runs a pass whenever some particle has moved [`PASS_MOTION`] / 2
//! thicknesses from its anchor (so no pair approached by more than [`PASS_MOTION`] thicknesses
//! since it was last tested), and a full pass at the end of every frame. The passes between are
//! partial ([`SelfCollision::pass`]): only the particles that moved a quarter thickness, against
//! every triangle, and every particle against the triangles with such a corner; the pairs of
//! slow particles and slow triangles left out approached by less than half a thickness since
//! their last test. A partial pass reads the whole cloth's grid of the last full pass, whose
//! boxes are grown by a margin ([`GRID_MARGIN`]); a triangle that has moved out of it is
//! retested. What is skipped: pinned and sleeping particles are not tested (they still hold
//! their triangles in place: infinite mass), and a cloth whose triangle normals all lie within
//! [`FLAT_CONE_COS`] of their mean is a height field over one plane that cannot fold onto
//! itself, so the pass does no work until it folds. Panels whose boxes cannot meet never share a
//! grid cell. Topological neighbours are excluded: a particle never collides with a triangle it
//! is a corner of, nor with one whose corner is its seam partner (welded pairs are one
//! particle). Edge–edge proximity is not tested: tried twice, it added crossings in every scene
//! measured (BENCHMARKS.md, *Self-collision: a bounded grid*).

use super::Cloth;
use crate::params::SimParams;
use glam::Vec3;
use rayon::prelude::*;

/// A pass is due once some particle is half this many thicknesses from its anchor (in the
/// frame of the cloth's mean step): two particles then approached each other by at most this
/// many thicknesses since they were last tested, so no pair can pass through the thickness
/// layer between passes. Looser bounds let the fold test's sheet (`tests/self_collision.rs`)
/// pass through itself (measured on the earlier whole-cloth passes: 17 intersecting pairs at 2
/// relative thicknesses; 4 and 7 with 2 and 4 thicknesses of the largest absolute step).
pub const PASS_MOTION: f32 = 1.0;

/// Cosine of the normal-cone half angle under which a cloth counts as flat (60°).
pub const FLAT_CONE_COS: f32 = 0.5;

/// What one self-collision pass did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SelfPassStats {
    /// Particle–triangle contacts resolved.
    pub contacts: usize,
    /// Particles tested against every triangle: all awake ones in a full pass, the fast ones in
    /// a partial pass (the others meet only the retested triangles).
    pub tested: usize,
    /// The pass was skipped because the cloth is flat (see [`FLAT_CONE_COS`]).
    pub flat: bool,
    /// Every awake particle was tested (the frame's last pass, or a fast set too large for a
    /// partial one; see [`SelfCollision::pass`]).
    pub full: bool,
}

/// A uniform grid of triangle boxes, hashed: each triangle is listed, with its (grown) box, in
/// the bucket of every cell that box touches. Buckets are filled by a counting sort in triangle
/// order, so a build is two linear passes (no comparison sort) and a bucket lists its triangles
/// in a fixed order; a bucket may also hold triangles of other cells that hash to it. A lookup
/// reads the bucket's boxes one after the other and yields only the triangles whose box holds
/// the point, so the callers' random reads of triangle corners are for real candidates only.
///
/// A box that spans more than [`MAX_CELLS_PER_BOX`] cells (a torn triangle, or one whose corner
/// flew) is not listed in cells but kept on a side list that every lookup scans, and a lookup
/// whose own box spans more cells than a scan of every box would cost scans every box instead:
/// memory and time stay linear in the triangle count whatever the cloth does.
#[derive(Debug, Clone, Default)]
pub struct TriangleGrid {
    origin: Vec3,
    cell_m: f32,
    /// Bucket `b` lists `entries[start[b]..start[b + 1]]`; the bucket count is a power of two.
    start: Vec<u32>,
    entries: Vec<Entry>,
    /// The triangles whose box spans more than [`MAX_CELLS_PER_BOX`] cells, in triangle order.
    large: Vec<Entry>,
    /// Each triangle's box, grown, metres, with its index (copied into its listings so that a
    /// lookup streams them; kept per triangle, at its position in a partial build's `ids`, for
    /// [`TriangleGrid::bounds`] and the scans).
    boxes: Vec<Entry>,
    /// Scratch: each listing's bucket and triangle, in triangle order.
    keys: Vec<(u32, u32)>,
}

/// One listing of a triangle in a bucket: its grown box (metres) and its index.
#[derive(Debug, Clone, Copy, Default)]
struct Entry {
    lo: Vec3,
    hi: Vec3,
    tri: u32,
}

/// Grid cells are this many times the mean (grown, swept) triangle box: measured on the
/// default t-shirt's passes (quick `tryon perf --only self`, a pass every 4 thicknesses of the
/// largest step, timed by a probe), 1.0 / 1.5 / 2.0 gave 7.8 / 5.5 / 4.8 ms builds and 7.8 / 7.6 / 8.1 ms
/// queries (the mean edge alone: 21 / 12 ms).
const CELL_PER_BOX: f32 = 1.5;

/// A triangle box spanning more grid cells than this is kept on the grid's side list instead
/// of in its cells. On the default t-shirt a box spans 8 cells or fewer (cells are 1.5 times
/// the mean box); a spring torn to a metre at 1.5 cm cells would otherwise list one triangle
/// in about 300,000 cells.
pub const MAX_CELLS_PER_BOX: usize = 64;

/// A box counts at most this many least cells (the build's `cell_m`) in the mean box that sizes
/// the cells: far larger than a pass's boxes (a few thicknesses), so only torn or flung
/// triangles are cut.
const MEAN_BOX_CAP: f32 = 8.0;

/// A lookup scans every box instead of the cells when its own box spans more than the box
/// count over this many cells (a cell's bucket read costs about this many box tests).
const SCAN_CELL_COST: usize = 16;

const KEY_BITS: u32 = 21;
const KEY_MAX: i64 = (1 << KEY_BITS) - 1;

impl TriangleGrid {
    /// Rebuilds the grid over `triangles`, each box bounding the triangle at `from` and at `pos`
    /// (the motion between them; pass `pos` twice for a still cloth), grown by `grow_m`, in
    /// cells of `cell_m`.
    pub fn build(
        &mut self,
        pos: &[Vec3],
        from: &[Vec3],
        triangles: &[[u32; 3]],
        grow_m: f32,
        cell_m: f32,
    ) {
        self.build_some(pos, from, triangles, None, grow_m, cell_m);
    }

    /// [`TriangleGrid::build`] over the triangles `ids` of `triangles` only (all of them when
    /// `None`); [`TriangleGrid::bounds`] then takes the position in `ids`.
    pub fn build_some(
        &mut self,
        pos: &[Vec3],
        from: &[Vec3],
        triangles: &[[u32; 3]],
        ids: Option<&[u32]>,
        grow_m: f32,
        cell_m: f32,
    ) {
        let grow = Vec3::splat(grow_m);
        let tri_of = |k: usize| ids.map_or(k as u32, |ids| ids[k]);
        let count = ids.map_or(triangles.len(), <[u32]>::len);
        self.boxes.clear();
        self.boxes.par_extend((0..count).into_par_iter().map(|k| {
            let t = tri_of(k);
            let tri = triangles[t as usize];
            let [a, bb, c] = tri.map(|i| pos[i as usize]);
            let [a0, b0, c0] = tri.map(|i| from[i as usize]);
            Entry {
                lo: a.min(bb).min(c).min(a0.min(b0).min(c0)) - grow,
                hi: a.max(bb).max(c).max(a0.max(b0).max(c0)) + grow,
                tri: t,
            }
        }));
        // cells no smaller than the mean box, so that a box is listed in a few cells (each
        // box counted at most [`MEAN_BOX_CAP`] least cells, so a few torn ones leave it be)
        let n = self.boxes.len().max(1) as f32;
        let cap = MEAN_BOX_CAP * cell_m;
        let mean_box = self
            .boxes
            .par_iter()
            .map(|e| (e.hi - e.lo).max_element().min(cap))
            .sum::<f32>()
            / n;
        let cell_m = cell_m.max(CELL_PER_BOX * mean_box);
        if self.boxes.is_empty() {
            self.start.clear();
            self.entries.clear();
            self.large.clear();
            return;
        }
        let (bmin, bmax) = self
            .boxes
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(l, h), e| {
                (l.min(e.lo), h.max(e.hi))
            });
        self.origin = bmin - Vec3::splat(cell_m);
        // keep every cell index inside the key's bits, whatever the cloth's extent
        let extent = (bmax - bmin).max_element() + 2.0 * cell_m;
        self.cell_m = cell_m.max(extent / (KEY_MAX as f32 - 2.0)).max(1e-6);
        let (origin, cm) = (self.origin, self.cell_m);
        let cell = move |p: Vec3| cell_at(origin, cm, p);
        let spans = move |e: &Entry| cells_spanned(cell(e.lo), cell(e.hi));
        // the distinct cells are far fewer than the listings (a cell lists many triangles);
        // and whether any box is large
        let (cells_max, large) = self
            .boxes
            .par_iter()
            .map(|e| match spans(e) {
                c if c > MAX_CELLS_PER_BOX => (0, 1),
                c => (c, 0),
            })
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        self.large.clear();
        if large > 0 {
            self.large
                .extend(self.boxes.iter().filter(|e| spans(e) > MAX_CELLS_PER_BOX));
        }
        let buckets = (cells_max / 2).next_power_of_two().clamp(1 << 10, 1 << 24);
        let mask = buckets - 1;
        // every listing's bucket, in triangle order
        self.keys.clear();
        self.keys.par_extend(
            self.boxes
                .par_iter()
                .enumerate()
                .filter(|(_, e)| large == 0 || spans(e) <= MAX_CELLS_PER_BOX)
                .flat_map_iter(|(t, e)| {
                    let (l, h) = (cell(e.lo), cell(e.hi));
                    (l[0]..=h[0]).flat_map(move |x| {
                        (l[1]..=h[1]).flat_map(move |y| {
                            (l[2]..=h[2]).map(move |z| (bucket([x, y, z], mask) as u32, t as u32))
                        })
                    })
                }),
        );
        // counting sort: count, running sum (each bucket's end), then fill from the back so
        // that every bucket keeps triangle order and `start[b]` ends at the bucket's start
        self.start.clear();
        self.start.resize(buckets + 1, 0);
        for &(b, _) in &self.keys {
            self.start[b as usize] += 1;
        }
        let mut sum = 0u32;
        for v in &mut self.start {
            sum += *v;
            *v = sum;
        }
        self.entries.clear();
        self.entries.resize(self.keys.len(), Entry::default());
        for &(b, t) in self.keys.iter().rev() {
            let s = &mut self.start[b as usize];
            *s -= 1;
            self.entries[*s as usize] = self.boxes[t as usize];
        }
    }

    /// Integer cell of a point (clamped into the grid).
    fn cell(&self, p: Vec3) -> [i64; 3] {
        cell_at(self.origin, self.cell_m, p)
    }

    /// Triangle `t`'s box as built, grown, metres.
    pub fn bounds(&self, t: u32) -> (Vec3, Vec3) {
        let e = &self.boxes[t as usize];
        (e.lo, e.hi)
    }

    /// Calls `f` once for every triangle whose grown box overlaps the box `lo..=hi` (metres),
    /// in a fixed order: cell by cell over the query box, each pair in the one cell that holds
    /// the low corner of the two boxes' overlap, then the side list of large boxes; or, for a
    /// query box spanning too many cells, every box in triangle order.
    pub fn for_each_overlap(&self, lo: Vec3, hi: Vec3, mut f: impl FnMut(u32)) {
        let overlaps = |blo: Vec3, bhi: Vec3| lo.cmple(bhi).all() && blo.cmple(hi).all();
        let (cl, ch) = (self.cell(lo), self.cell(hi));
        if cells_spanned(cl, ch) > self.boxes.len() / SCAN_CELL_COST {
            for e in &self.boxes {
                if overlaps(e.lo, e.hi) {
                    f(e.tri);
                }
            }
            return;
        }
        for x in cl[0]..=ch[0] {
            for y in cl[1]..=ch[1] {
                for z in cl[2]..=ch[2] {
                    let list = self.bucket_of([x, y, z]);
                    for (k, e) in list.iter().enumerate() {
                        // a triangle whose box touches two cells of one bucket is listed twice,
                        // side by side; a bucket also lists other cells' triangles
                        if k > 0 && list[k - 1].tri == e.tri {
                            continue;
                        }
                        let (mlo, mhi) = (lo.max(e.lo), hi.min(e.hi));
                        if mlo.cmpgt(mhi).any() || self.cell(mlo) != [x, y, z] {
                            continue;
                        }
                        f(e.tri);
                    }
                }
            }
        }
        for e in &self.large {
            if overlaps(e.lo, e.hi) {
                f(e.tri);
            }
        }
    }

    fn bucket_of(&self, c: [i64; 3]) -> &[Entry] {
        let n = self.start.len().saturating_sub(1);
        if n == 0 {
            return &[];
        }
        let b = bucket(c, n - 1);
        &self.entries[self.start[b] as usize..self.start[b + 1] as usize]
    }
}

/// Integer cell of `p` in a grid of `cell_m` cells from `origin`, clamped into the key's range.
#[inline]
fn cell_at(origin: Vec3, cell_m: f32, p: Vec3) -> [i64; 3] {
    let q = (p - origin) / cell_m;
    // truncation is the floor here: negative values clamp to 0 either way (and it compiles
    // to a conversion, where `floor` is a libm call on the baseline x86-64 target)
    [q.x, q.y, q.z].map(|v| (v as i64).clamp(0, KEY_MAX))
}

/// How many cells the cell box `l..=h` holds (saturating).
fn cells_spanned(l: [i64; 3], h: [i64; 3]) -> usize {
    (0..3)
        .map(|k| (h[k] - l[k] + 1).max(0) as usize)
        .fold(1usize, usize::saturating_mul)
}

/// The bucket of a cell: a multiplicative hash of its three indices, masked.
fn bucket(c: [i64; 3], mask: usize) -> usize {
    let h = (c[0] as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (c[1] as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (c[2] as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    ((h ^ (h >> 29)) as usize) & mask
}

/// Each particle's seam class: the smallest particle index joined to it by seam pairs (itself
/// when it has none). Two particles of one class count as the same particle for adjacency.
pub fn seam_classes(n: usize, seams: &[[u32; 2]]) -> Vec<u32> {
    let mut root: Vec<u32> = (0..n as u32).collect();
    fn find(r: &mut [u32], mut x: u32) -> u32 {
        while r[x as usize] != x {
            let p = r[r[x as usize] as usize];
            r[x as usize] = p;
            x = p;
        }
        x
    }
    for &[a, b] in seams {
        if (a as usize) < n && (b as usize) < n {
            let (ra, rb) = (find(&mut root, a), find(&mut root, b));
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            root[hi as usize] = lo;
        }
    }
    (0..n as u32).map(|i| find(&mut root, i)).collect()
}

/// Closest point to `p` on triangle `abc` as barycentric weights (Ericson, Real-Time Collision
/// Detection §5.1.5).
fn closest_barycentric(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> [f32; 3] {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    [1.0 - v - w, v, w]
}

/// A particle–triangle contact found by the parallel search.
#[derive(Debug, Clone, Copy)]
struct Contact {
    particle: u32,
    tri: [u32; 3],
    bary: [f32; 3],
    /// Unit normal pointing to the side the particle must stay on.
    normal: Vec3,
}

/// True when the cloth's triangle normals all lie within [`FLAT_CONE_COS`] of their
/// area-weighted mean: a height field over one plane, which cannot touch itself.
pub fn is_flat(pos: &[Vec3], triangles: &[[u32; 3]]) -> bool {
    let n: Vec<Vec3> = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| pos[i as usize]);
            (b - a).cross(c - a)
        })
        .collect();
    let mean = n.iter().copied().sum::<Vec3>().normalize_or_zero();
    mean != Vec3::ZERO
        && n.iter()
            .all(|v| v.dot(mean) >= FLAT_CONE_COS * v.length() - 1e-12)
}

/// Scratch and cached topology of the self-collision stage, kept by the pipeline between passes
/// (rebuilt when the topology changes). Not part of the checkpointed state: every frame starts
/// its anchors afresh.
///
/// Each particle keeps its own anchor, the position of its last test. Positions are compared in
/// the frame that moves with the cloth's mean step (`drift_m` is that frame's displacement), so
/// that anchors taken at different passes describe one configuration, each particle within a
/// quarter thickness of where it was at its pairs' last test, and a cloth that falls as one
/// moves nothing. Two grids serve a pass: the whole cloth's, built at the last full pass with
/// every box grown by [`GRID_MARGIN`] thicknesses more, so that it holds while the particles
/// stay that close to where they were then; and one over the triangles a partial pass retests.
#[derive(Debug, Clone, Default)]
pub struct SelfCollision {
    /// Every triangle at `built`, grown by the thickness and the margin (valid when
    /// `built.len()` is the particle count).
    grid: TriangleGrid,
    /// Each particle at the last full pass, in the mean step's frame, metres.
    built: Vec<Vec3>,
    /// The thickness `grid` was built for, metres (a new thickness needs a new grid).
    built_th: f32,
    /// The triangles this pass retests, at their anchors and now, grown by the thickness.
    retest: TriangleGrid,
    classes: Vec<u32>,
    topology: (usize, usize, usize),
    /// Mean stretch-spring rest length at the last topology change, metres (0: no springs):
    /// the grid's least cell size and the thickness cap's spacing.
    mean_edge_m: f32,
    /// Each particle's last tested position in the mean step's frame, metres.
    anchor: Vec<Vec3>,
    /// Displacement of the mean step's frame, summed over steps since the topology was set,
    /// metres.
    drift_m: Vec3,
    /// Each particle's distance from its anchor in the mean step's frame (as of the last
    /// [`SelfCollision::after_step`]), metres.
    motion: Vec<f32>,
    /// Scratch: each particle now, in the mean step's frame, metres.
    cur: Vec<Vec3>,
    /// Scratch: the particles a partial pass retests against every triangle.
    fast: Vec<bool>,
    /// Scratch: the triangles a partial pass retests against every particle.
    retested: Vec<bool>,
}

/// The whole cloth's grid of a partial pass is built at the last full pass with boxes grown by
/// this many thicknesses more than the contact distance; a triangle with a corner (or its
/// anchor) that has since left that margin is retested in the pass's own grid instead.
pub const GRID_MARGIN: f32 = 1.0;

/// The thickness self-collision keeps is at most this many times the cloth's mean stretch-spring
/// rest length ([`SelfCollision::thickness_m`]). A thickness near the particle spacing puts a
/// resting cloth's own neighbourhood (a particle and the triangles one ring out, about 0.9
/// spacings away on a regular mesh) inside it, and every pass pushes the cloth apart against its
/// springs: `tryon stress` drapes a sheet scaled with its body to 1 cm, where 3 mm is many times
/// the spacing, and that stretched a spring to 4x until the guard stopped the run.
pub const MAX_THICKNESS_OF_SPACING: f32 = 0.5;

impl SelfCollision {
    /// Starts a frame: every anchor is the cloth as it is now.
    pub fn begin_frame(&mut self, cloth: &Cloth) {
        let topo = (cloth.pos.len(), cloth.triangles.len(), cloth.seams.len());
        if topo != self.topology {
            self.topology = topo;
            self.classes = seam_classes(cloth.pos.len(), &cloth.seams);
            self.mean_edge_m = cloth.mean_stretch_rest_m().unwrap_or(0.0);
            self.drift_m = Vec3::ZERO;
            self.built.clear();
        }
        let drift = self.drift_m;
        self.anchor.clear();
        self.anchor.extend(cloth.pos.iter().map(|x| *x - drift));
        self.motion.clear();
        self.motion.resize(cloth.pos.len(), 0.0);
    }

    /// After an integration step: moves the mean step's frame on by the step's mean over all
    /// particles (still ones count, so a cloth mostly asleep keeps a still frame), measures each
    /// particle's distance from its anchor in that frame, and says whether a pass is due: some
    /// particle is [`PASS_MOTION`] / 2 thicknesses from its anchor (so two particles approached
    /// by at most [`PASS_MOTION`] thicknesses since their last test), or it is the `last` step
    /// of the frame.
    pub fn after_step(&mut self, p: &SimParams, cloth: &Cloth, last: bool) -> bool {
        let n = cloth.pos.len();
        let th = self.thickness_m(p);
        if th <= 0.0 || self.anchor.len() != n || n == 0 {
            return false;
        }
        let sum: Vec3 = cloth
            .pos
            .iter()
            .zip(&cloth.prev)
            .map(|(a, b)| *a - *b)
            .sum();
        self.drift_m += sum / n as f32;
        let drift = self.drift_m;
        self.motion.clear();
        self.motion.extend(
            cloth
                .pos
                .iter()
                .zip(&self.anchor)
                .map(|(x, a)| (*x - drift).distance(*a)),
        );
        let most = self.motion.iter().copied().fold(0.0f32, f32::max);
        last || 2.0 * most >= PASS_MOTION * th
    }

    /// The thickness the passes keep, metres: `self_thickness_m`, at most
    /// [`MAX_THICKNESS_OF_SPACING`] times the mean stretch-spring rest length of the cloth seen
    /// by the last [`SelfCollision::begin_frame`] (0: off).
    pub fn thickness_m(&self, p: &SimParams) -> f32 {
        let th = p.self_thickness_m.max(0.0);
        if self.mean_edge_m > 0.0 {
            th.min(MAX_THICKNESS_OF_SPACING * self.mean_edge_m)
        } else {
            th
        }
    }

    /// One pass: resolves the contacts of awake particles (not in `skip`) with non-adjacent
    /// triangles closer than the thickness ([`SelfCollision::thickness_m`]), then moves the
    /// anchors of the particles tested here to where they are.
    ///
    /// The `last` step's pass is full. Any other is partial: the particles a quarter thickness
    /// or more from their anchors (the fast ones) are retested against every triangle, and every
    /// particle against the triangles that have a fast corner; a slow particle and a slow
    /// triangle have approached by less than half a thickness since the pair's last test, so
    /// they cannot have crossed. A partial pass whose fast and out-of-margin particles are an
    /// eighth of the cloth or more runs full.
    pub fn pass(
        &mut self,
        p: &SimParams,
        cloth: &mut Cloth,
        skip: &[bool],
        last: bool,
    ) -> SelfPassStats {
        let th = self.thickness_m(p);
        let mut stats = SelfPassStats::default();
        let n = cloth.pos.len();
        if th <= 0.0 || self.anchor.len() != n || skip.iter().all(|&s| s) {
            return stats;
        }
        if is_flat(&cloth.pos, &cloth.triangles) {
            stats.flat = true;
            self.reset_anchors(cloth, None);
            return stats;
        }
        let drift = self.drift_m;
        self.cur.clear();
        self.cur.extend(cloth.pos.iter().map(|x| *x - drift));
        // fast: a quarter thickness from the anchor; out of margin: now or at the anchor
        // farther than the whole-cloth grid's margin from where it was built
        let quarter = 0.25 * PASS_MOTION * th;
        let margin = GRID_MARGIN * th;
        let valid = self.built.len() == n && self.built_th == th;
        let out = |i: usize| {
            !valid
                || (self.cur[i] - self.built[i]).abs().max_element() > margin
                || (self.anchor[i] - self.built[i]).abs().max_element() > margin
        };
        self.fast.clear();
        self.fast.extend(self.motion.iter().map(|&m| m >= quarter));
        let stale: Vec<bool> = (0..n).map(|i| self.fast[i] || out(i)).collect();
        let full = last || !valid || 8 * stale.iter().filter(|&&s| s).count() >= n;
        stats.full = full;
        // cells of a mean edge (1 cm without springs), at least two thicknesses
        let edge = if self.mean_edge_m > 0.0 {
            self.mean_edge_m
        } else {
            0.01
        };
        let cell = edge.max(2.0 * th);
        let tris = &cloth.triangles;
        // the retested triangles: all in a full pass, else those with a fast or
        // out-of-margin corner (read by partial passes only)
        self.retested.clear();
        let ids: Option<Vec<u32>> = (!full).then(|| {
            self.retested
                .extend(tris.iter().map(|t| t.iter().any(|&v| stale[v as usize])));
            (0..tris.len() as u32)
                .filter(|&t| self.retested[t as usize])
                .collect()
        });
        self.retest
            .build_some(&self.cur, &self.anchor, tris, ids.as_deref(), th, cell);
        let near = Near {
            th,
            classes: &self.classes,
            pos: &cloth.pos,
            cur: &self.cur,
            anchor: &self.anchor,
            tris,
            motion: &self.motion,
        };
        let (grid, retest, retested, fast) = (&self.grid, &self.retest, &self.retested, &self.fast);
        let awake: Vec<u32> = (0..n as u32).filter(|&i| !skip[i as usize]).collect();
        stats.tested = if full {
            awake.len()
        } else {
            awake.iter().filter(|&&i| fast[i as usize]).count()
        };
        // every awake particle against the retested triangles; a fast one also against the
        // others, in the whole cloth's grid
        let contacts: Vec<Contact> = awake
            .par_iter()
            .flat_map_iter(|&i| {
                let mut found = Vec::new();
                let (x, x0) = (near.cur[i as usize], near.anchor[i as usize]);
                let (lo, hi) = (x.min(x0), x.max(x0));
                retest.for_each_overlap(lo, hi, |t| found.extend(near.contact(i, t)));
                if !full && fast[i as usize] {
                    grid.for_each_overlap(lo, hi, |t| {
                        if !retested[t as usize] {
                            found.extend(near.contact(i, t));
                        }
                    });
                }
                found
            })
            .collect();
        for c in &contacts {
            if resolve(cloth, skip, p, th, c) {
                stats.contacts += 1;
            }
        }
        if full {
            self.reset_anchors(cloth, None);
            // the whole cloth's grid for the partial passes to come, here
            self.built.clone_from(&self.anchor);
            self.built_th = th;
            self.grid.build(
                &self.built,
                &self.built,
                &cloth.triangles,
                th + margin,
                cell,
            );
        } else {
            let fast = std::mem::take(&mut self.fast);
            self.reset_anchors(cloth, Some(&fast));
            self.fast = fast;
        }
        stats
    }

    /// Moves the anchors of the particles in `only` (all when `None`) to where they are now.
    fn reset_anchors(&mut self, cloth: &Cloth, only: Option<&[bool]>) {
        let drift = self.drift_m;
        for (i, x) in cloth.pos.iter().enumerate() {
            if only.is_none_or(|f| f[i]) {
                self.anchor[i] = *x - drift;
                self.motion[i] = 0.0;
            }
        }
    }
}

/// What the candidate test of one pass reads.
struct Near<'a> {
    th: f32,
    classes: &'a [u32],
    pos: &'a [Vec3],
    /// Each particle now and at its anchor, in the mean step's frame, metres.
    cur: &'a [Vec3],
    anchor: &'a [Vec3],
    tris: &'a [[u32; 3]],
    motion: &'a [f32],
}

impl Near<'_> {
    /// The contact of particle `i` with triangle `t`, when `t` is not adjacent to it and `i`
    /// is within the thickness of it, or behind it by less than their motions since their
    /// anchors (it may have crossed): the normal points to the side `i` was on at the anchors
    /// when it crossed through the face (over it at the anchors and now, the triangle facing the
    /// same way), else to the side it is on.
    fn contact(&self, i: u32, t: u32) -> Option<Contact> {
        let ci = self.classes[i as usize];
        let tri = self.tris[t as usize];
        if tri.iter().any(|&v| self.classes[v as usize] == ci) {
            return None;
        }
        let x = self.pos[i as usize];
        let [a, b, c] = tri.map(|v| self.pos[v as usize]);
        let n = (b - a).cross(c - a).normalize_or_zero();
        if n == Vec3::ZERO {
            return None;
        }
        let w = closest_barycentric(x, a, b, c);
        let q = w[0] * a + w[1] * b + w[2] * c;
        let dist = x.distance(q);
        let normal = if w.iter().all(|&v| v > 0.0) {
            // over the face: the side the particle was on at the anchors, so one that crossed
            // the face since then is pushed back (the frame's offset cancels in the side)
            let x0 = self.anchor[i as usize];
            let [a0, b0, c0] = tri.map(|v| self.anchor[v as usize]);
            let q0 = w[0] * a0 + w[1] * b0 + w[2] * c0;
            let n0 = (b0 - a0).cross(c0 - a0);
            let was = if (x0 - q0).dot(n0) < 0.0 { -n } else { n };
            let now = if (x - q).dot(n) < 0.0 { -n } else { n };
            if was == now {
                was
            } else {
                // the sides differ: a crossing only if the particle was over the face at the
                // anchors too, and the triangle did not turn over; else it went round an edge
                // of it (cloth sliding over a fold), and is kept on the side it is on
                let w0 = closest_barycentric(x0, a0, b0, c0);
                if w0.iter().all(|&v| v > 0.0) && n0.dot(n) > 0.0 {
                    was
                } else {
                    now
                }
            }
        } else if dist > 0.0 {
            // beside an edge or a corner: away from the closest point
            (x - q) / dist
        } else {
            return None;
        };
        let gap = (x - q).dot(normal);
        let reach = self.th
            + self.motion[i as usize]
            + tri
                .iter()
                .map(|&v| self.motion[v as usize])
                .fold(0.0, f32::max);
        (gap < self.th && (dist < self.th || -gap < reach)).then_some(Contact {
            particle: i,
            tri,
            bary: w,
            normal,
        })
    }
}

/// Position correction and velocity filter of one contact; false when it needed none.
fn resolve(cloth: &mut Cloth, skip: &[bool], p: &SimParams, th: f32, c: &Contact) -> bool {
    let inv = |k: u32| {
        if skip[k as usize] {
            0.0
        } else {
            1.0 / cloth.mass[k as usize].max(1e-12)
        }
    };
    let i = c.particle;
    let wi = inv(i);
    let wt = c.tri.map(inv);
    let b = c.bary;
    let denom = wi + b[0] * b[0] * wt[0] + b[1] * b[1] * wt[1] + b[2] * b[2] * wt[2];
    if denom <= 0.0 {
        return false;
    }
    let n = c.normal;
    let at = |v: &[Vec3]| {
        b[0] * v[c.tri[0] as usize] + b[1] * v[c.tri[1] as usize] + b[2] * v[c.tri[2] as usize]
    };
    let gap = (cloth.pos[i as usize] - at(&cloth.pos)).dot(n);
    if gap >= th {
        return false;
    }
    // position: C = gap - th >= 0, gradients n and -b_k n
    let lambda = (th - gap) / denom;
    cloth.pos[i as usize] += lambda * wi * n;
    for k in 0..3 {
        cloth.pos[c.tri[k] as usize] -= lambda * b[k] * wt[k] * n;
    }
    // velocity: stop the approach, Coulomb friction on the sliding part
    let rel = cloth.vel[i as usize] - at(&cloth.vel);
    let vn = rel.dot(n);
    if vn < 0.0 {
        let vt = rel - vn * n;
        let vt_len = vt.length();
        let fric = if vt_len > 0.0 {
            (p.friction * -vn / vt_len).min(1.0)
        } else {
            0.0
        };
        let dv = -vn * n - fric * vt;
        let l = 1.0 / denom;
        cloth.vel[i as usize] += l * wi * dv;
        for k in 0..3 {
            cloth.vel[c.tri[k] as usize] -= l * b[k] * wt[k] * dv;
        }
    }
    true
}

/// Orientation of `d` against the plane `abc` (six times the signed volume), in f64.
fn orient(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> f64 {
    let s = |u: [f64; 3], v: [f64; 3]| [u[0] - v[0], u[1] - v[1], u[2] - v[2]];
    let (ab, ac, ad) = (s(b, a), s(c, a), s(d, a));
    ab[0] * (ac[1] * ad[2] - ac[2] * ad[1]) - ab[1] * (ac[0] * ad[2] - ac[2] * ad[0])
        + ab[2] * (ac[0] * ad[1] - ac[1] * ad[0])
}

/// True when segment `pq` crosses the interior of triangle `abc` (strictly: touching and
/// coplanar segments do not count).
fn segment_crosses(p: [f64; 3], q: [f64; 3], t: &[[f64; 3]; 3]) -> bool {
    let (o1, o2) = (orient(t[0], t[1], t[2], p), orient(t[0], t[1], t[2], q));
    if o1 * o2 >= 0.0 {
        return false;
    }
    let s1 = orient(p, q, t[0], t[1]);
    let s2 = orient(p, q, t[1], t[2]);
    let s3 = orient(p, q, t[2], t[0]);
    (s1 > 0.0 && s2 > 0.0 && s3 > 0.0) || (s1 < 0.0 && s2 < 0.0 && s3 < 0.0)
}

/// True when two triangles intersect: an edge of one crosses the other (exact up to f64
/// rounding; coplanar overlaps are not counted).
pub fn triangles_intersect(a: &[Vec3; 3], b: &[Vec3; 3]) -> bool {
    let f = |t: &[Vec3; 3]| t.map(|v| [v.x as f64, v.y as f64, v.z as f64]);
    let (ta, tb) = (f(a), f(b));
    (0..3).any(|k| segment_crosses(ta[k], ta[(k + 1) % 3], &tb))
        || (0..3).any(|k| segment_crosses(tb[k], tb[(k + 1) % 3], &ta))
}

/// Pairs of cloth triangles that intersect and share no particle (seam partners count as one
/// particle): the exact test of [`triangles_intersect`] on every pair whose boxes share a cell
/// of a [`TriangleGrid`].
pub fn self_intersections(cloth: &Cloth) -> usize {
    let (pos, tris) = (&cloth.pos, &cloth.triangles);
    if tris.is_empty() {
        return 0;
    }
    let classes = seam_classes(pos.len(), &cloth.seams);
    let mean_edge = cloth.mean_stretch_rest_m().unwrap_or(0.0).max(1e-4);
    let mut grid = TriangleGrid::default();
    grid.build(pos, pos, tris, 0.0, 2.0 * mean_edge);
    let corners = |t: u32| tris[t as usize].map(|v| pos[v as usize]);
    (0..tris.len() as u32)
        .into_par_iter()
        .map(|t| {
            let (lo, hi) = grid.bounds(t);
            let ct = tris[t as usize].map(|v| classes[v as usize]);
            let mut n = 0usize;
            grid.for_each_overlap(lo, hi, |u| {
                if u <= t {
                    return;
                }
                let cu = tris[u as usize].map(|v| classes[v as usize]);
                if !ct.iter().any(|c| cu.contains(c))
                    && triangles_intersect(&corners(t), &corners(u))
                {
                    n += 1;
                }
            });
            n
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two unit triangles, the second `dz` above the first and shifted so they do not share
    /// particles.
    fn two_layers(dz: f32) -> Cloth {
        let pos = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.2, 0.2, dz),
            Vec3::new(1.2, 0.2, dz),
            Vec3::new(0.2, 1.2, dz),
        ];
        Cloth::from_mesh(pos, vec![[0, 1, 2], [3, 4, 5]], 0.1)
    }

    /// The grid's overlap query against every box tested one by one: small queries (mostly
    /// inside one cell) and large ones (many cells, where the reference-cell rule removes the
    /// repeats) each yield every overlapping triangle exactly once, on swept, grown boxes of
    /// random triangles.
    #[test]
    fn grid_overlaps_match_a_brute_force_scan() {
        let mut seed = 0x2545_f491_u64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut v = || Vec3::new(rnd(), rnd(), rnd());
        let n = 300;
        let from: Vec<Vec3> = (0..3 * n).map(|_| v()).collect();
        let pos: Vec<Vec3> = from.iter().map(|p| *p + 0.05 * (v() - 0.5)).collect();
        // small triangles: each corner near the first
        let (pos, from): (Vec<Vec3>, Vec<Vec3>) = (0..3 * n)
            .map(|i| {
                let a = i - i % 3;
                (
                    pos[a] + 0.1 * (pos[i] - pos[a]),
                    from[a] + 0.1 * (from[i] - from[a]),
                )
            })
            .unzip();
        // every 25th triangle large (a corner 0.6 m out): listed on the side list
        let pos: Vec<Vec3> = pos
            .iter()
            .enumerate()
            .map(|(i, p)| {
                if i % 75 == 1 {
                    *p + Vec3::splat(0.6)
                } else {
                    *p
                }
            })
            .collect();
        let tris: Vec<[u32; 3]> = (0..n as u32)
            .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
            .collect();
        let mut grid = TriangleGrid::default();
        grid.build(&pos, &from, &tris, 0.003, 0.01);
        assert_eq!(grid.large.len(), n / 25);
        for q in 0..600 {
            // small (mostly one cell), a few cells, and more cells than a scan of all costs
            let size = [0.002, 0.05, 0.3][q % 3];
            let lo = v();
            let hi = lo + size * v();
            let mut got = Vec::new();
            grid.for_each_overlap(lo, hi, |t| got.push(t));
            got.sort_unstable();
            let want = overlapping_boxes(&grid, n, lo, hi);
            assert_eq!(got, want, "query {q}: {lo} .. {hi}");
        }
    }

    /// The first `n` triangles of `grid` whose box overlaps `lo..=hi`, tested one by one, in
    /// triangle order: what a lookup must yield.
    fn overlapping_boxes(grid: &TriangleGrid, n: usize, lo: Vec3, hi: Vec3) -> Vec<u32> {
        (0..n as u32)
            .filter(|&t| {
                let (blo, bhi) = grid.bounds(t);
                lo.cmple(bhi).all() && blo.cmple(hi).all()
            })
            .collect()
    }

    /// A sheet of 20,000 small triangles with one corner thrown 100 m away (a torn spring):
    /// the grid lists the triangles around that corner on the side list, not in the billions of
    /// cells their boxes cross, and the exact judge still finishes (the torn triangles leave the
    /// sheet from its own corners and pierce none of it).
    #[test]
    fn a_triangle_torn_across_the_scene_costs_no_more_than_a_small_one() {
        // 101 × 101 particles over a 1 m box: 1.5 m of side, 1.5 cm apart
        let body = crate::mesh::Aabb {
            min: Vec3::ZERO,
            max: Vec3::ONE,
        };
        let mut cloth = crate::cloth::sheet::sheet_cloth(&body, 101 * 101, &SimParams::default());
        let n = cloth.triangles.len();
        assert_eq!(n, 20_000);
        let mean = cloth.mean_stretch_rest_m().expect("the sheet has springs");
        let mut whole = TriangleGrid::default();
        whole.build(&cloth.pos, &cloth.pos, &cloth.triangles, 0.003, 2.0 * mean);
        let far = cloth.pos.len() / 2 + 50;
        cloth.pos[far] += Vec3::new(100.0, 50.0, 30.0);
        let mut grid = TriangleGrid::default();
        grid.build(&cloth.pos, &cloth.pos, &cloth.triangles, 0.003, 2.0 * mean);
        assert!(
            !grid.large.is_empty() && grid.large.len() <= 6,
            "{}",
            grid.large.len()
        );
        assert!(
            grid.entries.len() <= 8 * n,
            "{} listings for {n} triangles",
            grid.entries.len()
        );
        // a query the size of the torn box scans the boxes instead of its cells
        let (lo, hi) = grid.bounds(grid.large[0].tri);
        let mut hits = Vec::new();
        grid.for_each_overlap(lo, hi, |t| hits.push(t));
        assert_eq!(hits, overlapping_boxes(&grid, n, lo, hi));
        // the cells keep the sheet's own size: the torn boxes do not widen them
        assert!(
            grid.cell_m < 1.1 * whole.cell_m,
            "{} against {} untorn",
            grid.cell_m,
            whole.cell_m
        );
        // the torn triangles leave the sheet from its own corners, so they pierce none of it;
        // the judge finishes
        assert_eq!(self_intersections(&cloth), 0);
    }

    #[test]
    fn crossing_triangles_intersect_and_parallel_ones_do_not() {
        let a = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let b = [
            Vec3::new(0.2, 0.2, -1.0),
            Vec3::new(0.2, 0.2, 1.0),
            Vec3::new(0.3, 0.25, 1.0),
        ];
        assert!(triangles_intersect(&a, &b));
        let c = a.map(|v| v + Vec3::Z * 0.01);
        assert!(!triangles_intersect(&a, &c));
        let cloth = two_layers(0.01);
        assert_eq!(self_intersections(&cloth), 0);
    }

    #[test]
    fn a_particle_inside_the_thickness_is_pushed_out_momentum_kept() {
        let mut cloth = two_layers(0.002);
        // a third layer so the cloth is not flat
        let p = SimParams {
            self_thickness_m: 0.004,
            ..SimParams::default()
        };
        cloth.vel[3] = Vec3::new(0.0, 0.0, -1.0);
        let mut sc = SelfCollision::default();
        sc.begin_frame(&cloth);
        // the two parallel layers are flat: no work
        let skip = vec![false; cloth.len()];
        assert!(sc.pass(&p, &mut cloth, &skip, true).flat);
        // tilt the first triangle's normal away so the cone is wide
        cloth.triangles[0] = [0, 2, 1];
        sc.begin_frame(&cloth);
        let momentum =
            |c: &Cloth| -> Vec3 { c.vel.iter().zip(&c.mass).map(|(v, m)| *v * *m).sum() };
        let m0 = momentum(&cloth);
        let s = sc.pass(&p, &mut cloth, &skip, true);
        assert!(s.contacts >= 1, "{s:?}");
        // particle 3 sits over triangle 0 at (0.2, 0.2): now the thickness above it
        let under = 0.6 * cloth.pos[0].z + 0.2 * cloth.pos[1].z + 0.2 * cloth.pos[2].z;
        assert!(cloth.pos[3].z - under >= 0.004 - 1e-5, "{:?}", cloth.pos);
        assert!(cloth.pos[0].z < 0.0);
        // the filter only exchanges momentum
        assert!((momentum(&cloth) - m0).length() < 1e-6);
        assert!(cloth.vel[3].z - cloth.vel[0].z >= -1e-6);
    }

    /// A resting sheet of 1 mm spacing, bent so it is not flat, with a thickness of 5 mm: the
    /// thickness kept is half the mean spacing, so the pass finds no contact and moves nothing
    /// (at 5 mm every particle would be inside the thickness of triangles one ring out, and the
    /// pass would push the sheet apart against its springs).
    #[test]
    fn a_thickness_beyond_the_spacing_is_capped_at_half_of_it() {
        let mm = 0.001;
        let (nx, ny) = (12usize, 12usize);
        let mut pos = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let x = i as f32 * mm;
                // bent round a cylinder of radius 4 mm (through 158 degrees: not flat)
                let a = x / (4.0 * mm);
                pos.push(Vec3::new(
                    4.0 * mm * a.sin(),
                    j as f32 * mm,
                    4.0 * mm * (1.0 - a.cos()),
                ));
            }
        }
        let mut tris = Vec::new();
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let k = (j * nx + i) as u32;
                let (a, b, c, d) = (k, k + 1, k + nx as u32, k + nx as u32 + 1);
                tris.extend([[a, b, d], [a, d, c]]);
            }
        }
        let mut cloth = Cloth::from_mesh(pos, tris, 0.1);
        let before = cloth.pos.clone();
        let p = SimParams {
            self_thickness_m: 5.0 * mm,
            ..SimParams::default()
        };
        let mut sc = SelfCollision::default();
        sc.begin_frame(&cloth);
        let th = sc.thickness_m(&p);
        let mean: f32 =
            cloth.stretch.iter().map(|s| s.rest_m).sum::<f32>() / cloth.stretch.len() as f32;
        assert!(
            (th - MAX_THICKNESS_OF_SPACING * mean).abs() < 1e-7,
            "{th} against mean {mean}"
        );
        let skip = vec![false; cloth.len()];
        let s = sc.pass(&p, &mut cloth, &skip, true);
        assert!(!s.flat);
        assert_eq!(s.contacts, 0, "{s:?}");
        assert_eq!(cloth.pos, before);
        // a thickness under the cap is kept as set
        let thin = SimParams {
            self_thickness_m: 0.2 * mm,
            ..p
        };
        assert_eq!(sc.thickness_m(&thin), 0.2 * mm);
    }

    /// A triangle slides far from where the whole-cloth grid saw it (its anchors moving with
    /// it, pass after pass), stops, and a particle then drops through it in one step: the
    /// partial pass still finds the pair (the triangle is out of the grid's margin, so it is
    /// retested) and puts the particle back on its side.
    #[test]
    fn a_triangle_that_left_the_grid_margin_is_still_found() {
        let mm = 0.001;
        // T at the origin, P (the dropping particle's triangle, upside down so the cloth is
        // not flat) 10 mm up, and 20 padding triangles a metre away
        let mut pos = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(20.0 * mm, 0.0, 0.0),
            Vec3::new(0.0, 20.0 * mm, 0.0),
            Vec3::new(89.0 * mm, 5.0 * mm, 10.0 * mm),
            Vec3::new(89.0 * mm, 25.0 * mm, 10.0 * mm),
            Vec3::new(109.0 * mm, 5.0 * mm, 10.0 * mm),
        ];
        let mut tris = vec![[0, 1, 2], [3, 4, 5]];
        for k in 0..20u32 {
            let o = Vec3::new(1.0, 0.05 * k as f32, 0.0);
            pos.extend([o, o + Vec3::X * 0.02, o + Vec3::Y * 0.02]);
            tris.push([6 + 3 * k, 7 + 3 * k, 8 + 3 * k]);
        }
        let mut cloth = Cloth::from_mesh(pos, tris, 0.1);
        let p = SimParams {
            self_thickness_m: 0.004,
            ..SimParams::default()
        };
        let skip = vec![false; cloth.len()];
        let mut sc = SelfCollision::default();
        sc.begin_frame(&cloth);
        assert!(sc.pass(&p, &mut cloth, &skip, true).full);
        // T slides 84 mm along x, 6 mm a step, the padding with the mean step (3 mm), so that
        // only T and P are fast; every step's pass is partial and moves T's anchors
        let step = |cloth: &mut Cloth, moves: &dyn Fn(usize) -> Vec3| {
            cloth.prev.clone_from(&cloth.pos);
            for i in 0..cloth.len() {
                cloth.pos[i] += moves(i);
            }
        };
        for _ in 0..14 {
            step(&mut cloth, &|i| match i {
                0..=2 => Vec3::X * 6.0 * mm,
                3..=5 => Vec3::ZERO,
                _ => Vec3::X * 3.0 * mm,
            });
            assert!(sc.after_step(&p, &cloth, false));
            let s = sc.pass(&p, &mut cloth, &skip, false);
            assert!(!s.full && s.tested < cloth.len(), "{s:?}");
        }
        // T (now at x 84-104 mm) stops; particle 3 drops from 10 mm over it to 3 mm under it
        step(&mut cloth, &|i| {
            if i == 3 {
                Vec3::Z * -13.0 * mm
            } else {
                Vec3::ZERO
            }
        });
        assert!(sc.after_step(&p, &cloth, false));
        let s = sc.pass(&p, &mut cloth, &skip, false);
        assert!(!s.full && s.contacts >= 1, "{s:?}");
        assert!(cloth.pos[3].z > cloth.pos[0].z, "{:?}", &cloth.pos[..6]);
    }

    #[test]
    fn a_particle_that_crossed_a_triangle_goes_back_to_its_side() {
        let mut cloth = two_layers(0.002);
        cloth.triangles[0] = [0, 2, 1];
        let p = SimParams {
            self_thickness_m: 0.004,
            ..SimParams::default()
        };
        let mut sc = SelfCollision::default();
        sc.begin_frame(&cloth);
        // particle 3 tunnels 3 mm below triangle 0 in one step
        cloth.pos[3].z = -0.003;
        let skip = vec![false; cloth.len()];
        assert!(sc.after_step(&p, &cloth, true));
        sc.pass(&p, &mut cloth, &skip, true);
        assert!(cloth.pos[3].z > cloth.pos[0].z, "{:?}", cloth.pos);
    }

    /// A particle that was beside triangle 0 at its anchor, 2 mm above its plane, and came
    /// round the triangle's edge to end 2 mm under its face (it crossed the plane outside the
    /// triangle) did not pass through it: it is kept under the face, not pushed back up
    /// through it.
    #[test]
    fn a_particle_that_came_round_an_edge_stays_on_its_side() {
        let mut cloth = two_layers(0.002);
        cloth.triangles[0] = [0, 2, 1];
        cloth.pos[3] = Vec3::new(-0.2, 0.3, 0.002);
        let p = SimParams {
            self_thickness_m: 0.004,
            ..SimParams::default()
        };
        let mut sc = SelfCollision::default();
        sc.begin_frame(&cloth);
        // it crosses the plane z = 0 at x = -0.095, beside the face
        cloth.pos[3] = Vec3::new(0.01, 0.3, -0.002);
        let skip = vec![false; cloth.len()];
        assert!(sc.after_step(&p, &cloth, true));
        let s = sc.pass(&p, &mut cloth, &skip, true);
        assert_eq!(s.contacts, 1, "{s:?}");
        // the face's height under the particle (corners at x, y = 0 / 1 in the plane)
        let (x, y) = (cloth.pos[3].x, cloth.pos[3].y);
        let [a, b, c] = [0, 1, 2].map(|k| cloth.pos[k].z);
        let face_z = (1.0 - x - y) * a + x * b + y * c;
        assert!(cloth.pos[3].z < face_z - 0.004 + 1e-4, "{:?}", cloth.pos);
    }
}
