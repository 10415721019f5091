//! The viewer's egui panels: Controls (files, parameters, playback, comparison mode,
//! screenshots, export), Debug (the four body maps with zoom, pan, hover read-out and the cloth
//! particles on top) and Stats (timings, per-simulation accuracy and a plot), and the 3D view:
//! one image, or two side by side in comparison mode, each with its label.
//! The panels only read the model and push [`Command`]s; the shell applies them and renders the
//! images whose texture ids it leaves in [`UiState::lane_textures`].

use super::model::{Command, Model};
use crate::collide::maps::{BodyMaps, FAR};
use crate::collide::preview::{map_rgb, MapPicture};
use crate::collide::Side;
use crate::params::{CollisionMode, Integrator, SimParams, XPBD_SUBSTEPS_RANGE};
use crate::scene::GarmentSpec;
use egui::{Color32, ColorImage, Pos2, Rect, TextureHandle, TextureOptions, Vec2};
use std::path::PathBuf;

/// Which map the debug window shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapKind {
    /// Front depth, colour-mapped.
    FrontDepth,
    /// Back depth, colour-mapped.
    BackDepth,
    /// Front normals as 0.5 n + 0.5.
    FrontNormal,
    /// Back normals as 0.5 n + 0.5.
    BackNormal,
}

impl MapKind {
    const ALL: [MapKind; 4] = [
        MapKind::FrontDepth,
        MapKind::BackDepth,
        MapKind::FrontNormal,
        MapKind::BackNormal,
    ];
    fn side(self) -> Side {
        match self {
            MapKind::FrontDepth | MapKind::FrontNormal => Side::Front,
            _ => Side::Back,
        }
    }
    fn name(self) -> &'static str {
        match self {
            MapKind::FrontDepth => "front depth",
            MapKind::BackDepth => "back depth",
            MapKind::FrontNormal => "front normal",
            MapKind::BackNormal => "back normal",
        }
    }
}

/// UI-only state (not persisted, not part of the model).
pub struct UiState {
    /// Map shown in the debug window.
    pub map: MapKind,
    /// Debug view zoom (1 = fit).
    pub zoom: f32,
    /// Debug view pan, in map-fit units.
    pub pan: Vec2,
    textures: Vec<(MapKind, TextureHandle)>,
    textures_revision: u64,
    /// Files found under assets/ and garments/.
    bundled: Vec<PathBuf>,
    /// Sheet particle count for "sheet".
    sheet_particles: usize,
    /// Rect of the 3D view (central panel), points.
    pub view_rect: Rect,
    /// Rects of the simulations' images inside the 3D view (two in comparison mode), points.
    pub lane_rects: Vec<Rect>,
    /// Texture of each simulation's image, registered by the shell.
    pub lane_textures: Vec<egui::TextureId>,
    /// The shell copies the images into the window itself (egui must leave their rects
    /// untouched); else egui draws `lane_textures`.
    pub lanes_direct: bool,
    /// Smoothed frames per second.
    pub fps: f64,
    /// A screenshot was asked for (button, F12 / Ctrl+S, or `TRYON_SCREENSHOT_AFTER_S`).
    pub screenshot_requested: bool,
    /// Editable copy of the screenshot folder.
    screenshot_dir_text: Option<String>,
}

impl Default for UiState {
    fn default() -> Self {
        UiState {
            map: MapKind::FrontDepth,
            zoom: 1.0,
            pan: Vec2::ZERO,
            textures: Vec::new(),
            textures_revision: u64::MAX,
            bundled: bundled_files(),
            sheet_particles: 2400,
            view_rect: Rect::NOTHING,
            lane_rects: Vec::new(),
            lane_textures: Vec::new(),
            lanes_direct: false,
            fps: 0.0,
            screenshot_requested: false,
            screenshot_dir_text: None,
        }
    }
}

/// `assets/*.{glb,gltf,obj}` and `garments/*.json` under the data root, sorted.
pub fn bundled_files() -> Vec<PathBuf> {
    let root = crate::scene::data_root();
    let mut v = Vec::new();
    for (dir, exts) in [
        ("assets", &["glb", "gltf", "obj"][..]),
        ("garments", &["json"][..]),
    ] {
        if let Ok(rd) = std::fs::read_dir(root.join(dir)) {
            let mut files: Vec<PathBuf> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.extension()
                        .and_then(|e| e.to_str())
                        .is_some_and(|e| exts.contains(&e.to_ascii_lowercase().as_str()))
                })
                .collect();
            files.sort();
            v.extend(files);
        }
    }
    v
}

