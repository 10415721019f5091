//! The drape report (`tryon drape --report`): scene facts, parameters, timings, and the
//! accuracy figures measured **exactly** against the body mesh, never with the maps.

use crate::cloth::Cloth;
use crate::mesh::exact::ExactBody;
use crate::mesh::TriMesh;
use crate::params::SimParams;
use serde::Serialize;

/// Avatar facts.
#[derive(Debug, Clone, Serialize)]
pub struct AvatarInfo {
    /// File the avatar came from.
    pub path: String,
    /// Vertex count.
    pub vertices: usize,
    /// Triangle count.
    pub triangles: usize,
    /// Height (y extent), metres.
    pub height_m: f32,
    /// Bounding box minimum, metres.
    pub bbox_min_m: [f32; 3],
    /// Bounding box maximum, metres.
    pub bbox_max_m: [f32; 3],
}

impl AvatarInfo {
    /// Facts of `mesh` loaded from `path`.
    pub fn new(path: &str, mesh: &TriMesh) -> AvatarInfo {
        let b = mesh.aabb();
        AvatarInfo {
            path: path.to_string(),
            vertices: mesh.positions.len(),
            triangles: mesh.triangles.len(),
            height_m: b.size().y,
            bbox_min_m: b.min.to_array(),
            bbox_max_m: b.max.to_array(),
        }
    }
}

/// Garment facts (at the end of the drape).
#[derive(Debug, Clone, Serialize)]
pub struct GarmentInfo {
    /// Pattern file or `sheet:N`.
    pub path: String,
    /// Particle count.
    pub particles: usize,
    /// Triangle count.
    pub triangles: usize,
    /// Seam pairs still unwelded.
    pub seams: usize,
    /// Bounding box minimum, metres.
    pub bbox_min_m: [f32; 3],
    /// Bounding box maximum, metres.
    pub bbox_max_m: [f32; 3],
}

/// Parameters echoed in the report.
#[derive(Debug, Clone, Serialize)]
pub struct ParamInfo {
    /// continuous | discrete.
    pub collision: String,
    /// Map side, pixels.
    pub map_size: u32,
    /// ε, metres.
    pub epsilon_m: f32,
    /// C_fric.
    pub friction: f32,
    /// C_res.
    pub restitution: f32,
    /// Integration step, seconds.
    pub dt_s: f32,
    /// Integration steps per frame.
    pub substeps: u32,
    /// Every parameter.
    pub all: SimParams,
}

/// Timings, milliseconds.
#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    /// Map bake.
    pub bake: f64,
    /// Which baker made the maps (cpu | gpu: adapter name).
    pub baker: String,
    /// Collision detection + response per integration step.
    pub collision_per_step: f64,
    /// Cloth forces + integration per integration step.
    pub cloth_per_step: f64,
    /// Collision + cloth per frame.
    pub per_frame: f64,
    /// Whole command.
    pub wall: f64,
    /// The paper's figures for its first scene, for comparison (2013 CPU, 2,400 particles).
    pub paper_bunny_collision_per_step: f64,
    /// See above.
    pub paper_bunny_cloth_per_step: f64,
    /// Median wall time of one simulated frame (`frame_dt_s`, 1/60 s by default).
    pub frame_p50: f64,
    /// 95th percentile of the same.
    pub frame_p95: f64,
}

/// The `q`-quantile (0..1) of `v` by the nearest-rank rule on a sorted copy; 0 when empty.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_unstable_by(f64::total_cmp);
    s[((s.len() as f64 * q) as usize).min(s.len() - 1)]
}

/// Strain above which a stretch edge counts as over-stretched.
pub const OVERSTRETCH: f32 = 0.10;

/// Stretch error of a cloth: the positive edge strain `max(len / rest − 1, 0)` of its stretch
/// springs (compressed edges count as zero: stretch springs act only in tension).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Strain {
    /// Mean over all stretch springs.
    pub mean: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
    /// Fraction of stretch springs with strain above [`OVERSTRETCH`].
    pub over_10pct: f64,
}

