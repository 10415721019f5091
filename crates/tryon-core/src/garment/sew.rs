//! Sewing: seam vertex pairs from the pattern's stitches, and welding of pairs that the seam
//! springs have pulled together into single particles.
//!
//! Pairing follows GarmentCode's mesh generator: by default the first edge is traversed
//! reversed (A.start ↔ B.end, right side to right side); with `"right_wrong"` A.start ↔ B.start.
//!
//! Welding ([`weld_close_seams`], the [`crate::sim::WeldFn`] hook) merges every pair closer than
//! `weld_distance_m` into one particle: positions, previous positions and velocities are
//! mass-weighted averages (momentum is conserved), masses add, triangles and springs are
//! re-indexed, degenerate and duplicate ones dropped, and bend springs are added across the new
//! shared seam edges with the rest length of the two triangles unfolded flat. Several seams
//! meeting at one vertex (collar corners, crotch points) merge through a union-find.

use super::pattern::Pattern;
use super::Garment;
use super::PanelInfo;
use crate::cloth::{Cloth, Spring};
use crate::params::SimParams;
use glam::Vec3;
use std::collections::{HashMap, HashSet};

/// Seam vertex pairs for every stitch (global garment indices, one pair per edge sample).
/// Pairs of a vertex with itself (a dart's tip) are skipped and duplicates removed.
pub fn seam_pairs(pattern: &Pattern, panels: &[PanelInfo]) -> Vec<[u32; 2]> {
    let mut seen = HashSet::new();
    let mut out = Vec::new();
    for s in &pattern.stitches {
        let (Some(pa), Some(pb)) = (panels.get(s.a.panel), panels.get(s.b.panel)) else {
            continue;
        };
        let (Some(va), Some(vb)) = (
            pa.edge_vertices.get(s.a.edge),
            pb.edge_vertices.get(s.b.edge),
        ) else {
            continue;
        };
        let n = va.len().min(vb.len());
        for i in 0..n {
            let a = va[i];
            let b = if s.right_wrong {
                vb[i]
            } else {
                vb[vb.len() - 1 - i]
            };
            if a != b && seen.insert((a.min(b), a.max(b))) {
                out.push([a, b]);
            }
        }
    }
    out
}

/// Largest distance between the two vertices of any seam pair, millimetres (0 for none).
pub fn max_seam_gap_mm(positions: &[Vec3], seams: &[[u32; 2]]) -> f32 {
    seams
        .iter()
        .filter_map(|&[a, b]| {
            Some(
                positions
                    .get(a as usize)?
                    .distance(*positions.get(b as usize)?),
            )
        })
        .fold(0.0, f32::max)
        * 1000.0
}

/// Builds the cloth for a garment: springs at the flat-pattern rest lengths (from the UVs, so
/// the wrap and the pre-closing do not change them), masses from the flat areas and
/// `params.density_kg_per_m2`, seam pairs and UVs copied.
pub fn garment_to_cloth(g: &Garment, params: &SimParams) -> Cloth {
    let flat_ok = g.uvs.len() == g.positions.len();
    let rest: Vec<Vec3> = if flat_ok {
        g.uvs.iter().map(|u| Vec3::new(u[0], u[1], 0.0)).collect()
    } else {
        g.positions.clone()
    };
    let mut c = Cloth::from_mesh(rest, g.triangles.clone(), params.density_kg_per_m2);
    c.pos = g.positions.clone();
    c.prev = g.positions.clone();
    c.seams = g.seams.clone();
    c.pattern_seams = g.seams.clone();
    c.uvs = g.uvs.clone();
    c
}

/// Union-find with path halving.
struct Dsu(Vec<u32>);

impl Dsu {
    fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let p = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = p;
            x = p;
        }
        x
    }
    fn union(&mut self, a: u32, b: u32) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return false;
        }
        // smaller index becomes the root: deterministic, keeps the first panel's vertex
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        self.0[hi as usize] = lo;
        true
    }
}

/// Welds every seam pair of `cloth` closer than `params.weld_distance_m` and returns how many
/// pairs were welded (0 leaves the cloth untouched). Signature matches [`crate::sim::WeldFn`].
pub fn weld_close_seams(cloth: &mut Cloth, params: &SimParams) -> usize {
    let n = cloth.pos.len();
    let d2 = params.weld_distance_m * params.weld_distance_m;
    let close: Vec<[u32; 2]> = cloth
        .seams
        .iter()
        .copied()
        .filter(|&[a, b]| {
            (a as usize) < n
                && (b as usize) < n
                && a != b
                && cloth.pos[a as usize].distance_squared(cloth.pos[b as usize]) <= d2
        })
        .collect();
    if close.is_empty() {
        return 0;
    }
    let mut dsu = Dsu((0..n as u32).collect());
    for &[a, b] in &close {
        dsu.union(a, b);
    }
    merge_particles(cloth, &mut dsu);
    close.len()
}

