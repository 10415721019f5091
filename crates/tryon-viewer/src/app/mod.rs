//! The desktop viewer: a winit 0.30 window, wgpu surface, the scene renderer and egui panels.
//!
//! Logic and drawing are separate: [`worker`] simulates on its own thread and publishes
//! snapshots; [`model::Model`] holds the scene, talks to the worker and applies
//! [`model::Command`]s; [`ui`] draws the panels and returns commands; this file is the shell
//! (events, surface, frame pacing, screenshots). Each simulation is rendered into its own
//! texture ([`LaneView`]) that egui shows in the 3D view, one or two side by side.
//!
//! The loop always waits for events (`ControlFlow::Wait`): the worker wakes it with a user event
//! when it publishes a frame, so the UI redraws at the simulation's rate or on input, and
//! sleeps when the simulation is paused or at rest.

pub mod model;
pub mod os;
pub mod picture;
pub mod script;
pub mod timing;
pub mod ui;
pub mod worker;

use crate::gpu::render::{supported_samples, RenderTargets, SceneRenderer, OFFSCREEN_FORMAT};
use crate::gpu::ui_paint::{Screen, UiPainter};
use crate::gpu::{render::ClothDraw, Gpu};
use crate::scene::GarmentSpec;
use anyhow::Context as _;
use model::{Model, Settings};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::window::{Window, WindowId};

/// How to start the viewer.
#[derive(Debug, Clone, Default)]
pub struct AppOptions {
    /// Avatar to open (None: the last one, else the bundled mannequin).
    pub avatar: Option<PathBuf>,
    /// Garment to drape (None: the last one, else the bundled default garment).
    pub garment: Option<GarmentSpec>,
    /// Quit after this long (tests and screenshots); also read from `TRYON_EXIT_AFTER_S`.
    pub exit_after: Option<Duration>,
    /// Allow the event loop off the main thread (X11/Wayland only; for tests).
    pub any_thread: bool,
    /// Initial window size in logical pixels (default 1600 × 960).
    pub window_size: Option<(u32, u32)>,
    /// Take one screenshot (as the button does) this long after start; also read from
    /// `TRYON_SCREENSHOT_AFTER_S`.
    pub screenshot_after: Option<Duration>,
    /// Run this script of UI actions ([`script`]); also read from `TRYON_SCRIPT`.
    pub script: Option<PathBuf>,
}

/// What the simulation thread sends the event loop.
#[derive(Debug, Clone, Copy)]
pub enum UserEvent {
    /// A new snapshot is ready.
    Snapshot,
}

fn env_seconds(name: &str) -> Option<Duration> {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s > 0.0)
        .map(Duration::from_secs_f64)
}

/// `TRYON_WINDOW_SIZE=WIDTHxHEIGHT` (logical pixels), e.g. `1280x720`.
fn env_window_size() -> Option<(u32, u32)> {
    let v = std::env::var("TRYON_WINDOW_SIZE").ok()?;
    let (w, h) = v.trim().split_once(['x', 'X'])?;
    let (w, h) = (w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?);
    if (1..=16384).contains(&w) && (1..=16384).contains(&h) {
        Some((w, h))
    } else {
        eprintln!("tryon: ignoring TRYON_WINDOW_SIZE={v}: each side must be 1..=16384");
        None
    }
}

/// Opens the viewer window and runs until it is closed.
///
/// Fails with a clear message (instead of winit's panic) when there is no display, pointing to
/// the headless commands.
pub fn run(opts: AppOptions) -> anyhow::Result<()> {
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        anyhow::bail!(
            "no display: neither DISPLAY nor WAYLAND_DISPLAY is set, so the viewer cannot open a \
             window. Use the headless commands instead, e.g. `tryon drape --screenshot out.png`, \
             `tryon compare --out cmp.png`, `tryon bake --out maps/` (see `tryon --help`), or \
             run under a virtual display: `Xvfb :99 & DISPLAY=:99 tryon`"
        );
    }
    os::keep_freed_memory();
    let mut builder = EventLoop::<UserEvent>::with_user_event();
    #[cfg(all(unix, not(target_os = "macos")))]
    if opts.any_thread {
        use winit::platform::wayland::EventLoopBuilderExtWayland;
        use winit::platform::x11::EventLoopBuilderExtX11;
        EventLoopBuilderExtX11::with_any_thread(&mut builder, true);
        EventLoopBuilderExtWayland::with_any_thread(&mut builder, true);
    }
    let event_loop = builder
        .build()
        .context("could not start the window event loop")?;
    event_loop.set_control_flow(ControlFlow::Wait);
    let exit_after = opts
        .exit_after
        .or_else(|| env_seconds("TRYON_EXIT_AFTER_S"));
    let shot_after = opts
        .screenshot_after
        .or_else(|| env_seconds("TRYON_SCREENSHOT_AFTER_S"));
    let script = match opts
        .script
        .clone()
        .or_else(|| std::env::var_os("TRYON_SCRIPT").map(PathBuf::from))
    {
        Some(p) => Some(script::Script::load(&p)?),
        None => None,
    };
    let proxy = event_loop.create_proxy();
    let mut app = App {
        script,
        opts,
        exit_at: exit_after.map(|d| Instant::now() + d),
        screenshot_at: shot_after.map(|d| Instant::now() + d),
        proxy,
        win: None,
        error: None,
    };
    event_loop
        .run_app(&mut app)
        .context("the window event loop failed")?;
    if let Some(w) = app.win.as_ref() {
        if w.timing.mode != timing::TimingMode::Off {
            // the first redraws compile shaders and upload the scene: leave them out
            eprint!("{}", w.timing.summary(5));
        }
    }
    match app.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

