//! Scripted input, for tests and for the screenshots in `docs/`: `TRYON_SCRIPT=FILE` runs a
//! list of actions, one a line, through the same paths as a user. Keys, text and the mouse are
//! injected as egui input events (so typing 256 into the map-size field is typing, and a grab is
//! a press and a drag on the 3D view); commands with no widget path (save a scene, a camera
//! preset, a screenshot to a given file) are pushed as [`Command`]s, as the panels do.
//!
//! ```text
//! # comment
//! wait 1.5                 # seconds
//! wait-jobs 30             # until no background job runs (at most 30 s)
//! wait-rest 30             # until no job runs and the cloth is at rest (at most 30 s)
//! button Open avatar…      # press the button with this label, as a click does
//! focus map-size           # keyboard focus to a named field (ui::MAP_SIZE_FIELD, ui::PATH_FIELD)
//! key ctrl+a               # a key, with modifiers (ctrl, shift, alt)
//! type 256                 # text typed into the focused field
//! hover-particle 120       # the pointer onto particle 120 of the first simulation
//! hover 0.5 0.4            # the pointer to this fraction of the 3D view (x, y)
//! mouse-down [shift]       # press the left button where the pointer is
//! drag-by 0 -80 10         # move the pointer by (dx, dy) points over 10 frames
//! mouse-up
//! click [shift]            # press and release
//! camera front             # a camera preset (front, back, left, right, top)
//! compare on|off | turntable on|off
//! frame-all | pause | play | reset | undo | redo | reset-params
//! settle | stop-settle     # Settle now (as fast as the machine allows until rest) / stop it
//! fabric denim             # a fabric preset by name (params::FABRICS)
//! strain on|off            # strain colouring
//! garment-colour 200 60 70 | garment-colour off   # the garment's sRGB colour
//! save-scene FILE | open-scene FILE
//! screenshot FILE [window] # PNG of the 3D view (or of the whole window)
//! state FILE [I J ...|all] # the viewer's state as JSON, with the positions of particles I, J
//! quit
//! ```

use super::model::{CameraPreset, Command, Model};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// One line of a script.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// Wait this long.
    Wait(Duration),
    /// Wait until no background job runs, at most this long.
    WaitJobs(Duration),
    /// Wait until no job runs and the cloth is at rest (or paused), at most this long.
    WaitRest(Duration),
    /// Give keyboard focus to the widget with this id.
    Focus(String),
    /// Press the button with this label, as a click does.
    Button(String),
    /// Press (and release) a key with modifiers.
    Key(egui::Key, egui::Modifiers),
    /// Type text.
    Type(String),
    /// Move the pointer onto a particle of the first simulation.
    HoverParticle(usize),
    /// Move the pointer to a fraction (x, y) of the 3D view.
    Hover(f32, f32),
    /// Press the primary button (with Shift when true).
    MouseDown(bool),
    /// Move the pointer by (dx, dy) points over this many frames.
    DragBy(f32, f32, u32),
    /// Release the primary button.
    MouseUp,
    /// A command, as a panel would push it.
    Do(Command),
    /// A screenshot to this file, of the whole window when true.
    Screenshot(PathBuf, bool),
    /// Write the state as JSON, with these particles' positions.
    State(PathBuf, Vec<usize>),
    /// Close the viewer.
    Quit,
}

/// What a script wants this frame.
#[derive(Debug, Default)]
pub struct Actions {
    /// Input events for egui.
    pub events: Vec<egui::Event>,
    /// Modifiers held this frame.
    pub modifiers: egui::Modifiers,
    /// Widget (by name) to give keyboard focus to this frame.
    pub focus: Option<String>,
    /// Button (by label) to press this frame.
    pub press: Option<String>,
    /// Commands to apply after the UI's.
    pub commands: Vec<Command>,
    /// A whole-window screenshot to this file.
    pub window_shot: Option<PathBuf>,
    /// State files to write (after this frame), with the particles to include.
    pub state: Vec<(PathBuf, Vec<usize>)>,
    /// Close the viewer.
    pub quit: bool,
}

/// A running script.
#[derive(Debug)]
pub struct Script {
    steps: Vec<Step>,
    next: usize,
    /// When the current wait began.
    waiting_since: Option<Instant>,
    /// Frames of the current drag left, and the step per frame.
    drag: Option<(u32, egui::Vec2)>,
    pointer: egui::Pos2,
    down: bool,
    shift: bool,
    /// Frames to let pass before the next step (egui needs a frame between press and move).
    settle: u32,
}

