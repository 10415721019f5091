//! Layered depth maps (issue 17): every entry and exit of each camera ray through the ε-offset
//! body, so that a ray that crosses the body more than twice (fingers, toes, a hand in front of
//! the thigh) is not read as one solid slab from its first entry to its last exit.
//!
//! The CPU bake rasterises the ε-offset body once more on the front camera with the two-map
//! baker's rule (pixel centres, top-left fill, the same offset vertices and frame) and records
//! every crossing of each pixel's ray: its depth, its facing (entry or exit, from the winding of
//! the triangle in image space) and its interpolated normal. Walking a pixel's crossings in depth
//! order with a winding count gives the intervals where the ray is inside the body (inside =
//! winding > 0, which is "an odd number of crossings in front of the point" for a body whose
//! parts do not overlap, and stays right where the ε-offset surfaces of touching parts do).
//!
//! The intervals of a pixel are dealt to **slabs**, each a pair of ordinary [`BodyMaps`]
//! (front = an interval's entry, back = its exit, mirrored as the back camera sees it): the
//! longest interval to slab 0 (the main part, so that slab 0 stays continuous across the
//! silhouette of a part in front of it), the others to slabs 1.. in depth order. Slab 0 is the
//! two-map bake itself, with front and back replaced only at the pixels whose ray has more
//! than one interval, so a body whose every ray crosses at most twice has one slab
//! that *is* the two-map bake and pays nothing extra. Extra slabs exist only when some ray needs
//! them; `k = 2 × slabs` is chosen per scene from the bake (the largest number of intervals any
//! ray has), capped at [`MAX_LAYERS`] (the tail intervals of a deeper ray merge into the last).
//!
//! Each slab is an ordinary [`crate::collide::MapView`], so the collision kernel's walk, slide
//! and inside test run on it unchanged: [`LayeredMaps::collide`] runs the kernel on slab 0 for
//! every particle and on each extra slab for the particles whose step meets that slab's box;
//! the point is inside the body when it is inside some slab ([`LayeredMaps::is_inside`]), and
//! the walk and response of a slab read the layer that was crossed.

use super::cpu::{bake_cpu, edge, is_top_left, validate};
use super::BakeError;
use crate::collide::frame::Side;
use crate::collide::maps::{encode_normal, BodyMaps};
use crate::collide::{
    collide_particles, collide_particles_with, detect, CollisionStats, ContactParams, ParticleView,
};
use crate::mesh::{Aabb, TriMesh};
use glam::Vec3;
use rayon::prelude::*;

/// Most depth layers per camera ray kept (entries plus exits): 4 slabs.
pub const MAX_LAYERS: usize = 8;

/// Fewest particles for which the layered collision's scans run on the thread pool.
const PARALLEL_MIN: usize = 4096;

/// Side of the square tiles, pixels, by which a particle finds whether an extra slab may touch
/// it (the extra slabs cover a few small regions: fingers, toes, ears).
pub const TILE: usize = 8;

/// One crossing of a pixel's front ray with the offset surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// Front-camera normalised depth.
    pub z: f32,
    /// The triangle's facing in the front image (+1 or −1; which of the two marks an entry is
    /// decided by the nearest crossings of most pixels, so either convention works).
    pub facing: i8,
    /// Encoded interpolated unit normal ([`encode_normal`]).
    pub normal: [i16; 2],
}

/// Every crossing of each front-camera pixel's ray, in compressed rows: pixel `i` (row-major,
/// row 0 at the bottom) holds `list[start[i]..start[i + 1]]`. Made by the CPU rasteriser here
/// or by the GPU baker's depth peeling; [`layered_from_crossings`] turns it into slabs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Crossings {
    /// Offsets into `list`, one per pixel plus one.
    pub start: Vec<u32>,
    /// The crossings, pixel by pixel (any order within a pixel).
    pub list: Vec<Crossing>,
}

/// How the layered bake saw the body.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LayerStats {
    /// Largest number of surface crossings of any front ray.
    pub max_crossings: usize,
    /// Pixels whose ray is inside the body on more than one interval.
    pub multi_pixels: usize,
    /// Pixels whose crossings did not pair up (open or inconsistently wound mesh): read as one
    /// interval from the first entry to the last exit, as the two maps do.
    pub unpaired_pixels: usize,
    /// Layers per ray kept (2 × slabs).
    pub layers: usize,
}