struct App {
    /// The script to hand to the window once it exists.
    script: Option<script::Script>,
    opts: AppOptions,
    exit_at: Option<Instant>,
    screenshot_at: Option<Instant>,
    proxy: winit::event_loop::EventLoopProxy<UserEvent>,
    win: Option<WindowState>,
    error: Option<anyhow::Error>,
}

/// How the lanes' pictures reach the window.
///
/// egui's shader costs lavapipe about 0.3 µs of CPU per fragment (it runs both sides of the
/// shader's branches, including the manual-filtering path with integer modulo), so drawing a
/// 1000 × 720 picture as an egui image cost about 230 ms of rasteriser CPU a frame. When the
/// surface allows it the picture is instead copied into the swapchain image (a memcpy) before
/// egui draws the panels over it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct LaneFormats {
    /// Storage format of the lane textures (gamma-encoded bytes: what egui and the surface
    /// expect).
    storage: wgpu::TextureFormat,
    /// Format the scene renders through (the sRGB view of `storage`: shaders output linear).
    render: wgpu::TextureFormat,
    /// Lanes are copied into the surface (else egui draws them as images).
    direct: bool,
}

impl LaneFormats {
    fn for_surface(format: wgpu::TextureFormat, copy_dst: bool) -> LaneFormats {
        let storage = format.remove_srgb_suffix();
        let render = storage.add_srgb_suffix();
        if render != storage {
            LaneFormats {
                storage,
                render,
                direct: copy_dst,
            }
        } else {
            // no sRGB twin (e.g. a 10-bit surface): render to RGBA8 and let egui draw it
            LaneFormats {
                storage: wgpu::TextureFormat::Rgba8Unorm,
                render: OFFSCREEN_FORMAT,
                direct: false,
            }
        }
    }
}

/// One simulation's image: its own renderer (own cloth buffers) drawing into a texture that is
/// copied into the window (or, where the surface cannot be copied to, shown by egui).
struct LaneView {
    renderer: SceneRenderer,
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    targets: RenderTargets,
    tex_id: egui::TextureId,
    avatar_revision: u64,
    /// The snapshot revision and the colouring (strain on, garment colour) of the cloth on the
    /// GPU.
    snapshot_revision: (u64, bool, Option<[u8; 3]>),
    /// What the texture holds now (camera, options, size); None: must render.
    drawn: Option<(
        crate::gpu::render::OrbitCamera,
        crate::gpu::render::RenderOptions,
        (u32, u32),
    )>,
}

impl LaneView {
    fn new(
        gpu: &Gpu,
        egui_renderer: &mut UiPainter,
        formats: LaneFormats,
        samples: u32,
        (w, h): (u32, u32),
    ) -> anyhow::Result<LaneView> {
        let renderer = SceneRenderer::new(gpu, formats.render, samples)?;
        let (texture, view, targets) = Self::textures(gpu, formats, samples, w, h);
        let tex_id = egui_renderer.register_native_texture(
            gpu,
            &Self::egui_view(&texture),
            wgpu::FilterMode::Linear,
        );
        Ok(LaneView {
            renderer,
            texture,
            view,
            targets,
            tex_id,
            avatar_revision: u64::MAX,
            snapshot_revision: (u64::MAX, false, None),
            drawn: None,
        })
    }

    fn textures(
        gpu: &Gpu,
        formats: LaneFormats,
        samples: u32,
        w: u32,
        h: u32,
    ) -> (wgpu::Texture, wgpu::TextureView, RenderTargets) {
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("lane colour"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: formats.storage,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[formats.render],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("lane colour (sRGB view)"),
            format: Some(formats.render),
            ..Default::default()
        });
        let targets = RenderTargets::new(gpu, formats.render, samples, w, h);
        (texture, view, targets)
    }

    /// The view egui samples: the stored bytes without sRGB decoding, because egui works on
    /// gamma-encoded colours (sampling the sRGB view would hand it linear values: too dark).
    fn egui_view(texture: &wgpu::Texture) -> wgpu::TextureView {
        texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("lane colour for egui"),
            ..Default::default()
        })
    }

    fn resize(
        &mut self,
        gpu: &Gpu,
        egui_renderer: &mut UiPainter,
        formats: LaneFormats,
        (w, h): (u32, u32),
    ) {
        if (self.texture.width(), self.texture.height()) == (w, h) {
            return;
        }
        let (texture, view, targets) =
            Self::textures(gpu, formats, self.renderer.sample_count(), w, h);
        egui_renderer.update_native_texture(
            gpu,
            &Self::egui_view(&texture),
            wgpu::FilterMode::Linear,
            self.tex_id,
        );
        self.texture = texture;
        self.view = view;
        self.targets = targets;
        self.drawn = None;
    }
}

