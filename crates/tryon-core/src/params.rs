//! Every simulation parameter in one struct: the CLI, the viewer's sliders and the tests share it.

use serde::{Deserialize, Serialize};

/// How a colliding particle is resolved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum CollisionMode {
    /// The paper's method: modified-DDA search of the contact point between P' and P (§2.4).
    #[default]
    Continuous,
    /// Vassilev et al. 2001: on collision, move the particle back to its previous position P'.
    Discrete,
}

impl CollisionMode {
    /// Name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            CollisionMode::Continuous => "continuous",
            CollisionMode::Discrete => "discrete",
        }
    }
}

impl std::str::FromStr for CollisionMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "continuous" => Ok(CollisionMode::Continuous),
            "discrete" | "non-continuous" => Ok(CollisionMode::Discrete),
            _ => Err(format!(
                "unknown collision mode '{s}': use continuous or discrete"
            )),
        }
    }
}

/// How the cloth is integrated in time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// The paper's baseline: symplectic Euler, Eq. (1), with the step from the explicit
    /// stability bound (`cloth::step`). The default, and the reference the other integrators
    /// are measured by.
    #[default]
    #[serde(rename = "explicit")]
    ExplicitEuler,
    /// XPBD with small steps (Macklin et al. 2019): `xpbd_substeps` substeps per frame, one
    /// constraint iteration each, constraints from the same springs (`cloth::xpbd`).
    Xpbd,
    /// Projective Dynamics (Bouaziz et al. 2014): `pd_substeps` implicit-Euler steps per frame
    /// (more while a garment is being placed), up to `pd_iterations` local-global iterations
    /// each on a prefactored sparse Cholesky, constraints from the same springs (`cloth::pd`).
    Pd,
}

impl Integrator {
    /// Name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::ExplicitEuler => "explicit",
            Integrator::Xpbd => "xpbd",
            Integrator::Pd => "pd",
        }
    }
}

impl std::str::FromStr for Integrator {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "explicit" | "explicit-euler" | "euler" => Ok(Integrator::ExplicitEuler),
            "xpbd" => Ok(Integrator::Xpbd),
            "pd" | "projective" => Ok(Integrator::Pd),
            _ => Err(format!(
                "unknown integrator '{s}': use explicit, xpbd or pd"
            )),
        }
    }
}

/// Smallest and largest XPBD substep count per frame.
pub const XPBD_SUBSTEPS_RANGE: (u32, u32) = (1, 1000);

/// Smallest and largest Projective Dynamics steps per frame.
pub const PD_SUBSTEPS_RANGE: (u32, u32) = (1, 1000);
/// Smallest and largest Projective Dynamics iterations per step.
pub const PD_ITERATIONS_RANGE: (u32, u32) = (1, 1000);

/// Smallest and largest map size (pixels per side) the bakers accept.
pub const MAP_SIZE_RANGE: (u32, u32) = (16, 8192);

