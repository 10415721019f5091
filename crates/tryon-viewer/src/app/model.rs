//! The viewer's state without any drawing: the loaded avatar and garment, the baked maps, the
//! handle on the simulation thread ([`super::worker`]) with its latest snapshot, the camera,
//! pins and grab, parameter undo/redo, persisted settings, and the [`Command`]s that change
//! them. The panels only read a `&Model` and push commands; [`Model::apply`] is the one place
//! state changes.
//!
//! Loading an avatar (file + GPU bake, then the layered maps by GPU depth peeling with their side
//! view: the maps the collision reads, as in `tryon drape`), re-baking the maps and meshing a garment run as
//! background [`Job`]s, so the UI never stalls; [`Model::progress`] lists what is running.
//! A request made while a job of the same kind runs is remembered and started when that job
//! ends (the newest wins), so dragging a slider bakes at most twice, never once per value.
//! Every fallible command leaves the current scene as it was and records a message in
//! [`Model::error`] for the UI to show.

use super::worker::{LaneSnapshot, SceneInput, SimWorker, Snapshot, WorkerCmd};
use crate::bake::LayeredMaps;
use crate::cloth::Cloth;
use crate::collide::maps::BodyMaps;
use crate::gpu::bake::GpuBaker;
use crate::gpu::render::{OrbitCamera, RenderOptions};
use crate::gpu::Gpu;
use crate::mesh::TriMesh;
use crate::params::SimParams;
use crate::scene::{GarmentSpec, SceneCamera, SceneFile, SCENE_FILE_VERSION};
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeSet, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Called from other threads (the simulation, background jobs) to make the UI redraw.
pub type Wake = Arc<dyn Fn() + Send + Sync>;

/// Settings kept between runs in `settings.json` under the user's config directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    /// Simulation parameters (the sliders).
    pub params: SimParams,
    /// What the 3D view draws.
    pub render: RenderOptions,
    /// Last avatar opened (None: the bundled mannequin).
    pub avatar: Option<PathBuf>,
    /// Last garment (`sheet:N` or a pattern path).
    pub garment: Option<String>,
    /// Show the debug-maps panel (docked right).
    pub show_debug: bool,
    /// Show the stats panel (docked at the bottom).
    pub show_stats: bool,
    /// 4× MSAA in the 3D view (slow on software rasterisers).
    pub msaa: bool,
    /// Comparison mode: Discrete (left) and Continuous (right) side by side.
    pub compare: bool,
    /// Folder screenshots are saved to.
    pub screenshot_dir: PathBuf,
    /// Screenshots show the whole window (panels, debug maps) instead of the 3D view only.
    pub screenshot_panels: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            params: default_params(),
            render: RenderOptions::default(),
            avatar: None,
            garment: None,
            show_debug: true,
            show_stats: true,
            msaa: true,
            compare: false,
            screenshot_dir: PathBuf::from("screenshots"),
            screenshot_panels: false,
        }
    }
}

/// The viewer's default parameters (*Reset parameters*): the library's, with 512² maps.
pub fn default_params() -> SimParams {
    SimParams {
        map_size: 512,
        ..SimParams::default()
    }
}

impl Settings {
    /// `$XDG_CONFIG_HOME/tryon/settings.json`, else `$HOME/.config/tryon/settings.json`.
    pub fn path() -> Option<PathBuf> {
        let base = std::env::var_os("XDG_CONFIG_HOME")
            .map(PathBuf::from)
            .filter(|p| p.is_absolute())
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))?;
        Some(base.join("tryon").join("settings.json"))
    }

    /// Loads the saved settings, with a warning for the status line per value not taken: a
    /// saved value that does not parse or is out of range falls back to its default; a file
    /// that cannot be read as JSON is kept as `settings.json.bad` (and said so) so that saving
    /// does not destroy it.
    pub fn load() -> (Settings, Vec<String>) {
        match Settings::path() {
            Some(path) => Settings::load_from(&path),
            None => (Settings::default(), Vec::new()),
        }
    }

    /// [`Settings::load`] from the file at `path`.
    pub fn load_from(path: &Path) -> (Settings, Vec<String>) {
        let text = match crate::mesh::read::read_input_text(path, crate::mesh::read::SETTINGS) {
            Ok(t) => Ok(t),
            Err(crate::mesh::read::ReadError::NotFound { .. }) => {
                return (Settings::default(), Vec::new())
            }
            Err(e) => Err(e.to_string()),
        };
        match text.and_then(|t| Settings::from_json(&t)) {
            Ok(r) => r,
            Err(why) => {
                let bad = path.with_extension("json.bad");
                let kept = match std::fs::rename(path, &bad) {
                    Ok(()) => format!("kept as {}", bad.display()),
                    Err(e) => format!("could not keep it as {}: {e}", bad.display()),
                };
                (
                    Settings::default(),
                    vec![format!(
                        "settings {} unreadable ({why}); {kept}; starting from defaults",
                        path.display()
                    )],
                )
            }
        }
    }

    /// Settings from saved JSON, key by key: each value that parses (and, for parameters, is
    /// within its range) is taken, every other keeps its default and is named in a warning.
    /// Err when the text is not a JSON object at all.
    pub fn from_json(text: &str) -> Result<(Settings, Vec<String>), String> {
        use serde_json::Value;
        let v: Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let Value::Object(saved) = v else {
            return Err("not a JSON object".into());
        };
        let defaults = Settings::default();
        let Ok(Value::Object(mut out)) = serde_json::to_value(&defaults) else {
            return Err("internal: settings do not serialise".into());
        };
        let Ok(Value::Object(mut params)) = serde_json::to_value(&defaults.params) else {
            return Err("internal: parameters do not serialise".into());
        };
        let mut warnings = Vec::new();
        for (key, value) in saved {
            if key == "params" {
                let Value::Object(saved_params) = value else {
                    warnings.push("saved params is not an object: defaults used".into());
                    continue;
                };
                for (name, value) in saved_params {
                    let mut trial = params.clone();
                    trial.insert(name.clone(), value.clone());
                    let why =
                        match serde_json::from_value::<SimParams>(Value::Object(trial.clone())) {
                            Ok(p) => match p.validate() {
                                Ok(()) => {
                                    params = trial;
                                    continue;
                                }
                                Err(e) => e.reason,
                            },
                            Err(e) => e.to_string(),
                        };
                    let default = params.get(&name).map(|d| d.to_string()).unwrap_or_default();
                    warnings.push(format!(
                        "saved {name} = {value} not used ({why}); default {default}"
                    ));
                }
            } else if out.contains_key(&key) {
                let mut trial = out.clone();
                trial.insert(key.clone(), value.clone());
                match serde_json::from_value::<Settings>(Value::Object(trial.clone())) {
                    Ok(_) => out = trial,
                    Err(e) => warnings.push(format!("saved {key} = {value} not used ({e})")),
                }
            }
        }
        out.insert("params".into(), Value::Object(params));
        let s = serde_json::from_value(Value::Object(out)).map_err(|e| e.to_string())?;
        Ok((s, warnings))
    }

    /// Writes the settings (to a temporary file renamed into place, so a failed write never
    /// leaves a truncated file); failures are reported, never fatal.
    pub fn save(&self) {
        let Some(path) = Settings::path() else { return };
        let write = || -> std::io::Result<()> {
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir)?;
            }
            let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
            let tmp = path.with_extension("json.tmp");
            std::fs::write(&tmp, text)?;
            std::fs::rename(&tmp, &path)
        };
        if let Err(e) = write() {
            eprintln!("tryon: could not save settings to {}: {e}", path.display());
        }
    }
}