/// Welds all seam pairs regardless of distance (e.g. to get the sewn topology directly).
/// Returns the number of pairs welded.
pub fn weld_all_seams(cloth: &mut Cloth) -> usize {
    let p = SimParams {
        weld_distance_m: f32::INFINITY,
        ..SimParams::default()
    };
    weld_close_seams(cloth, &p)
}

fn merge_particles(cloth: &mut Cloth, dsu: &mut Dsu) {
    let n = cloth.pos.len();
    // Compact new indices in order of first appearance of each root.
    let mut root_new: HashMap<u32, u32> = HashMap::new();
    let mut remap = vec![0u32; n];
    for i in 0..n as u32 {
        let r = dsu.find(i);
        let next = root_new.len() as u32;
        remap[i as usize] = *root_new.entry(r).or_insert(next);
    }
    let m = root_new.len();
    let mut mass = vec![0.0f32; m];
    let mut pos = vec![Vec3::ZERO; m];
    let mut prev = vec![Vec3::ZERO; m];
    let mut vel = vec![Vec3::ZERO; m];
    let mut pinned = vec![false; m];
    let mut in_contact = vec![false; m];
    let mut uvs = if cloth.uvs.len() == n {
        vec![[0.0f32; 2]; m]
    } else {
        Vec::new()
    };
    let mut uv_set = vec![false; if uvs.is_empty() { 0 } else { m }];
    for (i, &j) in remap.iter().enumerate() {
        let j = j as usize;
        let w = cloth.mass.get(i).copied().unwrap_or(1.0).max(1e-12);
        mass[j] += w;
        pos[j] += w * cloth.pos[i];
        prev[j] += w * cloth.prev.get(i).copied().unwrap_or(cloth.pos[i]);
        vel[j] += w * cloth.vel.get(i).copied().unwrap_or(Vec3::ZERO);
        pinned[j] |= cloth.pinned.get(i).copied().unwrap_or(false);
        in_contact[j] |= cloth.in_contact.get(i).copied().unwrap_or(false);
        if !uvs.is_empty() && !uv_set[j] {
            uvs[j] = cloth.uvs[i];
            uv_set[j] = true;
        }
    }
    for j in 0..m {
        let w = mass[j];
        pos[j] /= w;
        prev[j] /= w;
        vel[j] /= w;
    }
    // A merged pinned particle stays where the pinned one was.
    for (i, &j) in remap.iter().enumerate() {
        if cloth.pinned.get(i).copied().unwrap_or(false) {
            let j = j as usize;
            pos[j] = cloth.pos[i];
            prev[j] = cloth.prev.get(i).copied().unwrap_or(cloth.pos[i]);
            vel[j] = Vec3::ZERO;
        }
    }
    let map = |i: u32| remap.get(i as usize).copied().unwrap_or(0);

    // Triangles: re-index, drop degenerate and duplicate ones.
    let mut tri_seen = HashSet::new();
    let triangles: Vec<[u32; 3]> = cloth
        .triangles
        .iter()
        .map(|t| t.map(map))
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .filter(|t| {
            let mut k = *t;
            k.sort_unstable();
            tri_seen.insert(k)
        })
        .collect();

    // Stretch springs: re-index, merge duplicates (average rest length), drop degenerate.
    let stretch = merge_springs(&cloth.stretch, map);
    let rest: HashMap<(u32, u32), f32> = stretch
        .iter()
        .map(|s| ((s.i.min(s.j), s.i.max(s.j)), s.rest_m))
        .collect();
    let mut bend = merge_springs(&cloth.bend, map);

    // New bend springs across edges that became shared by welding.
    let mut edge_opp: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
    for t in &triangles {
        for k in 0..3 {
            let (a, b, o) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            edge_opp.entry((a.min(b), a.max(b))).or_default().push(o);
        }
    }
    let mut have: HashSet<(u32, u32)> = bend.iter().map(|s| (s.i.min(s.j), s.i.max(s.j))).collect();
    let mut keys: Vec<(u32, u32)> = edge_opp.keys().copied().collect();
    keys.sort_unstable();
    for (a, b) in keys {
        let opp = &edge_opp[&(a, b)];
        if opp.len() < 2 || opp[0] == opp[1] {
            continue;
        }
        let (o1, o2) = (opp[0], opp[1]);
        let key = (o1.min(o2), o1.max(o2));
        if have.contains(&key) {
            continue;
        }
        let len = |x: u32, y: u32| {
            rest.get(&(x.min(y), x.max(y)))
                .copied()
                .unwrap_or_else(|| pos[x as usize].distance(pos[y as usize]))
        };
        let r = unfolded_distance(len(a, b), len(a, o1), len(b, o1), len(a, o2), len(b, o2));
        if r.is_finite() && r > 0.0 {
            bend.push(Spring {
                i: key.0,
                j: key.1,
                rest_m: r,
            });
            have.insert(key);
        }
    }

    // Seams: re-index, drop welded and duplicate pairs.
    let mut seam_seen = HashSet::new();
    let seams: Vec<[u32; 2]> = cloth
        .seams
        .iter()
        .map(|s| s.map(map))
        .filter(|s| s[0] != s[1] && seam_seen.insert((s[0].min(s[1]), s[0].max(s[1]))))
        .collect();

    cloth.pos = pos;
    cloth.prev = prev;
    cloth.vel = vel;
    cloth.mass = mass;
    cloth.pinned = pinned;
    cloth.in_contact = in_contact;
    cloth.uvs = uvs;
    cloth.triangles = triangles;
    cloth.stretch = stretch;
    cloth.bend = bend;
    cloth.seams = seams;
    cloth.particle_of = if cloth.particle_of.is_empty() {
        remap
    } else {
        cloth.particle_of.iter().map(|&i| map(i)).collect()
    };
    cloth.force = vec![Vec3::ZERO; m];
}

