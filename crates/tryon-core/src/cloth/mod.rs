//! Mass-spring cloth (paper §1): tension-only stretch springs on mesh edges, compression-only
//! bend springs across shared edges, zero-rest-length seam springs, symplectic Euler (Eq. 1)
//! with the step chosen from the explicit stability bound; [`xpbd`] is the second integrator
//! (XPBD with small steps) behind the same springs.

pub mod factor;
pub mod layout;
pub mod order;
pub mod pd;
pub mod self_collision;
pub mod sheet;
pub mod sleep;
pub mod springs;
pub mod step;
pub mod xpbd;

pub use layout::ForceLayout;
pub use springs::{build_springs, Spring};
pub use step::{stable_step, StepPlan};

use crate::params::SimParams;
use glam::Vec3;

/// Lightest particle mass as a fraction of the median particle mass (see `Cloth::from_mesh`).
pub const MASS_FLOOR_OF_MEDIAN: f32 = 0.5;

/// Cloth state and topology. Positions in metres, velocities in metres per second, masses in kg.
#[derive(Debug, Clone, Default)]
pub struct Cloth {
    /// Current particle positions P.
    pub pos: Vec<Vec3>,
    /// Positions before the last integration step (P'), for continuous collision.
    pub prev: Vec<Vec3>,
    /// Particle velocities.
    pub vel: Vec<Vec3>,
    /// Particle masses (kg), from the fabric density and the triangle areas around each vertex.
    pub mass: Vec<f32>,
    /// Pinned particles do not move.
    pub pinned: Vec<bool>,
    /// Temporary pins: particle `i` is released (unpinned) once the simulated time reaches
    /// `pin_until_s[i]` seconds (0: no temporary pin). Empty means none. Draping tools hold a
    /// waistband or collar like this while the seams close.
    pub pin_until_s: Vec<f32>,
    /// Set for particles that collided during the last frame.
    pub in_contact: Vec<bool>,
    /// Triangles (indices into `pos`), oriented so their normal is the fabric's right side.
    pub triangles: Vec<[u32; 3]>,
    /// Per-vertex 2D fabric coordinates (metres in the flat pattern), for export; may be empty.
    pub uvs: Vec<[f32; 2]>,
    /// Stretch springs: every mesh edge, acting only in tension.
    pub stretch: Vec<Spring>,
    /// Bend springs: opposite vertices across each shared edge, acting only in compression.
    pub bend: Vec<Spring>,
    /// Seam pairs pulled together by zero-rest-length springs with a clamped force.
    pub seams: Vec<[u32; 2]>,
    /// The pattern's seam pairs as sewn, in the particle indices the cloth was built with; kept
    /// through welding (with [`Cloth::particle_of`]) so the report measures every seam.
    pub pattern_seams: Vec<[u32; 2]>,
    /// The current particle of each particle the cloth was built with (welding merges them);
    /// empty while no weld happened (each is itself).
    pub particle_of: Vec<u32>,
    /// Scratch force accumulator (newtons), kept to avoid a per-step allocation.
    pub(crate) force: Vec<Vec3>,
    /// Scratch per-spring forces of the optimised solver (newtons, on each spring's first end).
    pub(crate) spring_force: Vec<Vec3>,
}

