//! The viewer's egui panels: Controls (files, scene, parameters, playback, view, screenshots,
//! export) docked left, Debug (the four body maps of each layer pair, with a layer selector,
//! zoom, pan, hover read-out and the cloth particles that belong to the shown map) docked right, Stats (timings, per-simulation
//! accuracy and a plot) docked at the bottom, and the 3D view in what is left: one image, or
//! two side by side in comparison mode, with grab and pin on the cloth.
//!
//! The panels only read the model (`&Model`) and push [`Command`]s; the shell applies them.
//! What is here is UI-only state ([`UiState`]: text being typed, the debug view's zoom).

use super::model::{CameraPreset, Command, Model};
use crate::collide::maps::{BodyMaps, FAR};
use crate::collide::preview::{map_rgb, MapPicture};
use crate::collide::Side;
use crate::params::{
    self, CollisionMode, Integrator, ParamGroup, ParamSpec, SimParams, MAP_SIZE_RANGE,
};
use crate::scene::GarmentSpec;
use egui::{Color32, ColorImage, Pos2, Rect, TextureHandle, TextureOptions, Vec2};
use glam::{Vec3, Vec4Swizzles};
use std::path::PathBuf;

/// Widget id of the map-size field (scripts focus it by this name).
pub const MAP_SIZE_FIELD: &str = "map-size";
/// Widget id of the path field that stands in for a file dialog.
pub const PATH_FIELD: &str = "path-field";
/// A click lands on a particle when its projection is within this many points.
const PICK_RADIUS_PT: f32 = 12.0;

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

/// What the path field (the file dialog's stand-in) opens or saves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathPurpose {
    /// An avatar mesh.
    Avatar,
    /// A garment pattern.
    Garment,
    /// A scene file to open.
    OpenScene,
    /// Where to save the scene.
    SaveScene,
}

impl PathPurpose {
    fn verb(self) -> &'static str {
        match self {
            PathPurpose::Avatar => "Open avatar",
            PathPurpose::Garment => "Open garment",
            PathPurpose::OpenScene => "Open scene",
            PathPurpose::SaveScene => "Save scene",
        }
    }

    fn command(self, path: PathBuf) -> Command {
        match self {
            PathPurpose::Avatar => Command::OpenAvatar(Some(path)),
            PathPurpose::Garment => Command::OpenGarment(GarmentSpec::Pattern(path)),
            PathPurpose::OpenScene => Command::OpenScene(path),
            PathPurpose::SaveScene => Command::SaveScene(path),
        }
    }
}

/// The path field shown when no file dialog could open.
#[derive(Debug, Clone)]
pub struct PathPrompt {
    /// What the path is for.
    pub purpose: PathPurpose,
    /// The text typed so far.
    pub text: String,
    /// Why the dialog did not open.
    pub reason: String,
}

/// A drag that started on a particle.
#[derive(Debug, Clone, Copy)]
struct GrabDrag {
    /// Lane whose image the drag started on.
    lane: usize,
    /// Depth of the grab plane along the view direction, metres from the eye.
    depth_m: f32,
}

/// UI-only state (not persisted, not part of the model).
pub struct UiState {
    /// Map shown in the debug window.
    pub map: MapKind,
    /// Debug view zoom (1 = fit).
    pub zoom: f32,
    /// Debug view pan, in map-fit units.
    pub pan: Vec2,
    /// Layer pair shown in the debug window ([`map_layers`]: 0 the maps the collision reads
    /// first, then the extra slabs, then the side view's).
    pub layer: usize,
    textures: Vec<(MapKind, TextureHandle)>,
    /// Maps revision and layer the textures were made for.
    textures_revision: (u64, usize),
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
    /// Editable copy of the screenshot folder.
    screenshot_dir_text: Option<String>,
    /// The map-size field's text while it is edited (pixels).
    map_size_text: Option<String>,
    /// The map-size slider's exponent while it is dragged (applied on release).
    map_size_drag: Option<u32>,
    /// The path field, when a file dialog could not open.
    pub path_prompt: Option<PathPrompt>,
    grab: Option<GrabDrag>,
    /// A field to give keyboard focus to (by its widget name; scripts set it).
    pub focus_request: Option<String>,
    /// A button to press as if clicked (by its label; scripts set it).
    pub press: Option<String>,
}

impl Default for UiState {
    fn default() -> Self {
        UiState {
            map: MapKind::FrontDepth,
            zoom: 1.0,
            pan: Vec2::ZERO,
            layer: 0,
            textures: Vec::new(),
            textures_revision: (u64::MAX, 0),
            bundled: bundled_files(),
            sheet_particles: 2400,
            view_rect: Rect::NOTHING,
            lane_rects: Vec::new(),
            lane_textures: Vec::new(),
            lanes_direct: false,
            fps: 0.0,
            screenshot_dir_text: None,
            map_size_text: None,
            map_size_drag: None,
            path_prompt: None,
            grab: None,
            focus_request: None,
            press: None,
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

/// The command a dropped or picked file means: avatars by mesh extension, scenes by
/// `.scene.json`, garments by .json.
pub fn command_for_file(path: PathBuf) -> Option<Command> {
    let name = path.file_name()?.to_str()?.to_ascii_lowercase();
    if name.ends_with(".scene.json") {
        return Some(Command::OpenScene(path));
    }
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    match ext.as_str() {
        "glb" | "gltf" | "obj" | "vrm" => Some(Command::OpenAvatar(Some(path))),
        "json" => Some(Command::OpenGarment(GarmentSpec::Pattern(path))),
        _ => None,
    }
}

/// The power of two nearest to `px` (in ratio), within the bakers' range: what the map-size
/// field makes of a typed value.
pub fn snap_map_size(px: f64) -> u32 {
    let (lo, hi) = MAP_SIZE_RANGE;
    if !px.is_finite() || px <= 0.0 {
        return lo;
    }
    let e = px
        .log2()
        .round()
        .clamp(lo.ilog2() as f64, hi.ilog2() as f64);
    1u32 << (e as u32)
}

/// Draws all panels; returns the commands to apply.
pub fn draw(ui: &mut egui::Ui, model: &Model, st: &mut UiState) -> Vec<Command> {
    let mut cmds = Vec::new();
    let typing = ui.ctx().egui_wants_keyboard_input();
    ui.input_mut(|i| {
        if i.consume_key(egui::Modifiers::NONE, egui::Key::F12)
            || i.consume_key(egui::Modifiers::COMMAND, egui::Key::S)
        {
            cmds.push(Command::Screenshot(None));
        }
        if i.consume_key(
            egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
            egui::Key::Z,
        ) || i.consume_key(egui::Modifiers::COMMAND, egui::Key::Y)
        {
            cmds.push(Command::Redo);
        }
        if !typing && i.consume_key(egui::Modifiers::COMMAND, egui::Key::Z) {
            cmds.push(Command::Undo);
        }
        // F frames everything (not while typing into a text field)
        if !typing && i.consume_key(egui::Modifiers::NONE, egui::Key::F) {
            cmds.push(Command::FrameAll);
        }
    });
    egui::Panel::left("controls")
        .resizable(true)
        .default_size(300.0)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| controls(ui, model, st, &mut cmds));
        });
    if model.settings.show_stats {
        egui::Panel::bottom("stats")
            .resizable(true)
            .default_size(230.0)
            .show(ui, |ui| stats(ui, model, st));
    }
    if model.settings.show_debug {
        egui::Panel::right("debug maps")
            .resizable(true)
            .default_size(360.0)
            .show(ui, |ui| debug_maps(ui, model, st));
    }
    // the rest is the 3D view: record its rect for the renderer and the camera controls
    egui::CentralPanel::default()
        .frame(egui::Frame::NONE)
        .show(ui, |ui| {
            let rect = ui.max_rect();
            st.view_rect = rect;
            view_images(ui, model, st, rect);
            view_input(ui, model, st, rect, &mut cmds);
            view_overlay(ui, model, st, rect);
            toasts(ui, model, rect, &mut cmds);
        });
    cmds
}

