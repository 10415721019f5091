//! Benchmark scenes, a drape driver that mirrors `Simulation::step_frame` for any collision
//! method, and the `(P', P)` query sets recorded from real drapes.
//!
//! Every method answers exactly the same recorded trajectories: the query set is recorded once
//! per scene from a continuous-mode drape and kept in memory. A query set is a list of
//! [`Snapshot`]s, each the full cloth state of one integration step just before collision
//! (`P'` = `cloth.prev`, `P` = `cloth.pos`, the predicted velocity), so that replaying one
//! snapshot costs exactly one step of collision + response; the error statistics use the
//! particles of each snapshot that lie in the body box ([`QuerySet::near`]).

use super::exact_ref::ExactRef;
use super::Collider;
use crate::cloth::step::{self, StepPlan};
use crate::cloth::Cloth;
use crate::collide::{response, CollisionStats, ContactParams, ParticleView};
use crate::mesh::import::{load_mesh, Units};
use crate::mesh::{Aabb, TriMesh};
use crate::params::SimParams;
use crate::scene::{build_cloth, GarmentSpec};
use crate::sim::WeldFn;
use glam::Vec3;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The paper's Table 1 row a scene is compared with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperRow {
    /// Cloth particles in the paper's scene.
    pub particles: usize,
    /// Body vertices / faces in the paper's scene.
    pub body_verts: usize,
    /// Body faces in the paper's scene.
    pub body_faces: usize,
    /// Map bake time, milliseconds.
    pub bake_ms: f64,
    /// Collision + response, milliseconds per step.
    pub collision_ms: f64,
    /// Cloth solver, milliseconds per step.
    pub cloth_ms: f64,
}

/// Paper Table 1, bunny row.
pub const PAPER_BUNNY: PaperRow = PaperRow {
    particles: 2400,
    body_verts: 34834,
    body_faces: 69664,
    bake_ms: 109.0,
    collision_ms: 5.45,
    cloth_ms: 54.60,
};

/// Paper Table 1, human row.
pub const PAPER_HUMAN: PaperRow = PaperRow {
    particles: 1851,
    body_verts: 6311,
    body_faces: 12576,
    bake_ms: 20.0,
    collision_ms: 3.90,
    cloth_ms: 50.70,
};

/// Paper Table 2 (bunny scene): collision + response ms/step of continuous, discrete, RAPID.
pub const PAPER_TABLE2: [(&str, f64); 3] =
    [("continuous", 5.45), ("discrete", 4.20), ("exact", 180.40)];

/// One benchmark scene: a body and the cloth to drape on it.
pub struct BenchScene {
    /// Short name in the CSV (`bunny`, `human`, `ours`).
    pub name: String,
    /// Avatar and garment, for the tables.
    pub label: String,
    /// The body, metres.
    pub body: TriMesh,
    /// The cloth at its starting pose.
    pub cloth: Cloth,
    /// Seam welding (patterns only).
    pub weld: Option<WeldFn>,
    /// Parameters of the drape.
    pub params: SimParams,
    /// The paper's row for this scene, if any.
    pub paper: Option<PaperRow>,
}

/// The shared data folder next to the checkout: `$TRYON_DATA`, else `../shared/data`.
pub fn default_data_dir() -> PathBuf {
    match std::env::var_os("TRYON_DATA") {
        Some(d) => PathBuf::from(d),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data"),
    }
}