/// The command a dropped or picked file means: avatars by mesh extension, garments by .json.
pub fn command_for_file(path: PathBuf) -> Option<Command> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    match ext.as_str() {
        "glb" | "gltf" | "obj" | "vrm" => Some(Command::OpenAvatar(Some(path))),
        "json" => Some(Command::OpenGarment(GarmentSpec::Pattern(path))),
        _ => None,
    }
}

/// Draws all panels; returns the commands to apply.
pub fn draw(ui: &mut egui::Ui, model: &mut Model, st: &mut UiState) -> Vec<Command> {
    let mut cmds = Vec::new();
    let shot = ui.input_mut(|i| {
        i.consume_key(egui::Modifiers::NONE, egui::Key::F12)
            || i.consume_key(egui::Modifiers::COMMAND, egui::Key::S)
    });
    if shot {
        st.screenshot_requested = true;
    }
    // F frames everything (not while typing into a text field)
    let typing = ui.ctx().egui_wants_keyboard_input();
    if !typing && ui.input_mut(|i| i.consume_key(egui::Modifiers::NONE, egui::Key::F)) {
        model.frame_camera = true;
    }
    egui::Panel::left("controls")
        .resizable(true)
        .default_size(290.0)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| controls(ui, model, st, &mut cmds));
        });
    let ctx = ui.ctx().clone();
    if model.settings.show_debug {
        let mut open = true;
        egui::Window::new("Debug: body maps")
            .open(&mut open)
            .default_pos(ctx.content_rect().right_top() + egui::vec2(-470.0, 10.0))
            .default_size([450.0, 480.0])
            .show(&ctx, |ui| debug_maps(ui, model, st));
        model.settings.show_debug = open;
    }
    if model.settings.show_stats {
        let mut open = true;
        egui::Window::new("Stats")
            .open(&mut open)
            .default_pos(ctx.content_rect().right_bottom() + egui::vec2(-470.0, -330.0))
            .default_size([450.0, 300.0])
            .show(&ctx, |ui| stats(ui, model, st));
        model.settings.show_stats = open;
    }
    // the rest is the 3D view: record its rect for the renderer and the camera controls
    egui::CentralPanel::default()
        .frame(egui::Frame::NONE)
        .show(ui, |ui| {
            let rect = ui.max_rect();
            st.view_rect = rect;
            view_images(ui, model, st, rect);
            let resp = ui.interact(
                rect,
                ui.scope_id().with("3d view"),
                egui::Sense::click_and_drag(),
            );
            let d = resp.drag_delta();
            if resp.dragged_by(egui::PointerButton::Primary) {
                model.camera.orbit(d.x, d.y);
            } else if resp.dragged_by(egui::PointerButton::Secondary)
                || resp.dragged_by(egui::PointerButton::Middle)
            {
                model.camera.pan(d.x, d.y, rect.height());
            }
            if resp.hovered() {
                let scroll = ui.input(|i| i.smooth_scroll_delta.y);
                if scroll != 0.0 {
                    model.camera.zoom((-scroll * 0.002).exp());
                }
            }
            if resp.double_clicked() {
                model.frame_camera = true;
            }
            if let Some((msg, _)) = &model.error {
                let mut clear = false;
                egui::Area::new(egui::Id::unique("error toast"))
                    .fixed_pos(rect.left_top() + egui::vec2(12.0, 12.0))
                    .show(&ctx, |ui| {
                        egui::Frame::popup(ui.style())
                            .fill(Color32::from_rgb(90, 20, 20))
                            .show(ui, |ui| {
                                ui.set_max_width(rect.width() * 0.6);
                                ui.colored_label(Color32::WHITE, msg);
                                clear = ui.button("dismiss").clicked();
                            });
                    });
                if clear {
                    model.error = None;
                }
            }
            if let Some((msg, at)) = &model.info {
                if at.elapsed().as_secs_f32() < 6.0 {
                    egui::Area::new(egui::Id::unique("info toast"))
                        .fixed_pos(rect.center_top() + egui::vec2(-120.0, 12.0))
                        .show(&ctx, |ui| {
                            egui::Frame::popup(ui.style())
                                .fill(Color32::from_rgb(20, 60, 30))
                                .show(ui, |ui| ui.colored_label(Color32::WHITE, msg));
                        });
                    ctx.request_repaint_after(std::time::Duration::from_millis(500));
                } else {
                    model.info = None;
                }
            }
        });
    cmds
}