/// Camera and cloth manipulation in the 3D view: a left drag that starts on a particle grabs
/// it (a spring pulls it to the cursor), elsewhere (or with Alt) it orbits; Shift+click pins or
/// unpins a particle; right/middle drag pans; the wheel zooms; a double click frames all.
fn view_input(
    ui: &mut egui::Ui,
    model: &Model,
    st: &mut UiState,
    rect: Rect,
    cmds: &mut Vec<Command>,
) {
    let resp = ui.interact(
        rect,
        ui.scope_id().with("3d view"),
        egui::Sense::click_and_drag(),
    );
    let mods = ui.input(|i| i.modifiers);
    let pointer = resp.interact_pointer_pos().or(resp.hover_pos());
    if resp.drag_started_by(egui::PointerButton::Primary) && !mods.alt {
        let at = ui.input(|i| i.pointer.press_origin()).or(pointer);
        if let Some((lane, i, depth_m)) = at.and_then(|p| pick(model, st, p)) {
            st.grab = Some(GrabDrag { lane, depth_m });
            if let Some(t) = pointer.and_then(|p| unproject(model, st, lane, p, depth_m)) {
                cmds.push(Command::Grab(i, t));
            }
        }
    }
    let d = resp.drag_delta();
    if let Some(g) = st.grab {
        if resp.dragged_by(egui::PointerButton::Primary) {
            if d != Vec2::ZERO {
                if let Some(t) = pointer.and_then(|p| unproject(model, st, g.lane, p, g.depth_m)) {
                    cmds.push(Command::MoveGrab(t));
                }
            }
        } else {
            st.grab = None;
            cmds.push(Command::Release);
        }
    } else if resp.dragged_by(egui::PointerButton::Primary) {
        cmds.push(Command::Orbit(d.x, d.y));
    } else if resp.dragged_by(egui::PointerButton::Secondary)
        || resp.dragged_by(egui::PointerButton::Middle)
    {
        cmds.push(Command::Pan(d.x, d.y, rect.height()));
    }
    if resp.clicked() && mods.shift {
        if let Some((_, i, _)) = pointer.and_then(|p| pick(model, st, p)) {
            cmds.push(Command::TogglePin(i));
        }
    }
    if resp.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            cmds.push(Command::Zoom((-scroll * 0.002).exp()));
        }
    }
    if resp.double_clicked() && !mods.shift {
        cmds.push(Command::FrameAll);
    }
}

/// The lane whose image contains `p` (points).
fn lane_at(st: &UiState, p: Pos2) -> Option<usize> {
    st.lane_rects.iter().position(|r| r.contains(p))
}

/// Projects a world point into lane `lane`'s image: (screen point, distance from the eye along
/// the view direction in metres), None behind the camera.
fn project(model: &Model, st: &UiState, lane: usize, w: Vec3) -> Option<(Pos2, f32)> {
    let r = st.lane_rects.get(lane)?;
    let m = model
        .camera
        .clip_from_world(r.width() / r.height().max(1.0));
    let c = m * w.extend(1.0);
    if c.w <= 1e-6 {
        return None;
    }
    let ndc = c.xy() / c.w;
    let s = Pos2::new(
        r.left() + (0.5 + 0.5 * ndc.x) * r.width(),
        r.top() + (0.5 - 0.5 * ndc.y) * r.height(),
    );
    Some((s, c.w))
}

/// The world point under screen point `p` in lane `lane` at `depth_m` metres from the eye along
/// the view direction (the plane the grabbed particle moves in).
fn unproject(model: &Model, st: &UiState, lane: usize, p: Pos2, depth_m: f32) -> Option<Vec3> {
    let r = st.lane_rects.get(lane)?;
    let m = model
        .camera
        .clip_from_world(r.width() / r.height().max(1.0));
    let inv = m.inverse();
    let ndc_x = (p.x - r.left()) / r.width() * 2.0 - 1.0;
    let ndc_y = 1.0 - (p.y - r.top()) / r.height() * 2.0;
    let a = inv.project_point3(Vec3::new(ndc_x, ndc_y, 0.0));
    let b = inv.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
    let eye = model.camera.eye();
    let fwd = (model.camera.target - eye).normalize_or_zero();
    let dir = (b - a).normalize_or_zero();
    let along = dir.dot(fwd);
    if along <= 1e-6 {
        return None;
    }
    let t = (depth_m - (a - eye).dot(fwd)) / along;
    Some(a + dir * t)
}