/// All parameters of a drape. Units are in the field names or docs; defaults in `Default`;
/// ranges, slider ranges and help text in [`SPECS`], the one table everything reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SimParams {
    /// Collision method. Default: continuous.
    pub collision: CollisionMode,
    /// Depth/normal map side, pixels. Default: 1024.
    pub map_size: u32,
    /// Body offset along vertex normals before baking (paper §3), metres. Default: 0.005. The
    /// paper used 0.01 in its model units; 5 mm suits a human in metres (Marvelous uses 3 mm).
    pub epsilon_m: f32,
    /// Friction coefficient C_fric of Eq. (5); also the Coulomb cone of the slide.
    /// Default: 0.6 (cotton on skin is about 0.5-0.7; 0.3 lets a sheet slide off the bunny).
    pub friction: f32,
    /// Restitution coefficient C_res of Eq. (5). Default: 0.0.
    pub restitution: f32,
    /// Continuous mode: after the contact, keep the tangential part of the remaining motion
    /// (Coulomb friction) so cloth can slide on the pixel-staircase surface. Off gives the
    /// paper's pure `P ← C_p`. Default: true.
    pub slide: bool,
    /// Stretch spring stiffness (tension only), newtons per metre of elongation. Default: 60.
    pub stretch_stiffness_n_per_m: f32,
    /// Bend spring stiffness (compression only), newtons per metre. Default: 1.
    pub bend_stiffness_n_per_m: f32,
    /// Spring damping as a fraction of each spring's critical damping. Default: 0.2.
    pub spring_damping_ratio: f32,
    /// Air drag on every particle, per second (force = -drag * mass * velocity). Default: 0.5.
    pub air_drag_per_s: f32,
    /// Gravity acceleration along -Y, metres per second squared. Default: 9.81.
    pub gravity_m_per_s2: f32,
    /// Fabric areal density, kilograms per square metre. Default: 0.15 (a cotton jersey).
    pub density_kg_per_m2: f32,
    /// Simulated time per frame, seconds. Default: 1/60.
    pub frame_dt_s: f32,
    /// Upper bound on the integration step, seconds; the code picks the actual step from the
    /// explicit stability bound and never exceeds this. Default: 1/600.
    pub max_step_s: f32,
    /// Fraction of the stability bound actually used for the step. Default: 0.8.
    pub step_safety: f32,
    /// Target garment particle spacing when meshing patterns, metres. Default: 0.01.
    pub particle_spacing_m: f32,
    /// Seam spring stiffness (zero rest length), newtons per metre. Default: 40.
    pub seam_stiffness_n_per_m: f32,
    /// Largest force a seam spring applies, newtons. Default: 0.02.
    pub seam_max_force_n: f32,
    /// Seam pairs closer than this are welded into one particle, metres. Default: 0.004.
    pub weld_distance_m: f32,
    /// Seconds over which gravity is eased in from zero (draping tools sew first). Default: 0.5.
    pub gravity_ease_s: f32,
    /// Time integrator. Default: explicit Euler (the paper's method; Projective Dynamics is not
    /// yet accurate and stable enough on every garment and stress case to replace it,
    /// BENCHMARKS.md, *Projective Dynamics, fourth pass*).
    pub integrator: Integrator,
    /// XPBD substeps per frame, one constraint iteration each; only read when
    /// `integrator` is XPBD. Default: 20 (on the default t-shirt: 7x fewer steps than the
    /// explicit bound's 142, mean stretch strain 0.044 against explicit Euler's 0.037, the same
    /// collision error; `tryon perf --only integrator`).
    pub xpbd_substeps: u32,
    /// Sleeping: a particle whose displacement per frame, and its neighbours', stays under this
    /// speed × frame time for a while stops being stepped until the force on it changes;
    /// metres per second, 0 turns sleeping off. Default: 0.005.
    pub sleep_speed_m_per_s: f32,
    /// A floor at the body's lowest point (its ε-offset soles) that the cloth collides with,
    /// with the same friction and restitution. Default: true.
    pub ground: bool,
    /// Cloth self-collision: particles keep this far from the cloth's own triangles, metres;
    /// 0 turns self-collision off (`cloth::self_collision`). Default: 0 (off: at 3 mm it costs
    /// about a quarter of the default t-shirt's frame under explicit Euler and about half under
    /// PD, and the t-shirt has no crossing pairs without it under explicit Euler; BENCHMARKS.md,
    /// *Cloth self-collision* and *Self-collision: a bounded grid*).
    pub self_thickness_m: f32,
    /// Projective Dynamics steps per frame; only read when `integrator` is PD. More are taken
    /// while a garment is being placed, where a step would pass the stiffness bound
    /// (`cloth::pd::stiffness_steps`: light or stiff cloth, long frames, tiny bodies) and, in
    /// the non-continuous collision mode, where a particle would move more than ε a step
    /// (`cloth::pd::travel_steps`). Default: 2.
    pub pd_substeps: u32,
    /// Projective Dynamics local-global iterations per step at most (fewer once the iterate
    /// stops moving); only read when `integrator` is PD. Default: 3.
    pub pd_iterations: u32,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            collision: CollisionMode::Continuous,
            map_size: 1024,
            epsilon_m: 0.005,
            friction: 0.6,
            restitution: 0.0,
            slide: true,
            stretch_stiffness_n_per_m: 60.0,
            bend_stiffness_n_per_m: 1.0,
            spring_damping_ratio: 0.2,
            air_drag_per_s: 0.5,
            gravity_m_per_s2: 9.81,
            density_kg_per_m2: 0.15,
            frame_dt_s: 1.0 / 60.0,
            max_step_s: 1.0 / 600.0,
            step_safety: 0.8,
            particle_spacing_m: 0.01,
            seam_stiffness_n_per_m: 40.0,
            seam_max_force_n: 0.02,
            weld_distance_m: 0.004,
            gravity_ease_s: 0.5,
            integrator: Integrator::ExplicitEuler,
            xpbd_substeps: 20,
            sleep_speed_m_per_s: 0.005,
            ground: true,
            self_thickness_m: 0.0,
            pd_substeps: 2,
            pd_iterations: 3,
        }
    }
}

/// A parameter value that was out of range or not a number.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter {name} = {value} is invalid: {reason}")]
pub struct ParamError {
    /// Field name.
    pub name: &'static str,
    /// The rejected value.
    pub value: f64,
    /// What is allowed.
    pub reason: String,
}

/// Which panel group a parameter belongs to (the viewer's sections, the docs' tables).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamGroup {
    /// The paper's collision parameters and the maps.
    Collision,
    /// The cloth's material and the forces on it.
    Cloth,
    /// Seam springs and welding.
    Seams,
    /// Time stepping, integrators and sleeping.
    Time,
    /// Garment meshing.
    Meshing,
}

