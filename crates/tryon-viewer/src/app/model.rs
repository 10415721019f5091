//! The viewer's state without any drawing: the loaded avatar and garment, the baked maps, the
//! handle on the simulation thread ([`super::worker`]) with its latest snapshot, persisted
//! settings, and the [`Command`]s the UI sends to change them.
//!
//! The simulation runs on the worker thread; the model only sends it commands and keeps the
//! newest [`Snapshot`] it published. Baking (GPU) and garment meshing stay on the UI thread:
//! they happen only when the avatar, the garment, ε, the map size or the spacing change.
//! Every fallible command leaves the current scene as it was and records a message in
//! [`Model::error`] for the UI to show.

use super::worker::{LaneSnapshot, SceneInput, SimWorker, Snapshot, WorkerCmd};
use crate::cloth::Cloth;
use crate::collide::maps::BodyMaps;
use crate::gpu::bake::GpuBaker;
use crate::gpu::render::{OrbitCamera, RenderOptions};
use crate::gpu::Gpu;
use crate::mesh::TriMesh;
use crate::params::SimParams;
use crate::scene::GarmentSpec;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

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
    /// Show the debug-maps window.
    pub show_debug: bool,
    /// Show the stats window.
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
            params: SimParams {
                map_size: 512,
                ..SimParams::default()
            },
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

impl Settings {
    /// `$XDG_CONFIG_HOME/tryon/settings.json`, else `$HOME/.config/tryon/settings.json`.
    pub fn path() -> Option<PathBuf> {
        let base = std::env::var_os("XDG_CONFIG_HOME")
            .map(PathBuf::from)
            .filter(|p| p.is_absolute())
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))?;
        Some(base.join("tryon").join("settings.json"))
    }

    /// Loads the saved settings; defaults when there are none or they do not parse.
    pub fn load() -> Settings {
        let Some(path) = Settings::path() else {
            return Settings::default();
        };
        match std::fs::read_to_string(&path) {
            Ok(text) => match serde_json::from_str::<Settings>(&text) {
                Ok(mut s) => {
                    s.params = s.params.clamped();
                    s
                }
                Err(e) => {
                    eprintln!("tryon: ignoring {}: {e}", path.display());
                    Settings::default()
                }
            },
            Err(_) => Settings::default(),
        }
    }

    /// Writes the settings; failures are reported, never fatal.
    pub fn save(&self) {
        let Some(path) = Settings::path() else { return };
        let write = || -> std::io::Result<()> {
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir)?;
            }
            let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
            std::fs::write(&path, text)
        };
        if let Err(e) = write() {
            eprintln!("tryon: could not save settings to {}: {e}", path.display());
        }
    }
}

/// What the UI asks the model to do.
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
    /// Back to the garment's starting pose.
    Reset,
    /// New parameters from the sliders (re-bakes when ε or the map size change).
    SetParams(SimParams),
    /// Comparison mode on or off (both simulations restart from the garment's start).
    SetCompare(bool),
    /// Export the draped garment (.glb or .obj; the Continuous side in comparison mode).
    Export(PathBuf),
}

/// Per-frame timings kept for the stats plot.
#[derive(Debug, Clone, Copy, Default)]
pub struct FrameSample {
    /// Collision + response, ms.
    pub collision_ms: f64,
    /// Cloth solver, ms.
    pub cloth_ms: f64,
    /// CPU time to record and submit the UI's drawing, ms (of the redraw that showed it).
    pub render_ms: f64,
    /// Wall time between simulated frames, ms.
    pub frame_ms: f64,
}

/// The loaded scene and the handle on the simulation.
pub struct Model {
    /// Persisted settings (the UI edits `settings.params` and sends [`Command::SetParams`]).
    pub settings: Settings,
    /// The body.
    pub body: Arc<TriMesh>,
    /// Label of the body's source.
    pub avatar_label: String,
    /// The garment being simulated.
    pub garment: GarmentSpec,
    /// The maps the simulation uses.
    pub maps: Option<BodyMaps>,
    /// Last bake time, ms.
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
    /// Particles of the garment as built (0 before the first snapshot arrives).
    pub particles: usize,
    worker: SimWorker,
    baker: GpuBaker,
    baked_with: (f32, u32),
    last_frames: u64,
    last_scene_revision: u64,
    last_message: Option<u64>,
    last_sample_at: Option<Instant>,
}