/// The particle under screen point `p`: (lane, particle, its depth in metres from the eye),
/// the nearest to the camera among those within [`PICK_RADIUS_PT`].
fn pick(model: &Model, st: &UiState, p: Pos2) -> Option<(usize, usize, f32)> {
    let lane = lane_at(st, p)?;
    let l = model.lanes().get(lane)?;
    let mut best: Option<(usize, f32, f32)> = None;
    for (i, &w) in l.positions.iter().enumerate() {
        let Some((s, depth)) = project(model, st, lane, w) else {
            continue;
        };
        let d = s.distance(p);
        if d > PICK_RADIUS_PT {
            continue;
        }
        // nearest to the camera first, then nearest to the cursor
        let score = depth + d * 1e-4;
        if best.is_none_or(|b| score < b.2) {
            best = Some((i, depth, score));
        }
    }
    best.map(|(i, depth, _)| (lane, i, depth))
}

/// The screen point of particle `i` in the first lane (scripts hover it), if it is visible.
pub fn particle_screen_pos(model: &Model, st: &UiState, i: usize) -> Option<Pos2> {
    let w = *model.lanes().first()?.positions.get(i)?;
    project(model, st, 0, w).map(|(s, _)| s)
}

/// Pins (yellow rings) and the grab's spring (a line from the particle to the cursor point)
/// over the 3D view.
fn view_overlay(ui: &egui::Ui, model: &Model, st: &UiState, rect: Rect) {
    let painter = ui.painter_at(rect);
    for (lane, l) in model.lanes().iter().enumerate() {
        for &i in &model.pins {
            if let Some((s, _)) = l
                .positions
                .get(i)
                .and_then(|&w| project(model, st, lane, w))
            {
                painter.circle_stroke(s, 5.0, egui::Stroke::new(2.0, Color32::YELLOW));
                painter.circle_filled(s, 2.0, Color32::YELLOW);
            }
        }
        if let Some(g) = model.grab {
            let from = l
                .positions
                .get(g.particle)
                .and_then(|&w| project(model, st, lane, w));
            if let (Some((a, _)), Some((b, _))) = (from, project(model, st, lane, g.target)) {
                painter.line_segment([a, b], egui::Stroke::new(2.0, Color32::WHITE));
                painter.circle_filled(a, 4.0, Color32::WHITE);
                painter.circle_stroke(b, 6.0, egui::Stroke::new(2.0, Color32::WHITE));
            }
        }
    }
    // what is running, at the top of the view
    if let Some(text) = progress_text(model) {
        let galley = painter.layout_no_wrap(text, egui::FontId::proportional(15.0), Color32::WHITE);
        let at = rect.center_top() + egui::vec2(-0.5 * galley.size().x, 14.0);
        let bg = Rect::from_min_size(
            at - egui::vec2(10.0, 6.0),
            galley.size() + egui::vec2(20.0, 12.0),
        );
        painter.rect_filled(bg, 4.0, Color32::from_rgba_unmultiplied(15, 18, 24, 210));
        painter.galley(at, galley, Color32::WHITE);
        ui.ctx()
            .request_repaint_after(std::time::Duration::from_millis(100));
    }
}

/// The background job running, or the cloth settling: one line, None when nothing is.
fn progress_text(model: &Model) -> Option<String> {
    if let Some((what, t)) = model.busy() {
        return Some(format!("{what} … {:.1} s", t.as_secs_f32()));
    }
    None
}

/// Error and notice toasts in the 3D view's corners.
fn toasts(ui: &egui::Ui, model: &Model, rect: Rect, cmds: &mut Vec<Command>) {
    let ctx = ui.ctx().clone();
    if let Some((msg, _)) = &model.error {
        egui::Area::new(egui::Id::unique("error toast"))
            .fixed_pos(rect.left_top() + egui::vec2(12.0, 12.0))
            .show(&ctx, |ui| {
                egui::Frame::popup(ui.style())
                    .fill(Color32::from_rgb(90, 20, 20))
                    .show(ui, |ui| {
                        ui.set_max_width(rect.width() * 0.6);
                        ui.colored_label(Color32::WHITE, msg);
                        if ui.button("dismiss").clicked() {
                            cmds.push(Command::DismissError);
                        }
                    });
            });
    }
    if let Some((msg, at)) = &model.info {
        if at.elapsed().as_secs_f32() < 6.0 {
            egui::Area::new(egui::Id::unique("info toast"))
                .fixed_pos(rect.left_bottom() + egui::vec2(12.0, -48.0))
                .show(&ctx, |ui| {
                    egui::Frame::popup(ui.style())
                        .fill(Color32::from_rgb(20, 60, 30))
                        .show(ui, |ui| ui.colored_label(Color32::WHITE, msg));
                });
            ctx.request_repaint_after(std::time::Duration::from_millis(500));
        }
    }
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

/// Why no file dialog can open here, when that can be told in advance.
fn dialog_unavailable() -> Option<String> {
    #[cfg(all(unix, not(target_os = "macos")))]
    if std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_none() {
        return Some(
            "no file dialog: there is no D-Bus session bus (DBUS_SESSION_BUS_ADDRESS is unset), so \
             no desktop portal can show one; type the path instead"
                .into(),
        );
    }
    None
}

/// Shows a file dialog for `purpose`; when none can open (or it returns at once, as without a
/// desktop portal) the path field opens instead, saying why.
fn pick_path(st: &mut UiState, purpose: PathPurpose, cmds: &mut Vec<Command>) {
    let prompt = |reason: String| PathPrompt {
        purpose,
        text: String::new(),
        reason,
    };
    if let Some(reason) = dialog_unavailable() {
        st.path_prompt = Some(prompt(reason));
        return;
    }
    let t0 = std::time::Instant::now();
    let d = rfd::FileDialog::new();
    let picked = match purpose {
        PathPurpose::Avatar => d.add_filter("avatar", &["glb", "gltf", "obj"]).pick_file(),
        PathPurpose::Garment => d.add_filter("GarmentCode pattern", &["json"]).pick_file(),
        PathPurpose::OpenScene => d.add_filter("tryon scene", &["json"]).pick_file(),
        PathPurpose::SaveScene => d
            .add_filter("tryon scene", &["json"])
            .set_file_name("tryon.scene.json")
            .save_file(),
    };
    match picked {
        Some(p) => cmds.push(purpose.command(p)),
        None if t0.elapsed() < std::time::Duration::from_millis(300) => {
            st.path_prompt = Some(prompt(
                "no file dialog: the desktop portal did not answer (none is running?); type the \
                 path instead"
                    .into(),
            ));
        }
        None => {}
    }
}

fn controls(ui: &mut egui::Ui, model: &Model, st: &mut UiState, cmds: &mut Vec<Command>) {
    ui.heading("tryon");
    ui.label(
        egui::RichText::new("drag a .glb/.obj avatar or a .json pattern onto the window").weak(),
    );
    ui.separator();
    ui.horizontal(|ui| {
        if pressed(st, ui.button("Open avatar…"), "Open avatar…") {
            pick_path(st, PathPurpose::Avatar, cmds);
        }
        if pressed(st, ui.button("Open garment…"), "Open garment…") {
            pick_path(st, PathPurpose::Garment, cmds);
        }
    });
    ui.horizontal(|ui| {
        let b = ui
            .button("Open scene…")
            .on_hover_text("a .scene.json saved here: avatar, garment, parameters, camera, pins");
        if pressed(st, b, "Open scene…") {
            pick_path(st, PathPurpose::OpenScene, cmds);
        }
        let b = ui.button("Save scene…").on_hover_text(
            "avatar, garment, parameters, camera and pins as JSON; `tryon drape --scene` reads it",
        );
        if pressed(st, b, "Save scene…") {
            pick_path(st, PathPurpose::SaveScene, cmds);
        }
    });
    path_field(ui, st, cmds);
    ui.label(format!("avatar: {}", short(&model.avatar_label)));
    ui.label(format!("garment: {}", short(&model.garment.to_string())));
    egui::CollapsingHeader::new("Bundled files")
        .default_open(false)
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
        if ui
            .button("Reset")
            .on_hover_text("the garment back to its start (pins stay)")
            .clicked()
        {
            cmds.push(Command::Reset);
        }
        let settling = model.snapshot.as_ref().is_some_and(|s| s.settle.is_some());
        if settling {
            if pressed(st, ui.button("Stop settling"), "Stop settling") {
                cmds.push(Command::StopSettle);
            }
        } else {
            let b = ui.button("Settle now").on_hover_text(
                "simulate as fast as this machine allows until the cloth is at rest, then go on \
                 at real time (the simulation is otherwise paced to the wall clock)",
            );
            if pressed(st, b, "Settle now") {
                cmds.push(Command::Settle);
            }
        }
    });
    status_line(ui, model);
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
    params_controls(ui, model, st, cmds);
    view_controls(ui, model, cmds);
}