/// One numeric parameter of [`SimParams`]: the single place its range, slider range, unit and
/// help text live. `validate`, `clamped`, the CLI's `--params` checks, the viewer's sliders and
/// tooltips and `docs/params.md` all read [`SPECS`].
#[derive(Debug, Clone, Copy)]
pub struct ParamSpec {
    /// The field's name in [`SimParams`] and in parameter files.
    pub key: &'static str,
    /// Short label for the slider.
    pub label: &'static str,
    /// The paper's symbol, where it has one (ε, C_fric, C_res).
    pub symbol: Option<&'static str>,
    /// What it does, for tooltips and docs.
    pub help: &'static str,
    /// Unit of the stored value (SI).
    pub unit: &'static str,
    /// Valid range of the stored value, inclusive.
    pub range: (f64, f64),
    /// Range the viewer's slider offers, in stored units (within `range`).
    pub slider: (f64, f64),
    /// The slider is logarithmic (stiffnesses, sizes spanning decades).
    pub log: bool,
    /// Shown value = stored value × `display_scale`, in `display_unit` (ε in mm, dt in ms).
    pub display_scale: f64,
    /// Unit the viewer shows.
    pub display_unit: &'static str,
    /// Whole numbers only (map size, substeps).
    pub integer: bool,
    /// Panel group.
    pub group: ParamGroup,
    /// Reads the value.
    pub get: fn(&SimParams) -> f64,
    /// Writes the value (already checked or clamped by the caller).
    pub set: fn(&mut SimParams, f64),
}

impl ParamSpec {
    /// The default value (from `SimParams::default()`, the one place defaults live).
    pub fn default_value(&self) -> f64 {
        (self.get)(&SimParams::default())
    }

    /// True when `v` is a finite number inside [`ParamSpec::range`] (and whole if `integer`).
    pub fn accepts(&self, v: f64) -> bool {
        // the ends as an f32 field stores them: 0.1 is 0.10000000149 in f32, and a value typed
        // at the edge of the range must pass
        let (lo, hi) = (self.range.0 as f32 as f64, self.range.1 as f32 as f64);
        v.is_finite() && v >= lo && v <= hi && (!self.integer || v.fract() == 0.0)
    }

    /// `v` forced into the range; a non-finite value (NaN, ±∞) gives the default.
    pub fn clamp(&self, v: f64) -> f64 {
        if !v.is_finite() {
            return self.default_value();
        }
        let c = v.clamp(self.range.0, self.range.1);
        if self.integer {
            c.round()
        } else {
            c
        }
    }

    /// Tooltip text: what it does, the paper's symbol, unit, range and default.
    pub fn tooltip(&self) -> String {
        let sym = self
            .symbol
            .map(|s| format!(" Paper symbol: {s}."))
            .unwrap_or_default();
        let show = |v: f64| format_number(v * self.display_scale);
        format!(
            "{}{sym}\nUnit: {}. Range {} to {} {}; default {} {}.",
            self.help,
            self.display_unit,
            show(self.range.0),
            show(self.range.1),
            self.display_unit,
            show(self.default_value()),
            self.display_unit,
        )
    }
}

