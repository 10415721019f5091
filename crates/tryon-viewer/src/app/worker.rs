//! The simulation thread: owns one [`Simulation`] (or two in comparison mode, stepped in
//! lockstep), takes [`WorkerCmd`]s from the UI over a channel and publishes the latest
//! [`Snapshot`] (positions, contacts, stats) for the UI to draw. The UI never waits for a frame.
//!
//! When paused, with nothing to simulate, or at rest (the fastest particle below
//! [`REST_SPEED_M_PER_S`] for [`REST_SECONDS`] of simulated time) the thread blocks on the
//! channel, so an idle viewer uses no CPU. Exact accuracy figures ([`report::measure`]) are
//! refreshed about once a second of wall time, and once more when the cloth comes to rest.

use super::model::Grab;
use crate::cloth::Cloth;
use crate::collide::maps::BodyMaps;
use crate::mesh::exact::ExactBody;
use crate::mesh::TriMesh;
use crate::params::{CollisionMode, SimParams};
use crate::report::{self, Accuracy};
use crate::sim::{FrameStats, RestTracker, Simulation, WeldFn};
#[cfg(doc)]
use crate::sim::{REST_SECONDS, REST_SPEED_M_PER_S};
use glam::Vec3;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Wall time between exact accuracy measurements while simulating.
pub const MEASURE_EVERY: Duration = Duration::from_secs(1);
/// The worker never simulates faster than this many frames per wall-clock second.
pub const MAX_FRAMES_PER_S: f64 = 60.0;
/// The grab's spring: the held particle closes this fraction of its distance to the cursor
/// per second (`1 - exp(-rate t)`), about 95 % in a tenth of a second.
pub const GRAB_RATE_PER_S: f32 = 30.0;

/// Everything a new scene needs; the worker clones the cloth once per lane.
pub struct SceneInput {
    /// The cloth at its starting pose.
    pub cloth: Cloth,
    /// Seam welding hook (patterns only).
    pub weld: Option<WeldFn>,
    /// Baked maps for the body (shared with the UI).
    pub maps: Arc<BodyMaps>,
    /// Parameters (the lanes override the collision mode in comparison mode).
    pub params: SimParams,
    /// The body, for the exact accuracy measurements.
    pub body: Arc<TriMesh>,
}

/// What the UI asks the worker to do.
pub enum WorkerCmd {
    /// Replace the scene (both lanes restart from the new cloth).
    Scene(Box<SceneInput>),
    /// New parameters for every lane (the lanes keep their collision mode in comparison mode).
    Params(SimParams),
    /// Freshly baked maps for every lane.
    Maps(Arc<BodyMaps>),
    /// Drag a particle towards a point with a spring (the same particle in every lane), or
    /// let go.
    Grab(Option<Grab>),
    /// The particles pinned by hand (they stay pinned through parameter changes and resets).
    Pins(Vec<usize>),
    /// Comparison mode on (Discrete left, Continuous right) or off; the lanes restart.
    Compare(bool),
    /// Simulate continuously.
    Play,
    /// Stop simulating.
    Pause,
    /// Simulate exactly one frame, then pause.
    Step,
    /// Back to the starting cloth.
    Reset,
    /// End the thread.
    Quit,
}

/// One simulation's published state.
#[derive(Debug, Clone)]
pub struct LaneSnapshot {
    /// Collision method of this lane.
    pub mode: CollisionMode,
    /// Particle positions, metres.
    pub positions: Vec<Vec3>,
    /// Particles that collided in the last frame.
    pub in_contact: Vec<bool>,
    /// Cloth triangles.
    pub triangles: Arc<Vec<[u32; 3]>>,
    /// Per-vertex pattern coordinates (metres), may be empty.
    pub uvs: Arc<Vec<[f32; 2]>>,
    /// Stats of the last frame.
    pub last_frame: FrameStats,
    /// Particles inside the body by the maps' test.
    pub penetrations: usize,
    /// Latest exact measurement (None until the first one).
    pub accuracy: Option<Accuracy>,
    /// Simulated time, seconds.
    pub time_s: f64,
    /// Frames simulated since the (re)start.
    pub frames: u64,
    /// Wall milliseconds per integration step (collision + cloth) in the last frame.
    pub ms_per_step: f64,
    /// Fastest particle, metres per second.
    pub max_speed: f32,
    /// Kinetic energy, joules.
    pub kinetic_j: f64,
    /// Pinned particles (the garment's and the hand-made ones).
    pub pinned: Vec<bool>,
    /// Particles asleep at the end of the last frame.
    pub asleep: usize,
}