#[allow(clippy::too_many_arguments)]
fn scene_from(
    name: &str,
    avatar: &Path,
    units: Units,
    garment: &GarmentSpec,
    fallback_sheet: usize,
    params: &SimParams,
    paper: Option<PaperRow>,
    notes: &mut Vec<String>,
) -> anyhow::Result<BenchScene> {
    let loaded = load_mesh(avatar, units)?;
    let body = loaded.mesh;
    let (cloth, weld, glabel) = match build_cloth(garment, &body, params) {
        Ok((c, w)) => (c, w, garment.to_string()),
        Err(e) => {
            let sheet = GarmentSpec::Sheet {
                particles: fallback_sheet,
            };
            notes.push(format!(
                "{name}: garment {garment} failed ({e:#}); TODO: fell back to {sheet}"
            ));
            let (c, w) = build_cloth(&sheet, &body, params)?;
            (c, w, sheet.to_string())
        }
    };
    let short = |p: &Path| {
        p.file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let glabel = match garment {
        GarmentSpec::Pattern(p) if glabel == garment.to_string() => short(p),
        _ => glabel,
    };
    Ok(BenchScene {
        name: name.into(),
        label: format!("{} + {}", short(avatar), glabel),
        body,
        cloth,
        weld,
        params: params.clone(),
        paper,
    })
}

/// Loads the benchmark scenes: (a) `bunny`: the Stanford bunny with `sheet:2400` (paper
/// Fig. 10); (b) `human`: the GarmentCode t-shirt on the MakeHuman male (paper Fig. 11);
/// (c) `ours`: the bundled t-shirt on the bundled mannequin. A scene whose files are missing
/// is skipped with a note; a garment that fails to load falls back to a sheet, with a note.
pub fn load_scenes(data: &Path, params: &SimParams) -> (Vec<BenchScene>, Vec<String>) {
    let mut scenes = Vec::new();
    let mut notes = Vec::new();
    let objects = data.join("objects");
    let avatars = data.join("avatars");
    let patterns = data.join("patterns").join("garmentcode");
    let root = crate::scene::data_root();
    let specs: [(&str, PathBuf, Units, GarmentSpec, Option<PaperRow>); 3] = [
        (
            "bunny",
            objects.join("stanford-bunny.obj"),
            Units::M,
            GarmentSpec::Sheet { particles: 2400 },
            Some(PAPER_BUNNY),
        ),
        (
            "human",
            avatars.join("makehuman-male.glb"),
            Units::M,
            GarmentSpec::Pattern(patterns.join("tshirt.json")),
            Some(PAPER_HUMAN),
        ),
        (
            "ours",
            root.join("assets").join("mannequin.glb"),
            Units::M,
            GarmentSpec::Pattern(root.join("garments").join("tshirt.json")),
            None,
        ),
    ];
    for (name, avatar, units, garment, paper) in specs {
        if !avatar.is_file() {
            notes.push(format!(
                "{name}: skipped, {} not found (TODO once it lands)",
                avatar.display()
            ));
            continue;
        }
        if let GarmentSpec::Pattern(p) = &garment {
            if !p.is_file() {
                notes.push(format!(
                    "{name}: {} not found; TODO: using sheet:2400 until it lands",
                    p.display()
                ));
            }
        }
        match scene_from(
            name, &avatar, units, &garment, 2400, params, paper, &mut notes,
        ) {
            Ok(s) => scenes.push(s),
            Err(e) => notes.push(format!("{name}: skipped: {e:#}")),
        }
    }
    (scenes, notes)
}

/// The cloth state of one integration step just before collision.
#[derive(Debug, Clone, Default)]
pub struct Snapshot {
    /// `P'` of every particle.
    pub prev: Vec<Vec3>,
    /// `P` (predicted) of every particle.
    pub pos: Vec<Vec3>,
    /// Predicted velocity of every particle.
    pub vel: Vec<Vec3>,
    /// Pinned flags.
    pub pinned: Vec<bool>,
}

/// Recorded trajectories of one scene.
#[derive(Debug, Clone, Default)]
pub struct QuerySet {
    /// Scene name.
    pub scene: String,
    /// Full-cloth snapshots, in step order.
    pub snapshots: Vec<Snapshot>,
}

impl QuerySet {
    /// Cloth particles per snapshot.
    pub fn particles(&self) -> usize {
        self.snapshots.first().map_or(0, |s| s.pos.len())
    }

    /// Every `(P', P)` pair with `P` or `P'` in `aabb`, over all snapshots.
    pub fn near(&self, aabb: &Aabb) -> Vec<(Vec3, Vec3)> {
        let mut out = Vec::new();
        for s in &self.snapshots {
            for (i, (&a, &b)) in s.prev.iter().zip(&s.pos).enumerate() {
                if !s.pinned[i] && (aabb.contains(b) || aabb.contains(a)) {
                    out.push((a, b));
                }
            }
        }
        out
    }

    /// `n` particles resampled from the near pairs (cycling, with a tiny deterministic jitter
    /// of the whole pair so copies are not bit-identical), as one synthetic step.
    pub fn resample(near: &[(Vec3, Vec3)], n: usize) -> Snapshot {
        let mut s = Snapshot {
            prev: Vec::with_capacity(n),
            pos: Vec::with_capacity(n),
            vel: Vec::with_capacity(n),
            pinned: vec![false; n],
        };
        if near.is_empty() {
            s.prev = vec![Vec3::ZERO; n];
            s.pos = vec![Vec3::ZERO; n];
            s.vel = vec![Vec3::ZERO; n];
            return s;
        }
        // a stride coprime with most lengths spreads the picks over the whole drape
        let stride = 7919usize;
        for k in 0..n {
            let (a, b) = near[(k * stride) % near.len()];
            let j = (k / near.len()) as f32;
            let jitter = Vec3::new(
                (j * 0.618).fract() - 0.5,
                (j * 0.414).fract() - 0.5,
                (j * 0.732).fract() - 0.5,
            ) * 2e-5;
            s.prev.push(a + jitter);
            s.pos.push(b + jitter);
            s.vel.push((b - a) * 600.0);
        }
        s
    }
}

/// What a drape did and cost.
#[derive(Debug, Clone, Default)]
pub struct DrapeRun {
    /// The cloth at the end.
    pub cloth: Cloth,
    /// Frames simulated.
    pub frames: u32,
    /// Integration steps simulated.
    pub steps: u64,
    /// Collision + response time over all steps, milliseconds.
    pub collision_ms: f64,
    /// Cloth forces + integration over all steps, milliseconds.
    pub cloth_ms: f64,
    /// Contacts resolved over all steps.
    pub contacts: u64,
    /// Of those, by the nearest-surface fallback.
    pub degenerate: u64,
    /// Recorded snapshots (empty unless asked for).
    pub queries: QuerySet,
    /// True when a position became non-finite.
    pub nan: bool,
}

/// How the drape driver collides.
pub enum DrapeCollider<'a> {
    /// Any [`Collider`] through [`Collider::collide`] (the image-space methods use the
    /// production `collide_particles`).
    Plain(Collider<'a>),
    /// The exact reference, continuous: [`ExactRef::detect_swept_only`] every step and a
    /// winding-number sweep once a frame that puts any particle found inside on the closest
    /// surface point (keeps the exact drape affordable; see [`super::collide_exact`]).
    ExactSwept(&'a ExactRef),
}

/// Drapes `scene` for `frames` frames with `collider`, mirroring `Simulation::step_frame`
/// (same force, integration, collision and weld order). With `record_snapshots > 0` about that
/// many snapshots are recorded, evenly spaced over the steps. `tick` is called once a frame.
pub fn drape(
    scene: &BenchScene,
    collider: &DrapeCollider<'_>,
    frames: u32,
    record_snapshots: usize,
    tick: &mut dyn FnMut(),
) -> DrapeRun {
    let p = scene.params.clamped();
    let mut cloth = scene.cloth.clone();
    let mut plan: StepPlan = step::stable_step(&cloth, &p);
    let mut dirty = false;
    let mut run = DrapeRun {
        frames,
        queries: QuerySet {
            scene: scene.name.clone(),
            snapshots: Vec::new(),
        },
        ..Default::default()
    };
    let total_steps = frames as u64 * plan.substeps as u64;
    let every = if record_snapshots > 0 {
        (total_steps / record_snapshots as u64).max(1)
    } else {
        u64::MAX
    };
    let mut t = 0.0f64;
    let mut step_no = 0u64;
    for _ in 0..frames {
        if dirty
            || plan.stretch_c.len() != cloth.stretch.len()
            || plan.bend_c.len() != cloth.bend.len()
        {
            plan = step::stable_step(&cloth, &p);
            dirty = false;
        }
        cloth.in_contact.iter_mut().for_each(|c| *c = false);
        for _ in 0..plan.substeps {
            let ease = if p.gravity_ease_s > 0.0 {
                (t / p.gravity_ease_s as f64).min(1.0) as f32
            } else {
                1.0
            };
            let t0 = Instant::now();
            step::accumulate_forces(&mut cloth, &p, &plan, ease);
            step::integrate(&mut cloth, plan.dt_s);
            let t1 = Instant::now();
            if every != u64::MAX && step_no % every == every / 2 {
                run.queries.snapshots.push(Snapshot {
                    prev: cloth.prev.clone(),
                    pos: cloth.pos.clone(),
                    vel: cloth.vel.clone(),
                    pinned: cloth.pinned.clone(),
                });
            }
            let t1b = Instant::now();
            let c = &mut cloth;
            let stats: CollisionStats = match collider {
                DrapeCollider::Plain(col) => col.collide(
                    &p,
                    &c.prev,
                    &mut c.pos,
                    &mut c.vel,
                    &c.pinned,
                    &mut c.in_contact,
                ),
                DrapeCollider::ExactSwept(e) => super::collide_exact(
                    e,
                    true,
                    &ContactParams::from(&p),
                    ParticleView {
                        prev: &c.prev,
                        pos: &mut c.pos,
                        vel: &mut c.vel,
                        pinned: &c.pinned,
                        in_contact: &mut c.in_contact,
                    },
                ),
            };
            let t2 = Instant::now();
            run.cloth_ms += (t1 - t0).as_secs_f64() * 1e3;
            run.collision_ms += (t2 - t1b).as_secs_f64() * 1e3;
            run.contacts += stats.contacts as u64;
            run.degenerate += stats.degenerate as u64;
            t += plan.dt_s as f64;
            step_no += 1;
        }
        if let DrapeCollider::ExactSwept(e) = collider {
            let t0 = Instant::now();
            let c = &mut cloth;
            for i in 0..c.pos.len() {
                if !c.pinned[i] && e.is_inside(c.pos[i]) {
                    let k = e.nearest_contact(c.prev[i], c.pos[i]);
                    c.pos[i] = k.point;
                    c.vel[i] = response::respond(c.vel[i], k.normal, p.friction, p.restitution);
                    c.in_contact[i] = true;
                    run.degenerate += 1;
                    run.contacts += 1;
                }
            }
            run.collision_ms += t0.elapsed().as_secs_f64() * 1e3;
        }
        if let Some(weld) = scene.weld {
            if weld(&mut cloth, &p) > 0 {
                dirty = true;
            }
        }
        run.steps += plan.substeps as u64;
        tick();
        if cloth.has_nan() {
            run.nan = true;
            break;
        }
    }
    run.cloth = cloth;
    run
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::bake_cpu;
    use crate::body::shapes::uv_sphere;
    use crate::params::CollisionMode;
    use crate::sim::Simulation;

    #[test]
    fn driver_reproduces_simulation_step_frame_bit_for_bit() {
        let body = uv_sphere(Vec3::new(0.0, 0.5, 0.0), 0.2, 24, 48);
        let params = SimParams::default();
        let cloth = crate::cloth::sheet::sheet_cloth(&body.aabb(), 100, &params);
        let maps = bake_cpu(&body, params.epsilon_m, 128).expect("bake");
        let scene = BenchScene {
            name: "sphere".into(),
            label: "sphere".into(),
            body,
            cloth: cloth.clone(),
            weld: None,
            params: params.clone(),
            paper: None,
        };
        let mut sim = Simulation::new(cloth, maps.clone(), params);
        for _ in 0..20 {
            sim.step_frame();
        }
        let run = drape(
            &scene,
            &DrapeCollider::Plain(Collider::Image(&maps, CollisionMode::Continuous)),
            20,
            5,
            &mut || {},
        );
        assert_eq!(run.cloth.pos, sim.cloth.pos);
        assert_eq!(run.cloth.vel, sim.cloth.vel);
        assert!((4..=6).contains(&run.queries.snapshots.len()));
    }
}