/// A short human form of a number (no trailing zeros, exponent for very large or small).
pub fn format_number(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e6).contains(&a) {
        return format!("{v:e}");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

macro_rules! spec {
    ($key:ident, $label:expr, $sym:expr, $unit:expr, $range:expr, $slider:expr, $log:expr,
     ($scale:expr, $dunit:expr), $group:ident, $help:expr) => {
        ParamSpec {
            key: stringify!($key),
            label: $label,
            symbol: $sym,
            help: $help,
            unit: $unit,
            range: $range,
            slider: $slider,
            log: $log,
            display_scale: $scale,
            display_unit: $dunit,
            integer: false,
            group: ParamGroup::$group,
            get: |p| p.$key as f64,
            set: |p, v| p.$key = v as f32,
        }
    };
}

macro_rules! spec_u32 {
    ($key:ident, $label:expr, $unit:expr, $range:expr, $slider:expr, $log:expr, $group:ident,
     $help:expr) => {
        ParamSpec {
            key: stringify!($key),
            label: $label,
            symbol: None,
            help: $help,
            unit: $unit,
            range: $range,
            slider: $slider,
            log: $log,
            display_scale: 1.0,
            display_unit: $unit,
            integer: true,
            group: ParamGroup::$group,
            get: |p| p.$key as f64,
            set: |p, v| p.$key = v as u32,
        }
    };
}

/// Every numeric parameter: ranges, slider ranges, units and help. The non-numeric fields
/// (`collision`, `slide`, `integrator`, `ground`) are enums and flags with their own types.
pub static SPECS: &[ParamSpec] = &[
    spec_u32!(
        map_size,
        "map size",
        "px",
        (MAP_SIZE_RANGE.0 as f64, MAP_SIZE_RANGE.1 as f64),
        (64.0, 4096.0),
        true,
        Collision,
        "Side of each depth/normal map, pixels (a power of two is usual). Larger maps resolve \
         thinner body parts but take longer to bake and more memory."
    ),
    spec!(
        epsilon_m,
        "ε offset",
        Some("ε"),
        "m",
        (0.0, 0.1),
        (0.0, 0.03),
        false,
        (1000.0, "mm"),
        Collision,
        "Body offset along the vertex normals before baking (paper §3): the cloth rests this far \
         from the skin."
    ),
    spec!(
        friction,
        "friction",
        Some("C_fric"),
        "",
        (0.0, 1.0),
        (0.0, 1.0),
        false,
        (1.0, ""),
        Collision,
        "Friction coefficient of the collision response, Eq. (5); also the Coulomb cone of the \
         slide. Cotton on skin is about 0.5-0.7."
    ),
    spec!(
        restitution,
        "restitution",
        Some("C_res"),
        "",
        (0.0, 1.0),
        (0.0, 1.0),
        false,
        (1.0, ""),
        Collision,
        "Restitution coefficient of the collision response, Eq. (5): 0 stops the normal motion, \
         1 bounces it back whole."
    ),
    spec!(
        self_thickness_m,
        "self thickness",
        None,
        "m",
        (0.0, 0.02),
        (0.0, 0.01),
        false,
        (1000.0, "mm"),
        Collision,
        "Cloth self-collision: particles keep this far from the cloth's own triangles (not the \
         ones they belong to); 0 (the default) turns self-collision off. At 3 mm it costs about a \
         quarter of the default t-shirt's frame under explicit Euler and about half under PD. \
         3 mm suits 1 cm spacing; the thickness kept is at most half the cloth's mean edge \
         length (a larger one pushes the resting cloth apart)."
    ),
    spec!(
        stretch_stiffness_n_per_m,
        "stretch",
        None,
        "N/m",
        (0.0, 1e5),
        (1.0, 1e4),
        true,
        (1.0, "N/m"),
        Cloth,
        "Stretch spring stiffness; stretch springs act only in tension (paper §1)."
    ),
    spec!(
        bend_stiffness_n_per_m,
        "bend",
        None,
        "N/m",
        (0.0, 1e5),
        (0.0, 100.0),
        false,
        (1.0, "N/m"),
        Cloth,
        "Bend spring stiffness; bend springs act only in compression (paper §1)."
    ),
    spec!(
        spring_damping_ratio,
        "damping",
        None,
        "",
        (0.0, 1.0),
        (0.0, 1.0),
        false,
        (1.0, ""),
        Cloth,
        "Spring damping as a fraction of each spring's critical damping."
    ),
    spec!(
        air_drag_per_s,
        "air drag",
        None,
        "1/s",
        (0.0, 100.0),
        (0.0, 10.0),
        false,
        (1.0, "1/s"),
        Cloth,
        "Air drag on every particle: force = -drag × mass × velocity."
    ),
    spec!(
        gravity_m_per_s2,
        "gravity",
        None,
        "m/s²",
        (-100.0, 100.0),
        (-20.0, 20.0),
        false,
        (1.0, "m/s²"),
        Cloth,
        "Gravity acceleration along -Y."
    ),
    spec!(
        density_kg_per_m2,
        "density",
        None,
        "kg/m²",
        (0.01, 10.0),
        (0.02, 1.0),
        true,
        (1000.0, "g/m²"),
        Cloth,
        "Fabric areal density (a cotton jersey is about 150 g/m², denim 400)."
    ),
    spec!(
        frame_dt_s,
        "frame time",
        None,
        "s",
        (1e-4, 0.1),
        (0.001, 0.05),
        true,
        (1000.0, "ms"),
        Time,
        "Simulated time per frame."
    ),
    spec!(
        max_step_s,
        "max step",
        None,
        "s",
        (1e-6, 0.1),
        (1e-5, 0.01),
        true,
        (1000.0, "ms"),
        Time,
        "Upper bound on the explicit integration step; the step comes from the stability bound \
         and never exceeds this."
    ),
    spec!(
        step_safety,
        "step safety",
        None,
        "",
        (0.1, 0.95),
        (0.1, 0.95),
        false,
        (1.0, ""),
        Time,
        "Fraction of the explicit stability bound used for the step."
    ),
    spec!(
        particle_spacing_m,
        "particle spacing",
        None,
        "m",
        (0.002, 0.1),
        (0.002, 0.05),
        true,
        (1000.0, "mm"),
        Meshing,
        "Target distance between garment particles when meshing patterns and sheets."
    ),
    spec!(
        seam_stiffness_n_per_m,
        "seam stiffness",
        None,
        "N/m",
        (0.0, 1e5),
        (0.0, 1000.0),
        false,
        (1.0, "N/m"),
        Seams,
        "Seam spring stiffness (zero rest length)."
    ),
    spec!(
        seam_max_force_n,
        "seam max force",
        None,
        "N",
        (0.0, 100.0),
        (0.0, 1.0),
        false,
        (1.0, "N"),
        Seams,
        "Largest force a seam spring applies."
    ),
    spec!(
        weld_distance_m,
        "weld distance",
        None,
        "m",
        (0.0, 0.05),
        (0.0, 0.02),
        false,
        (1000.0, "mm"),
        Seams,
        "Seam pairs closer than this are welded into one particle."
    ),
    spec!(
        gravity_ease_s,
        "gravity ease-in",
        None,
        "s",
        (0.0, 10.0),
        (0.0, 5.0),
        false,
        (1.0, "s"),
        Time,
        "Seconds over which gravity is eased in from zero (sewing first)."
    ),
    spec_u32!(
        xpbd_substeps,
        "XPBD substeps",
        "",
        (XPBD_SUBSTEPS_RANGE.0 as f64, XPBD_SUBSTEPS_RANGE.1 as f64),
        (1.0, 200.0),
        true,
        Time,
        "XPBD substeps per frame, one constraint iteration each (XPBD integrator only)."
    ),
    spec!(
        sleep_speed_m_per_s,
        "sleep below",
        None,
        "m/s",
        (0.0, 1.0),
        (0.0, 0.05),
        false,
        (1000.0, "mm/s"),
        Time,
        "A particle that, with its neighbours, moves slower than this for a while sleeps until \
         the force on it changes; 0 turns sleeping off."
    ),
    spec_u32!(
        pd_substeps,
        "PD steps",
        "",
        (PD_SUBSTEPS_RANGE.0 as f64, PD_SUBSTEPS_RANGE.1 as f64),
        (1.0, 16.0),
        false,
        Time,
        "Projective Dynamics implicit-Euler steps per frame (PD integrator only; more while a \
         garment is being placed, for light or stiff cloth, long frames or tiny bodies, and for \
         fast cloth in the non-continuous collision mode)."
    ),
    spec_u32!(
        pd_iterations,
        "PD iterations",
        "",
        (PD_ITERATIONS_RANGE.0 as f64, PD_ITERATIONS_RANGE.1 as f64),
        (1.0, 50.0),
        false,
        Time,
        "Projective Dynamics local-global iterations per step at most (PD integrator only)."
    ),
];

/// The spec of the parameter called `key`.
pub fn spec(key: &str) -> Option<&'static ParamSpec> {
    SPECS.iter().find(|s| s.key == key)
}

