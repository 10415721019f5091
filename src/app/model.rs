//! The viewer's state without any drawing: the loaded avatar and garment, the baked maps, the
//! simulation, persisted settings, and the [`Command`]s the UI sends to change them.
//!
//! Every fallible command leaves the current scene as it was and records a message in
//! [`Model::error`] for the UI to show.

use crate::collide::maps::{BodyMaps, FAR};
use crate::collide::Side;
use crate::gpu::bake::GpuBaker;
use crate::gpu::render::{OrbitCamera, RenderOptions};
use crate::gpu::Gpu;
use crate::mesh::TriMesh;
use crate::params::SimParams;
use crate::scene::GarmentSpec;
use crate::sim::{FrameStats, Simulation};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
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
}

/// Per-frame timings kept for the stats plot.
#[derive(Debug, Clone, Copy, Default)]
pub struct FrameSample {
    /// Collision + response, ms.
    pub collision_ms: f64,
    /// Cloth solver, ms.
    pub cloth_ms: f64,
    /// CPU time to record and submit the frame's drawing, ms.
    pub render_ms: f64,
    /// Wall time between frames, ms.
    pub frame_ms: f64,
}

/// The loaded scene and the simulation.
pub struct Model {
    /// Persisted settings (the UI edits `settings.params` and sends [`Command::SetParams`]).
    pub settings: Settings,
    /// The body.
    pub body: TriMesh,
    /// Label of the body's source.
    pub avatar_label: String,
    /// The garment being simulated.
    pub garment: GarmentSpec,
    /// The simulation (None when there is no cloth yet).
    pub sim: Option<Simulation>,
    /// The maps the simulation uses.
    pub maps: Option<BodyMaps>,
    /// Last bake time, ms.
    pub bake_ms: f64,
    /// Bumped on every re-bake (debug textures rebuild when it changes).
    pub maps_revision: u64,
    /// Bumped when the avatar changes (the renderer re-uploads it).
    pub avatar_revision: u64,
    /// Simulating continuously.
    pub playing: bool,
    /// Stats of the last simulated frame.
    pub last_frame: FrameStats,
    /// Particles inside the body by the maps' test at the last frame.
    pub penetrations: usize,
    /// Recent frame samples, oldest first.
    pub history: VecDeque<FrameSample>,
    /// The latest error to show, with when it happened.
    pub error: Option<(String, Instant)>,
    /// The 3D camera.
    pub camera: OrbitCamera,
    /// The camera should be re-framed on the scene at the next draw.
    pub frame_camera: bool,
    baker: GpuBaker,
    baked_with: (f32, u32),
}

/// Number of frames kept in [`Model::history`].
pub const HISTORY: usize = 300;