/// The latest state of every lane.
#[derive(Debug, Clone, Default)]
pub struct Snapshot {
    /// Bumped on every publication.
    pub revision: u64,
    /// Bumped when the scene or comparison mode changes (the camera may re-frame).
    pub scene_revision: u64,
    /// One lane, or two in comparison mode (Discrete first).
    pub lanes: Vec<LaneSnapshot>,
    /// The worker is simulating.
    pub playing: bool,
    /// The cloth is at rest and the worker sleeps until a command arrives.
    pub at_rest: bool,
    /// A problem to show (divergence), with a counter so the UI shows each once.
    pub message: Option<(u64, String)>,
    /// Commands the worker had applied when it published this (see [`SimWorker::sent`]).
    pub commands: u64,
}

/// The UI's handle on the simulation thread.
pub struct SimWorker {
    tx: Sender<WorkerCmd>,
    sent: std::cell::Cell<u64>,
    latest: Arc<Mutex<Option<Arc<Snapshot>>>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl SimWorker {
    /// Starts the thread; `wake` is called (from the worker) after every publication so the UI
    /// can redraw without polling.
    pub fn spawn(wake: Box<dyn Fn() + Send>) -> anyhow::Result<SimWorker> {
        let (tx, rx) = mpsc::channel();
        let latest = Arc::new(Mutex::new(None));
        let shared = latest.clone();
        let thread = std::thread::Builder::new()
            .name("tryon-sim".into())
            .spawn(move || Worker::new(rx, shared, wake).run())?;
        Ok(SimWorker {
            tx,
            sent: std::cell::Cell::new(0),
            latest,
            thread: Some(thread),
        })
    }

    /// Sends a command; a worker that has stopped is ignored (the UI keeps working).
    pub fn send(&self, cmd: WorkerCmd) {
        if self.tx.send(cmd).is_ok() {
            self.sent.set(self.sent.get() + 1);
        }
    }

    /// Commands sent so far: a snapshot with [`Snapshot::commands`] at least this reflects them
    /// all (older ones may still say "playing" after a pause, or the reverse).
    pub fn sent(&self) -> u64 {
        self.sent.get()
    }

    /// The newest snapshot, if one was published since the last call.
    pub fn take(&self) -> Option<Arc<Snapshot>> {
        match self.latest.lock() {
            Ok(mut g) => g.take(),
            Err(p) => p.into_inner().take(),
        }
    }

    /// The thread is still running.
    pub fn is_alive(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }
}

impl Drop for SimWorker {
    fn drop(&mut self) {
        let _ = self.tx.send(WorkerCmd::Quit);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

struct Lane {
    sim: Simulation,
    /// The garment's own pins (hand-made pins are added to these).
    base_pinned: Vec<bool>,
    mode: CollisionMode,
    last: FrameStats,
    penetrations: usize,
    accuracy: Option<Accuracy>,
    rest: RestTracker,
}

struct Worker {
    rx: Receiver<WorkerCmd>,
    latest: Arc<Mutex<Option<Arc<Snapshot>>>>,
    wake: Box<dyn Fn() + Send>,
    scene: Option<SceneInput>,
    exact: Option<(Arc<TriMesh>, ExactBody)>,
    lanes: Vec<Lane>,
    compare: bool,
    playing: bool,
    at_rest: bool,
    revision: u64,
    scene_revision: u64,
    message: Option<(u64, String)>,
    /// The last divergence-guard message published (so each is shown once).
    stability_news: Option<String>,
    commands: u64,
    last_measure: Instant,
    next_frame: Instant,
    grab: Option<Grab>,
    pins: Vec<usize>,
    /// A grab moved while paused: simulate one frame.
    step_pending: bool,
}

impl Worker {
    fn new(
        rx: Receiver<WorkerCmd>,
        latest: Arc<Mutex<Option<Arc<Snapshot>>>>,
        wake: Box<dyn Fn() + Send>,
    ) -> Worker {
        Worker {
            rx,
            latest,
            wake,
            scene: None,
            exact: None,
            lanes: Vec::new(),
            compare: false,
            playing: true,
            at_rest: false,
            revision: 0,
            scene_revision: 0,
            message: None,
            stability_news: None,
            commands: 0,
            last_measure: Instant::now(),
            next_frame: Instant::now(),
            grab: None,
            pins: Vec::new(),
            step_pending: false,
        }
    }

    fn running(&self) -> bool {
        self.playing && !self.at_rest && !self.lanes.is_empty()
    }

    fn run(mut self) {
        loop {
            // idle: sleep on the channel; running: take what is there, pace to MAX_FRAMES_PER_S
            let cmd = if self.running() {
                let wait = self.next_frame.saturating_duration_since(Instant::now());
                if wait.is_zero() {
                    match self.rx.try_recv() {
                        Ok(c) => Some(c),
                        Err(TryRecvError::Empty) => None,
                        Err(TryRecvError::Disconnected) => return,
                    }
                } else {
                    match self.rx.recv_timeout(wait) {
                        Ok(c) => Some(c),
                        Err(RecvTimeoutError::Timeout) => None,
                        Err(RecvTimeoutError::Disconnected) => return,
                    }
                }
            } else {
                match self.rx.recv() {
                    Ok(c) => Some(c),
                    Err(_) => return,
                }
            };
            match cmd {
                Some(WorkerCmd::Quit) => return,
                Some(c) => {
                    self.commands += 1;
                    let step_once = matches!(c, WorkerCmd::Step);
                    self.apply(c);
                    if step_once || std::mem::take(&mut self.step_pending) {
                        self.frame();
                    }
                    self.publish();
                }
                None => {
                    if self.running() && Instant::now() >= self.next_frame {
                        self.next_frame =
                            Instant::now() + Duration::from_secs_f64(1.0 / MAX_FRAMES_PER_S);
                        self.frame();
                        self.publish();
                    }
                }
            }
        }
    }

    fn lane_params(&self, mode: CollisionMode) -> Option<SimParams> {
        self.scene.as_ref().map(|s| SimParams {
            collision: mode,
            ..s.params.clone()
        })
    }

    /// Rebuilds the lanes from the scene's starting cloth.
    fn rebuild(&mut self) {
        self.lanes.clear();
        let Some(s) = &self.scene else { return };
        let modes = if self.compare {
            vec![CollisionMode::Discrete, CollisionMode::Continuous]
        } else {
            vec![s.params.collision]
        };
        for mode in modes {
            let params = SimParams {
                collision: mode,
                ..s.params.clone()
            };
            let mut sim = Simulation::new(s.cloth.clone(), (*s.maps).clone(), params);
            sim.weld = s.weld;
            self.lanes.push(Lane {
                base_pinned: s.cloth.pinned.clone(),
                sim,
                mode,
                last: FrameStats::default(),
                penetrations: 0,
                accuracy: None,
                rest: RestTracker::default(),
            });
        }
        self.apply_pins();
        self.restart_rest();
        self.scene_revision += 1;
    }

    /// Pins every lane's particles: the garment's own pins and the hand-made ones (and the
    /// grabbed particle, which the grab moves).
    fn apply_pins(&mut self) {
        let grabbed = self.grab.map(|g| g.particle);
        for l in &mut self.lanes {
            let c = &mut l.sim.cloth;
            if l.base_pinned.len() != c.len() {
                continue;
            }
            c.pinned.copy_from_slice(&l.base_pinned);
            for &i in self.pins.iter().chain(grabbed.as_ref()) {
                if let Some(p) = c.pinned.get_mut(i) {
                    *p = true;
                    c.vel[i] = Vec3::ZERO;
                }
            }
            l.sim.wake();
        }
    }

    /// Moves the grabbed particle of every lane towards the target by a critically damped
    /// spring of rate [`GRAB_RATE_PER_S`] over one frame; the cloth follows through its springs.
    fn pull_grab(&mut self) {
        let Some(g) = self.grab else { return };
        for l in &mut self.lanes {
            let dt = l.sim.params().frame_dt_s;
            let c = &mut l.sim.cloth;
            let Some(&p) = c.pos.get(g.particle) else {
                continue;
            };
            let next = p + (g.target - p) * (1.0 - (-GRAB_RATE_PER_S * dt).exp());
            c.prev[g.particle] = p;
            c.pos[g.particle] = next;
            // the particle is pinned while held: no velocity of its own, its neighbours move
            c.vel[g.particle] = Vec3::ZERO;
            l.sim.wake();
        }
        self.restart_rest();
    }

    fn restart_rest(&mut self) {
        self.at_rest = false;
        self.lanes.iter_mut().for_each(|l| l.rest.restart());
    }

    fn apply(&mut self, cmd: WorkerCmd) {
        match cmd {
            WorkerCmd::Scene(s) => {
                let same_body = self
                    .exact
                    .as_ref()
                    .is_some_and(|(b, _)| Arc::ptr_eq(b, &s.body));
                if !same_body {
                    self.exact = None; // built lazily at the first measurement
                }
                self.scene = Some(*s);
                self.rebuild();
            }
            WorkerCmd::Params(p) => {
                let single = !self.compare;
                let mode_changed = single
                    && self
                        .scene
                        .as_ref()
                        .is_some_and(|s| s.params.collision != p.collision);
                if let Some(s) = &mut self.scene {
                    s.params = p;
                }
                if mode_changed {
                    // a single lane switches method in place (no restart), as before
                    if let Some(l) = self.lanes.first_mut() {
                        l.mode = p_mode(&self.scene);
                    }
                }
                for i in 0..self.lanes.len() {
                    let mode = self.lanes[i].mode;
                    if let Some(lp) = self.lane_params(mode) {
                        self.lanes[i].sim.set_params(lp);
                    }
                }
                self.restart_rest();
            }
            WorkerCmd::Maps(m) => {
                for l in &mut self.lanes {
                    l.sim.set_maps((*m).clone());
                }
                if let Some(s) = &mut self.scene {
                    s.maps = m;
                }
                self.restart_rest();
            }
            WorkerCmd::Grab(g) => {
                let released = self.grab.map(|old| old.particle);
                self.grab = g;
                if g.map(|g| g.particle) != released {
                    self.apply_pins();
                }
                self.restart_rest();
                if !self.playing {
                    // dragging a paused cloth moves it: one frame per move
                    self.step_pending = g.is_some();
                }
            }
            WorkerCmd::Pins(p) => {
                self.pins = p;
                self.apply_pins();
                self.restart_rest();
            }
            WorkerCmd::Compare(on) => {
                if on != self.compare {
                    self.compare = on;
                    self.rebuild();
                }
            }
            WorkerCmd::Play => {
                self.playing = true;
                self.restart_rest();
                self.next_frame = Instant::now();
            }
            WorkerCmd::Pause => self.playing = false,
            WorkerCmd::Step => {
                self.playing = false;
                self.restart_rest();
            }
            WorkerCmd::Reset => {
                for l in &mut self.lanes {
                    l.sim.reset();
                    l.last = FrameStats::default();
                    l.accuracy = None;
                }
                self.apply_pins();
                self.restart_rest();
                self.scene_revision += 1;
            }
            WorkerCmd::Quit => {}
        }
    }

    /// One frame of every lane, in parallel when there are two.
    fn frame(&mut self) {
        if self.lanes.is_empty() {
            return;
        }
        self.pull_grab();
        fn one(l: &mut Lane) {
            l.last = l.sim.step_frame();
            l.penetrations = crate::app::model::count_inside(l.sim.maps(), &l.sim.cloth.pos);
        }
        match self.lanes.as_mut_slice() {
            [a, b] => {
                rayon::join(|| one(a), || one(b));
            }
            lanes => lanes.iter_mut().for_each(one),
        }
        // the divergence guard's news (a rolled-back step, or stepping stopped), once each
        let news = self
            .lanes
            .iter()
            .filter_map(|l| {
                l.sim
                    .stability_message()
                    .map(|m| format!("{}: {m}", l.mode.name()))
            })
            .next();
        if news.is_some() && news != self.stability_news {
            let n = self.message.as_ref().map(|m| m.0 + 1).unwrap_or(0);
            self.message = news.clone().map(|m| (n, m));
            self.stability_news = news;
        }
        if self.lanes.iter().any(|l| l.sim.cloth.has_nan()) {
            self.playing = false;
            let n = self.message.as_ref().map(|m| m.0 + 1).unwrap_or(0);
            self.message = Some((
                n,
                "the cloth diverged (NaN): reset, or lower the time step / stiffness".into(),
            ));
            return;
        }
        let mut rest = true;
        for l in &mut self.lanes {
            let dt = l.sim.params().frame_dt_s;
            rest &= l.rest.update(&l.sim.cloth.pos, dt);
        }
        if rest || self.last_measure.elapsed() >= MEASURE_EVERY {
            self.measure();
        }
        self.at_rest = rest;
    }

    fn measure(&mut self) {
        let Some(scene) = &self.scene else { return };
        if self.exact.is_none() {
            let body = scene.body.clone();
            let exact = ExactBody::new(&body);
            self.exact = Some((body, exact));
        }
        let Some((body, exact)) = &self.exact else {
            return;
        };
        let bbox = body.aabb();
        for l in &mut self.lanes {
            let eps = l.sim.params().epsilon_m;
            l.accuracy = Some(report::measure(exact, &bbox, &l.sim.cloth, eps));
        }
        self.last_measure = Instant::now();
    }

    fn publish(&mut self) {
        self.revision += 1;
        let lanes = self
            .lanes
            .iter()
            .map(|l| {
                let c = &l.sim.cloth;
                let steps = l.last.substeps.max(1) as f64;
                LaneSnapshot {
                    mode: l.mode,
                    positions: c.pos.clone(),
                    in_contact: c.in_contact.clone(),
                    triangles: Arc::new(c.triangles.clone()),
                    uvs: Arc::new(c.uvs.clone()),
                    last_frame: l.last,
                    penetrations: l.penetrations,
                    accuracy: l.accuracy.clone(),
                    time_s: l.sim.time_s,
                    frames: l.sim.totals.frames,
                    ms_per_step: (l.last.collision_ms + l.last.cloth_ms) / steps,
                    max_speed: c.max_speed(),
                    kinetic_j: c.kinetic_energy(),
                    pinned: c.pinned.clone(),
                    asleep: l.sim.sleeping_particles(),
                }
            })
            .collect();
        let snap = Snapshot {
            revision: self.revision,
            scene_revision: self.scene_revision,
            lanes,
            playing: self.playing,
            at_rest: self.at_rest,
            message: self.message.clone(),
            commands: self.commands,
        };
        match self.latest.lock() {
            Ok(mut g) => *g = Some(Arc::new(snap)),
            Err(p) => *p.into_inner() = Some(Arc::new(snap)),
        }
        (self.wake)();
    }
}

fn p_mode(scene: &Option<SceneInput>) -> CollisionMode {
    scene
        .as_ref()
        .map(|s| s.params.collision)
        .unwrap_or_default()
}