/// Every key a parameter file may hold: the numeric [`SPECS`] and the enum/flag fields.
pub fn all_keys() -> impl Iterator<Item = &'static str> {
    SPECS
        .iter()
        .map(|s| s.key)
        .chain(["collision", "slide", "integrator", "ground"])
}

impl SimParams {
    /// Checks every field against [`SPECS`]; the first bad one is reported with its range.
    pub fn validate(&self) -> Result<(), ParamError> {
        for s in SPECS {
            let v = (s.get)(self);
            if !s.accepts(v) {
                return Err(ParamError {
                    name: s.key,
                    value: v,
                    reason: format!(
                        "must be a {} in [{}, {}]{}",
                        if s.integer { "whole number" } else { "number" },
                        format_number(s.range.0),
                        format_number(s.range.1),
                        if s.unit.is_empty() {
                            String::new()
                        } else {
                            format!(" {}", s.unit)
                        }
                    ),
                });
            }
        }
        Ok(())
    }

    /// Copy with every field forced into its valid range (NaN and ±∞ become the default), for
    /// sliders.
    pub fn clamped(&self) -> SimParams {
        let mut c = self.clone();
        for s in SPECS {
            (s.set)(&mut c, s.clamp((s.get)(self)));
        }
        c
    }

    /// Each out-of-range or non-numeric field replaced by its default; returns the names and
    /// rejected values, for loaders of saved settings (a value at the edge of its range is
    /// rarely what a broken file meant).
    pub fn defaults_for_invalid(&self) -> (SimParams, Vec<(&'static str, f64)>) {
        let d = SimParams::default();
        let mut c = self.clone();
        let mut bad = Vec::new();
        for s in SPECS {
            let v = (s.get)(self);
            if !s.accepts(v) {
                (s.set)(&mut c, (s.get)(&d));
                bad.push((s.key, v));
            }
        }
        (c, bad)
    }
}

/// The parameter table as Markdown (`docs/params.md`, regenerated by a test).
pub fn markdown_table() -> String {
    let mut s = String::from(
        "| key | symbol | what | unit | range | default |\n|---|---|---|---|---|---|\n",
    );
    for p in SPECS {
        s.push_str(&format!(
            "| `{}` | {} | {} | {} | {} .. {} | {} |\n",
            p.key,
            p.symbol.unwrap_or(""),
            p.help,
            p.unit,
            format_number(p.range.0),
            format_number(p.range.1),
            format_number(p.default_value()),
        ));
    }
    s
}

/// KES-FB1's tensile test stops at 500 gf/cm: that load per unit width in N/m
/// (500 × 9.80665e-3 N / 0.01 m).
pub const KES_MAX_TENSILE_N_PER_M: f64 = 490.3325;
/// One KES-FB2 bending-rigidity unit, gf·cm²/cm, in N·m (9.80665e-3 N × 1e-4 m² / 1e-2 m).
pub const GF_CM2_PER_CM_IN_N_M: f64 = 9.80665e-5;
/// Spring constant per unit 2D tensile modulus of a lattice of equal springs on the edges of
/// equilateral triangles: such a lattice has the 2D Young's modulus E = 2k/√3 (Ostoja-Starzewski,
/// "Lattice models in micromechanics", Appl. Mech. Rev. 55(1), 2002, §2), so k = (√3/2)·E.
pub const TRIANGLE_LATTICE_K_PER_E: f64 = 0.866_025_4;
/// The bend springs (between the vertices opposite each edge, compression only) resist a fold
/// of dihedral angle θ with a moment that grows as θ³, a fabric with B·θ/(hinge width): no
/// constant matches both at every angle. Matching the two moments at a fold of 1 rad across one
/// edge of an equilateral mesh of spacing h gives k_bend = 64/(3√3) · B / h² (this factor).
pub const BEND_SPRING_PER_B_OVER_H2: f64 = 12.317_1;

/// A fabric measured with the Kawabata Evaluation System (KES-FB), as published, and the
/// model parameters derived from it ([`Fabric::apply`]). The viewer's fabric list; every value
/// is the source's, the conversions are the constants above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fabric {
    /// Name in the viewer's list.
    pub name: &'static str,
    /// KES-FB1 EMT: extension at the 500 gf/cm maximum load, percent.
    pub emt_pct: f64,
    /// KES-FB2 B: bending rigidity per unit width, gf·cm²/cm.
    pub bending_gf_cm2_per_cm: f64,
    /// Areal density (fabric weight), g/m².
    pub weight_g_per_m2: f64,
    /// KES-FB4 MIU (mean friction coefficient against the standard probe), where the source
    /// printed a usable one; None leaves the friction as it is.
    pub miu: Option<f64>,
    /// Where the numbers come from.
    pub source: &'static str,
}