/// Layered body maps: slab 0 (the two-map bake where no ray needs more) and the extra slabs.
#[derive(Debug, Clone)]
pub struct LayeredMaps {
    /// Slab 0: the two-map bake, the longest interval where a ray has several; slab `j > 0`:
    /// the other intervals in depth order (front = entry, back = exit).
    pub slabs: Vec<BodyMaps>,
    /// World box of each slab's surface points, padded by two pixels (slab 0: its frame box).
    pub boxes: Vec<Aabb>,
    /// Per slab, the [`TILE`]-pixel tiles of the front image that hold or border a covered
    /// pixel (one tile of dilation), row-major, `tiles × tiles`; empty for slab 0.
    masks: Vec<Vec<bool>>,
    /// Tiles per map side.
    tiles: usize,
    /// What the bake found.
    pub stats: LayerStats,
    /// The side camera pair, where the front/back view misses points under an edge-on
    /// surface ([`LayeredMaps::add_side_view`], `bake::side`).
    side: Option<Box<super::side::SideView>>,
}

/// Bakes the layered maps of `body` offset by `epsilon_m` metres at `map_size` pixels
/// (see the module docs). Errors as [`bake_cpu`].
pub fn bake_layered(
    body: &TriMesh,
    epsilon_m: f32,
    map_size: u32,
) -> Result<LayeredMaps, BakeError> {
    validate(body, epsilon_m, map_size)?;
    let two = bake_cpu(body, epsilon_m, map_size)?;
    let crossings = cpu_crossings(body, epsilon_m, &two);
    Ok(layered_from_crossings(two, crossings))
}

/// Every crossing of each front ray of `two`'s frame with `body` offset by `epsilon_m`
/// (the two-map baker's rule: pixel centres, top-left fill, the same offset vertices).
fn cpu_crossings(body: &TriMesh, epsilon_m: f32, two: &BodyMaps) -> Crossings {
    let (frame, map_size) = (two.frame, two.size);
    let size = map_size as usize;
    let img: Vec<Vec3> = body
        .positions
        .iter()
        .zip(&body.normals)
        .map(|(p, n)| frame.to_side_image(*p + epsilon_m * *n, Side::Front, map_size))
        .collect();
    // pass 1 counts the crossings per pixel, pass 2 fills them (compressed rows)
    let mut count = vec![0u32; size * size];
    for_each_crossing(&body.triangles, &img, &body.normals, size, |i, _| {
        count[i] += 1;
    });
    let mut start = vec![0u32; size * size + 1];
    for i in 0..size * size {
        start[i + 1] = start[i] + count[i];
    }
    let mut fill = start.clone();
    let mut list = vec![
        Crossing {
            z: 0.0,
            facing: 0,
            normal: [0, 0],
        };
        start[size * size] as usize
    ];
    for_each_crossing(&body.triangles, &img, &body.normals, size, |i, c| {
        list[fill[i] as usize] = c;
        fill[i] += 1;
    });
    Crossings { start, list }
}

