//! Cache-friendly particle order: renumbering a cloth's particles along a Morton (Z-order)
//! curve through their positions puts particles that are near in space near in memory, so the
//! spring passes and the collision lookups of neighbouring particles share cache lines.

use super::{Cloth, Spring};
use glam::Vec3;

/// Bits per axis of the Morton code (2^10 cells a side: far finer than any garment's spacing).
const MORTON_BITS: u32 = 10;

/// Spreads the low 10 bits of `v` so that there are two zero bits between each.
fn spread_bits(v: u32) -> u32 {
    let mut x = v & 0x3ff;
    x = (x | (x << 16)) & 0x0300_00ff;
    x = (x | (x << 8)) & 0x0300_f00f;
    x = (x | (x << 4)) & 0x030c_30c3;
    x = (x | (x << 2)) & 0x0924_9249;
    x
}

/// The order (`order[new] = old`) that sorts `pos` along the Morton curve through their
/// bounding box; ties keep the original order, so the result is deterministic.
pub fn morton_order(pos: &[Vec3]) -> Vec<u32> {
    if pos.is_empty() {
        return Vec::new();
    }
    let b = crate::mesh::Aabb::from_points(pos);
    let size = (b.max - b.min).max(Vec3::splat(1e-9));
    let cells = ((1u32 << MORTON_BITS) - 1) as f32;
    let code = |p: Vec3| {
        let q = ((p - b.min) / size * cells).clamp(Vec3::ZERO, Vec3::splat(cells));
        // non-finite positions land in cell 0 (as_u32 of NaN is 0)
        spread_bits(q.x as u32) | (spread_bits(q.y as u32) << 1) | (spread_bits(q.z as u32) << 2)
    };
    let mut keyed: Vec<(u32, u32)> = pos
        .iter()
        .enumerate()
        .map(|(i, &p)| (code(p), i as u32))
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

impl Cloth {
    /// Renumbers the particles so that new particle `k` is old particle `order[k]`: every
    /// per-particle array is permuted and triangles, springs and seams are remapped (springs
    /// stored with `i < j` and sorted by their new ends, for locality). `order` must be a
    /// permutation of `0..len()`; returns false (cloth untouched) when it is not.
    pub fn permute(&mut self, order: &[u32]) -> bool {
        let n = self.len();
        if order.len() != n {
            return false;
        }
        let mut new_of_old = vec![u32::MAX; n];
        for (new, &old) in order.iter().enumerate() {
            match new_of_old.get_mut(old as usize) {
                Some(slot) if *slot == u32::MAX => *slot = new as u32,
                _ => return false,
            }
        }
        fn gather<T: Copy>(v: &[T], order: &[u32]) -> Vec<T> {
            order.iter().map(|&o| v[o as usize]).collect()
        }
        let remap = |i: u32| new_of_old.get(i as usize).copied().unwrap_or(i);
        self.pos = gather(&self.pos, order);
        if self.prev.len() == n {
            self.prev = gather(&self.prev, order);
        }
        if self.vel.len() == n {
            self.vel = gather(&self.vel, order);
        }
        if self.mass.len() == n {
            self.mass = gather(&self.mass, order);
        }
        if self.pinned.len() == n {
            self.pinned = gather(&self.pinned, order);
        }
        if self.pin_until_s.len() == n {
            self.pin_until_s = gather(&self.pin_until_s, order);
        }
        if self.in_contact.len() == n {
            self.in_contact = gather(&self.in_contact, order);
        }
        if self.uvs.len() == n {
            self.uvs = gather(&self.uvs, order);
        }
        if self.force.len() == n {
            self.force = gather(&self.force, order);
        }
        for t in &mut self.triangles {
            *t = t.map(remap);
        }
        let remap_springs = |springs: &mut Vec<Spring>| {
            for s in springs.iter_mut() {
                let (a, b) = (remap(s.i), remap(s.j));
                (s.i, s.j) = (a.min(b), a.max(b));
            }
            springs.sort_by_key(|s| (s.i, s.j));
        };
        remap_springs(&mut self.stretch);
        remap_springs(&mut self.bend);
        for s in &mut self.seams {
            *s = s.map(remap);
        }
        self.spring_force.clear();
        true
    }

    /// Renumbers the particles in Morton order of their current positions (see
    /// [`morton_order`]); returns the order used (`order[new] = old`). Garments and sheets are
    /// built this way (`scene::build_cloth`).
    pub fn reorder_spatially(&mut self) -> Vec<u32> {
        let order = morton_order(&self.pos);
        let ok = self.permute(&order);
        debug_assert!(ok, "a Morton order is a permutation");
        order
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::sheet::sheet_cloth;
    use crate::mesh::Aabb;
    use crate::params::SimParams;

    #[test]
    fn morton_codes_interleave_bits() {
        assert_eq!(spread_bits(0b11), 0b1001);
        assert_eq!(spread_bits(0x3ff), 0x0924_9249);
    }

    #[test]
    fn the_permuted_cloth_is_the_same_cloth() {
        let body = Aabb {
            min: Vec3::splat(-0.2),
            max: Vec3::splat(0.2),
        };
        let mut c = sheet_cloth(&body, 900, &SimParams::default());
        c.seams = vec![[0, 29], [5, 870], [899, 1]];
        c.pin_until_s = vec![0.0; c.len()];
        c.pin_until_s[7] = 0.25;
        c.pinned[7] = true;
        for (i, v) in c.vel.iter_mut().enumerate() {
            *v = Vec3::new(i as f32, 0.0, 0.0);
        }
        let before = c.clone();
        let order = c.reorder_spatially();
        assert_ne!(
            order,
            (0..c.len() as u32).collect::<Vec<_>>(),
            "a grid row order is not Morton order"
        );
        // per-particle data follow the particle
        for (new, &old) in order.iter().enumerate() {
            let old = old as usize;
            assert_eq!(c.pos[new], before.pos[old]);
            assert_eq!(c.vel[new], before.vel[old]);
            assert_eq!(c.mass[new], before.mass[old]);
            assert_eq!(c.uvs[new], before.uvs[old]);
            assert_eq!(c.pinned[new], before.pinned[old]);
            assert_eq!(c.pin_until_s[new], before.pin_until_s[old]);
        }
        // the same triangles, springs (with rest lengths) and seams, in old numbering
        let back = |i: u32| order[i as usize];
        let mut tris: Vec<[u32; 3]> = c.triangles.iter().map(|t| t.map(back)).collect();
        assert_eq!(tris.len(), before.triangles.len());
        tris.sort_unstable();
        let mut want = before.triangles.clone();
        want.sort_unstable();
        assert_eq!(tris, want);
        let key = |s: &Spring, f: &dyn Fn(u32) -> u32| {
            let (a, b) = (f(s.i), f(s.j));
            (a.min(b), a.max(b), s.rest_m.to_bits())
        };
        for (now, was) in [(&c.stretch, &before.stretch), (&c.bend, &before.bend)] {
            let mut a: Vec<_> = now.iter().map(|s| key(s, &back)).collect();
            let mut b: Vec<_> = was.iter().map(|s| key(s, &|i| i)).collect();
            a.sort_unstable();
            b.sort_unstable();
            assert_eq!(a, b);
            assert!(now.windows(2).all(|w| (w[0].i, w[0].j) <= (w[1].i, w[1].j)));
        }
        let seams: Vec<[u32; 2]> = c.seams.iter().map(|s| s.map(back)).collect();
        assert_eq!(seams, before.seams);
        // near in space is near in memory: more springs join particles at most 16 apart
        // (192 bytes of positions)
        let near = |s: &[Spring]| s.iter().filter(|s| s.j.abs_diff(s.i) <= 16).count();
        let (now, was) = (near(&c.stretch), near(&before.stretch));
        eprintln!("springs with ends <= 16 apart: {now} (Morton) vs {was} (rows)");
        assert!(now as f64 > 1.5 * was as f64, "{now} vs {was}");
    }

    #[test]
    fn a_non_permutation_is_refused() {
        let body = Aabb {
            min: Vec3::splat(-0.2),
            max: Vec3::splat(0.2),
        };
        let mut c = sheet_cloth(&body, 16, &SimParams::default());
        let before = c.clone();
        let mut bad: Vec<u32> = (0..c.len() as u32).collect();
        bad[3] = 0;
        assert!(!c.permute(&bad));
        assert!(!c.permute(&bad[..5]));
        assert_eq!(c.pos, before.pos);
        assert_eq!(c.stretch, before.stretch);
    }
}