/// Copies a lane's picture into `dst` with its top-left corner at pixel (`x`, `y`), clipped
/// to `dst`.
fn copy_lane(
    encoder: &mut wgpu::CommandEncoder,
    src: &wgpu::Texture,
    dst: &wgpu::Texture,
    x: u32,
    y: u32,
) {
    let w = src.width().min(dst.width().saturating_sub(x));
    let h = src.height().min(dst.height().saturating_sub(y));
    if w == 0 || h == 0 {
        return;
    }
    encoder.copy_texture_to_texture(
        wgpu::TexelCopyTextureInfo {
            texture: src,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyTextureInfo {
            texture: dst,
            mip_level: 0,
            origin: wgpu::Origin3d { x, y, z: 0 },
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
}

/// Everything that exists once the window does.
struct WindowState {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: Gpu,
    lanes: Vec<LaneView>,
    lane_formats: LaneFormats,
    samples: u32,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: UiPainter,
    model: Model,
    ui: ui::UiState,
    last_frame: Instant,
    last_save: Instant,
    saved: Settings,
    repaint_at: Option<Instant>,
    frame_times: std::collections::VecDeque<Instant>,
    /// Redraw phases and counters (`TRYON_TIMING` prints them).
    timing: timing::FrameTimes,
    /// `TRYON_SPIN_DEG_PER_S`: the camera turns by itself at this rate (benchmarks: every
    /// redraw re-renders the scene, as while the user orbits).
    spin_deg_per_s: Option<f32>,
    /// Scripted input ([`script`]), while it runs.
    script: Option<script::Script>,
    /// The script asked to close the viewer.
    quit: bool,
}

/// What the first phases of a redraw measured, for the timing record.
struct FrameStart {
    now: Instant,
    interval: Option<Duration>,
    cpu_ms: [f64; 4],
    wait_ms: [f64; 4],
    poll_ms: f64,
    ui_ms: f64,
    t_render: Instant,
    scene_passes: u32,
    draping: bool,
}

/// A screenshot to take at the end of this redraw: to this file (None: named after the time)
/// and of the whole window or the 3D view only.
struct ShotRequest {
    path: Option<PathBuf>,
    window: bool,
}

impl WindowState {
    fn new(
        event_loop: &ActiveEventLoop,
        opts: &AppOptions,
        proxy: winit::event_loop::EventLoopProxy<UserEvent>,
    ) -> anyhow::Result<WindowState> {
        let (w, h) = opts
            .window_size
            .or_else(env_window_size)
            .unwrap_or((1600, 960));
        let attrs = Window::default_attributes()
            .with_title("tryon: image-space cloth–body collision")
            .with_inner_size(winit::dpi::LogicalSize::new(w, h));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .context("could not create the window")?,
        );
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(
                Box::new(event_loop.owned_display_handle()),
            ));
        let surface = instance
            .create_surface(window.clone())
            .context("could not create a drawing surface for the window")?;
        let gpu = Gpu::from_instance(instance, Some(&surface))?;
        eprintln!("tryon: GPU {}", gpu.describe());
        let caps = surface.get_capabilities(&gpu.adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .context("the window surface offers no colour format")?;
        let size = window.inner_size();
        let present_mode = if caps.present_modes.contains(&wgpu::PresentMode::AutoVsync) {
            wgpu::PresentMode::AutoVsync
        } else {
            wgpu::PresentMode::Fifo
        };
        let lane_formats =
            LaneFormats::for_surface(format, caps.usages.contains(wgpu::TextureUsages::COPY_DST));
        let config = wgpu::SurfaceConfiguration {
            usage: if lane_formats.direct {
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_DST
            } else {
                wgpu::TextureUsages::RENDER_ATTACHMENT
            },
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&gpu.device, &config);
        let fresh = Settings::path().is_none_or(|p| !p.exists());
        let (mut settings, settings_warnings) = Settings::load();
        if fresh && gpu.adapter.get_info().device_type == wgpu::DeviceType::Cpu {
            // 4× MSAA multiplies lavapipe's scene cost about five times (110 vs 21 ms of
            // rasteriser CPU at 1000 × 720): off by default on software adapters
            settings.msaa = false;
        }
        let samples = if settings.msaa {
            supported_samples(&gpu, lane_formats.render, 4)
        } else {
            1
        };
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            window.theme(),
            Some(gpu.max_texture_side() as usize),
        );
        let egui_renderer = UiPainter::new(&gpu, format);
        let saved = settings.clone();
        let mut ui = ui::UiState::default();
        ui.lanes_direct = lane_formats.direct;
        let proxy = std::sync::Mutex::new(proxy);
        let wake: model::Wake = Arc::new(move || {
            if let Ok(p) = proxy.lock() {
                let _ = p.send_event(UserEvent::Snapshot);
            }
        });
        let mut model = Model::new(
            &gpu,
            settings,
            opts.avatar.clone(),
            opts.garment.clone(),
            wake,
        )?;
        if !settings_warnings.is_empty() {
            model.notify(settings_warnings.join("; "));
        }
        Ok(WindowState {
            window,
            surface,
            config,
            gpu,
            lanes: Vec::new(),
            lane_formats,
            samples,
            egui_ctx,
            egui_state,
            egui_renderer,
            model,
            ui,
            last_frame: Instant::now(),
            last_save: Instant::now(),
            saved,
            repaint_at: None,
            frame_times: std::collections::VecDeque::new(),
            timing: timing::FrameTimes::new(timing::TimingMode::from_env()),
            spin_deg_per_s: std::env::var("TRYON_SPIN_DEG_PER_S")
                .ok()
                .and_then(|s| s.parse::<f32>().ok())
                .filter(|v| v.is_finite() && *v != 0.0),
            script: None,
            quit: false,
        })
    }

    fn resize(&mut self, width: u32, height: u32) {
        if width == 0 || height == 0 {
            return;
        }
        self.config.width = width;
        self.config.height = height;
        self.surface.configure(&self.gpu.device, &self.config);
    }

    /// One redraw, in named phases: **input** (the simulation's newest snapshot, finished
    /// background jobs, window and script events) → **commands** (the panels, which only read the
    /// model, say what to change) → **apply** (the model changes) → **upload** (lanes sized to
    /// their rects, avatar and cloth to the GPU, camera framed) → **draw** (the lanes' scene
    /// passes where something changed, then the panels) → **present** (and a screenshot when one
    /// was asked for).
    fn redraw(&mut self) -> anyhow::Result<()> {
        let now = Instant::now();
        let (interval, cpu_ms, wait_ms) = self.timing.start(now);
        let t_poll = Instant::now();
        let (raw, actions, draping) = self.input(now, interval);
        let poll_ms = t_poll.elapsed().as_secs_f64() * 1e3;
        if actions.press.is_some() {
            self.ui.press = actions.press.clone();
        }
        if actions.window_shot.is_some() {
            // a scripted picture of the window shows the app, not the previous picture's
            // "screenshot saved" notice (the panels are drawn below, after this)
            self.model.info = None;
        }
        let (out, cmds) = self.commands(raw, actions.focus.clone());
        self.apply(cmds, &actions);
        let ui_ms = t_poll.elapsed().as_secs_f64() * 1e3 - poll_ms;
        let t_render = Instant::now();
        let ppp = out.pixels_per_point;
        if let Err(e) = self.upload(ppp) {
            // egui insists its texture changes are applied or cleared before they are dropped
            let mut out = out;
            out.textures_delta.clear();
            return Err(e);
        }
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame encoder"),
            });
        let scene_passes = self.draw_scenes(&mut encoder);
        let shot = self
            .model
            .screenshot
            .take()
            .map(|path| ShotRequest {
                path,
                window: self.model.settings.screenshot_panels,
            })
            .or(actions.window_shot.map(|p| ShotRequest {
                path: Some(p),
                window: true,
            }));
        self.draw_panels_and_present(
            out,
            encoder,
            shot,
            FrameStart {
                now,
                interval,
                cpu_ms,
                wait_ms,
                poll_ms,
                ui_ms,
                t_render,
                scene_passes,
                draping,
            },
        )
    }

    /// Input phase: frame rate, turntable, the model's news (snapshot, jobs), the window's
    /// events and the script's for egui.
    fn input(
        &mut self,
        now: Instant,
        interval: Option<Duration>,
    ) -> (egui::RawInput, script::Actions, bool) {
        if let Some(d) = interval {
            if let Some(rate) = self.spin_deg_per_s {
                self.model
                    .camera
                    .orbit(-rate.to_radians() * d.as_secs_f32() / 0.008, 0.0);
            }
            self.model.turn(d);
        }
        self.last_frame = now;
        // frames per second over the last two seconds of redraws
        self.frame_times.push_back(now);
        while self
            .frame_times
            .front()
            .is_some_and(|t| now - *t > Duration::from_secs(2))
        {
            self.frame_times.pop_front();
        }
        if let (Some(first), n) = (self.frame_times.front(), self.frame_times.len()) {
            let span = (now - *first).as_secs_f64();
            self.ui.fps = if n > 1 && span > 0.0 {
                (n - 1) as f64 / span
            } else {
                0.0
            };
        }
        self.model.poll();
        let draping = self.model.simulating();
        self.timing.stamp_render(&mut self.model.history);
        let mut raw = self.egui_state.take_egui_input(&self.window);
        let actions = match &mut self.script {
            Some(s) => {
                let a = s.frame(&self.model, &self.ui);
                if s.done() {
                    self.script = None;
                }
                a
            }
            None => script::Actions::default(),
        };
        if self.script.is_some() {
            // scripted keys go to this window even where no window manager gives it focus
            raw.focused = true;
        }
        if !actions.events.is_empty() {
            raw.events
                .push(egui::Event::ModifiersChanged(actions.modifiers));
            raw.events.extend(actions.events.iter().cloned());
        }
        (raw, actions, draping)
    }

    /// Commands phase: the panels read the model and return what to change.
    fn commands(
        &mut self,
        raw: egui::RawInput,
        focus: Option<String>,
    ) -> (egui::FullOutput, Vec<model::Command>) {
        if focus.is_some() {
            self.ui.focus_request = focus;
        }
        let (model, st) = (&self.model, &mut self.ui);
        let mut cmds = Vec::new();
        let out = self
            .egui_ctx
            .run_ui(raw, |ui| cmds = ui::draw(ui, model, st));
        self.egui_state
            .handle_platform_output(&self.window, out.platform_output.clone());
        (out, cmds)
    }

    /// Apply phase: the panels' commands, then the script's; the script's state files.
    fn apply(&mut self, cmds: Vec<model::Command>, actions: &script::Actions) {
        for c in cmds {
            self.model.apply(c);
        }
        // a state file says what was there before the script's next command
        for (path, ids) in &actions.state {
            let text =
                serde_json::to_string_pretty(&script::state_json(&self.model, &self.ui, ids))
                    .unwrap_or_default();
            if let Err(e) = std::fs::write(path, text) {
                self.model
                    .report(format!("script: cannot write {}: {e}", path.display()));
            }
        }
        for c in actions.commands.iter().cloned() {
            self.model.apply(c);
        }
        if actions.quit {
            self.quit = true;
        }
        if self.script.is_some() {
            // a running script waits on the clock, not on input
            self.window.request_redraw();
        }
    }

    /// Upload phase: one lane view per simulation, sized to its rect; the avatar and the newest
    /// cloth on the GPU; the camera framed on what is there when asked.
    fn upload(&mut self, ppp: f32) -> anyhow::Result<()> {
        // MSAA toggle: rebuild the lane renderers
        let want = if self.model.settings.msaa {
            supported_samples(&self.gpu, self.lane_formats.render, 4)
        } else {
            1
        };
        if want != self.samples {
            self.samples = want;
            for l in self.lanes.drain(..) {
                self.egui_renderer.free_texture(&l.tex_id);
            }
        }
        let px = |r: &egui::Rect| {
            (
                ((r.width() * ppp).round() as u32).clamp(1, self.gpu.max_texture_side()),
                ((r.height() * ppp).round() as u32).clamp(1, self.gpu.max_texture_side()),
            )
        };
        let sizes: Vec<(u32, u32)> = self.ui.lane_rects.iter().map(px).collect();
        let wanted = self.model.lanes().len().max(1);
        if self.lanes.len() > wanted {
            for l in self.lanes.drain(wanted..) {
                self.egui_renderer.free_texture(&l.tex_id);
            }
        }
        while self.lanes.len() < wanted {
            let size = sizes.get(self.lanes.len()).copied().unwrap_or((64, 64));
            let l = LaneView::new(
                &self.gpu,
                &mut self.egui_renderer,
                self.lane_formats,
                self.samples,
                size,
            )?;
            self.lanes.push(l);
        }
        for (i, l) in self.lanes.iter_mut().enumerate() {
            if let Some(&size) = sizes.get(i) {
                l.resize(&self.gpu, &mut self.egui_renderer, self.lane_formats, size);
            }
        }
        self.ui.lane_textures = self.lanes.iter().map(|l| l.tex_id).collect();
        if self.model.frame_camera && !self.model.body.triangles.is_empty() {
            let aspect = sizes
                .first()
                .map(|s| s.0 as f32 / s.1.max(1) as f32)
                .unwrap_or(1.0);
            // what is there: the avatar and the cloth of every simulation
            let mut b = self.model.body.aabb();
            for l in self.model.lanes() {
                let c = crate::mesh::Aabb::from_points(l.positions.iter());
                if c.is_valid() {
                    b.grow(c.min);
                    b.grow(c.max);
                }
            }
            self.model.camera.frame(&b, aspect);
            self.model.frame_camera = false;
        }
        let revision = self.model.snapshot.as_ref().map(|s| s.revision);
        for (i, l) in self.lanes.iter_mut().enumerate() {
            if l.avatar_revision != self.model.avatar_revision {
                l.renderer.set_avatar(&self.gpu, Some(&self.model.body));
                l.avatar_revision = self.model.avatar_revision;
                self.timing.avatar_uploads += 1;
                l.drawn = None;
            }
            let r = &self.model.settings.render;
            let rev = (revision.unwrap_or(u64::MAX - 1), r.strain, r.cloth_color);
            if l.snapshot_revision != rev {
                l.snapshot_revision = rev;
                let lane = self.model.lanes().get(i);
                l.renderer
                    .set_cloth_tints(lane.map(|c| cloth_tints(c, r)).unwrap_or_default());
                let cloth = lane.map(|c| ClothDraw {
                    positions: &c.positions,
                    triangles: &c.triangles,
                    colliding: &c.in_contact,
                });
                l.renderer.set_cloth(&self.gpu, cloth);
                self.timing.cloth_uploads += 1;
                l.drawn = None;
            }
        }
        Ok(())
    }

    /// Draw phase, scenes: each lane's scene pass, only where the picture changed.
    fn draw_scenes(&mut self, encoder: &mut wgpu::CommandEncoder) -> u32 {
        let mut scene_passes = 0u32;
        for l in self.lanes.iter_mut() {
            // the texture keeps its picture: draw only when something in it changed
            let key = (
                self.model.camera,
                self.model.settings.render,
                (l.texture.width(), l.texture.height()),
            );
            if l.drawn.as_ref() == Some(&key) {
                continue;
            }
            l.drawn = Some(key);
            scene_passes += 1;
            l.renderer.render(
                &self.gpu,
                encoder,
                &l.view,
                &l.targets,
                &self.model.camera,
                &self.model.settings.render,
                None,
            );
        }
        scene_passes
    }

    /// Draw phase, panels, then the present phase: tessellates egui, composes the lanes and the
    /// panels into the swapchain image (and a window screenshot), presents, records the timings,
    /// saves a screenshot, paces the next redraw and persists the settings.
    fn draw_panels_and_present(
        &mut self,
        out: egui::FullOutput,
        mut encoder: wgpu::CommandEncoder,
        shot: Option<ShotRequest>,
        start: FrameStart,
    ) -> anyhow::Result<()> {
        let FrameStart {
            now,
            interval,
            cpu_ms,
            wait_ms,
            poll_ms,
            ui_ms,
            t_render,
            scene_passes,
            draping,
        } = start;
        let ppp = out.pixels_per_point;
        let record_ms = t_render.elapsed().as_secs_f64() * 1e3;
        let gpu_diag = self.timing.mode == timing::TimingMode::Gpu;
        let mut gpu_scene_ms = 0.0;
        if gpu_diag {
            // diagnostic only: the scene passes alone, waited for
            let c = timing::CpuSample::now();
            self.gpu.queue.submit([encoder.finish()]);
            self.gpu.wait()?;
            gpu_scene_ms = timing::CpuSample::now().since_ms(&c).0[1];
            encoder = self
                .gpu
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("egui encoder"),
                });
        }
        let t_tess = Instant::now();
        let prims = self.egui_ctx.tessellate(out.shapes, ppp);
        // epaint panics (debug builds) when a TexturesDelta is dropped unconsumed: the painter
        // drains it (freeing before this frame's draw is safe: egui no longer references them)
        let mut textures = out.textures_delta;
        self.egui_renderer.update_textures(&self.gpu, &mut textures);
        let t_acquire = Instant::now();
        let tess_ms = (t_acquire - t_tess).as_secs_f64() * 1e3;
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.gpu.device, &self.config);
                self.window.request_redraw();
                return Ok(());
            }
            _ => {
                self.window.request_redraw();
                return Ok(());
            }
        };
        let acquire_ms = t_acquire.elapsed().as_secs_f64() * 1e3;
        let view = frame
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        let screen = Screen {
            size_px: [self.config.width, self.config.height],
            pixels_per_point: ppp,
        };
        self.egui_renderer.prepare(&self.gpu, &prims, &screen);
        let window_shot = shot.as_ref().filter(|s| s.window).map(|_| {
            self.gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("window screenshot"),
                size: wgpu::Extent3d {
                    width: self.config.width,
                    height: self.config.height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: self.config.format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::COPY_SRC
                    | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            })
        });
        let shot_view = window_shot
            .as_ref()
            .map(|t| t.create_view(&wgpu::TextureViewDescriptor::default()));
        let lane_origins: Vec<(u32, u32)> = self
            .ui
            .lane_rects
            .iter()
            .map(|r| {
                (
                    (r.min.x * ppp).round().max(0.0) as u32,
                    (r.min.y * ppp).round().max(0.0) as u32,
                )
            })
            .collect();
        let targets = std::iter::once((&view, &frame.texture))
            .chain(shot_view.as_ref().zip(window_shot.as_ref()));
        for (target, target_texture) in targets {
            let load = if self.lane_formats.direct {
                // clear, then the lanes' pictures copied in, then egui's panels over them
                drop(encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("window clear"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: target,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                }));
                for (l, &(x, y)) in self.lanes.iter().zip(&lane_origins) {
                    copy_lane(&mut encoder, &l.texture, target_texture, x, y);
                }
                wgpu::LoadOp::Load
            } else {
                wgpu::LoadOp::Clear(wgpu::Color::BLACK)
            };
            let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("egui pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load,
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let mut pass = pass.forget_lifetime();
            self.egui_renderer.render(&mut pass, &screen);
        }
        let c_submit = if gpu_diag {
            timing::CpuSample::now()
        } else {
            timing::CpuSample::default()
        };
        self.gpu.queue.submit([encoder.finish()]);
        let mut gpu_egui_ms = 0.0;
        if gpu_diag {
            self.gpu.wait()?;
            gpu_egui_ms = timing::CpuSample::now().since_ms(&c_submit).0[1];
        }
        let t_present = Instant::now();
        self.window.pre_present_notify();
        self.gpu.queue.present(frame);
        let render_ms = t_render.elapsed().as_secs_f64() * 1e3;
        let present_ms = t_present.elapsed().as_secs_f64() * 1e3;
        self.timing.push(timing::FrameRecord {
            interval_ms: interval.map(|d| d.as_secs_f64() * 1e3).unwrap_or(0.0),
            poll_ms,
            ui_ms,
            record_ms,
            tess_ms,
            acquire_ms,
            gpu_scene_ms,
            gpu_egui_ms,
            present_ms,
            total_ms: now.elapsed().as_secs_f64() * 1e3,
            scene_passes,
            cpu_ms,
            wait_ms,
            draping,
        });
        self.timing.last_render_ms = render_ms;
        self.timing.stamp_render(&mut self.model.history);
        self.model.redraw_ms = now.elapsed().as_secs_f64() * 1e3;
        if let Some(shot) = shot {
            match self.save_screenshot(window_shot.as_ref(), shot.path) {
                Ok(p) => self
                    .model
                    .notify(format!("screenshot saved to {}", p.display())),
                Err(e) => self.model.report(format!("screenshot failed: {e:#}")),
            }
            self.window.request_redraw();
        }
        // pacing: the worker's user events drive redraws while it simulates; egui asks for
        // its own animations
        let delay = out
            .viewport_output
            .get(&egui::ViewportId::ROOT)
            .map(|v| v.repaint_delay)
            .unwrap_or(Duration::MAX);
        self.repaint_at = None;
        if delay.is_zero() || self.spin_deg_per_s.is_some() || self.model.turntable {
            self.window.request_redraw();
        } else if delay < Duration::from_secs(3600) {
            self.repaint_at = Some(Instant::now() + delay);
        }
        // persist settings every few seconds when they changed
        if self.model.settings != self.saved && self.last_save.elapsed() > Duration::from_secs(3) {
            self.model.settings.save();
            self.saved = self.model.settings.clone();
            self.last_save = Instant::now();
        }
        Ok(())
    }

    /// Writes the screenshot PNG: the whole window when `window` is given, else the 3D view's
    /// images (both halves in comparison mode) with their labels burned in.
    fn save_screenshot(
        &mut self,
        window: Option<&wgpu::Texture>,
        path: Option<PathBuf>,
    ) -> anyhow::Result<PathBuf> {
        let img = match window {
            Some(t) => {
                let mut bytes = crate::gpu::read_texture(&self.gpu, t, 4)?;
                if matches!(
                    self.config.format,
                    wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
                ) {
                    for px in bytes.chunks_exact_mut(4) {
                        px.swap(0, 2);
                    }
                }
                for px in bytes.chunks_exact_mut(4) {
                    px[3] = 255;
                }
                image::RgbaImage::from_raw(t.width(), t.height(), bytes)
                    .ok_or_else(|| anyhow::anyhow!("window readback has the wrong size"))?
            }
            None => {
                let mut halves = Vec::new();
                let lanes = self.model.lanes();
                for (i, l) in self.lanes.iter().enumerate() {
                    let mut bytes = crate::gpu::read_texture(&self.gpu, &l.texture, 4)?;
                    if l.texture.format().remove_srgb_suffix() == wgpu::TextureFormat::Bgra8Unorm {
                        for px in bytes.chunks_exact_mut(4) {
                            px.swap(0, 2);
                        }
                    }
                    let mut img =
                        image::RgbaImage::from_raw(l.texture.width(), l.texture.height(), bytes)
                            .ok_or_else(|| anyhow::anyhow!("readback has the wrong size"))?;
                    if let Some(lane) = lanes.get(i) {
                        let acc = lane.accuracy.as_ref();
                        let lines = picture::lane_lines(
                            lane.mode,
                            acc.map(|a| a.contact_distance_mm.std),
                            acc.map(|a| a.penetrating_particles),
                            Some(lane.ms_per_step),
                        );
                        let y = img.height() as i32 - 110;
                        picture::label_box(&mut img, 14, y.max(0), 15.0, &lines);
                    }
                    halves.push(img);
                }
                let mut it = halves.into_iter();
                let first = it
                    .next()
                    .ok_or_else(|| anyhow::anyhow!("nothing is drawn yet"))?;
                it.fold(first, |a, b| picture::side_by_side(&a, &b))
            }
        };
        let path = match path {
            Some(p) => p,
            None => self
                .model
                .settings
                .screenshot_dir
                .join(picture::screenshot_name(
                    &self.model.settings.params,
                    self.model.settings.compare,
                )),
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create the folder {}", dir.display()))?;
        }
        img.save(&path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(path)
    }
}

