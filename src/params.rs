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
    /// stability bound (`cloth::step`).
    #[default]
    #[serde(rename = "explicit")]
    ExplicitEuler,
    /// XPBD with small steps (Macklin et al. 2019): `xpbd_substeps` substeps per frame, one
    /// constraint iteration each, constraints from the same springs (`cloth::xpbd`).
    Xpbd,
    /// Projective Dynamics (Bouaziz et al. 2014): `pd_substeps` implicit-Euler steps per frame,
    /// up to `pd_iterations` local-global iterations each on a prefactored sparse Cholesky,
    /// constraints from the same springs (`cloth::pd`).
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
                "unknown integrator '{s}': use pd, explicit or xpbd"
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

/// All parameters of a drape. Units are in the field names or docs; defaults in `Default`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SimParams {
    /// Collision method. Default: continuous.
    pub collision: CollisionMode,
    /// Depth/normal map side, pixels (16..=8192). Default: 1024.
    pub map_size: u32,
    /// Body offset along vertex normals before baking (paper §3), metres. Default: 0.005. The
    /// paper used 0.01 in its model units; 5 mm suits a human in metres (Marvelous uses 3 mm).
    pub epsilon_m: f32,
    /// Friction coefficient C_fric of Eq. (5), 0..1; also the Coulomb cone of the slide.
    /// Default: 0.6 (cotton on skin is about 0.5-0.7; 0.3 lets a sheet slide off the bunny).
    pub friction: f32,
    /// Restitution coefficient C_res of Eq. (5), 0..1. Default: 0.0.
    pub restitution: f32,
    /// Continuous mode: after the contact, keep the tangential part of the remaining motion
    /// (Coulomb friction) so cloth can slide on the pixel-staircase surface. Off gives the
    /// paper's pure `P ← C_p`. Default: true.
    pub slide: bool,
    /// Stretch spring stiffness (tension only), newtons per metre of elongation. Default: 60.
    pub stretch_stiffness_n_per_m: f32,
    /// Bend spring stiffness (compression only), newtons per metre. Default: 1.
    pub bend_stiffness_n_per_m: f32,
    /// Spring damping as a fraction of each spring's critical damping, 0..1. Default: 0.2.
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
    /// Fraction of the stability bound actually used for the step, 0.1..0.95. Default: 0.8.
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
    /// Time integrator. Default: explicit Euler (the paper's method).
    pub integrator: Integrator,
    /// XPBD substeps per frame (1..=1000), one constraint iteration each; only read when
    /// `integrator` is XPBD. Default: 20 (on the default t-shirt: 7x fewer steps than the
    /// explicit bound's 142, mean stretch strain 0.044 against explicit Euler's 0.037, the same
    /// collision error; `tryon perf --only integrator`).
    pub xpbd_substeps: u32,
    /// Sleeping: a particle whose displacement per frame, and its neighbours', stays under this
    /// speed × frame time for a while stops being stepped until the force on it changes;
    /// metres per second, 0 turns sleeping off (0..1). Default: 0.005.
    pub sleep_speed_m_per_s: f32,
    /// Projective Dynamics steps per frame (1..=1000); only read when `integrator` is PD.
    /// Default: 1.
    pub pd_substeps: u32,
    /// Projective Dynamics local-global iterations per step at most (1..=1000; fewer when the
    /// iterate stops moving); only read when `integrator` is PD. Default: 10.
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
            pd_substeps: 1,
            pd_iterations: 10,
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