/// Measures the strain of `cloth`'s stretch springs (springs with zero rest length skipped).
pub fn strain(cloth: &Cloth) -> Strain {
    let mut s: Vec<f32> = cloth
        .stretch
        .iter()
        .filter(|sp| sp.rest_m > 0.0)
        .map(|sp| {
            let len = cloth.pos[sp.i as usize].distance(cloth.pos[sp.j as usize]);
            ((len - sp.rest_m) / sp.rest_m).max(0.0)
        })
        .collect();
    if s.is_empty() {
        return Strain::default();
    }
    s.sort_unstable_by(f32::total_cmp);
    let n = s.len();
    Strain {
        mean: s.iter().map(|&x| x as f64).sum::<f64>() / n as f64,
        p99: s[((n as f64 * 0.99) as usize).min(n - 1)] as f64,
        max: s[n - 1] as f64,
        over_10pct: s.iter().filter(|&&x| x > OVERSTRETCH).count() as f64 / n as f64,
    }
}

/// Whether and when the drape came to rest (`tryon drape --until-rest`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct RestInfo {
    /// The cloth came to rest before the cap (always false without `--until-rest`).
    pub reached: bool,
    /// Simulated time at rest (or at the end), seconds.
    pub simulated_s: f64,
    /// Wall time of the simulation loop until then, seconds.
    pub wall_s: f64,
}

/// Summary statistics in millimetres.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Stats {
    /// Mean.
    pub mean: f64,
    /// Standard deviation.
    pub std: f64,
    /// Maximum.
    pub max: f64,
    /// Sample count.
    pub count: usize,
}