#[cfg(test)]
mod settings_tests {
    use super::*;

    #[test]
    fn absurd_saved_values_fall_back_to_defaults_each_named() {
        let text = r#"{"params": {"map_size": 1e9, "epsilon_m": 1e9, "particle_spacing_m": 1e-9,
            "frame_dt_s": 0, "friction": 0.3}, "msaa": "yes", "show_stats": false}"#;
        let (s, warnings) = Settings::from_json(text).expect("an object");
        let d = Settings::default();
        assert_eq!(s.params.map_size, d.params.map_size);
        assert_eq!(s.params.epsilon_m, d.params.epsilon_m);
        assert_eq!(s.params.particle_spacing_m, d.params.particle_spacing_m);
        assert_eq!(s.params.frame_dt_s, d.params.frame_dt_s);
        assert_eq!(s.params.friction, 0.3, "a good value is kept");
        assert!(!s.show_stats, "a good value is kept");
        assert_eq!(s.msaa, d.msaa);
        for name in [
            "map_size",
            "epsilon_m",
            "particle_spacing_m",
            "frame_dt_s",
            "msaa",
        ] {
            assert!(
                warnings.iter().any(|w| w.contains(name)),
                "{name} not named: {warnings:?}"
            );
        }
        assert_eq!(warnings.len(), 5, "{warnings:?}");
        assert!(Settings::from_json("{not json").is_err());
        assert!(Settings::from_json("[1]").is_err());
    }
}

/// A fixed camera direction (*Front*, *Back*, ...), keeping the target and distance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CameraPreset {
    /// Looking at the body's front (from +Z).
    Front,
    /// Looking at its back (from -Z).
    Back,
    /// From the body's left side (+X).
    Left,
    /// From its right side (-X).
    Right,
    /// From above.
    Top,
}

impl CameraPreset {
    /// Every preset, in the order the UI lists them.
    pub const ALL: [CameraPreset; 5] = [
        CameraPreset::Front,
        CameraPreset::Back,
        CameraPreset::Left,
        CameraPreset::Right,
        CameraPreset::Top,
    ];

    /// Its name (UI and scripts).
    pub fn name(self) -> &'static str {
        match self {
            CameraPreset::Front => "front",
            CameraPreset::Back => "back",
            CameraPreset::Left => "left",
            CameraPreset::Right => "right",
            CameraPreset::Top => "top",
        }
    }

    /// The preset named `s`.
    pub fn from_name(s: &str) -> Option<CameraPreset> {
        CameraPreset::ALL.into_iter().find(|p| p.name() == s)
    }

    /// (yaw, pitch) radians of [`OrbitCamera`].
    fn angles(self) -> (f32, f32) {
        use std::f32::consts::{FRAC_PI_2, PI};
        match self {
            CameraPreset::Front => (0.0, 0.05),
            CameraPreset::Back => (PI, 0.05),
            CameraPreset::Left => (FRAC_PI_2, 0.05),
            CameraPreset::Right => (-FRAC_PI_2, 0.05),
            CameraPreset::Top => (0.0, 1.5),
        }
    }
}

/// Strain colouring: a stretch strain of this (length / rest − 1) or more is drawn full red.
pub const STRAIN_RED: f32 = 0.5;

/// Turntable speed, radians of yaw per second.
pub const TURNTABLE_RAD_PER_S: f32 = 0.5;