fn parse_f32(s: Option<&str>, what: &str) -> Result<f32, String> {
    let s = s.ok_or_else(|| format!("missing {what}"))?;
    s.parse::<f32>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("{what}: '{s}' is not a number"))
}

fn seconds(s: Option<&str>, default: f32) -> Result<Duration, String> {
    let v = match s {
        Some(_) => parse_f32(s, "seconds")?,
        None => default,
    };
    if v < 0.0 {
        return Err("seconds must not be negative".into());
    }
    Ok(Duration::from_secs_f32(v))
}

fn parse_key(spec: &str) -> Result<(egui::Key, egui::Modifiers), String> {
    let mut mods = egui::Modifiers::NONE;
    let mut key = None;
    for part in spec.split('+') {
        match part.to_ascii_lowercase().as_str() {
            "ctrl" | "cmd" | "command" => mods |= egui::Modifiers::COMMAND,
            "shift" => mods |= egui::Modifiers::SHIFT,
            "alt" => mods |= egui::Modifiers::ALT,
            _ => {
                let name = match part.len() {
                    1 => part.to_ascii_uppercase(),
                    _ => {
                        let mut c = part.chars();
                        c.next()
                            .map(|f| f.to_ascii_uppercase().to_string() + c.as_str())
                            .unwrap_or_default()
                    }
                };
                key = Some(
                    egui::Key::from_name(&name).ok_or_else(|| format!("unknown key '{part}'"))?,
                );
            }
        }
    }
    Ok((key.ok_or_else(|| format!("'{spec}' names no key"))?, mods))
}

/// Parses one line (without its comment); None for a blank line.
fn parse_line(line: &str) -> Result<Option<Step>, String> {
    let line = line.split('#').next().unwrap_or("").trim();
    if line.is_empty() {
        return Ok(None);
    }
    let (word, rest) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
    let rest = rest.trim();
    let mut args = rest.split_whitespace();
    let path = |r: &str| -> Result<PathBuf, String> {
        if r.is_empty() {
            Err(format!("{word} needs a file"))
        } else {
            Ok(PathBuf::from(r))
        }
    };
    let step = match word {
        "wait" => Step::Wait(seconds(args.next(), 1.0)?),
        "wait-jobs" => Step::WaitJobs(seconds(args.next(), 60.0)?),
        "wait-rest" => Step::WaitRest(seconds(args.next(), 60.0)?),
        "focus" => Step::Focus(args.next().ok_or("focus needs a widget name")?.to_string()),
        "button" if !rest.is_empty() => Step::Button(rest.to_string()),
        "key" => {
            let (k, m) = parse_key(args.next().ok_or("key needs a key name")?)?;
            Step::Key(k, m)
        }
        "type" => Step::Type(rest.to_string()),
        "hover-particle" => Step::HoverParticle(
            args.next()
                .and_then(|s| s.parse().ok())
                .ok_or("hover-particle needs a particle number")?,
        ),
        "hover" => Step::Hover(parse_f32(args.next(), "x")?, parse_f32(args.next(), "y")?),
        "mouse-down" => Step::MouseDown(rest == "shift"),
        "drag-by" => {
            let dx = parse_f32(args.next(), "dx")?;
            let dy = parse_f32(args.next(), "dy")?;
            let n = args.next().and_then(|s| s.parse().ok()).unwrap_or(10u32);
            Step::DragBy(dx, dy, n.max(1))
        }
        "mouse-up" => Step::MouseUp,
        // a press; `Script::parse` adds the release
        "click" => Step::MouseDown(rest == "shift"),
        "camera" => Step::Do(Command::CameraPreset(
            CameraPreset::from_name(rest)
                .ok_or_else(|| format!("unknown camera preset '{rest}'"))?,
        )),
        "compare" if rest == "on" || rest == "off" => Step::Do(Command::SetCompare(rest == "on")),
        "turntable" if rest == "on" || rest == "off" => Step::Do(Command::Turntable(rest == "on")),
        "frame-all" => Step::Do(Command::FrameAll),
        "pause" => Step::Do(Command::Pause),
        "play" => Step::Do(Command::Play),
        "reset" => Step::Do(Command::Reset),
        "undo" => Step::Do(Command::Undo),
        "redo" => Step::Do(Command::Redo),
        "reset-params" => Step::Do(Command::ResetParams),
        "settle" => Step::Do(Command::Settle),
        "stop-settle" => Step::Do(Command::StopSettle),
        "fabric" => Step::Do(Command::ApplyFabric(
            crate::params::FABRICS
                .iter()
                .position(|f| f.name == rest)
                .ok_or_else(|| {
                    let names: Vec<&str> = crate::params::FABRICS.iter().map(|f| f.name).collect();
                    format!("unknown fabric '{rest}': one of {names:?}")
                })?,
        )),
        "strain" if rest == "on" || rest == "off" => Step::Do(Command::StrainColours(rest == "on")),
        "garment-colour" | "garment-color" if rest == "off" => {
            Step::Do(Command::GarmentColour(None))
        }
        "garment-colour" | "garment-color" => {
            let mut c = [0u8; 3];
            for (k, v) in c.iter_mut().enumerate() {
                *v = args.next().and_then(|a| a.parse().ok()).ok_or_else(|| {
                    format!("garment-colour needs three 0-255 values (component {k})")
                })?;
            }
            Step::Do(Command::GarmentColour(Some(c)))
        }
        "save-scene" => Step::Do(Command::SaveScene(path(rest)?)),
        "open-scene" => Step::Do(Command::OpenScene(path(rest)?)),
        "screenshot" => {
            let (file, window) = match rest.strip_suffix(" window") {
                Some(f) => (f.trim(), true),
                None => (rest, false),
            };
            Step::Screenshot(path(file)?, window)
        }
        "state" => {
            let file = args.next().ok_or("state needs a file")?;
            let ids = args
                .map(|s| match s {
                    "all" => Ok(ALL_PARTICLES),
                    _ => s
                        .parse::<usize>()
                        .map_err(|_| format!("'{s}' is not a particle number")),
                })
                .collect::<Result<Vec<_>, _>>()?;
            Step::State(PathBuf::from(file), ids)
        }
        "quit" => Step::Quit,
        _ => return Err(format!("unknown action '{word}'")),
    };
    Ok(Some(step))
}

