//! The simulation thread: owns one [`Simulation`] (or two in comparison mode, stepped in
//! lockstep), takes [`WorkerCmd`]s from the UI over a channel and publishes the latest
//! [`Snapshot`] (positions, contacts, stats) for the UI to draw. The UI never waits for a frame.
//!
//! When paused, with nothing to simulate, or at rest (the fastest particle below
//! [`REST_SPEED_M_PER_S`] for [`REST_SECONDS`] of simulated time) the thread blocks on the
//! channel, so an idle viewer uses no CPU. Exact accuracy figures ([`report::measure`]) are
//! refreshed about once a second of wall time, and once more when the cloth comes to rest.
//!
//! Pacing: while playing, a frame of `frame_dt_s` simulated seconds is started every
//! `frame_dt_s` of wall time, so a garment falls at the speed it would (both lanes of
//! comparison mode step in lockstep, so both are paced). A machine that cannot keep up runs
//! frames back to back and drops the lag rather than racing to catch up. *Settle now*
//! ([`WorkerCmd::Settle`]) lifts the pacing until the cloth is at rest (or
//! [`SETTLE_MAX_SIMULATED_S`] have been simulated), publishing progress every
//! [`SETTLE_PUBLISH_EVERY`]. The published real-time factor is simulated seconds per wall
//! second over the last [`RATE_WINDOW`].

use super::model::Grab;
use crate::cloth::Cloth;
use crate::collide::maps::BodyMaps;
use crate::mesh::exact::ExactBody;
use crate::mesh::TriMesh;
use crate::params::{CollisionMode, Integrator, SimParams};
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
/// A paced simulation that falls further behind the wall clock than this drops the lag (it
/// runs as fast as it can, and never races to catch up).
pub const MAX_LAG: Duration = Duration::from_millis(250);
/// *Settle now* stops after this much simulated time if the cloth has not come to rest.
pub const SETTLE_MAX_SIMULATED_S: f64 = 60.0;
/// While settling, a snapshot is published at most this often (copying the cloth for the UI
/// every frame would slow the settling down).
pub const SETTLE_PUBLISH_EVERY: Duration = Duration::from_millis(100);
/// The real-time factor is measured over this much wall time.
pub const RATE_WINDOW: Duration = Duration::from_secs(2);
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
    /// Layered maps of the same bake, which the collision reads where present.
    pub layers: Option<Arc<crate::bake::LayeredMaps>>,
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
    /// Freshly baked maps (and their layered maps) for every lane.
    Maps(Arc<BodyMaps>, Option<Arc<crate::bake::LayeredMaps>>),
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
    /// Simulate as fast as the machine allows until the cloth is at rest (then paced again).
    Settle,
    /// Stop a running *Settle now* (pacing resumes).
    StopSettle,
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
    /// The integrator stepping this lane.
    pub integrator: Integrator,
    /// Per particle: the largest positive edge strain (length / rest − 1, as in
    /// [`report::strain`]) of the stretch springs it belongs to, in the last frame.
    pub strain: Vec<f32>,
    /// Mean and largest positive edge strain over the stretch springs in the last frame.
    pub strain_mean: f32,
    /// Largest positive edge strain.
    pub strain_max: f32,
}