/// The simulations' images (shell-rendered textures) and their labels.
fn view_images(ui: &mut egui::Ui, model: &Model, st: &mut UiState, rect: Rect) {
    let n = model.lanes().len().max(1);
    st.lane_rects = if n == 2 {
        let mid = rect.center().x;
        vec![
            Rect::from_min_max(rect.min, Pos2::new(mid - 1.0, rect.max.y)),
            Rect::from_min_max(Pos2::new(mid + 1.0, rect.min.y), rect.max),
        ]
    } else {
        vec![rect]
    };
    let painter = ui.painter_at(rect);
    if !st.lanes_direct {
        painter.rect_filled(rect, 0.0, Color32::from_rgb(30, 30, 34));
        let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
        for (i, r) in st.lane_rects.iter().enumerate() {
            if let Some(id) = st.lane_textures.get(i) {
                painter.image(*id, *r, uv, Color32::WHITE);
            }
        }
    }
    if n != 2 {
        return;
    }
    for (lane, r) in model.lanes().iter().zip(&st.lane_rects) {
        let acc = lane.accuracy.as_ref();
        let lines = super::picture::lane_lines(
            lane.mode,
            acc.map(|a| a.contact_distance_mm.std),
            acc.map(|a| a.penetrating_particles),
            Some(lane.ms_per_step),
        );
        let text = lines.join("\n");
        let galley = painter.layout_no_wrap(text, egui::FontId::proportional(14.0), Color32::WHITE);
        let at = r.left_bottom() + egui::vec2(16.0, -galley.size().y - 16.0);
        let bg = Rect::from_min_size(
            at - egui::vec2(8.0, 6.0),
            galley.size() + egui::vec2(16.0, 12.0),
        );
        painter.rect_filled(bg, 4.0, Color32::from_rgba_unmultiplied(15, 18, 24, 200));
        painter.galley(at, galley, Color32::WHITE);
    }
}