/// What the UI (or a script) asks the model to do.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Load an avatar file (glb/gltf/obj); None = the bundled mannequin.
    OpenAvatar(Option<PathBuf>),
    /// Load a garment.
    OpenGarment(GarmentSpec),
    /// Start simulating.
    Play,
    /// Stop simulating.
    Pause,
    /// Simulate exactly one frame.
    Step,
    /// *Settle now*: simulate as fast as the machine allows until the cloth is at rest.
    Settle,
    /// Stop a running *Settle now* (the simulation goes on at real time).
    StopSettle,
    /// The fabric preset `params::FABRICS[i]`: its stretch, bend, density and friction through
    /// the parameter table (undoable, one step).
    ApplyFabric(usize),
    /// Colour the cloth by stretch strain (0 → garment colour, ≥ [`STRAIN_RED`] → red), or not.
    StrainColours(bool),
    /// The garment's colour (sRGB), or None for the two-tone front/back default.
    GarmentColour(Option<[u8; 3]>),
    /// Back to the garment's starting pose (pins stay).
    Reset,
    /// New parameters from the sliders (re-bakes when ε or the map size change; re-meshes when
    /// the spacing changes). Undoable.
    SetParams(SimParams),
    /// Every parameter back to its default (undoable).
    ResetParams,
    /// Undo the last parameter change.
    Undo,
    /// Redo the last undone parameter change.
    Redo,
    /// Comparison mode on or off (both simulations restart from the garment's start).
    SetCompare(bool),
    /// Export the draped garment (.glb or .obj; the Continuous side in comparison mode).
    Export(PathBuf),
    /// Save the scene (avatar, garment, parameters, camera, pins) as JSON.
    SaveScene(PathBuf),
    /// Open a scene file.
    OpenScene(PathBuf),
    /// The UI-owned settings (view options, panels, MSAA, screenshot folder) of this value;
    /// its parameters, files and comparison flag are ignored.
    SetView(Box<Settings>),
    /// Orbit the camera by a drag of (dx, dy) pixels.
    Orbit(f32, f32),
    /// Pan by a drag of (dx, dy) pixels in a view `height` pixels high.
    Pan(f32, f32, f32),
    /// Multiply the camera distance by this factor.
    Zoom(f32),
    /// Frame what is there (the avatar and the cloth).
    FrameAll,
    /// Look from a preset direction.
    CameraPreset(CameraPreset),
    /// Turn the camera slowly around the avatar, or stop.
    Turntable(bool),
    /// Start dragging a particle towards a point (metres): a spring pulls it there.
    Grab(usize, Vec3),
    /// Move the grab's target point (metres).
    MoveGrab(Vec3),
    /// Let go of the grabbed particle.
    Release,
    /// Pin or unpin a particle.
    TogglePin(usize),
    /// Remove every pin.
    ClearPins,
    /// Save a screenshot (to this file; None: named after the time in the screenshot folder).
    Screenshot(Option<PathBuf>),
    /// Hide the error message.
    DismissError,
}

/// Per-frame timings kept for the stats plot.
#[derive(Debug, Clone, Copy, Default)]
pub struct FrameSample {
    /// Collision + response, ms.
    pub collision_ms: f64,
    /// Cloth solver, ms.
    pub cloth_ms: f64,
    /// Wall time of the redraw that showed it (input to present), ms.
    pub render_ms: f64,
    /// Wall time between simulated frames, ms.
    pub frame_ms: f64,
}

/// A particle being dragged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grab {
    /// The particle.
    pub particle: usize,
    /// Where the spring pulls it, metres.
    pub target: Vec3,
}

/// A computation on another thread; its result arrives through a channel.
struct Job<T> {
    /// What it does, for the progress line.
    what: String,
    started: Instant,
    rx: mpsc::Receiver<anyhow::Result<T>>,
}

impl<T: Send + 'static> Job<T> {
    fn spawn(
        what: String,
        wake: &Wake,
        f: impl FnOnce() -> anyhow::Result<T> + Send + 'static,
    ) -> Job<T> {
        let (tx, rx) = mpsc::channel();
        let wake = wake.clone();
        let spawned = std::thread::Builder::new()
            .name("tryon-job".into())
            .spawn(move || {
                let r = f();
                let _ = tx.send(r);
                wake();
            });
        if let Err(e) = spawned {
            // no thread: the job fails with the reason (the channel end is still ours)
            let (tx, rx2) = mpsc::channel();
            let _ = tx.send(Err(anyhow::anyhow!("could not start a thread: {e}")));
            return Job {
                what,
                started: Instant::now(),
                rx: rx2,
            };
        }
        Job {
            what,
            started: Instant::now(),
            rx,
        }
    }

    /// The result, once it is there.
    fn take(&self) -> Option<anyhow::Result<T>> {
        match self.rx.try_recv() {
            Ok(r) => Some(r),
            Err(mpsc::TryRecvError::Empty) => None,
            Err(mpsc::TryRecvError::Disconnected) => Some(Err(anyhow::anyhow!(
                "{}: the job stopped unexpectedly",
                self.what
            ))),
        }
    }
}

/// A loaded and baked avatar.
struct AvatarLoad {
    body: TriMesh,
    label: String,
    path: Option<PathBuf>,
    maps: BodyMaps,
    layers: Option<LayeredMaps>,
    bake_ms: f64,
    /// A problem met on the way (the asked-for file failed and the mannequin was used).
    warning: Option<String>,
}

/// Baked maps and what they were baked with.
struct Bake {
    maps: BodyMaps,
    layers: Option<LayeredMaps>,
    key: BakeKey,
    ms: f64,
}

/// What a set of maps depends on: the avatar (revision), ε and the size.
#[derive(Debug, Clone, Copy, PartialEq)]
struct BakeKey {
    avatar_revision: u64,
    epsilon_m: f32,
    map_size: u32,
}

/// A meshed garment.
struct Meshed {
    cloth: Cloth,
    weld: Option<crate::sim::WeldFn>,
    spec: GarmentSpec,
    /// The avatar revision it was built on.
    avatar_revision: u64,
}

/// A scene file being opened: applied once its avatar and garment are loaded.
struct PendingScene {
    path: PathBuf,
    camera: Option<SceneCamera>,
    pins: Vec<usize>,
}

/// Number of frames kept in [`Model::history`].
pub const HISTORY: usize = 300;
/// Parameter edits closer together than this are one undo step (a slider drag).
const UNDO_MERGE: Duration = Duration::from_millis(700);
/// Most undo steps kept.
const UNDO_DEPTH: usize = 100;