/// The layered maps from the two-map bake `two` and every crossing of its front rays
/// (`crossings`, same frame and size): intervals by winding count, dealt to slabs as the
/// module docs say. The CPU bake ([`bake_layered`]) and the GPU baker's depth peeling share it.
pub fn layered_from_crossings(two: BodyMaps, crossings: Crossings) -> LayeredMaps {
    let frame = two.frame;
    let map_size = two.size;
    let epsilon_m = two.epsilon_m;
    let size = map_size as usize;
    let Crossings {
        start,
        list: mut cross,
    } = crossings;
    assert_eq!(
        start.len(),
        size * size + 1,
        "crossings of another map size"
    );
    // the facing of entries: that of most pixels' nearest crossing
    let mut vote = 0i64;
    let mut stats = LayerStats::default();
    for i in 0..size * size {
        let list = &mut cross[start[i] as usize..start[i + 1] as usize];
        stats.max_crossings = stats.max_crossings.max(list.len());
        list.sort_by(|a, b| a.z.total_cmp(&b.z));
        if let Some(c) = list.first() {
            vote += c.facing as i64;
        }
    }
    let entry = if vote >= 0 { 1i8 } else { -1 };
    // per pixel with more than two crossings: its inside intervals by winding count
    let max_slabs = MAX_LAYERS / 2;
    let mut multi: Vec<(usize, Vec<(Crossing, Crossing)>)> = Vec::new();
    for i in 0..size * size {
        let list = &cross[start[i] as usize..start[i + 1] as usize];
        if list.len() <= 2 {
            continue;
        }
        match intervals(list, entry) {
            Some(mut iv) if iv.len() > 1 => {
                if iv.len() > max_slabs {
                    let last = iv[iv.len() - 1].1;
                    iv.truncate(max_slabs);
                    iv[max_slabs - 1].1 = last;
                }
                // the longest interval goes to slab 0, the rest in depth order: the main part
                // (the torso behind a hand) then stays in one slab across the silhouette of
                // the part in front, instead of slab 0 jumping from the hand to the torso
                // there (a bilinear ramp through the gap)
                // the nearest unless another is longer by a quarter: near-equal parts keep
                // depth order, so neighbouring pixels do not alternate between them
                let len = |k: usize| iv[k].1.z - iv[k].0.z;
                let mut longest = 0;
                for k in 1..iv.len() {
                    if len(k) > 1.25 * len(longest) {
                        longest = k;
                    }
                }
                let main = iv.remove(longest);
                iv.insert(0, main);
                multi.push((i, iv));
            }
            Some(_) => {}
            None => stats.unpaired_pixels += 1,
        }
    }
    stats.multi_pixels = multi.len();
    let slabs_n = multi.iter().map(|(_, iv)| iv.len()).max().unwrap_or(1);
    stats.layers = 2 * slabs_n;
    let mut boxes = vec![frame.aabb()];
    let mut slabs = vec![two];
    for _ in 1..slabs_n {
        slabs.push(BodyMaps::empty(frame, map_size, epsilon_m));
        boxes.push(Aabb::EMPTY);
    }
    for (i, iv) in &multi {
        let (x, y) = (i % size, i / size);
        let back_i = y * size + (size - 1 - x);
        for (j, (a, b)) in iv.iter().enumerate() {
            let f = slabs[j].side_mut(Side::Front);
            f.depth[*i] = a.z;
            f.normal[*i] = a.normal;
            if j > 0 {
                let centre = (x as f32 + 0.5, y as f32 + 0.5);
                for z in [a.z, b.z] {
                    boxes[j].grow(frame.from_side_image(
                        Vec3::new(centre.0, centre.1, z),
                        Side::Front,
                        map_size,
                    ));
                }
            }
            let bk = slabs[j].side_mut(Side::Back);
            bk.depth[back_i] = 1.0 - b.z;
            bk.normal[back_i] = b.normal;
        }
    }
    let pad = 2.0 * frame.pixel_m(map_size);
    for b in boxes.iter_mut().skip(1) {
        *b = b.padded(pad);
    }
    let tiles = size.div_ceil(TILE);
    let mut masks = vec![Vec::new()];
    for slab in slabs.iter().skip(1) {
        let mut m = vec![false; tiles * tiles];
        for (i, &d) in slab.front.depth.iter().enumerate() {
            if d < crate::collide::maps::FAR {
                let (tx, ty) = ((i % size) / TILE, (i / size) / TILE);
                for y in ty.saturating_sub(1)..(ty + 2).min(tiles) {
                    for x in tx.saturating_sub(1)..(tx + 2).min(tiles) {
                        m[y * tiles + x] = true;
                    }
                }
            }
        }
        masks.push(m);
    }
    LayeredMaps {
        slabs,
        boxes,
        masks,
        tiles,
        stats,
        side: None,
    }
}

/// The maps the product collides with (`tryon drape`, the viewer, `tryon stress`, the
/// benchmark's layered method): [`bake_layered`] plus the side view where the body needs one
/// ([`LayeredMaps::add_side_view`]). Errors as [`bake_cpu`].
pub fn bake_for_collision(
    body: &TriMesh,
    epsilon_m: f32,
    map_size: u32,
) -> Result<LayeredMaps, BakeError> {
    let mut l = bake_layered(body, epsilon_m, map_size)?;
    l.add_side_view(body)?;
    Ok(l)
}

/// The inside intervals of one pixel's crossings (sorted by depth) by winding count: pairs of
/// (entry, exit). None when the crossings do not pair up (winding below 0 or not back to 0).
fn intervals(list: &[Crossing], entry: i8) -> Option<Vec<(Crossing, Crossing)>> {
    let mut out = Vec::new();
    let mut w = 0i32;
    let mut open = None;
    for c in list {
        let d = if c.facing == entry { 1 } else { -1 };
        if w == 0 && d > 0 {
            open = Some(*c);
        }
        w += d;
        if w < 0 {
            return None;
        }
        if w == 0 {
            out.push((open?, *c));
        }
    }
    (w == 0).then_some(out)
}