fn controls(ui: &mut egui::Ui, model: &mut Model, st: &mut UiState, cmds: &mut Vec<Command>) {
    ui.heading("tryon");
    ui.label(
        egui::RichText::new("drag a .glb/.obj avatar or a .json pattern onto the window").weak(),
    );
    ui.separator();
    ui.horizontal(|ui| {
        if ui.button("Open avatar…").clicked() {
            if let Some(p) = rfd::FileDialog::new()
                .add_filter("avatar", &["glb", "gltf", "obj"])
                .pick_file()
            {
                cmds.push(Command::OpenAvatar(Some(p)));
            }
        }
        if ui.button("Open garment…").clicked() {
            if let Some(p) = rfd::FileDialog::new()
                .add_filter("GarmentCode pattern", &["json"])
                .pick_file()
            {
                cmds.push(Command::OpenGarment(GarmentSpec::Pattern(p)));
            }
        }
    });
    ui.label(format!("avatar: {}", short(&model.avatar_label)));
    ui.label(format!("garment: {}", short(&model.garment.to_string())));
    egui::CollapsingHeader::new("Bundled files")
        .default_open(true)
        .show(ui, |ui| {
            if ui.button("default mannequin").clicked() {
                cmds.push(Command::OpenAvatar(None));
            }
            for p in &st.bundled {
                let name = p.file_name().map(|n| n.to_string_lossy().to_string());
                if ui.button(name.unwrap_or_default()).clicked() {
                    cmds.extend(command_for_file(p.clone()));
                }
            }
            ui.horizontal(|ui| {
                if ui.button("sheet").clicked() {
                    cmds.push(Command::OpenGarment(GarmentSpec::Sheet {
                        particles: st.sheet_particles,
                    }));
                }
                ui.add(
                    egui::DragValue::new(&mut st.sheet_particles)
                        .range(16..=40_000)
                        .suffix(" particles"),
                );
            });
        });
    ui.separator();
    ui.horizontal(|ui| {
        if model.playing {
            if ui.button("Pause").clicked() {
                cmds.push(Command::Pause);
            }
        } else if ui.button("Play").clicked() {
            cmds.push(Command::Play);
        }
        if ui.button("Step").clicked() {
            cmds.push(Command::Step);
        }
        if ui.button("Reset").clicked() {
            cmds.push(Command::Reset);
        }
    });
    let sleeping = model.snapshot.as_ref().is_some_and(|s| s.at_rest) && model.playing;
    if sleeping {
        ui.label(egui::RichText::new("at rest: simulation sleeps until something changes").weak());
    }
    let mut compare = model.settings.compare;
    if ui
        .checkbox(&mut compare, "Comparison mode (discrete | continuous)")
        .on_hover_text("two simulations of the same scene in lockstep, side by side")
        .changed()
    {
        cmds.push(Command::SetCompare(compare));
    }
    ui.separator();
    output_controls(ui, model, st, cmds);
    ui.separator();
    let mut p: SimParams = model.settings.params.clone();
    egui::CollapsingHeader::new("Collision")
        .default_open(true)
        .show(ui, |ui| {
            ui.add_enabled_ui(!model.settings.compare, |ui| {
                ui.horizontal(|ui| {
                    ui.selectable_value(&mut p.collision, CollisionMode::Continuous, "continuous");
                    ui.selectable_value(&mut p.collision, CollisionMode::Discrete, "discrete");
                });
            });
            let mut eps_mm = p.epsilon_m * 1000.0;
            ui.add(egui::Slider::new(&mut eps_mm, 0.0..=30.0).text("ε offset (mm)"));
            p.epsilon_m = eps_mm / 1000.0;
            let mut log2 = (p.map_size.max(64) as f32).log2().round() as u32;
            ui.add(
                egui::Slider::new(&mut log2, 6..=12)
                    .text("map size")
                    .custom_formatter(|v, _| format!("{}", 1u32 << (v as u32))),
            );
            p.map_size = 1 << log2;
            ui.add(egui::Slider::new(&mut p.friction, 0.0..=1.0).text("friction"));
            ui.add(egui::Slider::new(&mut p.restitution, 0.0..=1.0).text("restitution"));
            ui.label(format!("bake: {:.1} ms ({}²)", model.bake_ms, p.map_size));
        });
    egui::CollapsingHeader::new("Cloth")
        .default_open(true)
        .show(ui, |ui| {
            let mut spacing_mm = p.particle_spacing_m * 1000.0;
            ui.add(egui::Slider::new(&mut spacing_mm, 2.0..=50.0).text("particle spacing (mm)"));
            p.particle_spacing_m = spacing_mm / 1000.0;
            ui.add(
                egui::Slider::new(&mut p.stretch_stiffness_n_per_m, 1.0..=2000.0)
                    .logarithmic(true)
                    .text("stretch (N/m)"),
            );
            ui.add(
                egui::Slider::new(&mut p.bend_stiffness_n_per_m, 0.0..=100.0)
                    .logarithmic(true)
                    .text("bend (N/m)"),
            );
            ui.add(egui::Slider::new(&mut p.spring_damping_ratio, 0.0..=1.0).text("damping"));
            ui.add(egui::Slider::new(&mut p.air_drag_per_s, 0.0..=10.0).text("air drag (1/s)"));
            ui.add(egui::Slider::new(&mut p.gravity_m_per_s2, -20.0..=20.0).text("gravity (m/s²)"));
            let mut dt_ms = p.max_step_s * 1000.0;
            ui.add(
                egui::Slider::new(&mut dt_ms, 0.05..=10.0)
                    .logarithmic(true)
                    .text("max time step (ms)"),
            );
            p.max_step_s = dt_ms / 1000.0;
            ui.horizontal(|ui| {
                ui.label("integrator");
                ui.selectable_value(&mut p.integrator, Integrator::ExplicitEuler, "explicit")
                    .on_hover_text("the paper's symplectic Euler, step from the stability bound");
                ui.selectable_value(&mut p.integrator, Integrator::Xpbd, "XPBD")
                    .on_hover_text(
                        "XPBD with small steps: same springs and collision, fewer steps",
                    );
            });
            if p.integrator == Integrator::Xpbd {
                let (lo, hi) = XPBD_SUBSTEPS_RANGE;
                ui.add(
                    egui::Slider::new(&mut p.xpbd_substeps, lo..=hi.min(200))
                        .logarithmic(true)
                        .text("XPBD substeps / frame"),
                );
            }
            let mut sleep_mm_s = p.sleep_speed_m_per_s * 1000.0;
            ui.add(
                egui::Slider::new(&mut sleep_mm_s, 0.0..=50.0).text("sleep below (mm/s, 0 = off)"),
            )
            .on_hover_text("particles that stay slower than this stop being stepped until touched");
            p.sleep_speed_m_per_s = sleep_mm_s / 1000.0;
            if let Some(l) = model.lanes().first() {
                ui.label(format!(
                    "step {:.3} ms × {} per frame",
                    l.last_frame.dt_s * 1000.0,
                    l.last_frame.substeps
                ));
                if l.last_frame.asleep > 0 {
                    ui.label(format!("{} particles asleep", l.last_frame.asleep));
                }
            }
        });
    if p != model.settings.params {
        cmds.push(Command::SetParams(p));
    }
    egui::CollapsingHeader::new("View")
        .default_open(true)
        .show(ui, |ui| {
            let r = &mut model.settings.render;
            ui.checkbox(&mut r.avatar, "avatar");
            ui.checkbox(&mut r.cloth, "cloth");
            ui.checkbox(&mut r.wireframe, "wireframe");
            ui.checkbox(&mut r.particles, "particles (colliding in red)");
            ui.checkbox(&mut r.grid, "ground grid");
            ui.checkbox(&mut model.settings.msaa, "4× MSAA");
            ui.horizontal(|ui| {
                ui.checkbox(&mut model.settings.show_debug, "debug maps");
                ui.checkbox(&mut model.settings.show_stats, "stats");
            });
            if ui.button("Frame all (F)").clicked() {
                model.frame_camera = true;
            }
            ui.label(egui::RichText::new("drag: orbit · right/middle drag: pan · wheel: zoom · F: frame all · F12: screenshot").weak());
        });
}

