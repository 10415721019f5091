//! Sleeping particles: a particle that, with all its spring neighbours, has stayed still for a
//! while stops being integrated and collided until the net force on it changes by more than its
//! weight (a neighbour moved, gravity changed). A cloth whose particles all sleep is at rest and
//! costs nothing to step. Decided once a frame from per-frame displacements, so the result does
//! not depend on the thread count.

use super::{Cloth, ForceLayout};
use glam::Vec3;

/// Consecutive still frames after which a particle (and its neighbours) may fall asleep.
pub const SLEEP_FRAMES: u16 = 20;
/// A sleeping particle wakes when the net force on it differs from the force it fell asleep
/// with by more than this fraction of its weight `m g` (at least `m × 1 m/s²`).
pub const WAKE_FORCE_OF_WEIGHT: f32 = 1.0;

/// Per-particle sleep state of one cloth.
#[derive(Debug, Clone, Default)]
pub struct SleepState {
    /// True for sleeping particles (not integrated, not collided).
    pub asleep: Vec<bool>,
    /// Frames each particle has been still (displacement per frame under the threshold).
    still_frames: Vec<u16>,
    /// Positions at the start of the frame.
    frame_start: Vec<Vec3>,
    /// Net force on each sleeping particle when it fell asleep, newtons.
    held_force: Vec<Vec3>,
    /// Particles asleep now.
    pub sleeping: usize,
}

impl SleepState {
    /// Everything awake (after a reset, a parameter change, new maps, or welding).
    pub fn wake_all(&mut self) {
        self.asleep.clear();
        self.still_frames.clear();
        self.frame_start.clear();
        self.held_force.clear();
        self.sleeping = 0;
    }

    /// Called before the frame's substeps: sizes the state for `cloth` (waking everything if
    /// the particle count changed) and records where the particles start.
    pub fn begin_frame(&mut self, cloth: &Cloth) {
        let n = cloth.len();
        if self.asleep.len() != n {
            self.wake_all();
            self.asleep = vec![false; n];
            self.still_frames = vec![0; n];
            self.held_force = vec![Vec3::ZERO; n];
        }
        self.frame_start.clear();
        self.frame_start.extend_from_slice(&cloth.pos);
    }

    /// Called after the frame's substeps (the last one gathered the forces of sleeping
    /// particles too): wakes sleepers whose force changed, counts still frames, and puts to
    /// sleep the particles that, with all their neighbours in `layout`, have been still for
    /// [`SLEEP_FRAMES`] frames with per-frame displacement under `speed_m_per_s × frame_dt_s`.
    pub fn end_frame(
        &mut self,
        cloth: &mut Cloth,
        layout: &ForceLayout,
        speed_m_per_s: f32,
        frame_dt_s: f32,
        gravity_m_per_s2: f32,
    ) {
        let n = cloth.len();
        if self.asleep.len() != n || self.frame_start.len() != n || !layout.matches(cloth) {
            self.wake_all();
            return;
        }
        let accel = (WAKE_FORCE_OF_WEIGHT * gravity_m_per_s2.abs()).max(1.0);
        let still_m = speed_m_per_s * frame_dt_s;
        for i in 0..n {
            if self.asleep[i] {
                if (cloth.force[i] - self.held_force[i]).length() > accel * cloth.mass[i] {
                    self.asleep[i] = false;
                    self.still_frames[i] = 0;
                }
                continue;
            }
            let moved = cloth.pos[i].distance(self.frame_start[i]);
            self.still_frames[i] = if moved < still_m {
                self.still_frames[i].saturating_add(1)
            } else {
                0
            };
        }
        let ready = |k: usize, s: &SleepState| s.asleep[k] || s.still_frames[k] >= SLEEP_FRAMES;
        let fall: Vec<usize> = (0..n)
            .filter(|&i| {
                !self.asleep[i]
                    && self.still_frames[i] >= SLEEP_FRAMES
                    && layout.neighbours(i).all(|j| ready(j as usize, self))
            })
            .collect();
        for i in fall {
            self.asleep[i] = true;
            self.held_force[i] = cloth.force[i];
            cloth.vel[i] = Vec3::ZERO;
        }
        self.sleeping = self.asleep.iter().filter(|&&a| a).count();
    }