impl Script {
    /// Reads a script; errors name the file, the line and the problem.
    pub fn load(path: &Path) -> anyhow::Result<Script> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("cannot read script {}: {e}", path.display()))?;
        Script::parse(&text).map_err(|e| anyhow::anyhow!("script {}: {e}", path.display()))
    }

    /// Parses a script's text.
    pub fn parse(text: &str) -> Result<Script, String> {
        let mut steps = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let first = line.split('#').next().unwrap_or("").trim();
            let is_click = first.split_whitespace().next() == Some("click");
            match parse_line(line) {
                Ok(Some(s)) => {
                    steps.push(s);
                    if is_click {
                        steps.push(Step::MouseUp);
                    }
                }
                Ok(None) => {}
                Err(e) => return Err(format!("line {}: {e}", n + 1)),
            }
        }
        Ok(Script {
            steps,
            next: 0,
            waiting_since: None,
            drag: None,
            pointer: egui::Pos2::ZERO,
            down: false,
            shift: false,
            settle: 0,
        })
    }

    /// Every step has run.
    pub fn done(&self) -> bool {
        self.next >= self.steps.len() && self.drag.is_none()
    }

    /// The actions for this frame: runs steps until one has to wait for a later frame.
    pub fn frame(&mut self, model: &Model, ui: &super::ui::UiState) -> Actions {
        let mut a = Actions {
            modifiers: if self.shift {
                egui::Modifiers::SHIFT
            } else {
                egui::Modifiers::NONE
            },
            ..Default::default()
        };
        if let Some((left, step)) = self.drag {
            self.pointer += step;
            a.events.push(egui::Event::PointerMoved(self.pointer));
            self.drag = (left > 1).then_some((left - 1, step));
            return a;
        }
        if self.settle > 0 {
            self.settle -= 1;
            return a;
        }
        while let Some(step) = self.steps.get(self.next).cloned() {
            let waited = *self.waiting_since.get_or_insert_with(Instant::now);
            let waited = waited.elapsed();
            let done = match step {
                Step::Wait(d) => waited >= d,
                Step::WaitJobs(d) => model.busy().is_none() || waited >= d,
                Step::WaitRest(d) => model.idle() || waited >= d,
                _ => true,
            };
            if !done {
                return a;
            }
            self.waiting_since = None;
            self.next += 1;
            // input steps end the frame: egui sees one change per frame, as from a user
            let was_press = matches!(step, Step::MouseDown(_));
            let end_frame = match step {
                Step::Wait(_) | Step::WaitJobs(_) | Step::WaitRest(_) => false,
                Step::Focus(name) => {
                    a.focus = Some(name);
                    true
                }
                Step::Button(label) => {
                    a.press = Some(label);
                    true
                }
                Step::Key(key, modifiers) => {
                    for pressed in [true, false] {
                        a.events.push(egui::Event::Key {
                            key,
                            physical_key: None,
                            pressed,
                            repeat: false,
                            modifiers,
                        });
                    }
                    a.modifiers = modifiers;
                    true
                }
                Step::Type(t) => {
                    a.events.push(egui::Event::Text(t));
                    true
                }
                Step::HoverParticle(i) => {
                    match super::ui::particle_screen_pos(model, ui, i) {
                        Some(p) => self.pointer = p,
                        None => eprintln!("tryon: script: particle {i} is not in view"),
                    }
                    a.events.push(egui::Event::PointerMoved(self.pointer));
                    true
                }
                Step::Hover(fx, fy) => {
                    let r = ui.view_rect;
                    self.pointer = r.min + egui::vec2(fx * r.width(), fy * r.height());
                    a.events.push(egui::Event::PointerMoved(self.pointer));
                    true
                }
                Step::MouseDown(shift) => {
                    self.shift = shift;
                    self.down = true;
                    let modifiers = if shift {
                        egui::Modifiers::SHIFT
                    } else {
                        egui::Modifiers::NONE
                    };
                    a.modifiers = modifiers;
                    a.events.push(egui::Event::PointerButton {
                        pos: self.pointer,
                        button: egui::PointerButton::Primary,
                        pressed: true,
                        modifiers,
                    });
                    true
                }
                Step::DragBy(dx, dy, n) => {
                    self.drag = Some((n, egui::vec2(dx, dy) / n as f32));
                    true
                }
                Step::MouseUp => {
                    self.down = false;
                    a.events.push(egui::Event::PointerButton {
                        pos: self.pointer,
                        button: egui::PointerButton::Primary,
                        pressed: false,
                        modifiers: a.modifiers,
                    });
                    self.shift = false;
                    true
                }
                Step::Do(c) => {
                    a.commands.push(c);
                    true
                }
                Step::Screenshot(p, window) => {
                    if window {
                        a.window_shot = Some(p);
                    } else {
                        a.commands.push(Command::Screenshot(Some(p)));
                    }
                    true
                }
                Step::State(p, ids) => {
                    a.state.push((p, ids));
                    true
                }
                Step::Quit => {
                    a.quit = true;
                    true
                }
            };
            if end_frame {
                // a press followed by a release (a click) lets go on the very next frame, as a
                // hand does: on a slow machine two frames can outlast egui's click duration
                let click = was_press && self.steps.get(self.next) == Some(&Step::MouseUp);
                self.settle = if click { 0 } else { 1 };
                return a;
            }
        }
        a
    }
}