/// Screenshot and export controls.
fn output_controls(
    ui: &mut egui::Ui,
    model: &mut Model,
    st: &mut UiState,
    cmds: &mut Vec<Command>,
) {
    ui.horizontal(|ui| {
        if ui
            .button("Screenshot")
            .on_hover_text("F12 or Ctrl+S; saved as PNG in the folder below")
            .clicked()
        {
            st.screenshot_requested = true;
        }
        ui.checkbox(
            &mut model.settings.screenshot_panels,
            "whole window (debug maps)",
        );
    });
    ui.horizontal(|ui| {
        ui.label("folder");
        let text = st
            .screenshot_dir_text
            .get_or_insert_with(|| model.settings.screenshot_dir.display().to_string());
        let resp = ui.add(egui::TextEdit::singleline(text).desired_width(150.0));
        if resp.lost_focus() || resp.changed() {
            let t = text.trim();
            if !t.is_empty() {
                model.settings.screenshot_dir = PathBuf::from(t);
            }
        }
        if ui
            .button("…")
            .on_hover_text("choose the screenshot folder")
            .clicked()
        {
            if let Some(dir) = rfd::FileDialog::new()
                .set_directory(&model.settings.screenshot_dir)
                .pick_folder()
            {
                st.screenshot_dir_text = Some(dir.display().to_string());
                model.settings.screenshot_dir = dir;
            }
        }
    });
    ui.horizontal(|ui| {
        if ui
            .button("Export garment…")
            .on_hover_text("the draped garment as .glb or .obj (normals and pattern UVs)")
            .clicked()
        {
            let default_name = format!("tryon-garment-{}.glb", super::picture::timestamp());
            let t0 = std::time::Instant::now();
            let picked = rfd::FileDialog::new()
                .add_filter("binary glTF", &["glb"])
                .add_filter("Wavefront OBJ", &["obj"])
                .set_file_name(&default_name)
                .save_file();
            match picked {
                Some(p) => cmds.push(Command::Export(p)),
                // no dialog could open (no portal): it returns at once; use the default path
                None if t0.elapsed() < std::time::Duration::from_millis(300) => cmds.push(
                    Command::Export(model.settings.screenshot_dir.join(default_name)),
                ),
                None => {}
            }
        }
    });
}