fn merge_springs(springs: &[Spring], map: impl Fn(u32) -> u32) -> Vec<Spring> {
    let mut acc: HashMap<(u32, u32), (f32, u32)> = HashMap::new();
    let mut order = Vec::new();
    for s in springs {
        let (i, j) = (map(s.i), map(s.j));
        if i == j {
            continue;
        }
        let key = (i.min(j), i.max(j));
        let e = acc.entry(key).or_insert_with(|| {
            order.push(key);
            (0.0, 0)
        });
        e.0 += s.rest_m;
        e.1 += 1;
    }
    order.sort_unstable();
    order
        .into_iter()
        .map(|k| {
            let (sum, c) = acc[&k];
            Spring {
                i: k.0,
                j: k.1,
                rest_m: sum / c as f32,
            }
        })
        .collect()
}

/// Distance between the apexes of two triangles sharing an edge of length `e`, unfolded into
/// one plane on opposite sides of the edge. `a1, b1`: distances of apex 1 to the edge's ends.
fn unfolded_distance(e: f32, a1: f32, b1: f32, a2: f32, b2: f32) -> f32 {
    if e <= 0.0 {
        return f32::NAN;
    }
    let apex = |la: f32, lb: f32| {
        let x = (la * la - lb * lb + e * e) / (2.0 * e);
        (x, (la * la - x * x).max(0.0).sqrt())
    };
    let (x1, y1) = apex(a1, b1);
    let (x2, y2) = apex(a2, b2);
    ((x1 - x2).powi(2) + (y1 + y2).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two unit right triangles side by side with a duplicated shared edge (seamed).
    fn two_pieces(gap: f32) -> Cloth {
        let pos = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(1.0 + gap, 0.0, 0.0),
            Vec3::new(0.0 + gap, 1.0, 0.0),
            Vec3::new(1.0 + gap, 1.0, 0.0),
        ];
        let tris = vec![[0, 1, 2], [3, 5, 4]];
        let mut c = Cloth::from_mesh(pos, tris, 0.15);
        c.seams = vec![[1, 3], [2, 4]];
        c.vel[1] = Vec3::X;
        c
    }

    #[test]
    fn welding_merges_pairs_and_adds_a_bend_spring() {
        let p = SimParams::default();
        let mut far = two_pieces(0.1);
        assert_eq!(weld_close_seams(&mut far, &p), 0);
        assert_eq!(far.pos.len(), 6);
        let mut c = two_pieces(0.001);
        let m0: f32 = c.mass.iter().sum();
        let p0: Vec3 = c.vel.iter().zip(&c.mass).map(|(v, m)| *v * *m).sum();
        assert_eq!(weld_close_seams(&mut c, &p), 2);
        assert_eq!(c.pos.len(), 4);
        assert!(c.seams.is_empty());
        assert_eq!(c.triangles.len(), 2);
        assert_eq!(c.stretch.len(), 5);
        assert_eq!(c.bend.len(), 1);
        // flat square: the diagonal across the seam is sqrt(2)
        assert!((c.bend[0].rest_m - 2f32.sqrt()).abs() < 1e-3);
        let m1: f32 = c.mass.iter().sum();
        let p1: Vec3 = c.vel.iter().zip(&c.mass).map(|(v, m)| *v * *m).sum();
        assert!((m0 - m1).abs() < 1e-9 && (p0 - p1).length() < 1e-9);
        assert_eq!(c.force.len(), 4);
    }

    #[test]
    fn three_seams_at_one_corner_become_one_particle() {
        let pos = vec![
            Vec3::ZERO,
            Vec3::new(0.001, 0.0, 0.0),
            Vec3::new(0.0, 0.001, 0.0),
        ];
        let mut c = Cloth::from_mesh(pos, vec![], 0.15);
        c.seams = vec![[0, 1], [1, 2], [2, 0]];
        let n = weld_close_seams(&mut c, &SimParams::default());
        assert_eq!(n, 3);
        assert_eq!(c.pos.len(), 1);
        assert!(c.seams.is_empty());
    }
}