/// Calls `f(pixel index, crossing)` for every pixel centre every triangle covers on the front
/// camera, with the two-map baker's fill rule.
fn for_each_crossing(
    triangles: &[[u32; 3]],
    img: &[Vec3],
    normals: &[Vec3],
    size: usize,
    mut f: impl FnMut(usize, Crossing),
) {
    let s = size as f32;
    for t in triangles {
        let [a, mut b, mut c] = t.map(|i| img[i as usize]);
        let [na, mut nb, mut nc] = t.map(|i| normals[i as usize]);
        let area = edge(a, b, c.x, c.y);
        if area == 0.0 || !area.is_finite() {
            continue;
        }
        let facing = if area > 0.0 { 1 } else { -1 };
        if area < 0.0 {
            std::mem::swap(&mut b, &mut c);
            std::mem::swap(&mut nb, &mut nc);
        }
        let inv = 1.0 / area.abs();
        let x0 = (a.x.min(b.x).min(c.x) - 0.5).ceil().max(0.0);
        let x1 = (a.x.max(b.x).max(c.x) - 0.5).floor().min(s - 1.0);
        let y0 = (a.y.min(b.y).min(c.y) - 0.5).ceil().max(0.0);
        let y1 = (a.y.max(b.y).max(c.y) - 0.5).floor().min(s - 1.0);
        if !(x0 <= x1 && y0 <= y1) {
            continue;
        }
        let tl = [is_top_left(b, c), is_top_left(c, a), is_top_left(a, b)];
        for py in y0 as usize..=y1 as usize {
            let cy = py as f32 + 0.5;
            for px in x0 as usize..=x1 as usize {
                let cx = px as f32 + 0.5;
                let w = [edge(b, c, cx, cy), edge(c, a, cx, cy), edge(a, b, cx, cy)];
                if !(0..3).all(|k| w[k] > 0.0 || (w[k] == 0.0 && tl[k])) {
                    continue;
                }
                let (wa, wb, wc) = (w[0] * inv, w[1] * inv, w[2] * inv);
                f(
                    py * size + px,
                    Crossing {
                        z: wa * a.z + wb * b.z + wc * c.z,
                        facing,
                        normal: encode_normal(wa * na + wb * nb + wc * nc),
                    },
                );
            }
        }
    }
}

impl LayeredMaps {
    /// True when the body needs more than the two maps (some ray has more than one interval,
    /// or a side view was added).
    pub fn needs_layers(&self) -> bool {
        self.slabs.len() > 1 || self.side.is_some()
    }

    /// Bakes the side camera pair of `body` (the body these maps were baked from) where the
    /// front/back view misses points under an edge-on surface (`bake::side::bake_side`); a
    /// body without such misses gets none. Returns whether one was added.
    pub fn add_side_view(&mut self, body: &TriMesh) -> Result<bool, BakeError> {
        let (eps, size) = (self.slabs[0].epsilon_m, self.slabs[0].size);
        self.add_side_view_with(body, |t| bake_layered(t, eps, size))
    }

    /// [`LayeredMaps::add_side_view`] with the turned body's layered maps baked by
    /// `bake_turned` (at these maps' offset and size; the GPU baker passes its depth peeling).
    pub fn add_side_view_with<E: From<BakeError>>(
        &mut self,
        body: &TriMesh,
        bake_turned: impl FnOnce(&TriMesh) -> Result<LayeredMaps, E>,
    ) -> Result<bool, E> {
        self.side = None;
        let s0 = &self.slabs[0];
        self.side = super::side::bake_side_with(body, s0.epsilon_m, s0.size, self, bake_turned)?
            .map(Box::new);
        Ok(self.side.is_some())
    }

    /// The side camera pair, if the bake added one.
    pub fn side(&self) -> Option<&super::side::SideView> {
        self.side.as_deref()
    }

    /// Is world point `p` inside the ε-offset body as the layered maps see it: inside some
    /// slab by Eq. (4), or inside by the side view.
    pub fn is_inside(&self, p: Vec3) -> bool {
        detect::is_inside(&self.slabs[0], p)
            || (self.slabs.iter().zip(&self.boxes))
                .skip(1)
                .any(|(s, b)| b.contains(p) && detect::is_inside(s, p))
            || self.side.as_ref().is_some_and(|s| s.is_inside(p))
    }

