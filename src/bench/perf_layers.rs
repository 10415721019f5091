//! `tryon perf` area `layers`: what the layered depth maps (issue 17), with their side view
//! where the body needs one, cost against the two maps on the default t-shirt and on the
//! MakeHuman male. One drape per scene with the layered maps; at every step the two maps'
//! collision first runs on a copy of the same particles, so both costs are timed on identical
//! states in the same process (a second drape would follow a different trajectory and meet
//! different machine load).

use super::perf::{PerfConfig, PerfRow};
use super::perf_scene::default_scene;
use crate::bake::{bake_cpu, bake_for_collision, LayeredMaps};
use crate::cloth::Cloth;
use crate::collide::{collide_particles, BodyMaps, CollisionStats, ContactParams, ParticleView};
use crate::params::SimParams;
use crate::sim::{BodyCollider, Pipeline};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// Collides with the layered maps after timing the two maps on a copy of the particles.
struct Matched<'a> {
    layered: &'a LayeredMaps,
    two: &'a BodyMaps,
    two_ns: AtomicU64,
    layered_ns: AtomicU64,
    two_contacts: AtomicU64,
    layered_contacts: AtomicU64,
    calls: AtomicU64,
}

impl BodyCollider for Matched<'_> {
    fn collide(&self, p: &SimParams, c: &mut Cloth, skip: &[bool]) -> CollisionStats {
        let (mut pos, mut vel, mut hit) = (c.pos.clone(), c.vel.clone(), c.in_contact.clone());
        let mut two = |c: &Cloth| {
            let t = Instant::now();
            let s = collide_particles(
                self.two,
                &ContactParams::from(p),
                ParticleView {
                    prev: &c.prev,
                    pos: &mut pos,
                    vel: &mut vel,
                    pinned: skip,
                    in_contact: &mut hit,
                },
            );
            (s, t.elapsed().as_nanos() as u64)
        };
        let layered = |c: &mut Cloth| {
            let t = Instant::now();
            let s = BodyCollider::collide(self.layered, p, c, skip);
            (s, t.elapsed().as_nanos() as u64)
        };
        // alternate which runs first, so neither always finds the maps in cache
        let ((s2, ns2), (s, ns)) = if self.calls.fetch_add(1, Ordering::Relaxed) % 2 == 0 {
            let a = two(c);
            (a, layered(c))
        } else {
            let b = layered(c);
            (two(c), b)
        };
        self.two_ns.fetch_add(ns2, Ordering::Relaxed);
        self.layered_ns.fetch_add(ns, Ordering::Relaxed);
        self.two_contacts
            .fetch_add(s2.contacts as u64, Ordering::Relaxed);
        self.layered_contacts
            .fetch_add(s.contacts as u64, Ordering::Relaxed);
        s
    }

    fn floor_y_m(&self) -> Option<f32> {
        self.layered.floor_y_m()
    }

    fn size_m(&self) -> Option<f32> {
        self.layered.size_m()
    }
}

/// Drapes the bundled t-shirt on the bundled mannequin (the figure) and, where
/// `cfg.data` holds them, the GarmentCode t-shirt on the MakeHuman male (a body with a side
/// view), each for one simulated second (quick: 10 frames) with the layered maps, timing the
/// two maps beside them at every step.
pub fn run(cfg: &PerfConfig) -> anyhow::Result<Vec<PerfRow>> {
    let params = SimParams::default();
    let mut rows = measure("mannequin + tshirt", default_scene(&params)?, cfg, &params)?;
    let male = cfg.data.join("avatars/makehuman-male.glb");
    let shirt = cfg.data.join("patterns/garmentcode/tshirt.json");
    if male.exists() && shirt.exists() {
        let scene = crate::scene::Scene::load(
            &male,
            "m",
            &crate::scene::GarmentSpec::Pattern(shirt),
            &params,
        )?;
        rows.extend(measure(
            "MakeHuman male + GarmentCode tshirt",
            scene,
            cfg,
            &params,
        )?);
    } else {
        eprintln!(
            "NOTICE: perf layers: {} or {} not found, the MakeHuman case skipped",
            male.display(),
            shirt.display()
        );
    }
    Ok(rows)
}

fn measure(
    name: &str,
    scene: crate::scene::Scene,
    cfg: &PerfConfig,
    params: &SimParams,
) -> anyhow::Result<Vec<PerfRow>> {
    let params = params.clone();
    let frames = if cfg.quick { 10 } else { 60 };
    // as `tryon drape` bakes them: with the side view where the body needs one
    let layered = bake_for_collision(&scene.body, params.epsilon_m, params.map_size)?;
    let side = layered.side().is_some();
    // the two-map bake itself (slab 0 differs from it where a ray has several intervals)
    let two = bake_cpu(&scene.body, params.epsilon_m, params.map_size)?;
    let particles = scene.cloth.len();
    let mut pipe = Pipeline::new(scene.cloth, &params);
    pipe.weld = scene.weld;
    let m = Matched {
        layered: &layered,
        two: &two,
        two_ns: AtomicU64::new(0),
        layered_ns: AtomicU64::new(0),
        two_contacts: AtomicU64::new(0),
        layered_contacts: AtomicU64::new(0),
        calls: AtomicU64::new(0),
    };
    for _ in 0..frames {
        pipe.step_frame(&params, &m, &mut |_| {});
    }
    let st = pipe.state.totals.stages;
    let items = st.collide_particles.max(1);
    let extra = layered.slabs.len().saturating_sub(1) * 2;
    let two_s = m.two_ns.load(Ordering::Relaxed) as f64 * 1e-9;
    let layered_s = m.layered_ns.load(Ordering::Relaxed) as f64 * 1e-9;
    let case = format!("{name}, {particles} particles, {frames} frames");
    let row = |variant: String, s: f64, contacts: u64, note: String| PerfRow {
        area: "layers".into(),
        case: case.clone(),
        variant,
        threads: rayon::current_num_threads(),
        items,
        unit: "particle-step".into(),
        median_s: s,
        reps: 1,
        note: format!(
            "{:.1} ns a particle-step over {} steps, {contacts} contacts{note}",
            s * 1e9 / items as f64,
            pipe.state.totals.steps
        ),
    };
    Ok(vec![
        row(
            "two maps".into(),
            two_s,
            m.two_contacts.load(Ordering::Relaxed),
            String::new(),
        ),
        row(
            format!(
                "layered maps, {extra} extra layers, {}",
                if side { "a side view" } else { "no side view" }
            ),
            layered_s,
            m.layered_contacts.load(Ordering::Relaxed),
            format!(
                "; {:.2}x the two maps, on the same particles",
                layered_s / two_s.max(1e-12)
            ),
        ),
    ])
}