impl Cloth {
    /// Builds cloth from a triangle mesh at rest: rest lengths are the current distances,
    /// masses come from `density_kg_per_m2` (one third of each triangle's mass per corner).
    pub fn from_mesh(
        positions: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
        density_kg_per_m2: f32,
    ) -> Cloth {
        let n = positions.len();
        let mut mass = vec![0.0f32; n];
        for t in &triangles {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let m = 0.5 * (b - a).cross(c - a).length() * density_kg_per_m2 / 3.0;
            for &i in t {
                mass[i as usize] += m;
            }
        }
        // Light boundary and corner particles (a sixth of an interior one at a sharp corner)
        // would set the explicit stability bound for the whole cloth; floor every mass at half
        // the median, which adds a few per cent of mass along hems and speeds the step 2-3x.
        // Isolated or degenerate vertices get a finite mass the same way.
        let mut sorted: Vec<f32> = mass.iter().copied().filter(|m| *m > 0.0).collect();
        sorted.sort_unstable_by(f32::total_cmp);
        let median = sorted.get(sorted.len() / 2).copied().unwrap_or(1e-6);
        let floor = MASS_FLOOR_OF_MEDIAN * median;
        for m in &mut mass {
            *m = m.max(floor);
        }
        let (stretch, bend) = build_springs(&positions, &triangles);
        Cloth {
            prev: positions.clone(),
            vel: vec![Vec3::ZERO; n],
            pinned: vec![false; n],
            pin_until_s: Vec::new(),
            in_contact: vec![false; n],
            force: vec![Vec3::ZERO; n],
            spring_force: Vec::new(),
            mass,
            pos: positions,
            triangles,
            uvs: Vec::new(),
            stretch,
            bend,
            seams: Vec::new(),
            pattern_seams: Vec::new(),
            particle_of: Vec::new(),
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when the cloth has no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Total kinetic energy, joules.
    pub fn kinetic_energy(&self) -> f64 {
        self.vel
            .iter()
            .zip(&self.mass)
            .map(|(v, m)| 0.5 * *m as f64 * v.length_squared() as f64)
            .sum()
    }

    /// Releases the temporary pins whose time has come (see `pin_until_s`); returns how many.
    pub fn release_pins(&mut self, time_s: f64) -> usize {
        let mut released = 0;
        for (i, until) in self.pin_until_s.iter_mut().enumerate() {
            if *until > 0.0 && time_s >= *until as f64 {
                *until = 0.0;
                if let Some(p) = self.pinned.get_mut(i) {
                    *p = false;
                    released += 1;
                }
            }
        }
        released
    }

    /// Largest particle speed, metres per second.
    pub fn max_speed(&self) -> f32 {
        self.vel.iter().map(|v| v.length()).fold(0.0, f32::max)
    }

    /// True when any position or velocity is NaN or infinite.
    pub fn has_nan(&self) -> bool {
        self.pos.iter().chain(&self.vel).any(|v| !v.is_finite())
    }

    /// Mean rest length of the stretch springs (the mesh edges), metres; `None` without any.
    pub fn mean_stretch_rest_m(&self) -> Option<f32> {
        let n = self.stretch.len();
        (n > 0).then(|| self.stretch.iter().map(|s| s.rest_m).sum::<f32>() / n as f32)
    }

    /// Largest distance between the two particles of a seam pair, metres (0 with no seams).
    pub fn max_seam_gap_m(&self) -> f32 {
        self.seams
            .iter()
            .map(|&[a, b]| self.pos[a as usize].distance(self.pos[b as usize]))
            .fold(0.0, f32::max)
    }

    /// Bounding box of the particles.
    pub fn aabb(&self) -> crate::mesh::Aabb {
        crate::mesh::Aabb::from_points(&self.pos)
    }

    /// Smooth vertex normals of the current shape (for rendering and export).
    pub fn normals(&self) -> Vec<Vec3> {
        crate::mesh::vertex_normals(&self.pos, &self.triangles)
    }

    /// Visits every spring that stores energy now with its two particles and its energy,
    /// joules: stretch springs in tension, bend springs in compression (the paper's one-sided
    /// springs), seam springs (zero rest length, force clamped at `seam_max_force_n`).
    pub fn for_each_spring_energy(&self, p: &SimParams, mut f: impl FnMut(u32, u32, f64)) {
        let ks = p.stretch_stiffness_n_per_m as f64;
        for s in &self.stretch {
            let l = self.pos[s.i as usize].distance(self.pos[s.j as usize]);
            if l > s.rest_m {
                f(s.i, s.j, 0.5 * ks * ((l - s.rest_m) as f64).powi(2));
            }
        }
        let kb = p.bend_stiffness_n_per_m as f64;
        for s in &self.bend {
            let l = self.pos[s.i as usize].distance(self.pos[s.j as usize]);
            if l < s.rest_m {
                f(s.i, s.j, 0.5 * kb * ((l - s.rest_m) as f64).powi(2));
            }
        }
        let (k, fmax) = (p.seam_stiffness_n_per_m as f64, p.seam_max_force_n as f64);
        if k > 0.0 {
            for &[a, b] in &self.seams {
                let d = self.pos[a as usize].distance(self.pos[b as usize]) as f64;
                let e = if k * d <= fmax {
                    0.5 * k * d * d
                } else {
                    fmax * d - 0.5 * fmax * fmax / k
                };
                f(a, b, e);
            }
        }
    }

    /// Elastic energy of all springs, joules ([`Cloth::for_each_spring_energy`]).
    pub fn elastic_energy(&self, p: &SimParams) -> f64 {
        let mut e = 0.0;
        self.for_each_spring_energy(p, |_, _, x| e += x);
        e
    }
}

/// Which side of its rest length a spring constraint acts on (the paper's one-sided springs),
/// for the constraint solvers (`xpbd`, `pd`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ConstraintKind {
    /// Stretch spring: only when longer than rest.
    Tension,
    /// Bend spring: only when shorter than rest.
    Compression,
    /// Seam: zero rest length, always, with the force clamped.
    Seam,
}
