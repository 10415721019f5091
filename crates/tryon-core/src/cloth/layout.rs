//! The optimised solver's data layout: every spring's constants packed next to its endpoints,
//! and a per-particle list of incident springs (CSR) so that forces are gathered per particle,
//! in parallel and in a fixed order, instead of scattered per spring.
//!
//! The gather visits a particle's springs in ascending global order (stretch, then bend, then
//! seams), which is exactly the order in which the serial scatter of
//! [`super::step::reference::accumulate_forces_reference`] adds them, so the optimised forces
//! equal the reference bit for bit, whatever the number of threads.

use super::Cloth;

/// Marks an incident-spring entry whose particle is the spring's second end (`j`): the spring
/// force is subtracted there.
pub(crate) const J_END: u32 = 1 << 31;

/// One stretch or bend spring with its constants (16 bytes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SpringRow {
    /// First particle.
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// Rest length, metres.
    pub rest_m: f32,
    /// Damping coefficient, N·s/m.
    pub c: f32,
}

/// Packed springs and the per-particle incident lists, built with the step plan.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ForceLayout {
    /// Particles the layout was built for.
    pub(crate) n: usize,
    /// Stretch springs (`[0, n_stretch)` of the spring-force array), tension only.
    pub(crate) stretch: Vec<SpringRow>,
    /// Bend springs (next in the spring-force array), compression only.
    pub(crate) bend: Vec<SpringRow>,
    /// Seam pairs (last in the spring-force array).
    pub(crate) seams: Vec<[u32; 2]>,
    /// `incident[offsets[i]..offsets[i + 1]]`: the springs touching particle `i`, ascending,
    /// each a global spring-force index, with [`J_END`] set where `i` is the second end.
    pub(crate) offsets: Vec<u32>,
    /// See `offsets`.
    pub(crate) incident: Vec<u32>,
}

impl ForceLayout {
    /// Packs `cloth`'s springs with their damping coefficients (`stretch_c`, `bend_c`, one per
    /// spring, from the step plan). Spring endpoints out of range are left out of the incident
    /// lists (the layout then does not match and the solver falls back to the reference).
    pub fn new(cloth: &Cloth, stretch_c: &[f32], bend_c: &[f32]) -> ForceLayout {
        let n = cloth.len();
        let row = |s: &super::Spring, c: f32| SpringRow {
            i: s.i,
            j: s.j,
            rest_m: s.rest_m,
            c,
        };
        let stretch: Vec<SpringRow> = cloth
            .stretch
            .iter()
            .zip(stretch_c)
            .map(|(s, &c)| row(s, c))
            .collect();
        let bend: Vec<SpringRow> = cloth
            .bend
            .iter()
            .zip(bend_c)
            .map(|(s, &c)| row(s, c))
            .collect();
        let seams = cloth.seams.clone();
        let ends = stretch
            .iter()
            .chain(&bend)
            .map(|r| [r.i, r.j])
            .chain(seams.iter().copied());
        // counting sort of the 2 * springs endpoint entries by particle: ascending spring
        // order within each particle falls out of the stable fill
        let mut offsets = vec![0u32; n + 1];
        for [i, j] in ends.clone() {
            for e in [i, j] {
                if (e as usize) < n {
                    offsets[e as usize + 1] += 1;
                }
            }
        }
        for k in 0..n {
            offsets[k + 1] += offsets[k];
        }
        let mut fill: Vec<u32> = offsets[..n].to_vec();
        let mut incident = vec![0u32; offsets[n] as usize];
        for (s, [i, j]) in ends.enumerate() {
            let s = s as u32;
            if (i as usize) < n {
                incident[fill[i as usize] as usize] = s;
                fill[i as usize] += 1;
            }
            if (j as usize) < n {
                incident[fill[j as usize] as usize] = s | J_END;
                fill[j as usize] += 1;
            }
        }
        ForceLayout {
            n,
            stretch,
            bend,
            seams,
            offsets,
            incident,
        }
    }

    /// True when the layout was built for `cloth`'s current particles and springs (welding
    /// changes both; the plan is then rebuilt).
    pub fn matches(&self, cloth: &Cloth) -> bool {
        self.n == cloth.len()
            && self.stretch.len() == cloth.stretch.len()
            && self.bend.len() == cloth.bend.len()
            && self.seams.len() == cloth.seams.len()
            && self.offsets.len() == self.n + 1
            && self.incident.len() == 2 * self.springs()
    }

    /// Springs of every kind (the length of the spring-force array).
    pub fn springs(&self) -> usize {
        self.stretch.len() + self.bend.len() + self.seams.len()
    }

    /// The particles joined to `i` by any spring (with repeats), in incident order.
    pub fn neighbours(&self, i: usize) -> impl Iterator<Item = u32> + '_ {
        let (a, b) = (self.offsets[i] as usize, self.offsets[i + 1] as usize);
        self.incident[a..b].iter().map(move |&e| {
            let s = (e & !J_END) as usize;
            let [p, q] = self.ends(s);
            if e & J_END != 0 {
                p
            } else {
                q
            }
        })
    }

    fn ends(&self, s: usize) -> [u32; 2] {
        let (ns, nb) = (self.stretch.len(), self.bend.len());
        if s < ns {
            [self.stretch[s].i, self.stretch[s].j]
        } else if s < ns + nb {
            [self.bend[s - ns].i, self.bend[s - ns].j]
        } else {
            self.seams[s - ns - nb]
        }
    }
}