impl Stats {
    /// Statistics of `v`.
    pub fn of(v: &[f64]) -> Stats {
        if v.is_empty() {
            return Stats::default();
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        Stats {
            mean,
            std: var.sqrt(),
            max: v.iter().cloned().fold(f64::MIN, f64::max),
            count: v.len(),
        }
    }
}

/// Accuracy of a cloth against the body, measured exactly.
#[derive(Debug, Clone, Serialize)]
pub struct Accuracy {
    /// Particles inside the body mesh (generalised winding number > 0.5).
    pub penetrating_particles: usize,
    /// Deepest of those, millimetres below the surface.
    pub max_penetration_mm: f64,
    /// Distance to the un-offset surface of particles within 2 ε of it.
    pub contact_distance_mm: Stats,
}

/// Measures `cloth` against `exact` (the body mesh).
pub fn measure(
    exact: &ExactBody,
    body_box: &crate::mesh::Aabb,
    cloth: &Cloth,
    epsilon_m: f32,
) -> Accuracy {
    let mut pen = 0;
    let mut max_pen = 0.0f64;
    let mut near = Vec::new();
    let band = (2.0 * epsilon_m).max(1e-3);
    let probe = body_box.padded(band);
    for p in &cloth.pos {
        if !probe.contains(*p) {
            continue;
        }
        let d = exact.distance(*p) as f64;
        let inside = body_box.contains(*p) && exact.is_inside(*p);
        if inside {
            pen += 1;
            max_pen = max_pen.max(d * 1e3);
        } else if d <= band as f64 {
            near.push(d * 1e3);
        }
    }
    Accuracy {
        penetrating_particles: pen,
        max_penetration_mm: max_pen,
        contact_distance_mm: Stats::of(&near),
    }
}

/// Distance to the un-offset body surface of the particles the simulation has in contact
/// (`cloth.in_contact`, the resting layer), millimetres: the bumpiness of the layer that
/// touches the body, without the free-hanging cloth that `contact_distance_mm` also counts.
pub fn contact_layer(exact: &ExactBody, cloth: &Cloth) -> Stats {
    let d: Vec<f64> = cloth
        .pos
        .iter()
        .zip(&cloth.in_contact)
        .filter(|(_, c)| **c)
        .map(|(p, _)| exact.distance(*p) as f64 * 1e3)
        .collect();
    Stats::of(&d)
}

/// What the divergence guard ([`crate::sim::guard`]) did during a run.
#[derive(Debug, Clone, Serialize)]
pub struct GuardInfo {
    /// Frames rolled back and redone with a halved step.
    pub recoveries: u64,
    /// Most step halvings one frame needed (substeps × 2^n).
    pub max_halvings: u32,
    /// The most recent fault, in words (`null`: none).
    pub last_fault: Option<String>,
    /// The same fault, as data.
    pub last_fault_detail: Option<crate::sim::Fault>,
    /// Stepping stopped on a fault that halving did not cure.
    pub stopped: bool,
}

impl GuardInfo {
    /// From the simulation's running totals.
    pub fn from_totals(t: &crate::sim::Totals) -> GuardInfo {
        GuardInfo {
            recoveries: t.recoveries,
            max_halvings: t.max_halvings,
            last_fault: t.last_fault.map(|f| f.to_string()),
            last_fault_detail: t.last_fault,
            stopped: t.stopped,
        }
    }
}

/// The whole `drape --report` JSON.
#[derive(Debug, Clone, Serialize)]
pub struct DrapeReport {
    /// Avatar facts.
    pub avatar: AvatarInfo,
    /// Garment facts.
    pub garment: GarmentInfo,
    /// Parameters.
    pub params: ParamInfo,
    /// Frames simulated.
    pub frames: u64,
    /// Integration steps simulated.
    pub steps: u64,
    /// Timings.
    pub timing_ms: Timing,
    /// Particles inside the body at the end (exact test).
    pub penetrating_particles: usize,
    /// Deepest penetration at the end, millimetres.
    pub max_penetration_mm: f64,
    /// Contact distance statistics at the end, millimetres.
    pub contact_distance_mm: Stats,
    /// Distance statistics of the particles in contact in the last frame, millimetres.
    pub contact_layer_mm: Stats,
    /// Largest distance between paired seam vertices at the end, millimetres.
    pub max_seam_gap_mm: f64,
    /// Positive edge strain of the stretch springs in the last frame.
    pub strain: Strain,
    /// Rest: reached, simulated and wall time.
    pub rest: RestInfo,
    /// Particles in contact in the last frame (image-space).
    pub contacts_last_frame: usize,
    /// Contacts resolved by the ±z fallback over the run.
    pub degenerate_contacts: u64,
    /// Any NaN or infinity in the cloth state.
    pub nan: bool,
    /// The cloth left a generous box around the body or reached absurd speeds.
    pub diverged: bool,
    /// Kinetic energy at the end, joules.
    pub kinetic_energy_j: f64,
    /// What the divergence guard did.
    pub guard: GuardInfo,
    /// Drape quality: self-intersections, overstretched edges, seams (flattened into the
    /// report's top level).
    #[serde(flatten)]
    pub quality: Quality,
}

// ---- Drape quality (issue 16): self-intersections, overstretched edges, seams ----

/// A stretch spring counts as overstretched above this strain (50 % over rest).
pub const OVERSTRETCH_STRAIN: f32 = 0.5;

/// The pattern's seams on the final cloth.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SeamReport {
    /// Seam pairs of the pattern (welded or not).
    pub pairs: usize,
    /// Of those, closed: welded into one particle or within `weld_distance_m`.
    pub closed: usize,
    /// Largest distance between the two particles of a pair, millimetres.
    pub max_gap_mm: f64,
}

/// What the report judges a drape's quality by, measured exactly on the final cloth.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Quality {
    /// Pairs of cloth triangles that share no particle and intersect (exact triangle–triangle
    /// test, `cloth::self_collision::self_intersections`).
    pub self_intersections: usize,
    /// Stretch springs more than [`OVERSTRETCH_STRAIN`] over their rest length.
    pub overstretched_edges: usize,
    /// The pattern's seam pairs, measured whether they were welded or pulled shut.
    pub seams: SeamReport,
}