/// Last 40 characters of a long label.
fn short(s: &str) -> String {
    let n = s.chars().count();
    if n > 40 {
        format!("…{}", s.chars().skip(n - 39).collect::<String>())
    } else {
        s.to_string()
    }
}

/// One map as an egui image (the shared preview, at most 1024² pixels).
fn map_image(maps: &BodyMaps, kind: MapKind) -> ColorImage {
    let what = match kind {
        MapKind::FrontDepth | MapKind::BackDepth => MapPicture::Depth,
        _ => MapPicture::Normal,
    };
    let (m, px) = map_rgb(maps, kind.side(), what, 1024);
    let px = px
        .into_iter()
        .map(|[r, g, b]| Color32::from_rgb(r, g, b))
        .collect();
    ColorImage::new([m as usize, m as usize], px)
}

fn debug_maps(ui: &mut egui::Ui, model: &Model, st: &mut UiState) {
    let Some(maps) = &model.maps else {
        ui.label("no maps baked");
        return;
    };
    if st.textures_revision != model.maps_revision {
        st.textures = MapKind::ALL
            .iter()
            .map(|&k| {
                let tex =
                    ui.ctx()
                        .load_texture(k.name(), map_image(maps, k), TextureOptions::NEAREST);
                (k, tex)
            })
            .collect();
        st.textures_revision = model.maps_revision;
    }
    ui.horizontal(|ui| {
        for k in MapKind::ALL {
            ui.selectable_value(&mut st.map, k, k.name());
        }
    });
    ui.horizontal(|ui| {
        ui.label(format!(
            "{}² px, ε = {:.1} mm",
            maps.size,
            maps.epsilon_m * 1000.0
        ));
        if ui.button("reset view").clicked() {
            st.zoom = 1.0;
            st.pan = Vec2::ZERO;
        }
    });
    let Some((_, tex)) = st.textures.iter().find(|(k, _)| *k == st.map) else {
        return;
    };
    let avail = ui.available_size();
    let side_pts = avail.x.min(avail.y - 24.0).max(64.0);
    let (rect, resp) = ui.allocate_exact_size(Vec2::splat(side_pts), egui::Sense::click_and_drag());
    // zoom around the pointer, pan by dragging
    if resp.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            let z0 = st.zoom;
            st.zoom = (st.zoom * (scroll * 0.003).exp()).clamp(1.0, 64.0);
            if let Some(p) = resp.hover_pos() {
                let rel = (p - rect.center()) / side_pts;
                st.pan = (st.pan + rel / z0) - rel / st.zoom;
            }
        }
    }
    if resp.dragged() {
        st.pan -= resp.drag_delta() / (side_pts * st.zoom);
    }
    // visible uv window
    let half = 0.5 / st.zoom;
    let c = Vec2::splat(0.5) + st.pan;
    let c = Vec2::new(c.x.clamp(half, 1.0 - half), c.y.clamp(half, 1.0 - half));
    st.pan = c - Vec2::splat(0.5);
    let uv = Rect::from_min_max(
        Pos2::new(c.x - half, c.y - half),
        Pos2::new(c.x + half, c.y + half),
    );
    let painter = ui.painter_at(rect);
    painter.image(tex.id(), rect, uv, Color32::WHITE);
    // cloth particles projected into this map's image space
    let n = maps.size as f32;
    let to_screen = |ix: f32, iy: f32| -> Pos2 {
        let u = ix / n;
        let v = 1.0 - iy / n;
        Pos2::new(
            rect.left() + (u - uv.left()) / uv.width() * rect.width(),
            rect.top() + (v - uv.top()) / uv.height() * rect.height(),
        )
    };
    if let Some(lane) = model.main_lane() {
        let side = st.map.side();
        let r = (1.0 + 0.3 * st.zoom).min(4.0);
        for (i, p) in lane.positions.iter().enumerate() {
            let q = maps.frame.to_side_image(*p, side, maps.size);
            let s = to_screen(q.x, q.y);
            if rect.contains(s) {
                let hit = lane.in_contact.get(i).copied().unwrap_or(false);
                let col = if hit {
                    Color32::from_rgb(255, 40, 30)
                } else {
                    Color32::from_rgba_unmultiplied(120, 200, 255, 140)
                };
                painter.circle_filled(s, if hit { r * 1.4 } else { r }, col);
            }
        }
    }
    // hover read-out
    let info = resp.hover_pos().map(|p| {
        let u = uv.left() + (p.x - rect.left()) / rect.width() * uv.width();
        let v = uv.top() + (p.y - rect.top()) / rect.height() * uv.height();
        let (x, y) = ((u * n).floor() as i32, ((1.0 - v) * n).floor() as i32);
        let side = st.map.side();
        let z = maps.depth_at(side, x, y);
        match maps.normal_at(side, x, y) {
            Some(nm) if z < FAR => format!(
                "pixel ({x}, {y})  depth {z:.5} ({:.1} mm from camera)  normal ({:.3}, {:.3}, {:.3})",
                z * maps.frame.depth_range_m() * 1000.0,
                nm.x,
                nm.y,
                nm.z
            ),
            _ => format!("pixel ({x}, {y})  empty"),
        }
    });
    ui.label(info.unwrap_or_else(|| {
        "hover the map for pixel, depth, normal; wheel zooms, drag pans".into()
    }));
}