/// The fabric presets: published KES-FB measurements of a cotton single jersey, a denim and a
/// silk twill (directional values are not split in these sources: the model is isotropic).
pub static FABRICS: &[Fabric] = &[
    Fabric {
        name: "cotton jersey",
        emt_pct: 9.365,
        bending_gf_cm2_per_cm: 0.027,
        weight_g_per_m2: 162.0,
        miu: Some(0.208),
        source: "100 % cotton single jersey, 162 g/m²: Narasimhan, Kanakaraj, Rajagopalan, \
                 \"Virtual Fit Evaluation for Optimization of Garment Component's Parameters\", \
                 Tekstil ve Mühendis 31(136), 269-276, 2024, Tables 1-2, fabric F1 \
                 (doi:10.7216/teksmuh.1500589)",
    },
    Fabric {
        name: "denim",
        emt_pct: 5.515,
        bending_gf_cm2_per_cm: 0.172,
        weight_g_per_m2: 246.0,
        miu: None,
        source: "100 % cotton indigo denim, 246 g/m²: Kumari, Khurana, \"Regenerated \
                 Cellulose-Based Denim Fabric for Tropical Regions: An Analytical Study on Making \
                 Denim Comfortable\", Journal of Textiles 2016, 4614168, Tables 2 and 5, sample A \
                 (doi:10.1155/2016/4614168); its printed MIU (1.765) is far outside KES's usual \
                 0.1-0.4 and is not used",
    },
    Fabric {
        name: "silk twill",
        emt_pct: 11.29,
        bending_gf_cm2_per_cm: 0.0428,
        weight_g_per_m2: 180.0,
        miu: None,
        source: "100 % mulberry silk 2/1 twill, 180 g/m²: Singh, \"A Study on Comparative Hand \
                 Behaviour of Fabrics Produced from Different Natural and Man-made Fibers\", \
                 J. Fashion Technology & Textile Engineering 9(4), 1000202, 2021, Tables 1, 2 \
                 and 5, fabric F2 (B printed 0.042 cN·cm²/cm = 0.0428 gf·cm²/cm); no MIU printed",
    },
];

impl Fabric {
    /// Stretch spring stiffness, N/m: the secant tensile modulus at KES's limit load,
    /// E = 490.3 N/m / (EMT / 100), on the triangle lattice (k = (√3/2)·E).
    pub fn stretch_stiffness_n_per_m(&self) -> f64 {
        KES_MAX_TENSILE_N_PER_M / (self.emt_pct / 100.0) * TRIANGLE_LATTICE_K_PER_E
    }

