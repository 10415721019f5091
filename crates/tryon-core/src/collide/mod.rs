//! Image-space collision between cloth particles and the body (paper §2).

pub mod detect;
pub mod frame;
pub mod ground;
pub mod maps;
pub mod preview;
pub mod reference;
pub mod response;
pub mod view;

pub use detect::{detect, is_inside, Contact, ContactKind, Detection};
pub use frame::{BodyFrame, ImagePoint, Side};
pub use maps::BodyMaps;
pub use view::{MapView, PackedMaps};

use crate::params::{CollisionMode, SimParams};
use glam::Vec3;
use rayon::prelude::*;

/// The contact parameters of a collision pass, from [`SimParams`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// Continuous (the paper) or discrete (Vassilev) detection.
    pub mode: CollisionMode,
    /// Friction coefficient `C_fric` of Eq. (5), 0..1.
    pub friction: f32,
    /// Restitution coefficient `C_res` of Eq. (5), 0..1.
    pub restitution: f32,
    /// Coulomb slide along the surface after a contact ([`response::slide`]); continuous mode
    /// only.
    pub slide: bool,
}

impl ContactParams {
    /// True when contacts slide ([`Self::slide`] in continuous mode).
    #[inline(always)]
    pub fn slides(&self) -> bool {
        self.slide && self.mode == CollisionMode::Continuous
    }
}

impl From<&SimParams> for ContactParams {
    fn from(p: &SimParams) -> ContactParams {
        ContactParams {
            mode: p.collision,
            friction: p.friction,
            restitution: p.restitution,
            slide: p.slide,
        }
    }
}

/// The particles a collision pass reads and moves: `prev` holds P' (positions before the
/// step), `pos`/`vel` the predicted state, updated in place; `in_contact[i]` is set when
/// particle `i` collides. All five have the same length.
#[derive(Debug)]
pub struct ParticleView<'a> {
    /// Positions before the step (P'), metres.
    pub prev: &'a [Vec3],
    /// Predicted positions (P), metres; moved to the response.
    pub pos: &'a mut [Vec3],
    /// Velocities, metres per second; Eq. (5) applied.
    pub vel: &'a mut [Vec3],
    /// Particles the pass leaves alone.
    pub pinned: &'a [bool],
    /// Set for every particle that collided (never cleared here).
    pub in_contact: &'a mut [bool],
}

impl<'a> ParticleView<'a> {
    /// The view of a whole cloth, with `skip` (pinned or sleeping) left alone.
    pub fn of_cloth(c: &'a mut crate::cloth::Cloth, skip: &'a [bool]) -> ParticleView<'a> {
        ParticleView {
            prev: &c.prev,
            pos: &mut c.pos,
            vel: &mut c.vel,
            pinned: skip,
            in_contact: &mut c.in_contact,
        }
    }

    /// The same particles for one more pass (the view stays usable after it).
    pub fn reborrow(&mut self) -> ParticleView<'_> {
        ParticleView {
            prev: self.prev,
            pos: &mut *self.pos,
            vel: &mut *self.vel,
            pinned: self.pinned,
            in_contact: &mut *self.in_contact,
        }
    }
}

/// Counters of one collision pass.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CollisionStats {
    /// Particles found inside the body and moved to a contact.
    pub contacts: usize,
    /// Of those, contacts resolved by the ±z fallback (P' already inside).
    pub degenerate: usize,
}

impl std::ops::Add for CollisionStats {
    type Output = CollisionStats;
    fn add(self, o: CollisionStats) -> CollisionStats {
        CollisionStats {
            contacts: self.contacts + o.contacts,
            degenerate: self.degenerate + o.degenerate,
        }
    }
}

impl std::ops::AddAssign for CollisionStats {
    fn add_assign(&mut self, o: CollisionStats) {
        *self = *self + o;
    }
}

/// Particles per parallel work item: large enough that the per-chunk overhead is small, small
/// enough that two threads balance on a 20k-particle garment.
const CHUNK: usize = 1024;