/// The path field that stands in for a file dialog, with the reason the dialog did not open.
fn path_field(ui: &mut egui::Ui, st: &mut UiState, cmds: &mut Vec<Command>) {
    let Some(prompt) = &mut st.path_prompt else {
        return;
    };
    let mut close = false;
    egui::Frame::group(ui.style()).show(ui, |ui| {
        ui.label(egui::RichText::new(&prompt.reason).weak());
        ui.horizontal(|ui| {
            let resp = ui.add(
                egui::TextEdit::singleline(&mut prompt.text)
                    .id(egui::Id::unique(PATH_FIELD))
                    .hint_text("path to the file")
                    .desired_width(170.0),
            );
            take_focus(st_focus(&mut st.focus_request, PATH_FIELD), &resp);
            let enter = resp.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            if (ui.button(prompt.purpose.verb()).clicked() || enter)
                && !prompt.text.trim().is_empty()
            {
                cmds.push(prompt.purpose.command(PathBuf::from(prompt.text.trim())));
                close = true;
            }
            if ui.button("Cancel").clicked() {
                close = true;
            }
        });
    });
    if close {
        st.path_prompt = None;
    }
}

/// The button was clicked, or a script pressed the button labelled `label`.
fn pressed(st: &mut UiState, resp: egui::Response, label: &str) -> bool {
    let scripted = st.press.as_deref() == Some(label);
    if scripted {
        st.press = None;
    }
    resp.clicked() || scripted
}

/// True once when `name` is the requested focus (and clears the request).
fn st_focus(request: &mut Option<String>, name: &str) -> bool {
    if request.as_deref() == Some(name) {
        *request = None;
        true
    } else {
        false
    }
}

fn take_focus(yes: bool, resp: &egui::Response) {
    if yes {
        resp.request_focus();
    }
}

/// Simulating / settling / at rest / paused, and what runs in the background: always two lines
/// so the controls below never move.
fn status_line(ui: &mut egui::Ui, model: &Model) {
    let lane = model.lanes().first();
    let n = lane.map(|l| l.positions.len()).unwrap_or(0);
    let asleep = lane.map(|l| l.asleep).unwrap_or(0);
    let at_rest = model.snapshot.as_ref().is_some_and(|s| s.at_rest);
    let settle = model.snapshot.as_ref().and_then(|s| s.settle);
    let state = if let Some(p) = settle {
        format!(
            "settling fast: {:.1} s simulated in {:.1} s, {asleep} of {n} asleep",
            p.simulated_s, p.wall_s
        )
    } else if !model.playing {
        "paused".to_string()
    } else if at_rest {
        "at rest: the simulation sleeps until something changes".to_string()
    } else {
        format!("settling: {asleep} of {n} particles asleep")
    };
    ui.horizontal(|ui| {
        let frac = if at_rest || n == 0 {
            1.0
        } else {
            asleep as f32 / n as f32
        };
        ui.add(
            egui::ProgressBar::new(frac)
                .desired_width(60.0)
                .desired_height(10.0),
        )
        .on_hover_text("share of the particles asleep (not stepped until touched)");
        ui.label(egui::RichText::new(state).weak());
    });
    ui.horizontal(|ui| match model.busy() {
        Some((what, t)) => {
            ui.spinner();
            ui.label(format!("{what} … {:.1} s", t.as_secs_f32()));
        }
        None => {
            ui.label(egui::RichText::new("no background work").weak());
        }
    });
}

/// The slider of the parameter `key`, built from its [`ParamSpec`]: label, unit, slider range,
/// log scale and the tooltip (what it does, the paper's symbol, unit, range, default).
fn spec_slider(ui: &mut egui::Ui, p: &mut SimParams, key: &str) {
    let Some(s) = params::spec(key) else {
        return;
    };
    slider_for(ui, p, s);
}

fn slider_for(ui: &mut egui::Ui, p: &mut SimParams, s: &ParamSpec) {
    let k = s.display_scale;
    let mut shown = (s.get)(p) * k;
    let text = if s.display_unit.is_empty() {
        s.label.to_string()
    } else {
        format!("{} ({})", s.label, s.display_unit)
    };
    let mut slider = egui::Slider::new(&mut shown, s.slider.0 * k..=s.slider.1 * k)
        .logarithmic(s.log)
        // a value outside the slider's range (from a file, or typed) stays as it is; the
        // table's valid range is enforced below
        .clamping(egui::SliderClamping::Never)
        .text(text);
    if s.integer {
        slider = slider.integer();
    }
    if ui.add(slider).on_hover_text(s.tooltip()).changed() {
        (s.set)(p, s.clamp(shown / k));
    }
}