/// The pattern's seam pairs (`cloth.pattern_seams`, followed through welds with
/// `cloth.particle_of`) measured on `cloth`; a pair closer than `closed_m` counts as closed.
pub fn seams(cloth: &Cloth, closed_m: f32) -> SeamReport {
    let at = |i: u32| -> Option<glam::Vec3> {
        let j = if cloth.particle_of.is_empty() {
            i
        } else {
            *cloth.particle_of.get(i as usize)?
        };
        cloth.pos.get(j as usize).copied()
    };
    let mut r = SeamReport {
        pairs: cloth.pattern_seams.len(),
        ..SeamReport::default()
    };
    for &[a, b] in &cloth.pattern_seams {
        let (Some(pa), Some(pb)) = (at(a), at(b)) else {
            continue;
        };
        let d = pa.distance(pb);
        if d <= closed_m {
            r.closed += 1;
        }
        r.max_gap_mm = r.max_gap_mm.max(d as f64 * 1e3);
    }
    r
}

/// The quality figures of `cloth` under `params` (seams count closed within
/// `weld_distance_m`).
pub fn quality(cloth: &Cloth, params: &SimParams) -> Quality {
    Quality {
        self_intersections: crate::cloth::self_collision::self_intersections(cloth),
        overstretched_edges: cloth
            .stretch
            .iter()
            .filter(|s| {
                let l = cloth.pos[s.i as usize].distance(cloth.pos[s.j as usize]);
                l > (1.0 + OVERSTRETCH_STRAIN) * s.rest_m
            })
            .count(),
        seams: seams(cloth, params.weld_distance_m),
    }
}

#[cfg(test)]
mod quality_tests {
    use super::*;
    use crate::garment::sew::weld_all_seams;
    use glam::Vec3;

    #[test]
    fn welded_seams_still_count_and_an_open_one_shows_its_gap() {
        // two triangles side by side, their facing edges sewn: (1,3) and (2,4), 5 cm apart
        let pos = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(1.05, 0.0, 0.0),
            Vec3::new(1.05, 1.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
        ];
        let mut c = Cloth::from_mesh(pos, vec![[0, 1, 2], [3, 5, 4]], 0.1);
        c.seams = vec![[1, 3], [2, 4]];
        c.pattern_seams = c.seams.clone();
        let p = SimParams::default();
        let open = quality(&c, &p).seams;
        assert_eq!((open.pairs, open.closed), (2, 0));
        assert!((open.max_gap_mm - 50.0).abs() < 1e-3, "{open:?}");
        // stretch one edge to 2x: overstretched
        let mut s = c.clone();
        s.pos[5].x = 3.05;
        assert_eq!(quality(&s, &p).overstretched_edges, 2);
        assert_eq!(weld_all_seams(&mut c), 2);
        let welded = quality(&c, &p).seams;
        assert_eq!((welded.pairs, welded.closed), (2, 2));
        assert_eq!(welded.max_gap_mm, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::Spring;
    use glam::Vec3;

    #[test]
    fn strain_counts_only_strain_beyond_rest() {
        let mut c = Cloth::from_mesh(
            vec![Vec3::ZERO, Vec3::X, Vec3::new(0.0, 2.0, 0.0)],
            vec![[0, 1, 2]],
            1.0,
        );
        c.stretch = vec![
            // 20 % over rest
            Spring {
                i: 0,
                j: 1,
                rest_m: 1.0 / 1.2,
            },
            // compressed: counts as zero
            Spring {
                i: 0,
                j: 2,
                rest_m: 4.0,
            },
        ];
        let e = strain(&c);
        assert!((e.mean - 0.1).abs() < 1e-6, "{e:?}");
        assert!((e.max - 0.2).abs() < 1e-6, "{e:?}");
        assert!((e.p99 - 0.2).abs() < 1e-6, "{e:?}");
        assert!((e.over_10pct - 0.5).abs() < 1e-12, "{e:?}");
        assert_eq!(quantile(&[3.0, 1.0, 2.0], 0.5), 2.0);
        assert_eq!(quantile(&[], 0.5), 0.0);
    }
}