/// The loaded scene and the handle on the simulation.
pub struct Model {
    /// Persisted settings (the UI sends [`Command::SetParams`] / [`Command::SetView`]).
    pub settings: Settings,
    /// The body (empty until the first avatar has loaded).
    pub body: Arc<TriMesh>,
    /// Label of the body's source.
    pub avatar_label: String,
    /// The garment being simulated.
    pub garment: GarmentSpec,
    /// The maps the simulation uses, shared with the simulation thread.
    pub maps: Option<Arc<BodyMaps>>,
    /// The layered maps of the same bake (extra layers where a ray crosses the body more than
    /// twice, a side view where the front/back view misses the inside), which the collision
    /// reads instead of `maps`; None where the body needs neither or the maps are larger than
    /// [`LAYERED_MAX_MAP`].
    pub layers: Option<Arc<LayeredMaps>>,
    /// Time of the last bake that finished, ms.
    pub bake_ms: f64,
    /// Bumped on every re-bake (debug textures rebuild when it changes).
    pub maps_revision: u64,
    /// Bumped when the avatar changes (the renderer re-uploads it).
    pub avatar_revision: u64,
    /// Simulating continuously (what the UI asked; the worker may pause on divergence).
    pub playing: bool,
    /// The newest state the simulation thread published.
    pub snapshot: Option<Arc<Snapshot>>,
    /// Recent frame samples of the first lane, oldest first.
    pub history: VecDeque<FrameSample>,
    /// The latest error to show, with when it happened.
    pub error: Option<(String, Instant)>,
    /// The latest notice (screenshot saved, export written), with when it happened.
    pub info: Option<(String, Instant)>,
    /// The 3D camera (shared by both halves in comparison mode).
    pub camera: OrbitCamera,
    /// The camera should be re-framed on the scene at the next draw.
    pub frame_camera: bool,
    /// The camera turns by itself ([`TURNTABLE_RAD_PER_S`]).
    pub turntable: bool,
    /// Particles of the garment as built (0 before the first one).
    pub particles: usize,
    /// Pinned particles (they survive parameter changes and reset).
    pub pins: BTreeSet<usize>,
    /// The particle being dragged.
    pub grab: Option<Grab>,
    /// A screenshot was asked for (to this file, or named after the time).
    pub screenshot: Option<Option<PathBuf>>,
    /// Wall time of the last redraw (input to present), ms; the shell sets it.
    pub redraw_ms: f64,
    /// When the viewer started (scripts' state files time themselves from it).
    pub started: Instant,
    /// Parameters before each undoable change, oldest first.
    undo: Vec<SimParams>,
    /// Undone parameters, most recent last.
    redo: Vec<SimParams>,
    last_edit: Option<Instant>,
    /// The avatar file in use (None: the bundled mannequin).
    avatar_path: Option<PathBuf>,
    /// Starting positions of the current garment (pins follow a re-mesh by position).
    start_positions: Vec<Vec3>,
    baked: Option<BakeKey>,
    avatar_job: Option<Job<AvatarLoad>>,
    /// The avatar to load once the running job ends, and whether to fall back on failure.
    want_avatar: Option<(Option<PathBuf>, bool)>,
    bake_job: Option<Job<Bake>>,
    garment_job: Option<Job<Meshed>>,
    want_garment: Option<GarmentSpec>,
    pending_scene: Option<PendingScene>,
    worker: SimWorker,
    baker: Arc<GpuBaker>,
    gpu: Arc<Gpu>,
    wake: Wake,
    last_frames: u64,
    last_scene_revision: u64,
    last_message: Option<u64>,
    last_settled: Option<u64>,
    last_sample_at: Option<Instant>,
}

impl Model {
    /// Starts the simulation thread and loading the avatar and garment (`avatar` / `garment`,
    /// else the last ones used, else the bundled mannequin and t-shirt) in the background. A
    /// bad avatar falls back to the bundled mannequin, a bad garment to a sheet, so the viewer
    /// always opens; the problem is shown. `wake` is called from other threads whenever
    /// something new is ready.
    pub fn new(
        gpu: &Gpu,
        settings: Settings,
        avatar: Option<PathBuf>,
        garment: Option<GarmentSpec>,
        wake: Wake,
    ) -> anyhow::Result<Model> {
        let baker = Arc::new(GpuBaker::new(gpu)?);
        let w = wake.clone();
        let worker = SimWorker::spawn(Box::new(move || w()))?;
        worker.send(WorkerCmd::Compare(settings.compare));
        let garment = garment
            .or_else(|| settings.garment.as_deref().and_then(|g| g.parse().ok()))
            .unwrap_or_else(|| GarmentSpec::Pattern(crate::scene::default_garment_path()));
        let avatar = avatar.or_else(|| settings.avatar.clone());
        let mut m = Model {
            body: Arc::new(TriMesh::default()),
            avatar_label: String::new(),
            garment: garment.clone(),
            maps: None,
            layers: None,
            bake_ms: 0.0,
            maps_revision: 0,
            avatar_revision: 0,
            playing: true,
            snapshot: None,
            history: VecDeque::with_capacity(HISTORY),
            error: None,
            info: None,
            camera: OrbitCamera::default(),
            frame_camera: true,
            turntable: false,
            particles: 0,
            pins: BTreeSet::new(),
            grab: None,
            screenshot: None,
            redraw_ms: 0.0,
            started: Instant::now(),
            undo: Vec::new(),
            redo: Vec::new(),
            last_edit: None,
            avatar_path: None,
            start_positions: Vec::new(),
            baked: None,
            avatar_job: None,
            want_avatar: None,
            bake_job: None,
            garment_job: None,
            want_garment: Some(garment),
            pending_scene: None,
            worker,
            baker,
            gpu: Arc::new(gpu.share()),
            wake,
            last_frames: 0,
            last_scene_revision: u64::MAX,
            last_message: None,
            last_settled: None,
            last_sample_at: None,
            settings,
        };
        m.request_avatar(avatar, true);
        Ok(m)
    }

    /// Records an error for the UI (and stderr).
    pub fn report(&mut self, message: String) {
        eprintln!("tryon: {message}");
        self.error = Some((message, Instant::now()));
    }

    /// Records a notice for the UI (and stderr).
    pub fn notify(&mut self, message: String) {
        eprintln!("tryon: {message}");
        self.info = Some((message, Instant::now()));
    }