fn stats(ui: &mut egui::Ui, model: &Model, st: &UiState) {
    let last = model.history.back().copied().unwrap_or_default();
    let state = match &model.snapshot {
        Some(s) if s.at_rest && model.playing => "at rest (sleeping)",
        _ if model.playing => "simulating",
        _ => "paused",
    };
    egui::Grid::new("stats grid").num_columns(4).show(ui, |ui| {
        ui.label("UI fps");
        ui.label(format!("{:.1}", st.fps));
        ui.label("particles");
        ui.label(format!("{}", model.particles));
        ui.end_row();
        ui.label("bake");
        ui.label(format!("{:.1} ms", model.bake_ms));
        ui.label("simulation");
        ui.label(state);
        ui.end_row();
        ui.label("collision");
        ui.label(format!("{:.2} ms", last.collision_ms));
        ui.label("cloth");
        ui.label(format!("{:.2} ms", last.cloth_ms));
        ui.end_row();
        ui.label("render");
        ui.label(format!("{:.2} ms", last.render_ms));
        ui.label("sim frame");
        ui.label(format!("{:.0} ms wall", last.frame_ms));
        ui.end_row();
    });
    ui.separator();
    egui::Grid::new("lane grid")
        .num_columns(8)
        .striped(true)
        .show(ui, |ui| {
            for h in [
                "method",
                "sim time",
                "contacts",
                "inside (maps)",
                "penetrating",
                "contact std",
                "ms/step",
                "max speed",
            ] {
                ui.label(egui::RichText::new(h).strong());
            }
            ui.end_row();
            for l in model.lanes() {
                let acc = l.accuracy.as_ref();
                ui.label(l.mode.name());
                ui.label(format!("{:.2} s", l.time_s));
                ui.label(format!("{}", l.last_frame.particles_in_contact));
                ui.label(format!("{}", l.penetrations));
                ui.label(
                    acc.map(|a| format!("{}", a.penetrating_particles))
                        .unwrap_or_else(|| "…".into()),
                );
                ui.label(
                    acc.map(|a| format!("{:.3} mm", a.contact_distance_mm.std))
                        .unwrap_or_else(|| "…".into()),
                );
                ui.label(format!("{:.2}", l.ms_per_step));
                ui.label(format!("{:.3} m/s", l.max_speed));
                ui.end_row();
            }
        });
    let series = |f: fn(&super::model::FrameSample) -> f64| -> egui_plot::PlotPoints<'static> {
        model
            .history
            .iter()
            .enumerate()
            .map(|(i, s)| [i as f64, f(s)])
            .collect::<Vec<_>>()
            .into()
    };
    egui_plot::Plot::new("timings")
        .legend(egui_plot::Legend::default())
        .allow_scroll(false)
        .allow_zoom(false)
        .allow_drag(false)
        .include_y(0.0)
        .y_axis_label("ms")
        .show(ui, |plot| {
            plot.line(egui_plot::Line::new(
                "collision",
                series(|s| s.collision_ms),
            ));
            plot.line(egui_plot::Line::new("cloth", series(|s| s.cloth_ms)));
            plot.line(egui_plot::Line::new("render", series(|s| s.render_ms)));
        });
}