/// True when the segment `a → b` meets the box (slab test, after the cheap rejection of a
/// segment whose own box misses it).
#[inline]
pub(crate) fn segment_meets_box(a: Vec3, b: Vec3, bx: &crate::mesh::Aabb) -> bool {
    if a.min(b).cmpgt(bx.max).any() || a.max(b).cmplt(bx.min).any() {
        return false;
    }
    let d = b - a;
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for k in 0..3 {
        if d[k].abs() < 1e-12 {
            if a[k] < bx.min[k] || a[k] > bx.max[k] {
                return false;
            }
            continue;
        }
        let (mut u, mut v) = ((bx.min[k] - a[k]) / d[k], (bx.max[k] - a[k]) / d[k]);
        if u > v {
            std::mem::swap(&mut u, &mut v);
        }
        t0 = t0.max(u);
        t1 = t1.min(v);
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Runs detection and response (Eq. 4, §2.4, Eq. 5) on every free particle of `particles`
/// with `params`, through the packed view of `maps` ([`BodyMaps::packed`], built on the first
/// call) or, for maps too large to pack, the plain maps: the same kernel, the same answers.
///
/// Runs in parallel on the current rayon pool, in chunks of particles; every particle's answer
/// depends only on its own state and the maps, so the result is bit-identical whatever the
/// thread count.
pub fn collide_particles(
    maps: &BodyMaps,
    params: &ContactParams,
    particles: ParticleView<'_>,
) -> CollisionStats {
    match maps.packed() {
        Some(packed) => collide_particles_with(packed, params, particles),
        None => collide_particles_with(maps, params, particles),
    }
}

/// [`collide_particles`] through a given map view (monomorphised per view).
pub fn collide_particles_with<V: MapView>(
    maps: &V,
    params: &ContactParams,
    particles: ParticleView<'_>,
) -> CollisionStats {
    let ParticleView {
        prev,
        pos,
        vel,
        pinned,
        in_contact,
    } = particles;
    let n = pos.len();
    assert!(
        prev.len() == n && vel.len() == n && pinned.len() == n && in_contact.len() == n,
        "collide_particles: prev/pos/vel/pinned/in_contact lengths differ"
    );
    let continuous = params.mode == CollisionMode::Continuous;
    let chunk = |start: usize, pos: &mut [Vec3], vel: &mut [Vec3], contact: &mut [bool]| {
        let mut stats = CollisionStats::default();
        let prev = &prev[start..start + pos.len()];
        let pinned = &pinned[start..start + pos.len()];
        let frame = maps.frame();
        let size = maps.size();
        let m = pos.len();
        // pass 1: Eq. (4) for the whole chunk in stages, so that the map reads of many
        // particles are in flight at once instead of one after the other: (a) the image point
        // and cell of the nearer side (arithmetic only), (b) the cell reads, (c) the one-sided
        // tests; then the other side for the particles still in (`near && far` is
        // `detect::is_inside`)
        let mut side = [Side::Front; CHUNK];
        let mut img = [Vec3::ZERO; CHUNK];
        let mut at = [view::CellAt::of(0.0, 0.0); CHUNK];
        let mut cell = [[maps::FAR; 4]; CHUNK];
        let mut inside = [false; CHUNK];
        // the free particles in the body box, in order (outside it nothing is inside, and a
        // particle far from the box reads no map)
        let mut boxed = [0u16; CHUNK];
        let mut in_box = 0;
        for i in 0..m {
            boxed[in_box] = i as u16;
            in_box += (!pinned[i] && detect::in_box(maps, pos[i])) as usize;
        }
        for &i in &boxed[..in_box] {
            let i = i as usize;
            let p = pos[i];
            side[i] = Side::nearer(frame, p);
            img[i] = frame.to_side_image(p, side[i], size);
            at[i] = view::CellAt::of(img[i].x, img[i].y);
        }
        for &i in &boxed[..in_box] {
            let i = i as usize;
            cell[i] = maps.cell(side[i], at[i].x0, at[i].y0);
        }
        // the particles still in after the nearer side, in order
        let mut still = [0u16; CHUNK];
        let mut left = 0;
        for &i in &boxed[..in_box] {
            let i = i as usize;
            let yes =
                view::inside_in_cell(cell[i], &at[i], img[i], |x, y| maps.depth_at(side[i], x, y));
            inside[i] = yes;
            still[left] = i as u16;
            left += yes as usize;
        }
        for &i in &still[..left] {
            let i = i as usize;
            side[i] = side[i].other();
            img[i] = frame.to_side_image(pos[i], side[i], size);
            at[i] = view::CellAt::of(img[i].x, img[i].y);
            cell[i] = maps.cell(side[i], at[i].x0, at[i].y0);
        }
        for &i in &still[..left] {
            let i = i as usize;
            inside[i] =
                view::inside_in_cell(cell[i], &at[i], img[i], |x, y| maps.depth_at(side[i], x, y));
        }
        // pass 2: contact and response for the particles found inside; in continuous mode a
        // long step that ends outside may have passed through a thin part (a 20 m/s drop
        // through a plate only millimetres thick), see `detect::detect`
        for i in 0..pos.len() {
            let contact_found = if inside[i] {
                Some(detect::inside_contact(maps, params.mode, prev[i], pos[i]))
            } else if continuous && !pinned[i] {
                detect::passing_contact(maps, prev[i], pos[i])
            } else {
                None
            };
            if let Some(c) = contact_found {
                response::respond_contact(maps, &c, params, prev[i], &mut pos[i], &mut vel[i]);
                contact[i] = true;
                stats.contacts += 1;
                stats.degenerate += (c.kind == ContactKind::NearestZ) as usize;
            }
        }
        stats
    };
    if n <= CHUNK || rayon::current_num_threads() == 1 {
        return pos
            .chunks_mut(CHUNK)
            .zip(vel.chunks_mut(CHUNK))
            .zip(in_contact.chunks_mut(CHUNK))
            .enumerate()
            .map(|(k, ((p, v), c))| chunk(k * CHUNK, p, v, c))
            .fold(CollisionStats::default(), std::ops::Add::add);
    }
    pos.par_chunks_mut(CHUNK)
        .zip(vel.par_chunks_mut(CHUNK))
        .zip(in_contact.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(k, ((p, v), c))| chunk(k * CHUNK, p, v, c))
        .reduce(CollisionStats::default, std::ops::Add::add)
}