impl ApplicationHandler<UserEvent> for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.win.is_some() {
            return;
        }
        match WindowState::new(event_loop, &self.opts, self.proxy.clone()) {
            Ok(mut w) => {
                w.script = self.script.take();
                w.window.request_redraw();
                self.win = Some(w);
            }
            Err(e) => {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(w) = &mut self.win else { return };
        let resp = w.egui_state.on_window_event(&w.window, &event);
        match event {
            WindowEvent::CloseRequested => {
                w.model.settings.save();
                event_loop.exit();
            }
            WindowEvent::Resized(size) => {
                w.resize(size.width, size.height);
                w.window.request_redraw();
            }
            WindowEvent::DroppedFile(path) => {
                match ui::command_for_file(path.clone()) {
                    Some(c) => w.model.apply(c),
                    None => w.model.report(format!(
                        "{}: not an avatar (.glb, .gltf, .obj) or a pattern (.json)",
                        path.display()
                    )),
                }
                w.window.request_redraw();
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = w.redraw() {
                    self.error = Some(e);
                    event_loop.exit();
                }
            }
            _ => {
                if resp.repaint {
                    w.window.request_redraw();
                }
            }
        }
    }

    fn user_event(&mut self, _event_loop: &ActiveEventLoop, event: UserEvent) {
        match event {
            UserEvent::Snapshot => {
                if let Some(w) = &self.win {
                    w.window.request_redraw();
                }
            }
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        if let (Some(t), Some(w)) = (self.screenshot_at, &mut self.win) {
            if Instant::now() >= t {
                // the same path as the button and F12
                w.model.apply(model::Command::Screenshot(None));
                w.window.request_redraw();
                self.screenshot_at = None;
            }
        }
        if self.win.as_ref().is_some_and(|w| w.quit) {
            if let Some(w) = &self.win {
                w.model.settings.save();
            }
            event_loop.exit();
            return;
        }
        if let Some(t) = self.exit_at {
            if Instant::now() >= t {
                if let Some(w) = &self.win {
                    w.model.settings.save();
                }
                event_loop.exit();
                return;
            }
        }
        let repaint = self.win.as_ref().and_then(|w| w.repaint_at);
        let wake = [repaint, self.exit_at, self.screenshot_at]
            .into_iter()
            .flatten()
            .min();
        if let (Some(t), Some(w)) = (repaint, &self.win) {
            if Instant::now() >= t {
                w.window.request_redraw();
            }
        }
        event_loop.set_control_flow(match wake {
            Some(t) => ControlFlow::WaitUntil(t),
            None => ControlFlow::Wait,
        });
    }
}

/// The cloth's per-vertex tints (sRGB, alpha = weight): the garment colour where one is chosen,
/// blended towards red by the stretch strain when strain colouring is on (0 → the garment's
/// colour, [`model::STRAIN_RED`] or more → red). Empty: no tint (the two-tone default).
fn cloth_tints(lane: &worker::LaneSnapshot, r: &crate::gpu::render::RenderOptions) -> Vec<[u8; 4]> {
    const RED: [f32; 3] = [230.0, 25.0, 20.0];
    match (r.strain, r.cloth_color) {
        (false, None) => Vec::new(),
        (false, Some([cr, cg, cb])) => vec![[cr, cg, cb, 255]; lane.positions.len()],
        (true, c) => (0..lane.positions.len())
            .map(|i| {
                let s = lane.strain.get(i).copied().unwrap_or(0.0);
                let w = (s / model::STRAIN_RED).clamp(0.0, 1.0);
                match c {
                    // the garment colour, towards red
                    Some(c) => {
                        let m = |k: usize| (c[k] as f32 + (RED[k] - c[k] as f32) * w).round() as u8;
                        [m(0), m(1), m(2), 255]
                    }
                    // red over the two-tone default, by the strain
                    None => [
                        RED[0] as u8,
                        RED[1] as u8,
                        RED[2] as u8,
                        (w * 255.0).round() as u8,
                    ],
                }
            })
            .collect(),
    }
}