/// Every parameter of `group` in table order, except those listed in `skip` (drawn elsewhere).
fn group_sliders(ui: &mut egui::Ui, p: &mut SimParams, group: ParamGroup, skip: &[&str]) {
    for s in params::SPECS
        .iter()
        .filter(|s| s.group == group && !skip.contains(&s.key))
    {
        slider_for(ui, p, s);
    }
}

fn params_controls(ui: &mut egui::Ui, model: &Model, st: &mut UiState, cmds: &mut Vec<Command>) {
    let mut p: SimParams = model.settings.params.clone();
    ui.horizontal(|ui| {
        let (u, r) = model.undo_redo();
        if ui
            .add_enabled(u > 0, egui::Button::new("Undo"))
            .on_hover_text("undo the last parameter change (Ctrl+Z)")
            .clicked()
        {
            cmds.push(Command::Undo);
        }
        if ui
            .add_enabled(r > 0, egui::Button::new("Redo"))
            .on_hover_text("redo (Ctrl+Shift+Z or Ctrl+Y)")
            .clicked()
        {
            cmds.push(Command::Redo);
        }
        if ui
            .button("Reset parameters")
            .on_hover_text("every parameter back to its default (undoable)")
            .clicked()
        {
            cmds.push(Command::ResetParams);
        }
    });
    egui::CollapsingHeader::new("Collision")
        .default_open(true)
        .show(ui, |ui| {
            ui.add_enabled_ui(!model.settings.compare, |ui| {
                ui.horizontal(|ui| {
                    ui.selectable_value(&mut p.collision, CollisionMode::Continuous, "continuous")
                        .on_hover_text("the paper's continuous test: the contact point on the path P'→P (§2.4)");
                    ui.selectable_value(&mut p.collision, CollisionMode::Discrete, "discrete")
                        .on_hover_text("Vassilev et al. 2001: a colliding particle goes back to P'");
                });
            });
            map_size_controls(ui, model, st, &mut p);
            group_sliders(ui, &mut p, ParamGroup::Collision, &["map_size"]);
            ui.checkbox(&mut p.ground, "ground plane at the feet")
                .on_hover_text("a floor at the ε-offset body's lowest point that the cloth collides with, with the same friction and restitution");
        });
    egui::CollapsingHeader::new("Cloth")
        .default_open(true)
        .show(ui, |ui| {
            fabric_list(ui, model, cmds);
            group_sliders(ui, &mut p, ParamGroup::Meshing, &[]);
            group_sliders(ui, &mut p, ParamGroup::Cloth, &[]);
        });
    egui::CollapsingHeader::new("Time stepping")
        .default_open(true)
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.label("integrator");
                ui.selectable_value(&mut p.integrator, Integrator::ExplicitEuler, "explicit")
                    .on_hover_text("the paper's symplectic Euler, step from the stability bound");
                ui.selectable_value(&mut p.integrator, Integrator::Xpbd, "XPBD")
                    .on_hover_text(
                        "XPBD with small steps: same springs and collision, fewer steps",
                    );
                ui.selectable_value(&mut p.integrator, Integrator::Pd, "PD")
                    .on_hover_text("Projective Dynamics: implicit Euler, one large step a frame");
            });
            ui.add_enabled_ui(p.integrator == Integrator::Xpbd, |ui| {
                spec_slider(ui, &mut p, "xpbd_substeps");
            });
            group_sliders(ui, &mut p, ParamGroup::Time, &["xpbd_substeps"]);
            let l = model.lanes().first();
            ui.label(format!(
                "step {:.3} ms × {} per frame",
                l.map(|l| l.last_frame.dt_s * 1000.0).unwrap_or(0.0),
                l.map(|l| l.last_frame.substeps).unwrap_or(0)
            ));
        });
    egui::CollapsingHeader::new("Seams")
        .default_open(false)
        .show(ui, |ui| group_sliders(ui, &mut p, ParamGroup::Seams, &[]));
    if p != model.settings.params {
        cmds.push(Command::SetParams(p));
    }
}

/// The fabric presets (`params::FABRICS`): picking one sets stretch, bend, density and
/// friction from its published measurements (one undo step); the list shows the fabric whose
/// values the sliders hold, else "custom".
fn fabric_list(ui: &mut egui::Ui, model: &Model, cmds: &mut Vec<Command>) {
    let current = params::Fabric::matching(&model.settings.params);
    ui.horizontal(|ui| {
        ui.label("fabric").on_hover_text(
            "a fabric preset from published Kawabata (KES-FB) measurements; see docs/fabrics.md \
             for the sources and the conversion to this model's springs",
        );
        egui::ComboBox::from_id_salt("fabric preset")
            .selected_text(current.map(|f| f.name).unwrap_or("custom"))
            .show_ui(ui, |ui| {
                for (i, f) in params::FABRICS.iter().enumerate() {
                    let tip = format!(
                        "stretch {:.0} N/m, bend {:.3} N/m at this spacing, {} g/m², friction {}\n\
                         from EMT {} %, B {} gf·cm²/cm\n{}",
                        f.stretch_stiffness_n_per_m(),
                        f.bend_stiffness_n_per_m(model.settings.params.particle_spacing_m as f64),
                        f.weight_g_per_m2,
                        f.miu
                            .map(|m| format!("{m} (KES MIU)"))
                            .unwrap_or_else(|| "unchanged (not published)".into()),
                        f.emt_pct,
                        f.bending_gf_cm2_per_cm,
                        f.source
                    );
                    if ui
                        .selectable_label(current == Some(f), f.name)
                        .on_hover_text(tip)
                        .clicked()
                    {
                        cmds.push(Command::ApplyFabric(i));
                    }
                }
            });
    });
}

