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
use crate::cloth::step;
use crate::cloth::Cloth;
use crate::collide::{response, CollisionStats, ContactParams, ParticleView};
use crate::mesh::import::{load_mesh, Units};
use crate::mesh::{Aabb, TriMesh};
use crate::params::{Integrator, SimParams};
use crate::scene::{build_cloth, GarmentSpec};
use crate::sim::{BodyCollider, Pipeline, WeldFn};
use glam::Vec3;
use std::path::{Path, PathBuf};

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
                "{name}: garment {garment} failed ({e:#}); fell back to {sheet}"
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

/// The benchmark scenes' names, as `--scenes` takes them.
pub const SCENE_NAMES: [&str; 3] = ["bunny", "human", "ours"];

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
            SCENE_NAMES[0],
            objects.join("stanford-bunny.obj"),
            Units::M,
            GarmentSpec::Sheet { particles: 2400 },
            Some(PAPER_BUNNY),
        ),
        (
            SCENE_NAMES[1],
            avatars.join("makehuman-male.glb"),
            Units::M,
            GarmentSpec::Pattern(patterns.join("tshirt.json")),
            Some(PAPER_HUMAN),
        ),
        (
            SCENE_NAMES[2],
            root.join("assets").join("mannequin.glb"),
            Units::M,
            GarmentSpec::Pattern(root.join("garments").join("tshirt.json")),
            None,
        ),
    ];
    for (name, avatar, units, garment, paper) in specs {
        if !avatar.is_file() {
            notes.push(format!("{name}: skipped, {} not found", avatar.display()));
            continue;
        }
        if let GarmentSpec::Pattern(p) = &garment {
            if !p.is_file() {
                notes.push(format!(
                    "{name}: {} not found; using sheet:2400 instead",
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

impl BodyCollider for DrapeCollider<'_> {
    fn collide(&self, p: &SimParams, c: &mut Cloth, skip: &[bool]) -> CollisionStats {
        match self {
            DrapeCollider::Plain(col) => {
                col.collide(p, &c.prev, &mut c.pos, &mut c.vel, skip, &mut c.in_contact)
            }
            DrapeCollider::ExactSwept(e) => super::collide_exact(
                e,
                true,
                &ContactParams::from(p),
                ParticleView {
                    prev: &c.prev,
                    pos: &mut c.pos,
                    vel: &mut c.vel,
                    pinned: skip,
                    in_contact: &mut c.in_contact,
                },
            ),
        }
    }

    /// The exact drape's once-a-frame winding-number sweep: any particle found inside goes to
    /// the closest surface point.
    fn end_frame(&self, p: &SimParams, c: &mut Cloth) -> CollisionStats {
        let mut stats = CollisionStats::default();
        if let DrapeCollider::ExactSwept(e) = self {
            for i in 0..c.pos.len() {
                if !c.pinned[i] && e.is_inside(c.pos[i]) {
                    let k = e.nearest_contact(c.prev[i], c.pos[i]);
                    c.pos[i] = k.point;
                    c.vel[i] = response::respond(c.vel[i], k.normal, p.friction, p.restitution);
                    c.in_contact[i] = true;
                    stats.degenerate += 1;
                    stats.contacts += 1;
                }
            }
        }
        stats
    }

    fn floor_y_m(&self) -> Option<f32> {
        None
    }
}

/// Drapes `scene` for `frames` frames with `collider` through the frame pipeline
/// ([`Pipeline::step_frame`]: the same stages and guard as the viewer and `tryon drape`), with
/// sleeping off so that every particle is queried every step, and without the ground plane
/// (it measures collision with the body alone). With `record_snapshots > 0`
/// about that many snapshots are recorded, evenly spaced over the steps, after the integrate
/// stage. `tick` is called once a frame.
pub fn drape(
    scene: &BenchScene,
    collider: &DrapeCollider<'_>,
    frames: u32,
    record_snapshots: usize,
    tick: &mut dyn FnMut(),
) -> DrapeRun {
    drape_recording_from(scene, collider, frames, 0, record_snapshots, tick)
}

/// Steps a frame of `p`'s integrator outside its start-up phases, for spacing the recorded
/// snapshots: the explicit bound's substeps, XPBD's or Projective Dynamics' steps per frame.
fn steps_per_frame(cloth: &Cloth, p: &SimParams) -> u64 {
    match p.integrator {
        Integrator::ExplicitEuler => step::stable_step(cloth, p).substeps as u64,
        Integrator::Xpbd => p.xpbd_substeps.max(1) as u64,
        Integrator::Pd => crate::cloth::pd::steps_and_iterations(p, false).0 as u64,
    }
}

/// [`drape`] recording only from frame `record_from_frame` on (the snapshots evenly spaced over
/// the steps of frames `record_from_frame..frames`): a large-step integrator's first frames
/// (Projective Dynamics' placement phase of small steps, gravity easing in) are not its
/// typical step.
pub fn drape_recording_from(
    scene: &BenchScene,
    collider: &DrapeCollider<'_>,
    frames: u32,
    record_from_frame: u32,
    record_snapshots: usize,
    tick: &mut dyn FnMut(),
) -> DrapeRun {
    let p = SimParams {
        sleep_speed_m_per_s: 0.0,
        ..scene.params.clamped()
    };
    let mut pipe = Pipeline::new(scene.cloth.clone(), &p);
    pipe.weld = scene.weld;
    let mut run = DrapeRun {
        frames,
        queries: QuerySet {
            scene: scene.name.clone(),
            snapshots: Vec::new(),
        },
        ..Default::default()
    };
    let total_steps =
        frames.saturating_sub(record_from_frame) as u64 * steps_per_frame(&scene.cloth, &p);
    let every = if record_snapshots > 0 {
        (total_steps / record_snapshots as u64).max(1)
    } else {
        u64::MAX
    };
    let mut step_no = 0u64;
    let snapshots = &mut run.queries.snapshots;
    let recording = std::cell::Cell::new(record_from_frame == 0);
    let mut record = |c: &Cloth| {
        if !recording.get() {
            return;
        }
        if every != u64::MAX && step_no % every == every / 2 {
            snapshots.push(Snapshot {
                prev: c.prev.clone(),
                pos: c.pos.clone(),
                vel: c.vel.clone(),
                pinned: c.pinned.clone(),
            });
        }
        step_no += 1;
    };
    let mut nan = false;
    for frame in 0..frames {
        recording.set(frame >= record_from_frame);
        pipe.step_frame(&p, collider, &mut record);
        tick();
        if pipe.cloth.has_nan() || pipe.totals.stopped {
            nan = true;
            break;
        }
    }
    let t = pipe.state.totals;
    run.steps = t.steps;
    run.cloth_ms = t.cloth_ms;
    run.collision_ms = t.collision_ms;
    run.contacts = t.contacts;
    run.degenerate = t.degenerate;
    run.nan = nan;
    run.cloth = pipe.state.cloth;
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
        // the bench's drapes run without sleeping and the ground plane
        let params = SimParams {
            sleep_speed_m_per_s: 0.0,
            ground: false,
            integrator: Integrator::ExplicitEuler,
            ..SimParams::default()
        };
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