    /// Applies one command; errors are reported, the scene stays as it was.
    pub fn apply(&mut self, command: Command) {
        let r = match command {
            Command::OpenAvatar(path) => {
                self.request_avatar(path, false);
                Ok(())
            }
            Command::OpenGarment(spec) => {
                self.pins.clear();
                self.request_garment(spec);
                Ok(())
            }
            Command::Play => {
                self.playing = true;
                self.worker.send(WorkerCmd::Play);
                Ok(())
            }
            Command::Pause => {
                self.playing = false;
                self.worker.send(WorkerCmd::Pause);
                Ok(())
            }
            Command::Step => {
                self.playing = false;
                self.worker.send(WorkerCmd::Step);
                Ok(())
            }
            Command::Settle => {
                self.playing = true;
                self.worker.send(WorkerCmd::Settle);
                Ok(())
            }
            Command::StopSettle => {
                self.worker.send(WorkerCmd::StopSettle);
                Ok(())
            }
            Command::ApplyFabric(i) => match crate::params::FABRICS.get(i) {
                Some(f) => {
                    self.remember_params(false);
                    self.set_params(f.apply(&self.settings.params));
                    self.notify(format!("fabric: {}", f.name));
                    Ok(())
                }
                None => Err(anyhow::anyhow!("no fabric preset number {i}")),
            },
            Command::StrainColours(on) => {
                self.settings.render.strain = on;
                Ok(())
            }
            Command::GarmentColour(c) => {
                self.settings.render.cloth_color = c;
                Ok(())
            }
            Command::Reset => {
                self.worker.send(WorkerCmd::Reset);
                self.history.clear();
                Ok(())
            }
            Command::SetParams(p) => {
                self.remember_params(true);
                self.set_params(p);
                Ok(())
            }
            Command::ResetParams => {
                self.remember_params(false);
                self.set_params(default_params());
                Ok(())
            }
            Command::Undo => {
                if let Some(p) = self.undo.pop() {
                    self.redo.push(self.settings.params.clone());
                    self.set_params(p);
                }
                self.last_edit = None;
                Ok(())
            }
            Command::Redo => {
                if let Some(p) = self.redo.pop() {
                    self.undo.push(self.settings.params.clone());
                    self.set_params(p);
                }
                self.last_edit = None;
                Ok(())
            }
            Command::SetCompare(on) => {
                self.settings.compare = on;
                self.worker.send(WorkerCmd::Compare(on));
                self.history.clear();
                Ok(())
            }
            Command::Export(path) => self.export(&path),
            Command::SaveScene(path) => self.save_scene(&path),
            Command::OpenScene(path) => self.open_scene(&path),
            Command::SetView(s) => {
                let s = *s;
                self.settings.render = s.render;
                self.settings.show_debug = s.show_debug;
                self.settings.show_stats = s.show_stats;
                self.settings.msaa = s.msaa;
                self.settings.screenshot_dir = s.screenshot_dir;
                self.settings.screenshot_panels = s.screenshot_panels;
                Ok(())
            }
            Command::Orbit(dx, dy) => {
                self.camera.orbit(dx, dy);
                Ok(())
            }
            Command::Pan(dx, dy, h) => {
                self.camera.pan(dx, dy, h);
                Ok(())
            }
            Command::Zoom(f) => {
                self.camera.zoom(f);
                Ok(())
            }
            Command::FrameAll => {
                self.frame_camera = true;
                Ok(())
            }
            Command::CameraPreset(p) => {
                let (yaw, pitch) = p.angles();
                self.camera.yaw = yaw;
                self.camera.pitch = pitch;
                self.turntable = false;
                Ok(())
            }
            Command::Turntable(on) => {
                self.turntable = on;
                Ok(())
            }
            Command::Grab(particle, target) => {
                self.grab = Some(Grab { particle, target });
                self.worker.send(WorkerCmd::Grab(self.grab));
                Ok(())
            }
            Command::MoveGrab(target) => {
                if let Some(g) = &mut self.grab {
                    g.target = target;
                    self.worker.send(WorkerCmd::Grab(self.grab));
                }
                Ok(())
            }
            Command::Release => {
                self.grab = None;
                self.worker.send(WorkerCmd::Grab(None));
                Ok(())
            }
            Command::TogglePin(i) => {
                if !self.pins.remove(&i) {
                    self.pins.insert(i);
                }
                self.send_pins();
                Ok(())
            }
            Command::ClearPins => {
                self.pins.clear();
                self.send_pins();
                Ok(())
            }
            Command::Screenshot(path) => {
                self.screenshot = Some(path);
                Ok(())
            }
            Command::DismissError => {
                self.error = None;
                Ok(())
            }
        };
        if let Err(e) = r {
            self.report(format!("{e:#}"));
        }
    }

    /// Advances the camera's turntable by `dt` of wall time.
    pub fn turn(&mut self, dt: Duration) {
        if self.turntable {
            self.camera.yaw += TURNTABLE_RAD_PER_S * dt.as_secs_f32();
        }
    }

    /// Collects finished background jobs and takes the newest snapshot from the simulation
    /// thread; true when something new arrived.
    pub fn poll(&mut self) -> bool {
        let jobs = self.poll_jobs();
        if !self.worker.is_alive() && self.error.is_none() {
            self.report("the simulation thread stopped unexpectedly; restart the viewer".into());
        }
        let Some(snap) = self.worker.take() else {
            return jobs;
        };
        if let Some((n, msg)) = &snap.message {
            if self.last_message != Some(*n) {
                self.last_message = Some(*n);
                let msg = msg.clone();
                self.report(msg);
            }
        }
        if let Some((n, rested, p)) = snap.settled {
            if self.last_settled != Some(n) {
                self.last_settled = Some(n);
                let how = if rested {
                    "at rest"
                } else {
                    "settling stopped"
                };
                self.notify(format!(
                    "{how} after {:.1} s simulated in {:.1} s wall ({:.1}× real time)",
                    p.simulated_s,
                    p.wall_s,
                    p.simulated_s / p.wall_s.max(1e-9)
                ));
            }
        }
        if snap.commands >= self.worker.sent() {
            // the worker has seen every command: its state is current (it pauses on divergence)
            self.playing = snap.playing;
        }
        if snap.scene_revision != self.last_scene_revision {
            self.last_scene_revision = snap.scene_revision;
            self.last_frames = 0;
            self.history.clear();
        }
        if let Some(l) = snap.lanes.first() {
            self.particles = l.positions.len();
            if l.frames > self.last_frames {
                self.last_frames = l.frames;
                let now = Instant::now();
                let frame_ms = self
                    .last_sample_at
                    .map(|t| (now - t).as_secs_f64() * 1e3)
                    .unwrap_or(0.0);
                self.last_sample_at = Some(now);
                if self.history.len() >= HISTORY {
                    self.history.pop_front();
                }
                self.history.push_back(FrameSample {
                    collision_ms: l.last_frame.collision_ms,
                    cloth_ms: l.last_frame.cloth_ms,
                    render_ms: 0.0,
                    frame_ms,
                });
            }
        }
        self.snapshot = Some(snap);
        true
    }