/// The map size in pixels: a text field that accepts pixels (snapped to a power of two, applied
/// on Enter or when it loses focus) and a slider over the powers of two that applies on
/// release, so a drag bakes once.
fn map_size_controls(ui: &mut egui::Ui, model: &Model, st: &mut UiState, p: &mut SimParams) {
    let tip = match params::spec("map_size") {
        Some(s) => format!(
            "{}\nTyped values snap to the nearest power of two; the slider applies on release.",
            s.tooltip()
        ),
        None => String::new(),
    };
    ui.horizontal(|ui| {
        ui.label("map size").on_hover_text(&tip);
        let shown = st.map_size_drag.map(|e| 1u32 << e).unwrap_or(p.map_size);
        let text = st.map_size_text.get_or_insert_with(|| shown.to_string());
        let resp = ui
            .add(
                egui::TextEdit::singleline(text)
                    .id(egui::Id::unique(MAP_SIZE_FIELD))
                    .desired_width(52.0),
            )
            .on_hover_text(&tip);
        take_focus(st_focus(&mut st.focus_request, MAP_SIZE_FIELD), &resp);
        if resp.lost_focus() {
            if let Ok(v) = text.trim().parse::<f64>() {
                p.map_size = snap_map_size(v);
            }
            st.map_size_text = None;
        } else if !resp.has_focus() {
            st.map_size_text = None;
        }
        ui.label("px");
        // the slider walks the powers of two of the table's slider range
        let (lo, hi) = params::spec("map_size")
            .map(|s| (s.slider.0 as u32, s.slider.1 as u32))
            .unwrap_or(MAP_SIZE_RANGE);
        let (e_lo, e_hi) = (lo.max(1).ilog2(), hi.max(1).ilog2());
        let mut e = st
            .map_size_drag
            .unwrap_or_else(|| p.map_size.max(1).ilog2().clamp(e_lo, e_hi));
        let s = ui
            .add(
                egui::Slider::new(&mut e, e_lo..=e_hi)
                    .show_value(false)
                    .custom_formatter(|v, _| format!("{}", 1u32 << (v as u32))),
            )
            .on_hover_text(&tip);
        if s.dragged() {
            st.map_size_drag = Some(e);
            st.map_size_text = None;
        } else if s.drag_stopped() || s.changed() {
            st.map_size_drag = None;
            p.map_size = 1 << e;
        } else {
            st.map_size_drag = None;
        }
    });
    let baked = model.baked_map_size();
    let last = match baked {
        Some(s) => format!("last bake {:.0} ms ({s}² px)", model.bake_ms),
        None => "not baked yet".into(),
    };
    ui.label(egui::RichText::new(last).weak());
}

fn view_controls(ui: &mut egui::Ui, model: &Model, cmds: &mut Vec<Command>) {
    egui::CollapsingHeader::new("View")
        .default_open(true)
        .show(ui, |ui| {
            let mut s = model.settings.clone();
            let r = &mut s.render;
            ui.horizontal_wrapped(|ui| {
                ui.checkbox(&mut r.avatar, "avatar");
                ui.checkbox(&mut r.cloth, "cloth");
                ui.checkbox(&mut r.wireframe, "wireframe");
                ui.checkbox(&mut r.particles, "particles (colliding red)");
                ui.checkbox(&mut r.grid, "ground grid");
                ui.checkbox(&mut s.msaa, "4× MSAA")
                    .on_hover_text("smoother edges; slow on software rasterisers");
                ui.checkbox(&mut s.show_debug, "debug maps panel");
                ui.checkbox(&mut s.show_stats, "stats panel");
            });
            // these two have their own commands (scripts use them too)
            s.render.strain = model.settings.render.strain;
            s.render.cloth_color = model.settings.render.cloth_color;
            if s != model.settings {
                cmds.push(Command::SetView(Box::new(s)));
            }
            ui.horizontal_wrapped(|ui| {
                let mut on = model.settings.render.strain;
                if ui
                    .checkbox(&mut on, "strain colours")
                    .on_hover_text(format!(
                        "colour the cloth by the stretch strain (length / rest − 1) of each \
                         particle's springs: 0 is the garment colour, {:.0} % or more red",
                        super::model::STRAIN_RED * 100.0
                    ))
                    .changed()
                {
                    cmds.push(Command::StrainColours(on));
                }
                let mut custom = model.settings.render.cloth_color.is_some();
                if ui
                    .checkbox(&mut custom, "garment colour")
                    .on_hover_text("one colour for the garment; off: blue outside, orange inside")
                    .changed()
                {
                    cmds.push(Command::GarmentColour(custom.then_some([200, 60, 70])));
                }
                if let Some(c) = model.settings.render.cloth_color {
                    let mut c = c;
                    if ui.color_edit_button_srgb(&mut c).changed() {
                        cmds.push(Command::GarmentColour(Some(c)));
                    }
                }
            });
            ui.horizontal_wrapped(|ui| {
                for p in CameraPreset::ALL {
                    if ui.button(p.name()).clicked() {
                        cmds.push(Command::CameraPreset(p));
                    }
                }
                let mut spin = model.turntable;
                if ui.checkbox(&mut spin, "turntable").changed() {
                    cmds.push(Command::Turntable(spin));
                }
            });
            ui.horizontal(|ui| {
                if ui.button("Frame all (F)").clicked() {
                    cmds.push(Command::FrameAll);
                }
                if ui
                    .add_enabled(!model.pins.is_empty(), egui::Button::new("Clear pins"))
                    .clicked()
                {
                    cmds.push(Command::ClearPins);
                }
            });
            ui.label(egui::RichText::new(
                "drag cloth: grab · Shift+click cloth: pin/unpin · drag elsewhere (or Alt+drag): orbit · right/middle drag: pan · wheel: zoom · F: frame all · F12: screenshot · Ctrl+Z: undo",
            ).weak());
        });
}