impl SimParams {
    /// Checks every field; the first bad one is reported with its allowed range.
    pub fn validate(&self) -> Result<(), ParamError> {
        fn range(name: &'static str, v: f32, lo: f32, hi: f32) -> Result<(), ParamError> {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(ParamError {
                    name,
                    value: v as f64,
                    reason: format!("must be a number in [{lo}, {hi}]"),
                })
            }
        }
        let (lo, hi) = MAP_SIZE_RANGE;
        if self.map_size < lo || self.map_size > hi {
            return Err(ParamError {
                name: "map_size",
                value: self.map_size as f64,
                reason: format!("must be in [{lo}, {hi}] pixels"),
            });
        }
        range("epsilon_m", self.epsilon_m, 0.0, 0.1)?;
        range("friction", self.friction, 0.0, 1.0)?;
        range("restitution", self.restitution, 0.0, 1.0)?;
        range(
            "stretch_stiffness_n_per_m",
            self.stretch_stiffness_n_per_m,
            0.0,
            1e5,
        )?;
        range(
            "bend_stiffness_n_per_m",
            self.bend_stiffness_n_per_m,
            0.0,
            1e5,
        )?;
        range("spring_damping_ratio", self.spring_damping_ratio, 0.0, 1.0)?;
        range("air_drag_per_s", self.air_drag_per_s, 0.0, 100.0)?;
        range("gravity_m_per_s2", self.gravity_m_per_s2, -100.0, 100.0)?;
        range("density_kg_per_m2", self.density_kg_per_m2, 0.01, 10.0)?;
        range("frame_dt_s", self.frame_dt_s, 1e-4, 0.1)?;
        range("max_step_s", self.max_step_s, 1e-6, 0.1)?;
        range("step_safety", self.step_safety, 0.1, 0.95)?;
        range("particle_spacing_m", self.particle_spacing_m, 0.002, 0.1)?;
        range(
            "seam_stiffness_n_per_m",
            self.seam_stiffness_n_per_m,
            0.0,
            1e5,
        )?;
        range("seam_max_force_n", self.seam_max_force_n, 0.0, 100.0)?;
        range("weld_distance_m", self.weld_distance_m, 0.0, 0.05)?;
        range("gravity_ease_s", self.gravity_ease_s, 0.0, 10.0)?;
        let (lo, hi) = XPBD_SUBSTEPS_RANGE;
        if self.xpbd_substeps < lo || self.xpbd_substeps > hi {
            return Err(ParamError {
                name: "xpbd_substeps",
                value: self.xpbd_substeps as f64,
                reason: format!("must be in [{lo}, {hi}] substeps per frame"),
            });
        }
        range("sleep_speed_m_per_s", self.sleep_speed_m_per_s, 0.0, 1.0)?;
        for (name, v, (lo, hi)) in [
            ("pd_substeps", self.pd_substeps, PD_SUBSTEPS_RANGE),
            ("pd_iterations", self.pd_iterations, PD_ITERATIONS_RANGE),
        ] {
            if v < lo || v > hi {
                return Err(ParamError {
                    name,
                    value: v as f64,
                    reason: format!("must be in [{lo}, {hi}]"),
                });
            }
        }
        Ok(())
    }

    /// Copy with every field forced into its valid range (NaN becomes the default), for sliders.
    pub fn clamped(&self) -> SimParams {
        let d = SimParams::default();
        let c =
            |v: f32, dv: f32, lo: f32, hi: f32| if v.is_finite() { v.clamp(lo, hi) } else { dv };
        SimParams {
            collision: self.collision,
            map_size: self.map_size.clamp(MAP_SIZE_RANGE.0, MAP_SIZE_RANGE.1),
            epsilon_m: c(self.epsilon_m, d.epsilon_m, 0.0, 0.1),
            friction: c(self.friction, d.friction, 0.0, 1.0),
            restitution: c(self.restitution, d.restitution, 0.0, 1.0),
            slide: self.slide,
            stretch_stiffness_n_per_m: c(
                self.stretch_stiffness_n_per_m,
                d.stretch_stiffness_n_per_m,
                0.0,
                1e5,
            ),
            bend_stiffness_n_per_m: c(
                self.bend_stiffness_n_per_m,
                d.bend_stiffness_n_per_m,
                0.0,
                1e5,
            ),
            spring_damping_ratio: c(self.spring_damping_ratio, d.spring_damping_ratio, 0.0, 1.0),
            air_drag_per_s: c(self.air_drag_per_s, d.air_drag_per_s, 0.0, 100.0),
            gravity_m_per_s2: c(self.gravity_m_per_s2, d.gravity_m_per_s2, -100.0, 100.0),
            density_kg_per_m2: c(self.density_kg_per_m2, d.density_kg_per_m2, 0.01, 10.0),
            frame_dt_s: c(self.frame_dt_s, d.frame_dt_s, 1e-4, 0.1),
            max_step_s: c(self.max_step_s, d.max_step_s, 1e-6, 0.1),
            step_safety: c(self.step_safety, d.step_safety, 0.1, 0.95),
            particle_spacing_m: c(self.particle_spacing_m, d.particle_spacing_m, 0.002, 0.1),
            seam_stiffness_n_per_m: c(
                self.seam_stiffness_n_per_m,
                d.seam_stiffness_n_per_m,
                0.0,
                1e5,
            ),
            seam_max_force_n: c(self.seam_max_force_n, d.seam_max_force_n, 0.0, 100.0),
            weld_distance_m: c(self.weld_distance_m, d.weld_distance_m, 0.0, 0.05),
            gravity_ease_s: c(self.gravity_ease_s, d.gravity_ease_s, 0.0, 10.0),
            integrator: self.integrator,
            xpbd_substeps: self
                .xpbd_substeps
                .clamp(XPBD_SUBSTEPS_RANGE.0, XPBD_SUBSTEPS_RANGE.1),
            sleep_speed_m_per_s: c(self.sleep_speed_m_per_s, d.sleep_speed_m_per_s, 0.0, 1.0),
            pd_substeps: self
                .pd_substeps
                .clamp(PD_SUBSTEPS_RANGE.0, PD_SUBSTEPS_RANGE.1),
            pd_iterations: self
                .pd_iterations
                .clamp(PD_ITERATIONS_RANGE.0, PD_ITERATIONS_RANGE.1),
        }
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
    fn integrator_parses_serialises_and_substeps_are_range_checked() {
        assert_eq!("xpbd".parse::<Integrator>(), Ok(Integrator::Xpbd));
        assert_eq!(
            "explicit".parse::<Integrator>(),
            Ok(Integrator::ExplicitEuler)
        );
        assert!("verlet".parse::<Integrator>().is_err());
        for i in [Integrator::ExplicitEuler, Integrator::Xpbd] {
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
}
