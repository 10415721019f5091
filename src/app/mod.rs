//! The desktop viewer: a winit 0.30 window, wgpu surface, the scene renderer and egui panels.
//!
//! Logic and drawing are separate: [`model::Model`] holds the scene and simulation and applies
//! [`model::Command`]s; [`ui`] draws the panels and returns commands; this file is the shell
//! (events, surface, frame pacing). When paused and idle the loop waits for events
//! (`ControlFlow::Wait`); it only redraws continuously while simulating or while egui animates.

pub mod model;
pub mod ui;

use crate::gpu::render::{supported_samples, RenderTargets, SceneRenderer};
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
    let mut builder = EventLoop::builder();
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
    let exit_after = opts.exit_after.or_else(|| {
        std::env::var("TRYON_EXIT_AFTER_S")
            .ok()
            .and_then(|s| s.parse::<f64>().ok())
            .filter(|s| s.is_finite() && *s > 0.0)
            .map(Duration::from_secs_f64)
    });
    let mut app = App {
        opts,
        exit_at: exit_after.map(|d| Instant::now() + d),
        win: None,
        error: None,
    };
    event_loop
        .run_app(&mut app)
        .context("the window event loop failed")?;
    match app.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

struct App {
    opts: AppOptions,
    exit_at: Option<Instant>,
    win: Option<WindowState>,
    error: Option<anyhow::Error>,
}

/// Everything that exists once the window does.
struct WindowState {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: Gpu,
    scene: SceneRenderer,
    targets: RenderTargets,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    model: Model,
    ui: ui::UiState,
    avatar_revision: u64,
    last_frame: Instant,
    last_save: Instant,
    saved: Settings,
    repaint_at: Option<Instant>,
    frame_times: std::collections::VecDeque<Instant>,
}

impl WindowState {
    fn new(event_loop: &ActiveEventLoop, opts: &AppOptions) -> anyhow::Result<WindowState> {
        let (w, h) = opts.window_size.unwrap_or((1600, 960));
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
            .find(|f| f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .context("the window surface offers no colour format")?;
        let size = window.inner_size();
        let present_mode = if caps.present_modes.contains(&wgpu::PresentMode::AutoVsync) {
            wgpu::PresentMode::AutoVsync
        } else {
            wgpu::PresentMode::Fifo
        };
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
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
        let settings = Settings::load();
        let samples = if settings.msaa {
            supported_samples(&gpu, format, 4)
        } else {
            1
        };
        let scene = SceneRenderer::new(&gpu, format, samples)?;
        let targets = RenderTargets::new(&gpu, format, samples, config.width, config.height);
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            window.theme(),
            Some(gpu.max_texture_side() as usize),
        );
        let egui_renderer =
            egui_wgpu::Renderer::new(&gpu.device, format, egui_wgpu::RendererOptions::default());
        let saved = settings.clone();
        let model = Model::new(&gpu, settings, opts.avatar.clone(), opts.garment.clone())?;
        Ok(WindowState {
            window,
            surface,
            config,
            gpu,
            scene,
            targets,
            egui_ctx,
            egui_state,
            egui_renderer,
            model,
            ui: ui::UiState::default(),
            avatar_revision: u64::MAX,
            last_frame: Instant::now(),
            last_save: Instant::now(),
            saved,
            repaint_at: None,
            frame_times: std::collections::VecDeque::new(),
        })
    }

    fn resize(&mut self, width: u32, height: u32) {
        if width == 0 || height == 0 {
            return;
        }
        self.config.width = width;
        self.config.height = height;
        self.surface.configure(&self.gpu.device, &self.config);
        self.rebuild_targets();
    }

    fn rebuild_targets(&mut self) {
        self.targets = RenderTargets::new(
            &self.gpu,
            self.config.format,
            self.scene.sample_count(),
            self.config.width,
            self.config.height,
        );
    }