    /// The detection of one step `prev → p` (world metres) as [`LayeredMaps::collide`] would
    /// find it on a particle alone: slab 0's, else that of the first extra slab the step may
    /// touch that finds one, else the side view's (`detect::detect` on each; for queries that
    /// need no response, as the benchmark's).
    pub fn detect(
        &self,
        mode: crate::params::CollisionMode,
        prev: Vec3,
        p: Vec3,
    ) -> detect::Detection {
        use detect::Detection::{Inside, Outside};
        let d = detect::detect(&self.slabs[0], mode, prev, p);
        if matches!(d, Inside(_)) {
            return d;
        }
        for (j, slab) in self.slabs.iter().enumerate().skip(1) {
            if self.may_touch(j, prev, p) {
                let d = detect::detect(slab, mode, prev, p);
                if matches!(d, Inside(_)) {
                    return d;
                }
            }
        }
        match &self.side {
            Some(side) => side.detect(mode, prev, p),
            None => Outside,
        }
    }

    /// True when the step `a → b` (world metres) may touch slab `j > 0`: it meets the slab's
    /// box, and (a step shorter than a tile) an end lies in a tile the slab covers or borders.
    fn may_touch(&self, j: usize, a: Vec3, b: Vec3) -> bool {
        if !crate::collide::segment_meets_box(a, b, &self.boxes[j]) {
            return false;
        }
        let s = &self.slabs[j];
        let (ia, ib) = (
            s.frame.to_side_image(a, Side::Front, s.size),
            s.frame.to_side_image(b, Side::Front, s.size),
        );
        if (ib - ia).truncate().abs().max_element() >= TILE as f32 {
            return true;
        }
        let tile = |i: Vec3| {
            let (x, y) = (i.x / TILE as f32, i.y / TILE as f32);
            let t = self.tiles as f32;
            x >= 0.0 && y >= 0.0 && x < t && y < t && {
                self.masks[j][y as usize * self.tiles + x as usize]
            }
        };
        tile(ia) || tile(ib)
    }

    /// Detection and response on every free particle: the collision kernel on slab 0 for all
    /// particles, then on each extra slab for the free particles whose step `prev → pos` may
    /// touch it ([`TILE`] mask; gathered, run through the same kernel, scattered back), then
    /// through the side view where there is one.
    pub fn collide(
        &self,
        params: &ContactParams,
        mut particles: ParticleView<'_>,
    ) -> CollisionStats {
        let mut stats = self.collide_front(params, particles.reborrow());
        if let Some(side) = &self.side {
            stats += side.collide(params, particles);
        }
        stats
    }

    /// [`LayeredMaps::collide`] through the front/back slabs only.
    fn collide_front(
        &self,
        params: &ContactParams,
        mut particles: ParticleView<'_>,
    ) -> CollisionStats {
        let mut stats = collide_particles(&self.slabs[0], params, particles.reborrow());
        if self.slabs.len() == 1 {
            return stats;
        }
        let ParticleView {
            prev,
            pos,
            vel,
            pinned,
            in_contact,
        } = particles;
        // which extra slabs each free particle's step may touch, one bit per slab, in one pass
        // (parallel only where there are enough particles to pay for waking the pool: the
        // side view runs this on the few particles it gathers)
        let n = pos.len();
        let touches = |i: usize, a: Vec3, b: Vec3| -> u8 {
            if pinned[i] {
                return 0;
            }
            (1..self.slabs.len()).fold(0u8, |m, j| m | ((self.may_touch(j, a, b) as u8) << j))
        };
        let mut mask: Vec<u8> = if n >= PARALLEL_MIN {
            (0..n)
                .into_par_iter()
                .map(|i| touches(i, prev[i], pos[i]))
                .collect()
        } else {
            (0..n).map(|i| touches(i, prev[i], pos[i])).collect()
        };
        for (j, slab) in self.slabs.iter().enumerate().skip(1) {
            let idx: Vec<usize> = (0..n).filter(|&i| mask[i] >> j & 1 == 1).collect();
            if idx.is_empty() {
                continue;
            }
            // the plain view: an extra slab is read by few particles, not worth packing
            let (s, hit) = collide_gathered(&idx, None, prev, pos, vel, in_contact, |v| {
                collide_particles_with(slab, params, v)
            });
            for (&i, _) in idx.iter().zip(&hit).filter(|(_, &h)| h) {
                // moved by this slab's response: the later slabs it may touch from here
                mask[i] = touches(i, prev[i], pos[i]);
            }
            stats += s;
        }
        stats
    }