    /// Bend spring stiffness, N/m, for particles `spacing_m` apart:
    /// [`BEND_SPRING_PER_B_OVER_H2`] · B / h².
    pub fn bend_stiffness_n_per_m(&self, spacing_m: f64) -> f64 {
        BEND_SPRING_PER_B_OVER_H2 * self.bending_gf_cm2_per_cm * GF_CM2_PER_CM_IN_N_M
            / spacing_m.max(1e-4).powi(2)
    }

    /// Areal density, kg/m².
    pub fn density_kg_per_m2(&self) -> f64 {
        self.weight_g_per_m2 * 1e-3
    }

    /// `p` with this fabric's stretch, bend, density and (where published) friction, set
    /// through [`SPECS`] (each clamped to its range); everything else as it was. The bend
    /// stiffness is for `p`'s particle spacing.
    pub fn apply(&self, p: &SimParams) -> SimParams {
        let mut out = p.clone();
        let spacing = p.particle_spacing_m as f64;
        let mut values = vec![
            (
                "stretch_stiffness_n_per_m",
                self.stretch_stiffness_n_per_m(),
            ),
            (
                "bend_stiffness_n_per_m",
                self.bend_stiffness_n_per_m(spacing),
            ),
            ("density_kg_per_m2", self.density_kg_per_m2()),
        ];
        values.extend(self.miu.map(|m| ("friction", m)));
        for (key, v) in values {
            if let Some(s) = spec(key) {
                (s.set)(&mut out, s.clamp(v));
            }
        }
        out
    }

    /// The fabric whose parameters `p` holds (as [`Fabric::apply`] sets them), if any.
    pub fn matching(p: &SimParams) -> Option<&'static Fabric> {
        FABRICS.iter().find(|f| f.apply(p) == *p)
    }
}

/// The fabric presets and what they become in the model, as Markdown (`docs/fabrics.md`).
pub fn fabrics_markdown() -> String {
    let mut s = String::from(
        "| fabric | EMT (%) | B (gf·cm²/cm) | weight (g/m²) | MIU | stretch (N/m) | bend at 1 cm (N/m) | source |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for f in FABRICS {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {:.0} | {:.3} | {} |\n",
            f.name,
            format_number(f.emt_pct),
            format_number(f.bending_gf_cm2_per_cm),
            format_number(f.weight_g_per_m2),
            f.miu
                .map(format_number)
                .unwrap_or_else(|| "not published".into()),
            f.stretch_stiffness_n_per_m(),
            f.bend_stiffness_n_per_m(0.01),
            f.source,
        ));
    }
    s
}

#[cfg(test)]
mod fabric_tests {
    use super::*;

    #[test]
    fn fabrics_convert_by_the_documented_rules_and_apply_through_the_table() {
        let denim = FABRICS.iter().find(|f| f.name == "denim").expect("denim");
        // 490.3 N/m at 5.515 % is 8891 N/m; on the triangle lattice 7700 N/m
        assert!((denim.stretch_stiffness_n_per_m() - 7699.6).abs() < 1.0);
        // 0.172 gf·cm²/cm = 1.687e-5 N·m; × 12.32 / (0.01 m)² = 2.078 N/m
        assert!((denim.bend_stiffness_n_per_m(0.01) - 2.078).abs() < 0.01);
        let d = SimParams::default();
        for f in FABRICS {
            let p = f.apply(&d);
            assert!(p.validate().is_ok(), "{}: {:?}", f.name, p.validate());
            assert_eq!(Fabric::matching(&p).map(|m| m.name), Some(f.name));
            assert_eq!(p.density_kg_per_m2, (f.weight_g_per_m2 * 1e-3) as f32);
            assert_eq!(
                p.map_size, d.map_size,
                "{}: only the fabric's fields change",
                f.name
            );
            match f.miu {
                Some(m) => assert_eq!(p.friction, m as f32),
                None => assert_eq!(p.friction, d.friction),
            }
        }
        assert!(Fabric::matching(&d).is_none());
        // the stiffer fabric is stiffer in the model too
        let jersey = &FABRICS[0];
        assert!(denim.stretch_stiffness_n_per_m() > jersey.stretch_stiffness_n_per_m());
        assert!(denim.bend_stiffness_n_per_m(0.01) > jersey.bend_stiffness_n_per_m(0.01));
    }