impl Model {
    /// Loads the saved avatar and garment (falling back to the defaults, then to a sphere and a
    /// sheet, so the viewer always opens).
    pub fn new(
        gpu: &Gpu,
        settings: Settings,
        avatar: Option<PathBuf>,
        garment: Option<GarmentSpec>,
    ) -> anyhow::Result<Model> {
        let baker = GpuBaker::new(gpu)?;
        let mut m = Model {
            body: TriMesh::default(),
            avatar_label: String::new(),
            garment: GarmentSpec::Sheet { particles: 2400 },
            sim: None,
            maps: None,
            bake_ms: 0.0,
            maps_revision: 0,
            avatar_revision: 0,
            playing: true,
            last_frame: FrameStats::default(),
            penetrations: 0,
            history: VecDeque::with_capacity(HISTORY),
            error: None,
            camera: OrbitCamera::default(),
            frame_camera: true,
            baker,
            baked_with: (f32::NAN, 0),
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

    /// Applies one command; errors are reported, the scene stays as it was.
    pub fn apply(&mut self, gpu: &Gpu, command: Command) {
        let r = match command {
            Command::OpenAvatar(path) => self.load_avatar(gpu, path.as_deref()).and_then(|_| {
                let g = self.garment.clone();
                self.load_garment(&g)
            }),
            Command::OpenGarment(spec) => self.load_garment(&spec),
            Command::Play => {
                self.playing = true;
                Ok(())
            }
            Command::Pause => {
                self.playing = false;
                Ok(())
            }
            Command::Step => {
                self.playing = false;
                self.step(0.0);
                Ok(())
            }
            Command::Reset => {
                if let Some(s) = &mut self.sim {
                    s.reset();
                }
                self.history.clear();
                Ok(())
            }
            Command::SetParams(p) => self.set_params(gpu, p),
        };
        if let Err(e) = r {
            self.report(format!("{e:#}"));
        }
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
        self.body = body;
        self.avatar_label = label;
        self.maps = Some(maps);
        self.maps_revision += 1;
        self.avatar_revision += 1;
        self.sim = None;
        self.frame_camera = true;
        Ok(())
    }

    fn load_garment(&mut self, spec: &GarmentSpec) -> anyhow::Result<()> {
        let maps = self
            .maps
            .clone()
            .ok_or_else(|| anyhow::anyhow!("no avatar loaded"))?;
        let (cloth, weld) = crate::scene::build_cloth(spec, &self.body, &self.settings.params)?;
        if cloth.is_empty() {
            anyhow::bail!("garment {spec} has no particles");
        }
        let mut sim = Simulation::new(cloth, maps, self.settings.params.clone());
        sim.weld = weld;
        self.sim = Some(sim);
        self.garment = spec.clone();
        self.settings.garment = Some(spec.to_string());
        self.history.clear();
        Ok(())
    }

    fn set_params(&mut self, gpu: &Gpu, params: SimParams) -> anyhow::Result<()> {
        let params = params.clamped();
        let rebake = (params.epsilon_m, params.map_size) != self.baked_with;
        let respace = params.particle_spacing_m != self.settings.params.particle_spacing_m;
        self.settings.params = params.clone();
        if rebake {
            let t0 = Instant::now();
            let maps = self
                .baker
                .bake(gpu, &self.body, params.epsilon_m, params.map_size)?;
            self.bake_ms = t0.elapsed().as_secs_f64() * 1e3;
            self.baked_with = (params.epsilon_m, params.map_size);
            if let Some(s) = &mut self.sim {
                s.set_maps(maps.clone());
            }
            self.maps = Some(maps);
            self.maps_revision += 1;
        }
        if respace && matches!(self.garment, GarmentSpec::Pattern(_)) {
            let g = self.garment.clone();
            self.load_garment(&g)?;
        }
        if let Some(s) = &mut self.sim {
            s.set_params(params);
        }
        Ok(())
    }

    /// Simulates one frame and records its stats; `frame_ms` is the wall time since the last.
    pub fn step(&mut self, frame_ms: f64) {
        let Some(sim) = &mut self.sim else { return };
        let fs = sim.step_frame();
        let diverged = sim.cloth.has_nan();
        self.penetrations = self
            .maps
            .as_ref()
            .map(|m| count_inside(m, &sim.cloth.pos))
            .unwrap_or(0);
        self.last_frame = fs;
        if diverged {
            self.playing = false;
            self.report(
                "the cloth diverged (NaN): reset, or lower the time step / stiffness".into(),
            );
        }
        if self.history.len() >= HISTORY {
            self.history.pop_front();
        }
        self.history.push_back(FrameSample {
            collision_ms: fs.collision_ms,
            cloth_ms: fs.cloth_ms,
            render_ms: 0.0,
            frame_ms,
        });
    }
}

/// Particles that the maps' point test (§2.4 steps 1–3) finds inside the ε-offset body.
pub fn count_inside(maps: &BodyMaps, positions: &[glam::Vec3]) -> usize {
    let aabb = maps.frame.aabb();
    positions
        .iter()
        .filter(|&&p| {
            if !aabb.contains(p) {
                return false;
            }
            [Side::Front, Side::Back].iter().all(|&side| {
                let i = maps.frame.to_side_image(p, side, maps.size);
                let z = maps.depth_at(side, i.x.floor() as i32, i.y.floor() as i32);
                z < FAR && z <= i.z
            })
        })
        .count()
}