    /// Simulates (when playing), draws the UI and the scene, presents.
    fn redraw(&mut self) -> anyhow::Result<()> {
        let now = Instant::now();
        let frame_ms = (now - self.last_frame).as_secs_f64() * 1e3;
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
        if self.model.playing {
            self.model.step(frame_ms);
        }
        // UI pass
        let raw = self.egui_state.take_egui_input(&self.window);
        let (model, st) = (&mut self.model, &mut self.ui);
        let mut cmds = Vec::new();
        let out = self
            .egui_ctx
            .run_ui(raw, |ui| cmds = ui::draw(ui, model, st));
        self.egui_state
            .handle_platform_output(&self.window, out.platform_output);
        for c in cmds {
            self.model.apply(&self.gpu, c);
        }
        // MSAA toggle
        let want = if self.model.settings.msaa {
            supported_samples(&self.gpu, self.config.format, 4)
        } else {
            1
        };
        if want != self.scene.sample_count() {
            self.scene = SceneRenderer::new(&self.gpu, self.config.format, want)?;
            self.rebuild_targets();
            self.avatar_revision = u64::MAX;
        }
        let t_render = Instant::now();
        if self.avatar_revision != self.model.avatar_revision {
            self.scene.set_avatar(&self.gpu, Some(&self.model.body));
            self.avatar_revision = self.model.avatar_revision;
        }
        match &self.model.sim {
            Some(sim) => self.scene.set_cloth(
                &self.gpu,
                Some(ClothDraw {
                    positions: &sim.cloth.pos,
                    triangles: &sim.cloth.triangles,
                    colliding: &sim.cloth.in_contact,
                }),
            ),
            None => self.scene.set_cloth(&self.gpu, None),
        }
        let ppp = out.pixels_per_point;
        let r = self.ui.view_rect;
        let viewport = r.is_positive().then(|| {
            [
                r.left() * ppp,
                r.top() * ppp,
                r.width() * ppp,
                r.height() * ppp,
            ]
        });
        if self.model.frame_camera {
            let aspect = viewport.map(|v| v[2] / v[3]).unwrap_or(1.0);
            let mut b = self.model.body.aabb();
            if let Some(s) = &self.model.sim {
                let c = s.cloth.aabb();
                if c.is_valid() {
                    b.grow(c.min);
                    b.grow(c.max);
                }
            }
            self.model.camera.frame(&b, aspect);
            self.model.frame_camera = false;
        }
        let prims = self.egui_ctx.tessellate(out.shapes, ppp);
        // epaint panics (debug builds) when a TexturesDelta is dropped unconsumed: drain it
        let mut textures = out.textures_delta;
        for (id, deltas) in textures.set.drain() {
            for delta in deltas.iter() {
                self.egui_renderer
                    .update_texture(&self.gpu.device, &self.gpu.queue, id, delta);
            }
        }
        let to_free: Vec<egui::TextureId> = textures.free.drain().collect();
        for id in &to_free {
            // freeing before this frame's draw is safe: egui no longer references them
            self.egui_renderer.free_texture(id);
        }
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
        let view = frame
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame encoder"),
            });
        let clamped_vp = viewport.map(|v| {
            let (w, h) = (self.config.width as f32, self.config.height as f32);
            let x = v[0].clamp(0.0, w - 1.0);
            let y = v[1].clamp(0.0, h - 1.0);
            [x, y, v[2].min(w - x), v[3].min(h - y)]
        });
        self.scene.render(
            &self.gpu,
            &mut encoder,
            &view,
            &self.targets,
            &self.model.camera,
            &self.model.settings.render,
            clamped_vp,
        );
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [self.config.width, self.config.height],
            pixels_per_point: ppp,
        };
        let extra = self.egui_renderer.update_buffers(
            &self.gpu.device,
            &self.gpu.queue,
            &mut encoder,
            &prims,
            &screen,
        );
        {
            let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("egui pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Load,
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let mut pass = pass.forget_lifetime();
            self.egui_renderer.render(&mut pass, &prims, &screen);
        }
        self.gpu
            .queue
            .submit(extra.into_iter().chain([encoder.finish()]));
        self.window.pre_present_notify();
        self.gpu.queue.present(frame);
        let render_ms = t_render.elapsed().as_secs_f64() * 1e3;
        if let Some(s) = self.model.history.back_mut() {
            s.render_ms = render_ms;
        }
        // pacing: keep going while simulating or when egui wants it
        let delay = out
            .viewport_output
            .get(&egui::ViewportId::ROOT)
            .map(|v| v.repaint_delay)
            .unwrap_or(Duration::MAX);
        self.repaint_at = None;
        if self.model.playing || delay.is_zero() {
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
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.win.is_some() {
            return;
        }
        match WindowState::new(event_loop, &self.opts) {
            Ok(w) => {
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
                    Some(c) => w.model.apply(&w.gpu, c),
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

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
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
        let wake = match (repaint, self.exit_at) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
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