/// Screenshot and export controls.
fn output_controls(ui: &mut egui::Ui, model: &Model, st: &mut UiState, cmds: &mut Vec<Command>) {
    let mut s = model.settings.clone();
    ui.horizontal(|ui| {
        if ui
            .button("Screenshot")
            .on_hover_text("F12 or Ctrl+S; saved as PNG in the folder below")
            .clicked()
        {
            cmds.push(Command::Screenshot(None));
        }
        ui.checkbox(&mut s.screenshot_panels, "whole window (panels)");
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
                s.screenshot_dir = PathBuf::from(t);
            }
        }
        if ui
            .button("…")
            .on_hover_text("choose the screenshot folder")
            .clicked()
            && dialog_unavailable().is_none()
        {
            if let Some(dir) = rfd::FileDialog::new()
                .set_directory(&model.settings.screenshot_dir)
                .pick_folder()
            {
                st.screenshot_dir_text = Some(dir.display().to_string());
                s.screenshot_dir = dir;
            }
        }
    });
    if s != model.settings {
        cmds.push(Command::SetView(Box::new(s)));
    }
    ui.horizontal(|ui| {
        if ui
            .button("Export garment…")
            .on_hover_text("the draped garment as .glb or .obj (normals and pattern UVs)")
            .clicked()
        {
            let default_name = format!("tryon-garment-{}.glb", super::picture::timestamp());
            let fallback = model.settings.screenshot_dir.join(&default_name);
            if dialog_unavailable().is_some() {
                cmds.push(Command::Export(fallback));
                return;
            }
            let t0 = std::time::Instant::now();
            let picked = rfd::FileDialog::new()
                .add_filter("binary glTF", &["glb"])
                .add_filter("Wavefront OBJ", &["obj"])
                .set_file_name(&default_name)
                .save_file();
            match picked {
                Some(p) => cmds.push(Command::Export(p)),
                // no dialog could open (no portal): it returns at once; use the default path
                None if t0.elapsed() < std::time::Duration::from_millis(300) => {
                    cmds.push(Command::Export(fallback))
                }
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

/// Colours of the particle overlay on the maps, by state.
const DOT_FREE: Color32 = Color32::from_rgba_premultiplied(84, 140, 178, 140);
const DOT_CONTACT: Color32 = Color32::from_rgb(255, 40, 30);
const DOT_PINNED: Color32 = Color32::YELLOW;
const DOT_GRABBED: Color32 = Color32::WHITE;

/// One pair of depth/normal maps the debug window can show.
struct MapLayer<'a> {
    /// Selector label.
    label: String,
    /// What the pair holds, for the line under the selector.
    about: String,
    maps: &'a BodyMaps,
    /// The side view's maps: baked on the body turned by `bake::side::turn`.
    turned: bool,
}

/// The layer pairs of the maps in use: the two maps (or slab 0 of the layered maps), each
/// extra slab, and the side view's slabs.
fn map_layers(model: &Model) -> Vec<MapLayer<'_>> {
    let Some(maps) = model.maps.as_deref() else {
        return Vec::new();
    };
    let Some(l) = model.layers.as_deref() else {
        return vec![MapLayer {
            label: "layers 1-2".into(),
            about: "the two maps: every ray crosses the body at most twice, or the layered maps are off above 2048²".into(),
            maps,
            turned: false,
        }];
    };
    let mut v = vec![MapLayer {
        label: "layers 1-2".into(),
        about: "nearest entry and last exit of each ray, or the longest inside interval where a ray has several".into(),
        maps: &l.slabs[0],
        turned: false,
    }];
    for (j, s) in l.slabs.iter().enumerate().skip(1) {
        v.push(MapLayer {
            label: format!("layers {}-{}", 2 * j + 1, 2 * j + 2),
            about: format!(
                "interval {} of the rays that cross the body more than twice: the {} pixels where the two-map method was ambiguous",
                j + 1,
                l.stats.multi_pixels
            ),
            maps: s,
            turned: false,
        });
    }
    if let Some(side) = l.side() {
        for (j, s) in side.maps.slabs.iter().enumerate() {
            v.push(MapLayer {
                label: format!("side {}-{}", 2 * j + 1, 2 * j + 2),
                about: format!(
                    "the side view (body turned a quarter turn), read in {} tiles where the front/back maps missed {} of {} points under the surface",
                    side.stats.tiles, side.stats.missed_front, side.stats.probes
                ),
                maps: s,
                turned: true,
            });
        }
    }
    v
}

fn debug_maps(ui: &mut egui::Ui, model: &Model, st: &mut UiState) {
    ui.strong("Debug: body maps");
    let layers = map_layers(model);
    if layers.is_empty() {
        ui.label("no maps baked");
        return;
    }
    if st.layer >= layers.len() {
        st.layer = 0;
    }
    if layers.len() > 1 {
        ui.horizontal_wrapped(|ui| {
            for (k, l) in layers.iter().enumerate() {
                let r = ui
                    .selectable_label(st.layer == k, l.label.as_str())
                    .on_hover_text(l.about.as_str());
                if pressed(st, r, &l.label) {
                    st.layer = k;
                }
            }
        });
    }
    let layer = &layers[st.layer];
    ui.label(egui::RichText::new(layer.about.as_str()).small());
    let maps = layer.maps;
    let turn = if layer.turned {
        crate::bake::side::turn()
    } else {
        glam::Quat::IDENTITY
    };
    if st.textures_revision != (model.maps_revision, st.layer) {
        st.textures = MapKind::ALL
            .iter()
            .map(|&k| {
                let tex =
                    ui.ctx()
                        .load_texture(k.name(), map_image(maps, k), TextureOptions::NEAREST);
                (k, tex)
            })
            .collect();
        st.textures_revision = (model.maps_revision, st.layer);
    }
    ui.horizontal_wrapped(|ui| {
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
    ui.horizontal_wrapped(|ui| {
        for (c, what) in [
            (DOT_FREE, "free"),
            (DOT_CONTACT, "in contact"),
            (DOT_PINNED, "pinned"),
            (DOT_GRABBED, "grabbed"),
        ] {
            let (r, _) = ui.allocate_exact_size(Vec2::splat(10.0), egui::Sense::hover());
            ui.painter().circle_filled(r.center(), 4.0, c);
            ui.label(egui::RichText::new(what).small());
        }
    })
    .response
    .on_hover_text("only the particles nearer this map's camera (front or back) are shown");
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
    // the cloth particles that belong to this map (nearer its camera), by state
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
        // one mesh of square dots (two triangles each, no anti-aliased rim): a software
        // rasteriser pays for every triangle, and egui's circles are ~20 with their feathering
        let mut dots = egui::Mesh::default();
        let side = st.map.side();
        let r = (1.0 + 0.3 * st.zoom).min(4.0);
        let grabbed = model.grab.map(|g| g.particle);
        for (i, p) in lane.positions.iter().enumerate() {
            let q = maps.frame.to_side_image(turn * *p, side, maps.size);
            // normalised depths from the two cameras add up to one: nearer this one below 0.5
            if q.z > 0.5 {
                continue;
            }
            let s = to_screen(q.x, q.y);
            if !rect.contains(s) {
                continue;
            }
            let (col, rad) = if grabbed == Some(i) {
                (DOT_GRABBED, r * 2.0)
            } else if lane.pinned.get(i).copied().unwrap_or(false) {
                (DOT_PINNED, r * 1.6)
            } else if lane.in_contact.get(i).copied().unwrap_or(false) {
                (DOT_CONTACT, r * 1.3)
            } else {
                (DOT_FREE, r)
            };
            dots.add_colored_rect(Rect::from_center_size(s, Vec2::splat(2.0 * rad)), col);
        }
        painter.add(egui::Shape::mesh(dots));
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

/// A column header with its explanation on hover.
fn header(ui: &mut egui::Ui, h: &str, tip: &str) {
    ui.label(egui::RichText::new(h).strong()).on_hover_text(tip);
}

fn stats(ui: &mut egui::Ui, model: &Model, st: &UiState) {
    let last = model.history.back().copied().unwrap_or_default();
    let state = match &model.snapshot {
        Some(s) if s.at_rest && model.playing => "at rest (sleeping)",
        _ if model.playing => "simulating",
        _ => "paused",
    };
    ui.columns(2, |cols| {
        let [ui, plot_ui] = cols else { return };
        {
            egui::Grid::new("stats grid").num_columns(4).show(ui, |ui| {
                header(ui, "UI fps", "window redraws per second over the last two seconds");
                ui.label(format!("{:.1}", st.fps));
                header(ui, "particles", "cloth particles of the garment");
                ui.label(format!("{}", model.particles));
                ui.end_row();
                header(ui, "last bake", "wall time of the last finished bake: the four maps on the GPU, then the layered maps and side view (depth peeling on the GPU; on the CPU with a software adapter such as lavapipe)");
                ui.label(format!("{:.1} ms", model.bake_ms));
                header(ui, "simulation", "what the simulation thread is doing");
                ui.label(state);
                ui.end_row();
                header(ui, "collision", "collision detection + response in the last simulated frame (all steps)");
                ui.label(format!("{:.2} ms", last.collision_ms));
                header(ui, "cloth", "spring forces + integration in the last simulated frame (all steps)");
                ui.label(format!("{:.2} ms", last.cloth_ms));
                ui.end_row();
                header(ui, "redraw", "wall time of the last redraw (input, UI, scene, panels, present)");
                ui.label(format!("{:.1} ms", model.redraw_ms));
                header(ui, "sim frame", "wall time between two simulated frames");
                ui.label(format!("{:.0} ms wall", last.frame_ms));
                ui.end_row();
                header(
                    ui,
                    "real time",
                    "real-time factor: simulated seconds per wall second over the last 2 s. The \
                     simulation is paced to the wall clock (1.00×) when the machine keeps up; \
                     below 1 it cannot; above 1 during Settle now",
                );
                let snap = model.snapshot.as_ref();
                ui.label(match snap.and_then(|s| s.realtime_factor) {
                    Some(f) if snap.is_some_and(|s| s.settle.is_some()) => {
                        format!("{f:.2}× (settling)")
                    }
                    Some(f) if f < 0.95 => format!("{f:.2}× (cannot keep up)"),
                    Some(f) => format!("{f:.2}×"),
                    None => "–".into(),
                });
                header(ui, "integrator", "the time integrator stepping the cloth, and its steps per frame");
                let l0 = model.lanes().first();
                ui.label(l0.map(|l| format!("{} × {} steps", l.integrator.name(), l.last_frame.substeps)).unwrap_or_else(|| "–".into()));
                ui.end_row();
                header(
                    ui,
                    "self-collision",
                    "the cloth self-collision stage in the last simulated frame: wall time, \
                     passes (each after a step that moved some particle half the self thickness) \
                     and particle–triangle self-contacts resolved, and the thickness kept (at \
                     most half the cloth's mean edge length: marked \"capped\" when that is less \
                     than the slider's); off while the self thickness is 0",
                );
                ui.label(match l0 {
                    Some(l) if model.settings.params.self_thickness_m > 0.0 => {
                        let st = &l.last_frame.stages;
                        // the thickness kept, where the frame ran the stage (not at rest)
                        let kept = l.last_frame.self_thickness_m;
                        let thickness = if kept <= 0.0 {
                            String::new()
                        } else if kept < model.settings.params.self_thickness_m {
                            format!(" · {:.1} mm (capped)", kept * 1e3)
                        } else {
                            format!(" · {:.1} mm", kept * 1e3)
                        };
                        format!(
                            "{:.1} ms · {} passes · {} contacts{thickness}",
                            st.self_ms, st.self_passes, st.self_contacts
                        )
                    }
                    Some(_) => "off".into(),
                    None => "–".into(),
                });
                ui.end_row();
            });
            ui.separator();
            egui::Grid::new("lane grid")
                .num_columns(10)
                .striped(true)
                .show(ui, |ui| {
                    for (h, tip) in [
                        ("method", "collision method of this simulation"),
                        ("sim time", "simulated seconds since the start"),
                        ("contacts", "particles touching the body at the end of the last frame"),
                        ("inside (maps)", "particles inside the ε-offset body by the maps' point test (§2.4)"),
                        ("penetrating", "particles inside the body mesh by the exact winding-number test (refreshed about once a second)"),
                        ("contact std", "standard deviation of the distance to the body over particles within 2ε: small is a smooth drape"),
                        ("ms/step", "wall milliseconds per integration step (collision + cloth)"),
                        ("iter/frame", "integrator iterations in the last frame (the solver's iterations summed over its steps; 1 per step for explicit Euler)"),
                        ("strain mean / max", "positive edge strain (length / rest − 1) of the stretch springs in the last frame"),
                        ("max speed", "fastest particle, metres per second"),
                    ] {
                        header(ui, h, tip);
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
                        ui.label(format!("{}", l.last_frame.stages.iterations));
                        ui.label(format!("{:.3} / {:.3}", l.strain_mean, l.strain_max));
                        ui.label(format!("{:.3} m/s", l.max_speed));
                        ui.end_row();
                    }
                });
        }
        let series = |f: fn(&super::model::FrameSample) -> f64| -> egui_plot::PlotPoints<'static> {
            model
                .history
                .iter()
                .enumerate()
                .map(|(i, s)| [i as f64, f(s)])
                .collect::<Vec<_>>()
                .into()
        };
        let ui = plot_ui;
        egui_plot::Plot::new("timings")
            .height(ui.available_height().max(120.0))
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
                plot.line(egui_plot::Line::new("redraw", series(|s| s.render_ms)));
            });
    });
}