/// `state FILE all`: every particle's position.
const ALL_PARTICLES: usize = usize::MAX;

/// The viewer's state as a script's `state` action writes it (JSON); each listed particle
/// with its world position (metres) and where it is in the window (`screen`, points from the
/// window's top left, None when out of view).
pub fn state_json(model: &Model, ui: &super::ui::UiState, ids: &[usize]) -> serde_json::Value {
    let lane = model.lanes().first();
    let all: Vec<usize>;
    let ids = if ids.contains(&ALL_PARTICLES) {
        all = (0..lane.map(|l| l.positions.len()).unwrap_or(0)).collect();
        &all[..]
    } else {
        ids
    };
    let pos = |i: usize| lane.and_then(|l| l.positions.get(i)).map(|p| p.to_array());
    let c = &model.camera;
    serde_json::json!({
        "avatar": model.avatar_label,
        "avatar_path": model.avatar_path(),
        "garment": model.garment.to_string(),
        "particles": model.particles,
        "params": model.settings.params,
        "baked_map_size": model.baked_map_size(),
        "bake_ms": model.bake_ms,
        "busy": model.busy().map(|(w, _)| w.to_string()),
        "playing": model.playing,
        "at_rest": model.snapshot.as_ref().is_some_and(|s| s.at_rest),
        "frames": lane.map(|l| l.frames),
        "pins": model.pins.iter().collect::<Vec<_>>(),
        "pinned_in_simulation": lane.map(|l| l.pinned.iter().enumerate().filter(|(_, &p)| p).map(|(i, _)| i).collect::<Vec<_>>()),
        "grab": model.grab.map(|g| serde_json::json!({"particle": g.particle, "target": g.target.to_array(), "position": pos(g.particle)})),
        "positions": ids.iter().map(|&i| serde_json::json!({"particle": i, "position": pos(i), "screen": super::ui::particle_screen_pos(model, ui, i).map(|p| [p.x, p.y])})).collect::<Vec<_>>(),
        "camera": {"yaw": c.yaw, "pitch": c.pitch, "distance": c.distance, "target": c.target.to_array()},
        "time_s": lane.map(|l| l.time_s),
        "integrator": lane.map(|l| l.integrator.name()),
        "iterations": lane.map(|l| l.last_frame.stages.iterations),
        "self_collision": lane.map(|l| serde_json::json!({"ms": l.last_frame.stages.self_ms, "passes": l.last_frame.stages.self_passes, "contacts": l.last_frame.stages.self_contacts, "thickness_m": l.last_frame.self_thickness_m})),
        "substeps": lane.map(|l| l.last_frame.substeps),
        "strain": lane.map(|l| serde_json::json!({"mean": l.strain_mean, "max": l.strain_max})),
        "realtime_factor": model.snapshot.as_ref().and_then(|s| s.realtime_factor),
        "settling": model.snapshot.as_ref().and_then(|s| s.settle).map(|p| serde_json::json!({"simulated_s": p.simulated_s, "wall_s": p.wall_s})),
        "settled": model.snapshot.as_ref().and_then(|s| s.settled).map(|(_, rested, p)| serde_json::json!({"rested": rested, "simulated_s": p.simulated_s, "wall_s": p.wall_s})),
        "lanes": model.lanes().iter().map(|l| serde_json::json!({"mode": l.mode.name(), "time_s": l.time_s, "frames": l.frames})).collect::<Vec<_>>(),
        "fabric": crate::params::Fabric::matching(&model.settings.params).map(|f| f.name),
        "render": {"strain": model.settings.render.strain, "cloth_color": model.settings.render.cloth_color},
        "wall_s": model.started.elapsed().as_secs_f64(),
        "undo_redo": model.undo_redo(),
        "error": model.error.as_ref().map(|e| e.0.clone()),
        "info": model.info.as_ref().map(|e| e.0.clone()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_action_and_names_bad_lines() {
        let s = Script::parse(
            "# a comment\nwait 0.5\nfocus map-size\nkey ctrl+a\ntype 256\nkey enter\n\
             hover-particle 3\nmouse-down\ndrag-by 0 -40 5\nmouse-up\nclick shift\n\
             camera back\nsave-scene /tmp/a.scene.json\nscreenshot /tmp/a.png window\n\
             state /tmp/s.json 1 2\nquit\n",
        )
        .expect("parses");
        assert_eq!(s.steps.len(), 16, "{:?}", s.steps);
        assert_eq!(
            s.steps[2],
            Step::Key(egui::Key::A, egui::Modifiers::COMMAND)
        );
        assert_eq!(s.steps[3], Step::Type("256".into()));
        // `click shift` is a shift-press and a release
        assert_eq!(s.steps[9], Step::MouseDown(true));
        assert_eq!(s.steps[10], Step::MouseUp);
        assert_eq!(
            s.steps[13],
            Step::Screenshot(PathBuf::from("/tmp/a.png"), true)
        );
        let s = Script::parse(
            "settle\nstop-settle\nfabric denim\nstrain on\ngarment-colour 10 20 30\ngarment-colour off\n",
        )
        .expect("parses");
        let denim = crate::params::FABRICS
            .iter()
            .position(|f| f.name == "denim")
            .expect("denim");
        assert_eq!(
            s.steps,
            vec![
                Step::Do(Command::Settle),
                Step::Do(Command::StopSettle),
                Step::Do(Command::ApplyFabric(denim)),
                Step::Do(Command::StrainColours(true)),
                Step::Do(Command::GarmentColour(Some([10, 20, 30]))),
                Step::Do(Command::GarmentColour(None)),
            ]
        );
        let e = Script::parse("fabric tweed\n").expect_err("unknown fabric");
        assert!(e.contains("tweed") && e.contains("denim"), "{e}");
        let e = Script::parse("wait 1\nfly away\n").expect_err("bad action");
        assert!(e.contains("line 2") && e.contains("fly"), "{e}");
        let e = Script::parse("key hyper+q\n").expect_err("bad key");
        assert!(e.contains("hyper"), "{e}");
    }
}