    #[test]
    fn docs_fabrics_md_is_the_table() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/fabrics.md");
        let want = format!(
            "# Fabric presets\n\nGenerated from `tryon_core::params::FABRICS` (the test \
             `docs_fabrics_md_is_the_table` rewrites it with `TRYON_BLESS=1`). The viewer's \
             *Fabric* list applies these through the parameter table and the undo stack.\n\n\
             Conversions: stretch k = (√3/2) · 490.3 N/m / (EMT / 100) (KES-FB1's secant modulus \
             at its 500 gf/cm limit load, on an equilateral spring lattice, whose 2D modulus is \
             2k/√3); bend k = 12.32 · B / h² with B in N·m (1 gf·cm²/cm = 9.80665e-5 N·m) and h \
             the particle spacing (the bend springs' θ³ moment matched to the fabric's B·θ at a \
             1 rad fold); density = weight; friction = MIU where published (KES-FB4 measures it \
             against a steel-wire probe, not skin, which gives higher values), else unchanged.\n\n{}",
            fabrics_markdown()
        );
        if std::env::var_os("TRYON_BLESS").is_some() {
            std::fs::write(&path, &want).expect("write docs/fabrics.md");
        }
        let have = std::fs::read_to_string(&path).unwrap_or_default();
        assert_eq!(
            have, want,
            "docs/fabrics.md is stale: run with TRYON_BLESS=1"
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_nan_is_rejected_then_clamped() {
        let p = SimParams::default();
        assert!(p.validate().is_ok());
        let bad = SimParams {
            friction: f32::NAN,
            map_size: 3,
            ..p.clone()
        };
        assert!(bad.validate().is_err());
        let fixed = bad.clamped();
        assert!(fixed.validate().is_ok());
        assert_eq!(fixed.friction, p.friction);
        assert_eq!(fixed.map_size, 16);
    }

    #[test]
    fn the_ends_of_every_range_are_valid_values() {
        for s in SPECS {
            for v in [s.range.0, s.range.1] {
                let mut p = SimParams::default();
                (s.set)(&mut p, v);
                assert!(p.validate().is_ok(), "{} = {v}: {:?}", s.key, p.validate());
            }
        }
    }

    #[test]
    fn integrator_parses_serialises_and_substeps_are_range_checked() {
        assert_eq!("xpbd".parse::<Integrator>(), Ok(Integrator::Xpbd));
        assert_eq!(
            "explicit".parse::<Integrator>(),
            Ok(Integrator::ExplicitEuler)
        );
        assert!("verlet".parse::<Integrator>().is_err());
        for i in [Integrator::ExplicitEuler, Integrator::Xpbd, Integrator::Pd] {
            assert_eq!(i.name().parse::<Integrator>(), Ok(i));
        }
        let p = SimParams {
            integrator: Integrator::Xpbd,
            xpbd_substeps: 0,
            ..SimParams::default()
        };
        let e = p.validate().expect_err("0 substeps is out of range");
        assert_eq!(e.name, "xpbd_substeps");
        assert_eq!(p.clamped().xpbd_substeps, XPBD_SUBSTEPS_RANGE.0);
        let json = serde_json::to_string(&p).expect("serialise");
        assert!(json.contains("\"integrator\":\"xpbd\""), "{json}");
        // older parameter files without the new fields still load, with the defaults
        let old: SimParams =
            serde_json::from_str("{\"friction\": 0.5}").expect("old parameter file");
        assert_eq!(old.integrator, Integrator::ExplicitEuler);
        assert_eq!(old.xpbd_substeps, 20);
    }

    #[test]
    fn every_numeric_field_has_one_spec_and_defaults_are_in_range() {
        let json = serde_json::to_value(SimParams::default()).expect("serialise");
        let obj = json.as_object().expect("object");
        for (k, v) in obj {
            if v.is_number() {
                let s = spec(k).unwrap_or_else(|| panic!("{k} has no spec"));
                assert!(
                    s.accepts(s.default_value()),
                    "{k} default outside its range"
                );
                assert!(
                    s.slider.0 >= s.range.0 && s.slider.1 <= s.range.1,
                    "{k} slider"
                );
            }
        }
        assert_eq!(
            all_keys().count(),
            obj.len(),
            "keys without a spec or field"
        );
        let p = SimParams {
            stretch_stiffness_n_per_m: 2.0e5,
            epsilon_m: f32::NAN,
            ..SimParams::default()
        };
        let (fixed, bad) = p.defaults_for_invalid();
        assert_eq!(bad.len(), 2);
        assert_eq!(fixed, SimParams::default());
        assert_eq!(p.clamped().stretch_stiffness_n_per_m, 1e5);
    }

    #[test]
    fn docs_params_md_is_the_table() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/params.md");
        let want = format!(
            "# Parameters\n\nGenerated from `tryon_core::params::SPECS` (the test \
             `docs_params_md_is_the_table` rewrites it with `TRYON_BLESS=1`).\n\n{}",
            markdown_table()
        );
        if std::env::var_os("TRYON_BLESS").is_some() {
            std::fs::write(&path, &want).expect("write docs/params.md");
        }
        let have = std::fs::read_to_string(&path).unwrap_or_default();
        assert_eq!(
            have, want,
            "docs/params.md is stale: run with TRYON_BLESS=1"
        );
    }
}