    /// The lanes of the newest snapshot (empty before the first).
    pub fn lanes(&self) -> &[LaneSnapshot] {
        self.snapshot
            .as_ref()
            .map(|s| s.lanes.as_slice())
            .unwrap_or(&[])
    }

    /// The cloth is being simulated: playing and not at rest (the frame-time summary's
    /// "draping" redraws).
    pub fn simulating(&self) -> bool {
        self.playing && !self.snapshot.as_ref().is_some_and(|s| s.at_rest)
    }

    /// The simulation thread sleeps (paused or at rest) and no job runs: nothing new will
    /// arrive by itself.
    pub fn idle(&self) -> bool {
        self.busy().is_none()
            && (!self.playing || self.snapshot.as_ref().is_some_and(|s| s.at_rest))
    }

    /// The background job running now and for how long (loading, baking, meshing).
    pub fn busy(&self) -> Option<(&str, Duration)> {
        let a = self.avatar_job.as_ref().map(|j| (&j.what, j.started));
        let b = self.bake_job.as_ref().map(|j| (&j.what, j.started));
        let g = self.garment_job.as_ref().map(|j| (&j.what, j.started));
        a.or(b).or(g).map(|(w, t)| (w.as_str(), t.elapsed()))
    }

    /// Undo and redo steps available.
    pub fn undo_redo(&self) -> (usize, usize) {
        (self.undo.len(), self.redo.len())
    }

    /// The avatar file in use (None: the bundled mannequin).
    pub fn avatar_path(&self) -> Option<&Path> {
        self.avatar_path.as_deref()
    }

    /// The map size of the maps in use (what the simulation collides with), pixels.
    pub fn baked_map_size(&self) -> Option<u32> {
        self.maps.as_ref().map(|m| m.size)
    }

    /// The lane an export or a single-view screenshot uses: the Continuous one in comparison
    /// mode, else the only one.
    pub fn main_lane(&self) -> Option<&LaneSnapshot> {
        self.lanes().last()
    }

    /// Saves the old parameters for undo before a change; edits in quick succession (one
    /// slider drag) are one step when `merge`.
    fn remember_params(&mut self, merge: bool) {
        let now = Instant::now();
        let merged = merge && self.last_edit.is_some_and(|t| now - t < UNDO_MERGE);
        if !merged {
            self.undo.push(self.settings.params.clone());
            if self.undo.len() > UNDO_DEPTH {
                self.undo.remove(0);
            }
        }
        self.redo.clear();
        self.last_edit = merge.then_some(now);
    }

    fn set_params(&mut self, params: SimParams) {
        let params = params.clamped();
        let old = std::mem::replace(&mut self.settings.params, params.clone());
        self.worker.send(WorkerCmd::Params(params.clone()));
        self.request_bake();
        if params.particle_spacing_m != old.particle_spacing_m {
            let spec = match &self.garment {
                GarmentSpec::Sheet { .. } => GarmentSpec::Sheet {
                    particles: crate::cloth::sheet::sheet_particles_for_spacing(
                        &self.body.aabb(),
                        params.particle_spacing_m,
                        &params,
                    ),
                },
                g => g.clone(),
            };
            self.request_garment(spec);
        }
    }

    fn send_pins(&self) {
        self.worker
            .send(WorkerCmd::Pins(self.pins.iter().copied().collect()));
    }

    /// Loads `path` (None: the bundled mannequin) and bakes it in the background. With
    /// `fallback` (start-up) a file that fails gives the bundled mannequin, and a mannequin file
    /// that fails the one built from the default measurements.
    fn request_avatar(&mut self, path: Option<PathBuf>, fallback: bool) {
        if self.avatar_job.is_some() {
            self.want_avatar = Some((path, fallback));
            return;
        }
        let p = &self.settings.params;
        let (eps, size) = (p.epsilon_m, p.map_size);
        let (gpu, baker) = (self.gpu.clone(), self.baker.clone());
        let name = path
            .as_deref()
            .and_then(Path::file_name)
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_else(|| "the mannequin".into());
        let what = format!("loading {name} and baking {size}² maps");
        self.avatar_job = Some(Job::spawn(what, &self.wake, move || {
            let load = |path: Option<&Path>| -> anyhow::Result<(TriMesh, String, Option<PathBuf>)> {
                let file = path
                    .map(Path::to_path_buf)
                    .unwrap_or_else(crate::scene::default_avatar_path);
                let loaded = crate::scene::load_avatar(&file, crate::mesh::import::Units::M)?;
                for w in &loaded.warnings {
                    eprintln!("tryon: warning: {w}");
                }
                let label = file.display().to_string();
                Ok((loaded.mesh, label, path.map(Path::to_path_buf)))
            };
            let mut warning = None;
            let (body, label, path) = match load(path.as_deref()) {
                Ok(b) => b,
                Err(e) if fallback => {
                    let mut w = format!("{e:#}; showing the default mannequin instead");
                    let b = if path.is_some() {
                        load(None).ok()
                    } else {
                        None
                    };
                    let b = match b {
                        Some(b) => b,
                        None => {
                            let m = crate::body::mannequin::Measurements::default();
                            let mesh = crate::body::mannequin::make_mannequin(&m)
                                .map_err(anyhow::Error::msg)?;
                            w = format!(
                                "{e:#}; showing a mannequin built from the default measurements"
                            );
                            (mesh, "mannequin (default measurements)".into(), None)
                        }
                    };
                    warning = Some(w);
                    b
                }
                Err(e) => return Err(e),
            };
            let t0 = Instant::now();
            let maps = baker.bake(&gpu, &body, eps, size)?;
            let layers = bake_layers(&gpu, &baker, &body, &maps);
            Ok(AvatarLoad {
                body,
                label,
                path,
                maps,
                layers,
                bake_ms: t0.elapsed().as_secs_f64() * 1e3,
                warning,
            })
        }));
    }