/// A running *Settle now*.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettleProgress {
    /// Simulated seconds since it started.
    pub simulated_s: f64,
    /// Wall seconds since it started.
    pub wall_s: f64,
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
    /// Simulated seconds per wall second over the last [`RATE_WINDOW`] (None when not
    /// simulating).
    pub realtime_factor: Option<f64>,
    /// *Settle now* is running.
    pub settle: Option<SettleProgress>,
    /// The last *Settle now* that ended, with a counter so the UI tells each once: (counter,
    /// came to rest, progress at the end).
    pub settled: Option<(u64, bool, SettleProgress)>,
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
    /// *Settle now*: when it started (wall) and the first lane's simulated time then.
    settle: Option<(Instant, f64)>,
    settled: Option<(u64, bool, SettleProgress)>,
    last_publish: Instant,
    /// (wall time, simulated seconds) after recent frames, oldest first.
    rate: std::collections::VecDeque<(Instant, f64)>,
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
            settle: None,
            settled: None,
            last_publish: Instant::now(),
            rate: std::collections::VecDeque::new(),
        }
    }

    /// Simulated seconds per frame (the first lane's).
    fn frame_dt(&self) -> Duration {
        let dt = self
            .lanes
            .first()
            .map(|l| l.sim.params().frame_dt_s as f64)
            .unwrap_or(1.0 / 60.0);
        Duration::from_secs_f64(dt.max(1e-4))
    }

    /// The wall time the next paced frame starts: one frame time after the one that started
    /// at `started` was due, never counting more than [`MAX_LAG`] of lag (a machine that
    /// cannot keep up runs back to back without racing to catch up).
    fn schedule_next(&mut self, started: Instant) {
        let floor = started.checked_sub(MAX_LAG).unwrap_or(started);
        self.next_frame = self.next_frame.max(floor) + self.frame_dt();
    }

    fn settle_progress(&self) -> Option<SettleProgress> {
        let (t0, sim0) = self.settle?;
        let sim = self.lanes.first().map(|l| l.sim.time_s).unwrap_or(sim0);
        Some(SettleProgress {
            simulated_s: sim - sim0,
            wall_s: t0.elapsed().as_secs_f64(),
        })
    }

    /// Ends a running *Settle now*, recording how it ended for the UI.
    fn end_settle(&mut self, rested: bool) {
        if let Some(p) = self.settle_progress() {
            let n = self.settled.map(|s| s.0 + 1).unwrap_or(0);
            self.settled = Some((n, rested, p));
        }
        self.settle = None;
        self.next_frame = Instant::now();
    }

    /// Simulated seconds per wall second over the recent frames.
    fn realtime_factor(&self) -> Option<f64> {
        if !self.running() {
            return None;
        }
        let (a, b) = (self.rate.front()?, self.rate.back()?);
        let wall = (b.0 - a.0).as_secs_f64();
        (self.rate.len() >= 3 && wall > 0.0).then(|| (b.1 - a.1) / wall)
    }

    fn running(&self) -> bool {
        self.playing && !self.at_rest && !self.lanes.is_empty()
    }

    fn run(mut self) {
        loop {
            // idle: sleep on the channel; running: take what is there, pace to the wall clock
            // (not while settling)
            let cmd = if self.running() {
                let wait = if self.settle.is_some() {
                    Duration::ZERO
                } else {
                    self.next_frame.saturating_duration_since(Instant::now())
                };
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
                    let was_running = self.running();
                    self.apply(c);
                    if !was_running {
                        // waking up: the wall clock starts now (no catching up on the idle time)
                        self.next_frame = Instant::now();
                    }
                    if step_once || std::mem::take(&mut self.step_pending) {
                        self.frame();
                    }
                    self.publish();
                }
                None => {
                    let now = Instant::now();
                    if self.running() && (self.settle.is_some() || now >= self.next_frame) {
                        self.schedule_next(now);
                        self.frame();
                        if let Some(p) = self.settle_progress() {
                            if self.at_rest || p.simulated_s >= SETTLE_MAX_SIMULATED_S {
                                self.end_settle(self.at_rest);
                            }
                        }
                        // settling publishes progress now and then; paced frames every frame
                        if self.settle.is_none()
                            || self.last_publish.elapsed() >= SETTLE_PUBLISH_EVERY
                        {
                            self.publish();
                        }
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

    /// Rebuilds the lanes from the scene's starting cloth (a running *Settle now* ends).
    fn rebuild(&mut self) {
        if self.settle.is_some() {
            self.end_settle(false);
        }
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
            let mut sim = Simulation::new(s.cloth.clone(), s.maps.clone(), params);
            sim.set_layers(s.layers.clone());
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
            WorkerCmd::Maps(m, layers) => {
                for l in &mut self.lanes {
                    l.sim.set_maps(m.clone());
                    l.sim.set_layers(layers.clone());
                }
                if let Some(s) = &mut self.scene {
                    s.maps = m;
                    s.layers = layers;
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
            WorkerCmd::Pause => {
                self.playing = false;
                if self.settle.is_some() {
                    self.end_settle(false);
                }
            }
            WorkerCmd::Step => {
                self.playing = false;
                if self.settle.is_some() {
                    self.end_settle(false);
                }
                self.restart_rest();
            }
            WorkerCmd::Settle => {
                self.playing = true;
                let sim0 = self.lanes.first().map(|l| l.sim.time_s).unwrap_or(0.0);
                self.settle = Some((Instant::now(), sim0));
                if self.at_rest {
                    // already at rest: nothing to do, say so
                    self.end_settle(true);
                }
            }
            WorkerCmd::StopSettle => {
                if self.settle.is_some() {
                    self.end_settle(false);
                }
            }
            WorkerCmd::Reset => {
                if self.settle.is_some() {
                    self.end_settle(false);
                }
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
            l.penetrations =
                crate::app::model::count_inside(l.sim.maps(), l.sim.layers(), &l.sim.cloth.pos);
        }
        match self.lanes.as_mut_slice() {
            [a, b] => {
                rayon::join(|| one(a), || one(b));
            }
            lanes => lanes.iter_mut().for_each(one),
        }
        let now = Instant::now();
        if let Some(l) = self.lanes.first() {
            if self.rate.back().is_some_and(|&(_, t)| l.sim.time_s < t) {
                self.rate.clear(); // a reset
            }
            self.rate.push_back((now, l.sim.time_s));
        }
        while self
            .rate
            .front()
            .is_some_and(|&(t, _)| now - t > RATE_WINDOW)
        {
            self.rate.pop_front();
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
        self.last_publish = Instant::now();
        if !self.running() {
            self.rate.clear();
        }
        let lanes = self
            .lanes
            .iter()
            .map(|l| {
                let c = &l.sim.cloth;
                let steps = l.last.substeps.max(1) as f64;
                let strain = vertex_strain(c);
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
                    integrator: l.sim.params().integrator,
                    strain: strain.0,
                    strain_mean: strain.1,
                    strain_max: strain.2,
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
            realtime_factor: self.realtime_factor(),
            settle: self.settle_progress(),
            settled: self.settled,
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

/// Per particle, the largest positive edge strain `max(len / rest − 1, 0)` of its stretch
/// springs (the definition of [`report::strain`], springs of zero rest length skipped), with
/// the mean and the largest over the springs: (per particle, mean, max).
pub fn vertex_strain(c: &Cloth) -> (Vec<f32>, f32, f32) {
    let mut per = vec![0.0f32; c.pos.len()];
    let (mut sum, mut max, mut n) = (0.0f64, 0.0f32, 0usize);
    for sp in c.stretch.iter().filter(|sp| sp.rest_m > 0.0) {
        let (i, j) = (sp.i as usize, sp.j as usize);
        let (Some(&a), Some(&b)) = (c.pos.get(i), c.pos.get(j)) else {
            continue;
        };
        let e = ((a.distance(b) - sp.rest_m) / sp.rest_m).max(0.0);
        per[i] = per[i].max(e);
        per[j] = per[j].max(e);
        sum += e as f64;
        max = max.max(e);
        n += 1;
    }
    let mean = if n > 0 { (sum / n as f64) as f32 } else { 0.0 };
    (per, mean, max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertex_strain_matches_the_report_and_marks_the_stretched_edge() {
        let body = crate::mesh::Aabb::from_points(&[Vec3::ZERO, Vec3::splat(0.3)]);
        let mut c = crate::cloth::sheet::sheet_cloth(&body, 16, &SimParams::default());
        let (per, mean, max) = vertex_strain(&c);
        assert!(per.iter().all(|&s| s == 0.0) && mean == 0.0 && max == 0.0);
        // pull one corner out: its springs stretch, the far corner's do not
        c.pos[0] += Vec3::new(-0.1, 0.0, 0.0);
        let (per, mean, max) = vertex_strain(&c);
        let r = report::strain(&c);
        assert!((mean as f64 - r.mean).abs() < 1e-6, "{mean} vs {}", r.mean);
        assert!((max as f64 - r.max).abs() < 1e-6, "{max} vs {}", r.max);
        assert!(per[0] > 0.3, "{}", per[0]);
        assert_eq!(per[per.len() - 1], 0.0);
    }
}