/// Number of frames kept in [`Model::history`].
pub const HISTORY: usize = 300;

impl Model {
    /// Loads the saved avatar and garment (falling back to the defaults, then to a sphere and a
    /// sheet, so the viewer always opens) and starts the simulation thread; `wake` is called
    /// from that thread whenever it publishes a snapshot.
    pub fn new(
        gpu: &Gpu,
        settings: Settings,
        avatar: Option<PathBuf>,
        garment: Option<GarmentSpec>,
        wake: Box<dyn Fn() + Send>,
    ) -> anyhow::Result<Model> {
        let baker = GpuBaker::new(gpu)?;
        let worker = SimWorker::spawn(wake)?;
        worker.send(WorkerCmd::Compare(settings.compare));
        let mut m = Model {
            body: Arc::new(TriMesh::default()),
            avatar_label: String::new(),
            garment: GarmentSpec::Sheet { particles: 2400 },
            maps: None,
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
            particles: 0,
            worker,
            baker,
            baked_with: (f32::NAN, 0),
            last_frames: 0,
            last_scene_revision: u64::MAX,
            last_message: None,
            last_sample_at: None,
            settings,
        };
        let avatar = avatar.or_else(|| m.settings.avatar.clone());
        if let Err(e) = m.load_avatar(gpu, avatar.as_deref()) {
            m.report(format!("{e:#}"));
            let sphere =
                crate::body::shapes::uv_sphere(glam::Vec3::new(0.0, 1.0, 0.0), 0.3, 48, 96);
            m.set_body(gpu, sphere, "sphere (fallback)".into())?;
        }
        let garment = garment
            .or_else(|| m.settings.garment.as_deref().and_then(|g| g.parse().ok()))
            .unwrap_or_else(|| GarmentSpec::Pattern(crate::scene::default_garment_path()));
        if let Err(e) = m.load_garment(&garment) {
            m.report(format!("{e:#}"));
            m.load_garment(&GarmentSpec::Sheet { particles: 2400 })?;
        }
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
    pub fn apply(&mut self, gpu: &Gpu, command: Command) {
        let r = match command {
            Command::OpenAvatar(path) => self.open_avatar(gpu, path.as_deref()),
            Command::OpenGarment(spec) => self.load_garment(&spec),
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
            Command::Reset => {
                self.worker.send(WorkerCmd::Reset);
                self.history.clear();
                Ok(())
            }
            Command::SetParams(p) => self.set_params(gpu, p),
            Command::SetCompare(on) => {
                self.settings.compare = on;
                self.worker.send(WorkerCmd::Compare(on));
                self.history.clear();
                Ok(())
            }
            Command::Export(path) => self.export(&path),
        };
        if let Err(e) = r {
            self.report(format!("{e:#}"));
        }
    }

    /// Takes the newest snapshot from the simulation thread; true when there was one.
    pub fn poll(&mut self) -> bool {
        if !self.worker.is_alive() && self.error.is_none() {
            self.report("the simulation thread stopped unexpectedly; restart the viewer".into());
        }
        let Some(snap) = self.worker.take() else {
            return false;
        };
        if let Some((n, msg)) = &snap.message {
            if self.last_message != Some(*n) {
                self.last_message = Some(*n);
                let msg = msg.clone();
                self.report(msg);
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

    /// The simulation thread sleeps (paused or at rest): nothing new will arrive by itself.
    pub fn idle(&self) -> bool {
        !self.playing || self.snapshot.as_ref().is_some_and(|s| s.at_rest)
    }

    fn open_avatar(&mut self, gpu: &Gpu, path: Option<&Path>) -> anyhow::Result<()> {
        // keep the old avatar, maps and cloth if either the avatar or the garment fails
        let old = (
            self.body.clone(),
            self.avatar_label.clone(),
            self.maps.clone(),
            self.baked_with,
            self.settings.avatar.clone(),
        );
        let r = self.load_avatar(gpu, path).and_then(|_| {
            let g = self.garment.clone();
            self.load_garment(&g)
        });
        if r.is_err() && !Arc::ptr_eq(&old.0, &self.body) {
            let (body, label, maps, baked, setting) = old;
            self.body = body;
            self.avatar_label = label;
            self.maps = maps;
            self.baked_with = baked;
            self.settings.avatar = setting;
            self.maps_revision += 1;
            self.avatar_revision += 1;
        }
        r
    }

    fn load_avatar(&mut self, gpu: &Gpu, path: Option<&Path>) -> anyhow::Result<()> {
        let path = path
            .map(Path::to_path_buf)
            .unwrap_or_else(crate::scene::default_avatar_path);
        let loaded = crate::scene::load_avatar(&path, crate::mesh::import::Units::M)?;
        for w in &loaded.warnings {
            eprintln!("tryon: warning: {w}");
        }
        self.set_body(gpu, loaded.mesh, path.display().to_string())?;
        self.settings.avatar = Some(path).filter(|p| *p != crate::scene::default_avatar_path());
        Ok(())
    }

    fn set_body(&mut self, gpu: &Gpu, body: TriMesh, label: String) -> anyhow::Result<()> {
        let p = &self.settings.params;
        let t0 = Instant::now();
        let maps = self.baker.bake(gpu, &body, p.epsilon_m, p.map_size)?;
        self.bake_ms = t0.elapsed().as_secs_f64() * 1e3;
        self.baked_with = (p.epsilon_m, p.map_size);
        self.body = Arc::new(body);
        self.avatar_label = label;
        self.maps = Some(maps);
        self.maps_revision += 1;
        self.avatar_revision += 1;
        self.frame_camera = true;
        Ok(())
    }

    fn load_garment(&mut self, spec: &GarmentSpec) -> anyhow::Result<()> {
        let maps = self
            .maps
            .clone()
            .ok_or_else(|| anyhow::anyhow!("no avatar loaded"))?;
        let (cloth, weld): (Cloth, _) =
            crate::scene::build_cloth(spec, &self.body, &self.settings.params)?;
        if cloth.is_empty() {
            anyhow::bail!("garment {spec} has no particles");
        }
        self.particles = cloth.len();
        self.worker.send(WorkerCmd::Scene(Box::new(SceneInput {
            cloth,
            weld,
            maps,
            params: self.settings.params.clone(),
            body: self.body.clone(),
        })));
        if self.playing {
            self.worker.send(WorkerCmd::Play);
        }
        self.garment = spec.clone();
        self.settings.garment = Some(spec.to_string());
        self.history.clear();
        Ok(())
    }

    fn set_params(&mut self, gpu: &Gpu, params: SimParams) -> anyhow::Result<()> {
        let params = params.clamped();
        let rebake = (params.epsilon_m, params.map_size) != self.baked_with;
        let respace = params.particle_spacing_m != self.settings.params.particle_spacing_m;
        if rebake {
            let t0 = Instant::now();
            let maps = self
                .baker
                .bake(gpu, &self.body, params.epsilon_m, params.map_size)?;
            self.bake_ms = t0.elapsed().as_secs_f64() * 1e3;
            self.baked_with = (params.epsilon_m, params.map_size);
            self.worker.send(WorkerCmd::Maps(Box::new(maps.clone())));
            self.maps = Some(maps);
            self.maps_revision += 1;
        }
        let old = std::mem::replace(&mut self.settings.params, params.clone());
        if respace && matches!(self.garment, GarmentSpec::Pattern(_)) {
            let g = self.garment.clone();
            if let Err(e) = self.load_garment(&g) {
                self.settings.params.particle_spacing_m = old.particle_spacing_m;
                self.worker
                    .send(WorkerCmd::Params(self.settings.params.clone()));
                return Err(e);
            }
        }
        self.worker.send(WorkerCmd::Params(params));
        Ok(())
    }

    /// The lane an export or a single-view screenshot uses: the Continuous one in comparison
    /// mode, else the only one.
    pub fn main_lane(&self) -> Option<&LaneSnapshot> {
        self.lanes().last()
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

/// Particles that the maps' point test (Eq. 4, the collision kernel's own inside test) finds
/// inside the ε-offset body.
pub fn count_inside(maps: &BodyMaps, positions: &[glam::Vec3]) -> usize {
    positions
        .iter()
        .filter(|&&p| crate::collide::is_inside(maps, p))
        .count()
}