    /// Re-bakes the maps when ε or the map size no longer match them (in the background; one
    /// bake at a time, the newest values win).
    fn request_bake(&mut self) {
        let p = &self.settings.params;
        let key = BakeKey {
            avatar_revision: self.avatar_revision,
            epsilon_m: p.epsilon_m,
            map_size: p.map_size,
        };
        if self.baked == Some(key) || self.bake_job.is_some() || self.avatar_job.is_some() {
            // a running job re-checks when it ends
            return;
        }
        if self.body.triangles.is_empty() {
            return;
        }
        let (gpu, baker, body) = (self.gpu.clone(), self.baker.clone(), self.body.clone());
        let what = format!("baking {}² maps", key.map_size);
        self.bake_job = Some(Job::spawn(what, &self.wake, move || {
            let t0 = Instant::now();
            let maps = baker.bake(&gpu, &body, key.epsilon_m, key.map_size)?;
            let layers = bake_layers(&gpu, &baker, &body, &maps);
            Ok(Bake {
                maps,
                layers,
                key,
                ms: t0.elapsed().as_secs_f64() * 1e3,
            })
        }));
    }

    /// Meshes `spec` on the current body in the background (one at a time, the newest wins).
    fn request_garment(&mut self, spec: GarmentSpec) {
        if self.garment_job.is_some() || self.avatar_job.is_some() || self.maps.is_none() {
            self.want_garment = Some(spec);
            return;
        }
        self.want_garment = None;
        let (body, params) = (self.body.clone(), self.settings.params.clone());
        let avatar_revision = self.avatar_revision;
        let what = format!("meshing {}", short_name(&spec.to_string()));
        self.garment_job = Some(Job::spawn(what, &self.wake, move || {
            let (cloth, weld) = crate::scene::build_cloth(&spec, &body, &params)?;
            if cloth.is_empty() {
                anyhow::bail!("garment {spec} has no particles");
            }
            Ok(Meshed {
                cloth,
                weld,
                spec,
                avatar_revision,
            })
        }));
    }

    /// Takes the results of finished jobs and starts what was waiting; true when one ended.
    fn poll_jobs(&mut self) -> bool {
        let mut any = false;
        if let Some(r) = self.avatar_job.as_ref().and_then(Job::take) {
            any = true;
            self.avatar_job = None;
            match r {
                Ok(a) => self.avatar_loaded(a),
                Err(e) => {
                    self.report(format!("{e:#}"));
                    self.pending_scene = None;
                }
            }
            if let Some((path, fallback)) = self.want_avatar.take() {
                self.request_avatar(path, fallback);
            } else if let Some(g) = self.want_garment.take() {
                self.request_garment(g);
            }
            self.request_bake();
        }
        if let Some(r) = self.bake_job.as_ref().and_then(Job::take) {
            any = true;
            self.bake_job = None;
            match r {
                Ok(b) if b.key.avatar_revision == self.avatar_revision => {
                    let maps = Arc::new(b.maps);
                    let layers = b.layers.map(Arc::new);
                    self.worker
                        .send(WorkerCmd::Maps(maps.clone(), layers.clone()));
                    self.maps = Some(maps);
                    self.layers = layers;
                    self.baked = Some(b.key);
                    self.bake_ms = b.ms;
                    self.maps_revision += 1;
                }
                Ok(_) => {} // baked for an avatar since replaced
                Err(e) => {
                    self.report(format!("{e:#}"));
                    // keep the maps in use; remember what failed so it is not retried
                    let p = &self.settings.params;
                    self.baked = Some(BakeKey {
                        avatar_revision: self.avatar_revision,
                        epsilon_m: p.epsilon_m,
                        map_size: p.map_size,
                    });
                }
            }
            self.request_bake();
        }
        if let Some(r) = self.garment_job.as_ref().and_then(Job::take) {
            any = true;
            self.garment_job = None;
            match r {
                Ok(m) if m.avatar_revision == self.avatar_revision => self.garment_meshed(m),
                Ok(_) => {}
                Err(e) => {
                    self.report(format!("{e:#}"));
                    if self.particles == 0 && self.want_garment.is_none() {
                        // nothing simulates yet (start-up): a sheet rather than an empty view
                        self.want_garment = Some(GarmentSpec::Sheet { particles: 2400 });
                    }
                    self.pending_scene = None;
                }
            }
            if let Some(g) = self.want_garment.take() {
                self.request_garment(g);
            }
        }
        any
    }

    fn avatar_loaded(&mut self, a: AvatarLoad) {
        if let Some(w) = a.warning {
            self.report(w);
        }
        // the maps match the new avatar at the values it was baked with; request_bake re-bakes
        // when the sliders moved meanwhile
        self.baked = Some(BakeKey {
            avatar_revision: self.avatar_revision + 1,
            epsilon_m: a.maps.epsilon_m,
            map_size: a.maps.size,
        });
        self.body = Arc::new(a.body);
        self.avatar_label = a.label;
        self.avatar_path = a.path.clone();
        self.settings.avatar = a.path;
        self.maps = Some(Arc::new(a.maps));
        self.layers = a.layers.map(Arc::new);
        self.bake_ms = a.bake_ms;
        self.maps_revision += 1;
        self.avatar_revision += 1;
        if self
            .pending_scene
            .as_ref()
            .is_none_or(|s| s.camera.is_none())
        {
            self.frame_camera = true;
        }
        if self.want_garment.is_none() {
            // the garment is re-sewn on the new body
            self.want_garment = Some(self.garment.clone());
        }
    }