    /// True when every particle sleeps.
    pub fn all_asleep(&self) -> bool {
        !self.asleep.is_empty() && self.sleeping == self.asleep.len()
    }
}

#[cfg(test)]
mod tests {
    use crate::bake::bake_cpu;
    use crate::body::shapes::uv_sphere;
    use crate::mesh::exact::ExactBody;
    use crate::params::SimParams;
    use crate::sim::Simulation;
    use glam::Vec3;

    /// A small sheet dropped on a sphere, `frames` frames, with the given sleep threshold.
    fn drape(sleep_speed_m_per_s: f32, frames: usize) -> (Simulation, ExactBody, usize) {
        let body = uv_sphere(Vec3::new(0.0, 0.5, 0.0), 0.2, 24, 48);
        let params = SimParams {
            sleep_speed_m_per_s,
            map_size: 256,
            ..SimParams::default()
        };
        let mut cloth = crate::cloth::sheet::sheet_cloth(&body.aabb(), 400, &params);
        cloth.reorder_spatially();
        let maps = bake_cpu(&body, params.epsilon_m, params.map_size).expect("bake");
        let mut sim = Simulation::new(cloth, maps, params);
        let mut rest_frame = usize::MAX;
        for f in 0..frames {
            sim.step_frame();
            if sim.at_rest() && rest_frame == usize::MAX {
                rest_frame = f;
            }
        }
        (sim, ExactBody::new(&body), rest_frame)
    }

    #[test]
    fn a_drape_with_sleeping_ends_where_one_without_does_and_stays_outside_the_body() {
        let frames = 420;
        let (awake, exact, never) = drape(0.0, frames);
        let (sleepy, _, rest_frame) = drape(0.005, frames);
        assert_eq!(never, usize::MAX, "sleeping off never reports rest");
        assert!(!awake.at_rest());
        assert!(
            sleepy.sleeping_particles() > sleepy.cloth.len() / 2,
            "{} of {} asleep",
            sleepy.sleeping_particles(),
            sleepy.cloth.len()
        );
        let worst = awake
            .cloth
            .pos
            .iter()
            .zip(&sleepy.cloth.pos)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0f32, f32::max);
        eprintln!(
            "max |P_sleep - P_awake| {:.2} mm; {} of {} asleep; at rest from frame {rest_frame}",
            worst * 1e3,
            sleepy.sleeping_particles(),
            sleepy.cloth.len()
        );
        assert!(worst < 0.01, "sleeping moved the drape by {worst} m");
        let inside = sleepy
            .cloth
            .pos
            .iter()
            .filter(|p| exact.is_inside(**p))
            .count();
        assert_eq!(inside, 0, "particles inside the sphere with sleeping");
        // a parameter change wakes everything
        let mut s = sleepy;
        let mut p = s.params().clone();
        p.friction *= 0.5;
        s.set_params(p);
        assert!(!s.at_rest());
        assert_eq!(s.sleeping_particles(), 0);
    }

    #[test]
    fn a_cloth_that_cannot_move_falls_asleep_and_frames_then_cost_nothing() {
        let body = uv_sphere(Vec3::new(0.0, 0.5, 0.0), 0.2, 12, 24);
        let params = SimParams {
            map_size: 64,
            gravity_ease_s: 0.0,
            ..SimParams::default()
        };
        let mut cloth = crate::cloth::sheet::sheet_cloth(&body.aabb(), 64, &params);
        cloth.pinned.iter_mut().for_each(|p| *p = true);
        let maps = bake_cpu(&body, params.epsilon_m, params.map_size).expect("bake");
        let mut sim = Simulation::new(cloth, maps, params);
        let mut frames = 0;
        while !sim.at_rest() && frames < 100 {
            assert!(sim.step_frame().substeps > 0);
            frames += 1;
        }
        assert!(sim.at_rest(), "still awake after {frames} frames");
        assert_eq!(
            frames as u16,
            super::SLEEP_FRAMES,
            "asleep after the still frames"
        );
        let t = sim.time_s;
        let fs = sim.step_frame();
        assert_eq!((fs.substeps, fs.asleep), (0, sim.cloth.len()));
        assert!(sim.time_s > t, "the clock still runs");
        sim.reset();
        assert!(!sim.at_rest());
        assert!(sim.step_frame().substeps > 0);
    }
}