    /// Bytes held by the extra slabs' maps (slab 0 is the two-map bake).
    pub fn extra_bytes(&self) -> usize {
        self.slabs.iter().skip(1).map(|s| s.bytes()).sum()
    }
}

/// A collision pass `run` on gathered copies of the particles `idx`: positions and velocities
/// turned by `turn` first (the side view's frame) and back after, where given. Only the
/// particles that collided are written back (the kernel changes no other), so the rest keep
/// their bits. Returns the pass's counters and which of `idx` collided.
pub(crate) fn collide_gathered(
    idx: &[usize],
    turn: Option<glam::Quat>,
    prev: &[Vec3],
    pos: &mut [Vec3],
    vel: &mut [Vec3],
    in_contact: &mut [bool],
    run: impl FnOnce(ParticleView<'_>) -> CollisionStats,
) -> (CollisionStats, Vec<bool>) {
    let into = |v: Vec3| turn.map_or(v, |q| q * v);
    let lp: Vec<Vec3> = idx.iter().map(|&i| into(prev[i])).collect();
    let mut lx: Vec<Vec3> = idx.iter().map(|&i| into(pos[i])).collect();
    let mut lv: Vec<Vec3> = idx.iter().map(|&i| into(vel[i])).collect();
    let free = vec![false; idx.len()];
    let mut hit = vec![false; idx.len()];
    let stats = run(ParticleView {
        prev: &lp,
        pos: &mut lx,
        vel: &mut lv,
        pinned: &free,
        in_contact: &mut hit,
    });
    let back = |v: Vec3| turn.map_or(v, |q| q.inverse() * v);
    for (k, &i) in idx.iter().enumerate().filter(|(k, _)| hit[*k]) {
        pos[i] = back(lx[k]);
        vel[i] = back(lv[k]);
        in_contact[i] = true;
    }
    (stats, hit)
}

impl crate::sim::BodyCollider for LayeredMaps {
    fn collide(
        &self,
        p: &crate::params::SimParams,
        c: &mut crate::cloth::Cloth,
        skip: &[bool],
    ) -> CollisionStats {
        LayeredMaps::collide(
            self,
            &ContactParams::from(p),
            ParticleView::of_cloth(c, skip),
        )
    }

    fn floor_y_m(&self) -> Option<f32> {
        self.slabs[0].floor_y_m()
    }

    fn size_m(&self) -> Option<f32> {
        self.slabs[0].size_m()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::shapes::{merged, uv_sphere};

    #[test]
    fn one_sphere_needs_no_extra_layer_and_slab_0_is_the_two_map_bake() {
        let body = uv_sphere(Vec3::ZERO, 0.2, 24, 48);
        let l = bake_layered(&body, 0.005, 128).expect("bake");
        assert!(!l.needs_layers(), "{:?}", l.stats);
        assert_eq!(l.stats.layers, 2);
        assert_eq!(l.stats.max_crossings, 2);
        assert_eq!(l.slabs[0], bake_cpu(&body, 0.005, 128).expect("bake"));
    }

    #[test]
    fn two_spheres_in_a_row_give_two_slabs_and_an_empty_gap() {
        let body = merged(&[
            uv_sphere(Vec3::new(0.0, 0.0, 0.3), 0.1, 24, 48),
            uv_sphere(Vec3::new(0.0, 0.0, -0.3), 0.1, 24, 48),
        ]);
        let l = bake_layered(&body, 0.0, 128).expect("bake");
        assert_eq!(l.stats.layers, 4, "{:?}", l.stats);
        assert!(l.stats.multi_pixels > 0 && l.stats.unpaired_pixels == 0);
        let two = bake_cpu(&body, 0.0, 128).expect("bake");
        let gap = Vec3::new(0.0, 0.0, 0.0);
        assert!(detect::is_inside(&two, gap), "the two maps fill the gap");
        assert!(!l.is_inside(gap), "the layers see it empty");
        for c in [Vec3::new(0.0, 0.0, 0.3), Vec3::new(0.0, 0.0, -0.3)] {
            assert!(l.is_inside(c), "sphere centre {c} inside");
        }
    }
}