    fn garment_meshed(&mut self, m: Meshed) {
        let Some(maps) = self.maps.clone() else {
            self.want_garment = Some(m.spec);
            return;
        };
        let starts: Vec<Vec3> = m.cloth.pos.clone();
        // pins: from a scene file being opened, else carried over by position (a re-mesh)
        let pins: BTreeSet<usize> = match self.pending_scene.take() {
            Some(s) => {
                if let Some(c) = s.camera {
                    self.camera.yaw = c.yaw_rad;
                    self.camera.pitch = c.pitch_rad;
                    self.camera.distance = c.distance_m;
                    self.camera.target = Vec3::from(c.target_m);
                }
                let bad: Vec<usize> = s
                    .pins
                    .iter()
                    .copied()
                    .filter(|&i| i >= starts.len())
                    .collect();
                if !bad.is_empty() {
                    self.report(format!(
                        "scene file {}: pinned particles {bad:?} do not exist (the garment has {} particles); they are left out",
                        s.path.display(),
                        starts.len()
                    ));
                }
                self.notify(format!("scene opened from {}", s.path.display()));
                s.pins.into_iter().filter(|&i| i < starts.len()).collect()
            }
            None => self
                .pins
                .iter()
                .filter_map(|&i| self.start_positions.get(i))
                .filter_map(|&p| nearest(&starts, p))
                .collect(),
        };
        self.particles = m.cloth.len();
        self.worker.send(WorkerCmd::Scene(Box::new(SceneInput {
            cloth: m.cloth,
            weld: m.weld,
            maps,
            layers: self.layers.clone(),
            params: self.settings.params.clone(),
            body: self.body.clone(),
        })));
        self.pins = pins;
        self.grab = None;
        self.send_pins();
        if self.playing {
            self.worker.send(WorkerCmd::Play);
        }
        self.start_positions = starts;
        self.settings.garment = Some(m.spec.to_string());
        self.garment = m.spec;
        self.history.clear();
    }

    /// The scene as a scene file says it.
    pub fn scene_file(&self) -> SceneFile {
        let c = &self.camera;
        SceneFile {
            version: SCENE_FILE_VERSION,
            avatar: self.avatar_path.clone(),
            garment: self.garment.to_string(),
            params: self.settings.params.clone(),
            camera: Some(SceneCamera {
                yaw_rad: c.yaw,
                pitch_rad: c.pitch,
                distance_m: c.distance,
                target_m: c.target.to_array(),
            }),
            pins: self.pins.iter().copied().collect(),
        }
    }

    fn save_scene(&mut self, path: &Path) -> anyhow::Result<()> {
        self.scene_file().save(path)?;
        self.notify(format!("scene saved to {}", path.display()));
        Ok(())
    }

    fn open_scene(&mut self, path: &Path) -> anyhow::Result<()> {
        let s = SceneFile::load(path)?;
        let spec = s.garment_spec().map_err(anyhow::Error::msg)?;
        self.remember_params(false);
        self.settings.params = s.params.clamped();
        self.worker
            .send(WorkerCmd::Params(self.settings.params.clone()));
        self.pending_scene = Some(PendingScene {
            path: path.to_path_buf(),
            camera: s.camera,
            pins: s.pins.clone(),
        });
        self.pins.clear();
        self.garment = spec.clone();
        self.want_garment = Some(spec);
        self.request_avatar(s.avatar.clone(), false);
        Ok(())
    }

    fn export(&mut self, path: &Path) -> anyhow::Result<()> {
        let lane = self
            .main_lane()
            .ok_or_else(|| anyhow::anyhow!("nothing to export yet: no cloth has been simulated"))?;
        crate::export::export_garment(path, &lane.positions, &lane.triangles, &lane.uvs)?;
        self.notify(format!("garment exported to {}", path.display()));
        Ok(())
    }
}

/// The index of the point of `points` nearest to `p`.
fn nearest(points: &[Vec3], p: Vec3) -> Option<usize> {
    points
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.distance_squared(p).total_cmp(&b.1.distance_squared(p)))
        .map(|(i, _)| i)
}

/// The file name of a garment label (`sheet:N` stays as it is).
fn short_name(s: &str) -> String {
    Path::new(s)
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| s.to_string())
}

/// Largest map size the viewer bakes layered maps for, pixels: each extra slab and the side
/// view hold full-size maps (4 slabs of 8192² would take 4 GiB); larger maps collide with the
/// two maps alone.
pub const LAYERED_MAX_MAP: u32 = 2048;

/// The layered maps of `body` on its GPU bake `two` (depth peeling on the GPU, with the side
/// view where it is needed: `GpuBaker::bake_for_collision_on`), or None when the body needs
/// no more than the two maps or the maps are larger than [`LAYERED_MAX_MAP`]. On a software
/// adapter (lavapipe) the CPU bakes them (`bake::bake_for_collision`: the same maps, measured
/// 0.29 s against 2.0 s for the MakeHuman male at 1024², `tests/gpu.rs`), as it does when the
/// GPU fails; if that fails too, the two maps are used, with the reason on stderr.
fn bake_layers(gpu: &Gpu, baker: &GpuBaker, body: &TriMesh, two: &BodyMaps) -> Option<LayeredMaps> {
    if two.size > LAYERED_MAX_MAP {
        return None;
    }
    let on_gpu = if gpu.is_software() {
        Err("software adapter".to_string())
    } else {
        baker
            .bake_for_collision_on(gpu, body, two.clone())
            .map_err(|e| e.to_string())
    };
    let baked = on_gpu.or_else(|e| {
        if !gpu.is_software() {
            eprintln!("tryon: GPU layered bake failed ({e}); baking the layered maps on the CPU");
        }
        crate::bake::bake_for_collision(body, two.epsilon_m, two.size).map_err(|e| e.to_string())
    });
    match baked {
        Ok(l) if l.needs_layers() => Some(l),
        Ok(_) => None,
        Err(e) => {
            eprintln!("tryon: layered maps not baked ({e}); colliding with the two maps");
            None
        }
    }
}

/// Particles that the collision's point test (Eq. 4 through the layered maps where there are
/// any, else the two maps: the kernel's own inside test) finds inside the body.
pub fn count_inside(
    maps: &BodyMaps,
    layers: Option<&LayeredMaps>,
    positions: &[glam::Vec3],
) -> usize {
    positions
        .iter()
        .filter(|&&p| match layers {
            Some(l) => l.is_inside(p),
            None => crate::collide::is_inside(maps, p),
        })
        .count()
}
