//! The numerical stability suite behind `tryon stress`: every parameter at its slider and
//! range extremes, fast impacts on thin parts (tunnelling), cloth starting inside the body,
//! degenerate cloth/avatar/pattern input, tiny and huge avatars and a long soak of a draped
//! garment; each case checked for NaN, panics, energy growth, penetration and guard stops.

use crate::bake::bake_for_collision;
use crate::body::shapes::{merged, thin_box, uv_sphere, x_cylinder};
use crate::cloth::{sheet::sheet_cloth, Cloth};
use crate::mesh::exact::ExactBody;
use crate::mesh::{Aabb, TriMesh};
use crate::params::{CollisionMode, Integrator, SimParams};
use crate::report::measure;
use crate::sim::Simulation;
use glam::Vec3;
use serde::Serialize;
use std::time::Instant;

/// The worst values a case reached.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Worst {
    /// Largest rise of total energy (kinetic + gravity + springs + seams) above its start, as
    /// a fraction of `m |g| r` (total mass, gravity, half the body's largest extent). Damped
    /// cloth should not gain.
    pub energy_growth: f64,
    /// Deepest particle inside the body at any checked frame, millimetres (exact test).
    pub max_penetration_mm: f64,
    /// Particles inside the body at the end (exact test).
    pub penetrating_at_end: usize,
    /// Largest particle speed seen, metres per second.
    pub max_speed_m_per_s: f64,
    /// Integration steps per frame the planner chose (before any guard halving).
    pub substeps: u32,
    /// Frames the divergence guard rolled back and redid with a halved step.
    pub recoveries: u64,
    /// Most step halvings the guard needed on one frame.
    pub max_halvings: u32,
    /// Particles that crossed a thin part from one side to the other within a frame.
    pub tunnelled: usize,
    /// Integration steps simulated in all.
    pub steps: u64,
}

/// One case's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// Case name.
    pub name: String,
    /// Group (sweep, impact, inside, degenerate, scale, soak).
    pub group: String,
    /// Whether every check held.
    pub passed: bool,
    /// Worst values.
    pub worst: Worst,
    /// What was checked, and what failed.
    pub note: String,
    /// Wall time of the case, seconds.
    pub wall_s: f64,
}

/// The `stress --report` JSON.
#[derive(Debug, Clone, Serialize)]
pub struct StressReport {
    /// Quick (CI) or full suite.
    pub quick: bool,
    /// The integrator every case ran under (each case's own parameters otherwise).
    pub integrator: Integrator,
    /// Cases run.
    pub cases: usize,
    /// Cases that passed.
    pub passed: usize,
    /// Cases that failed.
    pub failed: usize,
    /// Worst figures over all cases (of the passed and failed alike).
    pub worst: Worst,
    /// Wall time of the whole suite, seconds.
    pub wall_s: f64,
    /// Every case.
    pub results: Vec<CaseResult>,
}

/// Total mechanical energy, joules: kinetic + gravitational (y above 0) + elastic (active
/// stretch and bend springs, seam springs with their force clamp).
pub fn energy(c: &Cloth, p: &SimParams) -> f64 {
    let mut e = c.kinetic_energy() + c.elastic_energy(p);
    for (q, m) in c.pos.iter().zip(&c.mass) {
        e += (*m as f64) * p.gravity_m_per_s2 as f64 * q.y as f64;
    }
    e
}

/// The body a case drapes on.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Body {
    /// A UV sphere of this radius, metres.
    Sphere(f32),
    /// A sphere with duplicate vertices, zero-area and repeated-index triangles added.
    DegenerateSphere,
    /// A 40 × 40 cm plate 2 mm thick; `facing`: in the xy plane (facing the map cameras),
    /// otherwise horizontal (seen edge-on by them).
    Plate { facing: bool },
    /// Four 16 mm thick, 12 cm long cylinders along x, 4 mm apart.
    Fingers,
    /// The bundled mannequin (`assets/mannequin.glb`) scaled to this height, metres.
    Mannequin(f32),
}

/// How the cloth starts.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Start {
    /// A horizontal sheet just above the body.
    Above,
    /// A vertical sheet in front of the body (+z), for throws along -z.
    InFront,
    /// A horizontal sheet through the body's centre (partly inside it).
    Inside,
    /// A sheet above with duplicate vertices and degenerate triangles added.
    Degenerate,
}

struct Case {
    name: String,
    group: &'static str,
    params: SimParams,
    body: Body,
    start: Start,
    particles: usize,
    frames: u32,
    /// Initial velocity of every particle, m/s.
    v0: Vec3,
    /// Allowed energy growth (fraction of m g r).
    max_growth: f64,
    /// Require zero penetration at the end.
    no_penetration: bool,
    /// Instead of zero, allow penetration up to this many map pixels.
    allowance_px: f64,
    /// Count particles crossing the thin part; fail when any does (unless `report_tunnel`).
    tunnel_check: bool,
    /// Tunnelling is reported, not failed (discrete mode, expected to tunnel).
    report_tunnel: bool,
}

impl Case {
    /// A case that must not blow up (energy growth up to 2 % of `m g r`) nor penetrate.
    fn new(name: impl Into<String>, params: SimParams, particles: usize, frames: u32) -> Case {
        Case {
            name: name.into(),
            group: "sweep",
            params,
            body: Body::Sphere(0.3),
            start: Start::Above,
            particles,
            frames,
            v0: Vec3::ZERO,
            max_growth: 0.02,
            no_penetration: true,
            allowance_px: 0.0,
            tunnel_check: false,
            report_tunnel: false,
        }
    }
    fn group(self, group: &'static str) -> Case {
        Case { group, ..self }
    }
    fn body(self, body: Body) -> Case {
        Case { body, ..self }
    }
    fn start(self, start: Start) -> Case {
        Case { start, ..self }
    }
    /// Every particle starts with velocity `v0` (its kinetic energy is allowed on top).
    fn impact(self, v0: Vec3) -> Case {
        Case { v0, ..self }
    }
    /// Allowed energy growth, fraction of `m g r`.
    fn growth(self, max_growth: f64) -> Case {
        Case { max_growth, ..self }
    }
    /// Penetration is reported, not failed.
    fn may_penetrate(self) -> Case {
        Case {
            no_penetration: false,
            ..self
        }
    }
    /// Penetration up to this many pixels is allowed.
    fn allow_px(self, allowance_px: f64) -> Case {
        Case {
            allowance_px,
            ..self
        }
    }
    /// Checks tunnelling through the thin part; `report_only` for discrete mode.
    fn tunnel(self, report_only: bool) -> Case {
        Case {
            tunnel_check: true,
            report_tunnel: report_only,
            no_penetration: !report_only && self.no_penetration,
            ..self
        }
    }
}

/// One sweep value: case-name suffix and the parameters.
type Variant = (String, SimParams);

fn sweep(name: &str, values: &[f32], set: impl Fn(&mut SimParams, f32)) -> Vec<Variant> {
    values
        .iter()
        .map(|&v| {
            let mut p = SimParams::default();
            set(&mut p, v);
            (format!("{name}={v}"), p)
        })
        .collect()
}

/// The sweeps: every slider's and every range's extremes plus interior values. Slider ranges
/// are those of `src/app/ui.rs`; parameter ranges are those of [`SimParams::validate`].
fn sweeps(quick: bool) -> Vec<Variant> {
    let mut v = Vec::new();
    // time step: range 1e-6..0.1 s, slider 0.05..10 ms
    v.extend(sweep(
        "max_step_s",
        &[1e-6, 5e-5, 1e-3, 1e-2, 0.1],
        |p, x| p.max_step_s = x,
    ));
    v.extend(sweep("frame_dt_s", &[1e-4, 1.0 / 30.0, 0.1], |p, x| {
        p.frame_dt_s = x;
        p.max_step_s = p.max_step_s.max(1e-6);
    }));
    v.extend(sweep("step_safety", &[0.1, 0.5, 0.95], |p, x| {
        p.step_safety = x
    }));
    // stretch: range 0..1e5, slider 1..2000
    v.extend(sweep("stretch", &[0.0, 1.0, 300.0, 2000.0, 1e5], |p, x| {
        p.stretch_stiffness_n_per_m = x
    }));
    // bend: range 0..1e5, slider 0..100
    v.extend(sweep("bend", &[0.0, 10.0, 100.0, 1e5], |p, x| {
        p.bend_stiffness_n_per_m = x
    }));
    v.extend(sweep("density", &[0.01, 0.5, 2.0, 10.0], |p, x| {
        p.density_kg_per_m2 = x
    }));
    v.extend(sweep("damping", &[0.0, 0.5, 1.0], |p, x| {
        p.spring_damping_ratio = x
    }));
    // air drag: range 0..100, slider 0..10
    v.extend(sweep("air_drag", &[0.0, 2.0, 10.0, 100.0], |p, x| {
        p.air_drag_per_s = x
    }));
    // gravity: range ±100, slider ±20
    v.extend(sweep(
        "gravity",
        &[-100.0, -20.0, 0.0, 20.0, 100.0],
        |p, x| p.gravity_m_per_s2 = x,
    ));
    // ε: range 0..0.1 m, slider 0..30 mm
    v.extend(sweep("epsilon_m", &[0.0, 0.002, 0.03, 0.1], |p, x| {
        p.epsilon_m = x
    }));
    v.extend(sweep("friction", &[0.0, 0.3, 1.0], |p, x| p.friction = x));
    v.extend(sweep("restitution", &[0.0, 0.5, 1.0], |p, x| {
        p.restitution = x
    }));
    // map size: range 16..8192, slider 64..4096
    let sizes: &[f32] = if quick {
        &[16.0, 64.0, 256.0, 4096.0]
    } else {
        &[16.0, 64.0, 256.0, 4096.0, 8192.0]
    };
    v.extend(sweep("map_size", sizes, |p, x| p.map_size = x as u32));
    v.push((
        "slide=false".into(),
        SimParams {
            slide: false,
            ..SimParams::default()
        },
    ));
    v
}

/// Allowed energy growth for a sweep case (fraction of `m g r`); the undamped, frictionless
/// and elastic ones may exchange more energy back and forth (it must still stay bounded).
fn sweep_case(name: String, p: SimParams, n: usize, f: u32) -> Case {
    let mut frames = f;
    // 1e-6 s steps are ~16,700 per frame: a few frames show stability without minutes of CPU
    if p.max_step_s < 1e-5 || p.frame_dt_s < 1e-3 {
        frames = if p.frame_dt_s < 1e-3 { f } else { 3 };
    }
    if p.stretch_stiffness_n_per_m > 1e4 || p.bend_stiffness_n_per_m > 1e4 {
        frames = (f / 4).max(10);
    }
    let undamped = p.spring_damping_ratio == 0.0
        || p.restitution > 0.0
        || p.friction == 0.0
        || p.air_drag_per_s == 0.0;
    let mut c = Case::new(name, p.clone(), n, frames);
    if undamped {
        c = c.growth(0.05);
    }
    if p.epsilon_m == 0.0 {
        // no margin for the pixel staircase (why the paper offsets the body)
        c = c.allow_px(1.0);
    }
    if p.map_size <= 64 {
        // a 16 px map is a crude body: bounded and NaN-free is what is asked, not accuracy
        c = c.growth(1.0).may_penetrate();
    }
    c
}

fn cases(quick: bool) -> Vec<Case> {
    let d = SimParams::default();
    let (n, f) = if quick { (400, 60) } else { (900, 120) };
    let mut cases: Vec<Case> = sweeps(quick)
        .into_iter()
        .map(|(name, p)| sweep_case(name, p, n, f))
        .collect();
    cases.push(Case::new(
        "nan_parameters_are_clamped",
        SimParams {
            friction: f32::NAN,
            stretch_stiffness_n_per_m: f32::INFINITY,
            epsilon_m: -1.0,
            ..d.clone()
        },
        n,
        f / 4,
    ));
    cases.push(
        Case::new(
            "all_sliders_max",
            SimParams {
                epsilon_m: 0.03,
                map_size: 4096,
                friction: 1.0,
                restitution: 1.0,
                stretch_stiffness_n_per_m: 2000.0,
                bend_stiffness_n_per_m: 100.0,
                spring_damping_ratio: 1.0,
                air_drag_per_s: 10.0,
                gravity_m_per_s2: 20.0,
                max_step_s: 0.01,
                ..d.clone()
            },
            n,
            f / 2,
        )
        .growth(0.05),
    );
    cases.push(
        Case::new(
            "all_sliders_min",
            SimParams {
                epsilon_m: 0.0,
                map_size: 64,
                friction: 0.0,
                restitution: 0.0,
                stretch_stiffness_n_per_m: 1.0,
                bend_stiffness_n_per_m: 0.0,
                spring_damping_ratio: 0.0,
                air_drag_per_s: 0.0,
                gravity_m_per_s2: -20.0,
                max_step_s: 5e-5,
                ..d.clone()
            },
            n,
            f / 4,
        )
        .growth(0.05),
    );
    // fast impacts onto thin parts at 20 m/s
    let down = Vec3::new(0.0, -20.0, 0.0);
    let back = Vec3::new(0.0, 0.0, -20.0);
    let disc = SimParams {
        collision: CollisionMode::Discrete,
        ..d.clone()
    };
    for (mode, p, report_only) in [("continuous", &d, false), ("discrete", &disc, true)] {
        let fr = f / 2;
        cases.push(
            Case::new(format!("impact_sphere_20m_s_{mode}"), p.clone(), n, fr)
                .group("impact")
                .impact(down)
                .tunnel(report_only),
        );
        cases.push(
            Case::new(
                format!("impact_plate_edge_on_20m_s_{mode}"),
                p.clone(),
                n,
                fr,
            )
            .group("impact")
            .body(Body::Plate { facing: false })
            .impact(down)
            .tunnel(report_only),
        );
        cases.push(
            Case::new(
                format!("impact_plate_facing_20m_s_{mode}"),
                p.clone(),
                n,
                fr,
            )
            .group("impact")
            .body(Body::Plate { facing: true })
            .start(Start::InFront)
            .impact(back)
            .tunnel(report_only),
        );
        // ε = 1 mm: the offset plate is 4 mm thick, thinner than one step of travel at 20 m/s
        let thin = SimParams {
            epsilon_m: 0.001,
            ..p.clone()
        };
        cases.push(
            Case::new(
                format!("impact_plate_edge_on_eps1mm_{mode}"),
                thin.clone(),
                n,
                fr,
            )
            .group("impact")
            .body(Body::Plate { facing: false })
            .impact(down)
            .tunnel(report_only),
        );
        cases.push(
            Case::new(format!("impact_plate_facing_eps1mm_{mode}"), thin, n, fr)
                .group("impact")
                .body(Body::Plate { facing: true })
                .start(Start::InFront)
                .impact(back)
                .tunnel(report_only),
        );
        cases.push(
            Case::new(format!("impact_fingers_20m_s_{mode}"), p.clone(), n, fr)
                .group("impact")
                .body(Body::Fingers)
                .impact(down)
                .tunnel(report_only),
        );
    }
    // cloth starting inside the body must end outside
    cases.push(
        Case::new("starts_inside_sphere", d.clone(), n, f)
            .group("inside")
            .start(Start::Inside),
    );
    // degenerate input
    cases.push(
        Case::new("degenerate_cloth_mesh", d.clone(), n, f)
            .group("degenerate")
            .start(Start::Degenerate),
    );
    cases.push(
        Case::new("degenerate_avatar_mesh", d.clone(), n, f)
            .group("degenerate")
            .body(Body::DegenerateSphere),
    );
    // avatars scaled to 1 cm and 100 m (the sheet follows the body's size): a sphere and the
    // bundled human mannequin. 10 cm pixels on a 100 m body: ε = 5 mm gives no margin for the
    // staircase, so one pixel of penetration is allowed there.
    for (name, body, allow_px) in [
        ("avatar_1cm", Body::Sphere(0.005), 0.0),
        ("avatar_100m", Body::Sphere(50.0), 1.0),
        ("mannequin_1cm", Body::Mannequin(0.01), 0.0),
        ("mannequin_100m", Body::Mannequin(100.0), 1.0),
    ] {
        cases.push(
            Case::new(name, d.clone(), n, f)
                .group("scale")
                .body(body)
                .allow_px(allow_px),
        );
    }
    // self-collision on the 1 cm mannequin: 3 mm is many times that sheet's spacing, so the
    // thickness kept is capped at half of it (`cloth::self_collision::MAX_THICKNESS_OF_SPACING`)
    let thick = SimParams {
        self_thickness_m: 0.003,
        ..d.clone()
    };
    cases.push(
        Case::new("self_collision_1cm", thick, n, f)
            .group("scale")
            .body(Body::Mannequin(0.01)),
    );
    cases
}

fn body_mesh(b: Body) -> Result<TriMesh, String> {
    let c = Vec3::new(0.0, 1.0, 0.0);
    Ok(match b {
        Body::Mannequin(height_m) => {
            let path = crate::scene::default_avatar_path();
            let m = crate::mesh::import::load_mesh(&path, crate::mesh::import::Units::M)
                .map_err(|e| format!("cannot load {}: {e}", path.display()))?
                .mesh;
            let bb = m.aabb();
            let k = height_m / bb.size().y.max(1e-9);
            let foot = Vec3::new(
                0.5 * (bb.min.x + bb.max.x),
                bb.min.y,
                0.5 * (bb.min.z + bb.max.z),
            );
            let pos = m.positions.iter().map(|q| (*q - foot) * k).collect();
            TriMesh::new(pos, m.triangles)
        }
        Body::Sphere(r) => uv_sphere(Vec3::new(0.0, 1.0 * r / 0.3, 0.0), r, 96, 192),
        Body::DegenerateSphere => {
            let mut m = uv_sphere(c, 0.3, 48, 96);
            let n = m.positions.len() as u32;
            // duplicate vertices: the first 200 triangles use copies of their corners
            let mut copies = std::collections::HashMap::new();
            for t in m.triangles.iter_mut().take(200) {
                for i in t.iter_mut() {
                    let p = m.positions[*i as usize];
                    *i = *copies.entry(*i).or_insert_with(|| {
                        m.positions.push(p);
                        m.positions.len() as u32 - 1
                    });
                }
            }
            // zero-area triangles: repeated indices and collinear corners
            for k in 0..100u32 {
                let a = (k * 37) % n;
                let b = (a + 1) % n;
                m.triangles.push([a, a, b]);
                let (pa, pb) = (m.positions[a as usize], m.positions[b as usize]);
                m.positions.push(0.5 * (pa + pb));
                m.triangles.push([a, b, m.positions.len() as u32 - 1]);
            }
            TriMesh::new(m.positions, m.triangles)
        }
        Body::Plate { facing } => {
            let half = if facing {
                Vec3::new(0.2, 0.2, 0.001)
            } else {
                Vec3::new(0.2, 0.001, 0.2)
            };
            thin_box(c, half)
        }
        Body::Fingers => merged(
            &[-0.03f32, -0.01, 0.01, 0.03].map(|z| x_cylinder(c + Vec3::Z * z, 0.008, 0.12, 24)),
        ),
    })
}

/// A g × g sheet of side `side_m` spanned by `u`, `v` from `origin`.
fn grid_cloth(origin: Vec3, u: Vec3, v: Vec3, side_m: f32, g: usize, p: &SimParams) -> Cloth {
    let s = side_m / (g - 1) as f32;
    let mut pos = Vec::with_capacity(g * g);
    for r in 0..g {
        for k in 0..g {
            pos.push(origin + u * (k as f32 * s) + v * (r as f32 * s));
        }
    }
    let mut tris = Vec::new();
    for r in 0..g - 1 {
        for k in 0..g - 1 {
            let i = (r * g + k) as u32;
            let (a, b, c, d) = (i, i + 1, i + g as u32, i + g as u32 + 1);
            tris.push([a, c, b]);
            tris.push([b, c, d]);
        }
    }
    Cloth::from_mesh(pos, tris, p.density_kg_per_m2)
}

fn start_cloth(s: Start, body: &Aabb, n: usize, p: &SimParams) -> Cloth {
    let g = ((n as f64).sqrt().round() as usize).max(2);
    match s {
        Start::Above => sheet_cloth(body, n, p),
        Start::InFront => {
            let size = body.size();
            let side = 1.5 * size.x.max(size.y);
            let c = body.center();
            let origin = Vec3::new(
                c.x - 0.5 * side,
                c.y - 0.5 * side,
                body.max.z + p.epsilon_m + 0.02,
            );
            grid_cloth(origin, Vec3::X, Vec3::Y, side, g, p)
        }
        Start::Inside => {
            let size = body.size();
            let side = 1.5 * size.x.max(size.z);
            let c = body.center();
            let origin = Vec3::new(c.x - 0.5 * side, c.y, c.z - 0.5 * side);
            grid_cloth(origin, Vec3::X, Vec3::Z, side, g, p)
        }
        Start::Degenerate => {
            let base = sheet_cloth(body, n, p);
            let mut pos = base.pos.clone();
            let mut tris = base.triangles.clone();
            let m = pos.len() as u32;
            for k in 0..(m / 10).max(1) {
                let a = (k * 7) % m;
                let b = (a + 1) % m;
                // a duplicate vertex in a zero-area triangle, a repeated index, collinear corners
                pos.push(pos[a as usize]);
                tris.push([a, pos.len() as u32 - 1, b]);
                tris.push([a, a, b]);
                pos.push(0.5 * (pos[a as usize] + pos[b as usize]));
                tris.push([a, b, pos.len() as u32 - 1]);
            }
            Cloth::from_mesh(pos, tris, p.density_kg_per_m2)
        }
    }
}

/// The thin part crossed within one frame: `before` on the near side and `after` on the far
/// side of the slab `b` along `axis` (travel towards -axis), both inside the footprint (the
/// slab's other two extents, shrunk by `margin`).
fn crossed(before: Vec3, after: Vec3, b: &Aabb, axis: usize, margin: f32) -> bool {
    let inside_fp = |q: Vec3| {
        (0..3)
            .filter(|&k| k != axis)
            .all(|k| q[k] > b.min[k] + margin && q[k] < b.max[k] - margin)
    };
    before[axis] > b.max[axis] && after[axis] < b.min[axis] && inside_fp(before) && inside_fp(after)
}

fn run_case(case: &Case) -> CaseResult {
    let t0 = Instant::now();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_case_inner(case)));
    let (passed, worst, note) = match outcome {
        Ok(r) => r,
        Err(e) => {
            let msg = e
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| e.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            (false, Worst::default(), format!("panicked: {msg}"))
        }
    };
    CaseResult {
        name: case.name.clone(),
        group: case.group.into(),
        passed,
        worst,
        note,
        wall_s: t0.elapsed().as_secs_f64(),
    }
}

fn run_case_inner(case: &Case) -> (bool, Worst, String) {
    let p = case.params.clamped();
    let mut notes = Vec::new();
    if case.params.validate().is_err() {
        notes.push("invalid input parameters were clamped".to_string());
    }
    let body = match body_mesh(case.body) {
        Ok(b) => b,
        Err(e) => return (false, Worst::default(), e),
    };
    let exact = ExactBody::new(&body);
    let bbox = body.aabb();
    // the maps the product collides with: layered, with the side view where one is needed
    let layers = match bake_for_collision(&body, p.epsilon_m, p.map_size) {
        Ok(m) => m,
        Err(e) => return (false, Worst::default(), format!("bake failed: {e}")),
    };
    let maps = layers.slabs[0].clone();
    let pixel_mm = maps.frame.pixel_m(maps.size) as f64 * 1e3;
    let mut cloth = start_cloth(case.start, &bbox, case.particles, &p);
    cloth.vel.iter_mut().for_each(|v| *v = case.v0);
    let mut sim = Simulation::new(cloth, maps, p.clone());
    sim.set_layers(Some(std::sync::Arc::new(layers)));
    let mass: f64 = sim.cloth.mass.iter().map(|m| *m as f64).sum();
    let r = 0.5 * bbox.size().max_element() as f64;
    let scale = mass * (p.gravity_m_per_s2.abs().max(1.0) as f64) * r;
    let mut e0 = energy(&sim.cloth, &p);
    let mut worst = Worst {
        substeps: sim.plan().substeps,
        ..Default::default()
    };
    let mut ok = true;
    // cloth that starts inside is pushed out at once, which stores elastic energy by design:
    // energy is judged from the state 10 frames in, or 10 frames after the integrator's
    // start-up phase (Projective Dynamics pushes the sheet out in its placement steps; in the
    // three frames after the switch to its large steps the 272 m g r that the sheet holds in
    // the springs the sphere keeps torn move by 0.3 %, which read as a growth of 0.94)
    const SETTLE_FRAMES: u32 = 10;
    let mut reference_frame = if case.start == Start::Inside {
        SETTLE_FRAMES
    } else {
        0
    };
    // the thin axis of a plate, the travel axis otherwise
    let axis = if case.v0.z != 0.0 { 2 } else { 1 };
    let margin = 0.01f32.min(0.1 * bbox.size().max_element());
    let mut tunnelled = vec![false; sim.cloth.len()];
    for frame in 0..case.frames {
        let before = sim.cloth.pos.clone();
        let fs = sim.step_frame();
        if sim.cloth.has_nan() {
            notes.push(format!("NaN at frame {frame}"));
            ok = false;
            break;
        }
        if fs.stopped {
            notes.push(format!(
                "guard stopped the simulation at frame {frame}: {}",
                fs.fault.map(|f| f.to_string()).unwrap_or_default()
            ));
            ok = false;
            break;
        }
        if case.tunnel_check && sim.cloth.len() == before.len() {
            for (i, (a, b)) in before.iter().zip(&sim.cloth.pos).enumerate() {
                // through the part: near side at the start, far side at the end of the frame
                if crossed(*a, *b, &bbox, axis, margin) {
                    tunnelled[i] = true;
                }
            }
        }
        worst.max_speed_m_per_s = worst.max_speed_m_per_s.max(sim.cloth.max_speed() as f64);
        let e = energy(&sim.cloth, &p);
        if case.start == Start::Inside && sim.integrator().starting_up() {
            reference_frame = reference_frame.max(frame + 1 + SETTLE_FRAMES);
        }
        if frame + 1 == reference_frame {
            e0 = e;
        }
        if frame + 1 >= reference_frame {
            worst.energy_growth = worst.energy_growth.max((e - e0) / scale);
        }
        if frame % 10 == 9 || frame + 1 == case.frames {
            let acc = measure(&exact, &bbox, &sim.cloth, p.epsilon_m);
            worst.max_penetration_mm = worst.max_penetration_mm.max(acc.max_penetration_mm);
            if frame + 1 == case.frames {
                worst.penetrating_at_end = acc.penetrating_particles;
            }
            // ε = 0 (also when a bad value was clamped to it) leaves no margin for the pixel
            // staircase: one pixel, as for the epsilon_m=0 sweep
            let allowance_px = if p.epsilon_m == 0.0 {
                case.allowance_px.max(1.0)
            } else {
                case.allowance_px
            };
            let allowed_mm = allowance_px * pixel_mm;
            if case.no_penetration
                && frame + 1 == case.frames
                && acc.penetrating_particles > 0
                && acc.max_penetration_mm > allowed_mm
            {
                notes.push(format!(
                    "{} particles inside the body at the end, deepest {:.2} mm (allowed {:.2} mm)",
                    acc.penetrating_particles, acc.max_penetration_mm, allowed_mm
                ));
                ok = false;
            }
        }
    }
    worst.recoveries = sim.totals.recoveries;
    worst.max_halvings = sim.totals.max_halvings;
    worst.steps = sim.totals.steps;
    worst.tunnelled = tunnelled.iter().filter(|t| **t).count();
    if case.tunnel_check && worst.tunnelled > 0 {
        if case.report_tunnel {
            notes.push(format!(
                "{} particles tunnelled through the thin part (reported, expected of discrete mode)",
                worst.tunnelled
            ));
        } else {
            notes.push(format!(
                "{} particles tunnelled through the thin part",
                worst.tunnelled
            ));
            ok = false;
        }
    }
    // a fast impact adds its initial kinetic energy on purpose: judge growth above that
    let allowed = case.max_growth + 0.5 * mass * case.v0.length_squared() as f64 / scale;
    if worst.energy_growth > allowed {
        notes.push(format!(
            "energy grew by {:.3} (allowed {:.3})",
            worst.energy_growth, allowed
        ));
        ok = false;
    }
    if let Some(f) = sim.totals.last_fault {
        notes.push(format!("guard recovered from: {f}"));
    }
    notes.push(format!(
        "{} frames, {} particles",
        case.frames,
        sim.cloth.len()
    ));
    (ok, worst, notes.join("; "))
}

/// A pattern with a zero-area panel (collinear corners) and one with a point panel next to a
/// good one: loading must give a clear error naming the panel, or skip it, never panic.
fn zero_area_pattern_case() -> CaseResult {
    let t0 = Instant::now();
    let good = r#""good": {"vertices": [[0,0],[40,0],[40,40],[0,40]],
        "edges": [{"endpoints":[0,1]},{"endpoints":[1,2]},{"endpoints":[2,3]},{"endpoints":[3,0]}],
        "translation": [-20, 100, 20], "rotation": [0,0,0]}"#;
    let variants = [
        (
            "collinear",
            r#""flat": {"vertices": [[0,0],[10,0],[20,0]],
            "edges": [{"endpoints":[0,1]},{"endpoints":[1,2]},{"endpoints":[2,0]}],
            "translation": [0, 100, 20], "rotation": [0,0,0]}"#,
        ),
        (
            "point",
            r#""flat": {"vertices": [[5,5],[5,5],[5,5]],
            "edges": [{"endpoints":[0,1]},{"endpoints":[1,2]},{"endpoints":[2,0]}],
            "translation": [0, 100, 20], "rotation": [0,0,0]}"#,
        ),
    ];
    let mut notes = Vec::new();
    let mut ok = true;
    let dir = std::env::temp_dir().join(format!("tryon-stress-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let p = SimParams::default();
    for (label, panel) in variants {
        let text = format!(r#"{{"pattern": {{"panels": {{{good}, {panel}}}, "stitches": []}}}}"#);
        let path = dir.join(format!("zero_area_{label}.json"));
        if let Err(e) = std::fs::write(&path, text) {
            notes.push(format!("cannot write {}: {e}", path.display()));
            ok = false;
            continue;
        }
        let r = std::panic::catch_unwind(|| {
            crate::garment::load_garment(&path, &crate::garment::reference_body_aabb(), &p)
        });
        match r {
            Err(_) => {
                notes.push(format!("{label}: loading panicked"));
                ok = false;
            }
            Ok(Err(e)) => {
                let msg = e.to_string();
                if msg.contains("flat") {
                    notes.push(format!("{label}: clear error: {msg}"));
                } else {
                    notes.push(format!("{label}: error does not name the panel: {msg}"));
                    ok = false;
                }
            }
            Ok(Ok(g)) => {
                let finite = g.positions.iter().all(|q| q.is_finite());
                let cloth = crate::garment::sew::garment_to_cloth(&g, &p);
                if !finite || cloth.has_nan() || g.triangles.is_empty() {
                    notes.push(format!("{label}: loaded with NaN or no triangles"));
                    ok = false;
                } else {
                    notes.push(format!(
                        "{label}: loaded, panel skipped or kept with {} triangles",
                        g.triangles.len()
                    ));
                }
            }
        }
        let _ = std::fs::remove_file(&path);
    }
    let _ = std::fs::remove_dir(&dir);
    CaseResult {
        name: "zero_area_pattern_panel".into(),
        group: "degenerate".into(),
        passed: ok,
        worst: Worst::default(),
        note: notes.join("; "),
        wall_s: t0.elapsed().as_secs_f64(),
    }
}

/// A garment draped on the bundled mannequin for `steps` integration steps: no NaN, bounded
/// energy (no rise above the start by more than 2 % of `m g h/2`), and no drift through the
/// body (no particle inside it at any check after the first simulated second).
fn soak_case(steps: u64, spacing_m: f32, integrator: Integrator) -> CaseResult {
    let t0 = Instant::now();
    let name = soak_name(steps, spacing_m);
    let r = std::panic::catch_unwind(|| soak_inner(steps, spacing_m, integrator));
    let (passed, worst, note) = match r {
        Ok(Ok(x)) => x,
        Ok(Err(e)) => (false, Worst::default(), format!("setup failed: {e}")),
        Err(_) => (false, Worst::default(), "panicked".into()),
    };
    CaseResult {
        name,
        group: "soak".into(),
        passed,
        worst,
        note,
        wall_s: t0.elapsed().as_secs_f64(),
    }
}

fn soak_inner(
    steps: u64,
    spacing_m: f32,
    integrator: Integrator,
) -> anyhow::Result<(bool, Worst, String)> {
    let root = crate::scene::data_root();
    let p = SimParams {
        integrator,
        particle_spacing_m: spacing_m,
        // every one of the steps must really be integrated: no sleeping (a cloth at rest would
        // take no steps and the soak would never reach its count)
        sleep_speed_m_per_s: 0.0,
        ..SimParams::default()
    };
    let scene = crate::scene::Scene::load(
        &crate::scene::default_avatar_path(),
        "m",
        &crate::scene::GarmentSpec::Pattern(root.join("garments").join("skirt.json")),
        &p,
    )?;
    let layers = bake_for_collision(&scene.body, p.epsilon_m, p.map_size)?;
    let exact = ExactBody::new(&scene.body);
    let bbox = scene.body.aabb();
    let mut sim = Simulation::new(scene.cloth, layers.slabs[0].clone(), p.clone());
    sim.set_layers(Some(std::sync::Arc::new(layers)));
    sim.weld = scene.weld;
    let mass: f64 = sim.cloth.mass.iter().map(|m| *m as f64).sum();
    let scale = mass * p.gravity_m_per_s2 as f64 * 0.5 * bbox.size().y as f64;
    let e0 = energy(&sim.cloth, &p);
    let mut worst = Worst {
        substeps: sim.plan().substeps,
        ..Default::default()
    };
    let mut notes = Vec::new();
    let mut ok = true;
    let mut frame = 0u64;
    let check_every = (steps / 10 / sim.plan().substeps as u64).max(10);
    let mut e_last = e0;
    // a frame takes at least one step; the cap only guards against a frame that takes none
    let max_frames = steps.saturating_mul(2);
    while sim.totals.steps < steps {
        if frame >= max_frames {
            notes.push(format!(
                "no progress: {} steps after {frame} frames",
                sim.totals.steps
            ));
            ok = false;
            break;
        }
        let fs = sim.step_frame();
        frame += 1;
        if sim.cloth.has_nan() || fs.stopped {
            notes.push(format!(
                "{} at frame {frame}",
                if fs.stopped { "guard stop" } else { "NaN" }
            ));
            ok = false;
            break;
        }
        worst.max_speed_m_per_s = worst.max_speed_m_per_s.max(sim.cloth.max_speed() as f64);
        if frame % 10 == 0 {
            e_last = energy(&sim.cloth, &p);
            worst.energy_growth = worst.energy_growth.max((e_last - e0) / scale);
        }
        if frame % check_every == 0 || sim.totals.steps >= steps {
            let acc = measure(&exact, &bbox, &sim.cloth, p.epsilon_m);
            worst.max_penetration_mm = worst.max_penetration_mm.max(acc.max_penetration_mm);
            worst.penetrating_at_end = acc.penetrating_particles;
            if sim.time_s > 1.0 && acc.penetrating_particles > 0 {
                notes.push(format!(
                    "{} particles inside the body at t = {:.1} s, deepest {:.2} mm",
                    acc.penetrating_particles, sim.time_s, acc.max_penetration_mm
                ));
                ok = false;
            }
        }
    }
    if worst.energy_growth > 0.02 {
        notes.push(format!(
            "energy grew by {:.3} (allowed 0.02)",
            worst.energy_growth
        ));
        ok = false;
    }
    worst.recoveries = sim.totals.recoveries;
    worst.max_halvings = sim.totals.max_halvings;
    worst.steps = sim.totals.steps;
    notes.push(format!(
        "{frame} frames ({:.0} s simulated), {} particles, energy at the end {:+.3} of m g h/2 from the start, KE {:.2e} J",
        sim.time_s,
        sim.cloth.len(),
        (e_last - e0) / scale,
        sim.cloth.kinetic_energy()
    ));
    Ok((ok, worst, notes.join("; ")))
}

/// Names of the cases [`run_suite`] runs (for listing and filtering).
pub fn case_names(quick: bool) -> Vec<String> {
    let mut v: Vec<String> = cases(quick).into_iter().map(|c| c.name).collect();
    v.push("zero_area_pattern_panel".into());
    let (steps, spacing) = soak_setup(quick);
    v.push(soak_name(steps, spacing));
    v
}

/// Soak length (integration steps) and garment particle spacing (metres): the skirt at 20 mm
/// (about 2,600 particles, 67 steps per frame), 100,000 steps (25 simulated seconds) in the
/// full suite and 10,000 in the quick one.
fn soak_setup(quick: bool) -> (u64, f32) {
    if quick {
        (10_000, 0.02)
    } else {
        (100_000, 0.02)
    }
}

fn soak_name(steps: u64, spacing_m: f32) -> String {
    format!("soak_skirt_{steps}_steps_{:.0}mm", spacing_m * 1e3)
}

/// Runs the suite; `quick` uses 400-particle sheets for 60 frames, no 8192 map and a
/// 10,000-step soak (for CI); the full suite uses 900-particle sheets for 120 frames and soaks
/// for 100,000 steps. `filter` keeps cases whose name contains
/// it (empty: all). `progress` is called with each case's result as it finishes.
pub fn run_suite_filtered(
    quick: bool,
    filter: &str,
    progress: impl FnMut(&CaseResult),
) -> StressReport {
    let integrator = SimParams::default().integrator;
    run_suite_sharded(quick, filter, (0, 1), integrator, progress)
}

/// [`run_suite_filtered`] restricted to shard `k` of `n` (case index modulo `n`), so that
/// several processes can share the full suite (`(0, 1)` runs everything), with every case
/// (the soak too) run under `integrator` instead of the default one.
pub fn run_suite_sharded(
    quick: bool,
    filter: &str,
    (k, n): (usize, usize),
    integrator: Integrator,
    mut progress: impl FnMut(&CaseResult),
) -> StressReport {
    let t0 = Instant::now();
    let mut results = Vec::new();
    let n = n.max(1);
    let mut index = 0usize;
    let mut mine = |name: &str| {
        let take = name.contains(filter) && index % n == k;
        index += 1;
        take
    };
    for mut case in cases(quick) {
        if !mine(&case.name) {
            continue;
        }
        case.params.integrator = integrator;
        let r = run_case(&case);
        progress(&r);
        results.push(r);
    }
    if mine("zero_area_pattern_panel") {
        let r = zero_area_pattern_case();
        progress(&r);
        results.push(r);
    }
    let (steps, spacing) = soak_setup(quick);
    if mine(&soak_name(steps, spacing)) {
        let r = soak_case(steps, spacing, integrator);
        progress(&r);
        results.push(r);
    }
    let passed = results.iter().filter(|r| r.passed).count();
    let mut worst = Worst::default();
    for r in &results {
        let w = &r.worst;
        worst.energy_growth = worst.energy_growth.max(w.energy_growth);
        worst.max_penetration_mm = worst.max_penetration_mm.max(w.max_penetration_mm);
        worst.penetrating_at_end = worst.penetrating_at_end.max(w.penetrating_at_end);
        worst.max_speed_m_per_s = worst.max_speed_m_per_s.max(w.max_speed_m_per_s);
        worst.substeps = worst.substeps.max(w.substeps);
        worst.recoveries += w.recoveries;
        worst.max_halvings = worst.max_halvings.max(w.max_halvings);
        worst.tunnelled = worst.tunnelled.max(if r.name.contains("discrete") {
            0
        } else {
            w.tunnelled
        });
        worst.steps += w.steps;
    }
    StressReport {
        quick,
        integrator,
        cases: results.len(),
        passed,
        failed: results.len() - passed,
        worst,
        wall_s: t0.elapsed().as_secs_f64(),
        results,
    }
}

/// Runs the whole suite (see [`run_suite_filtered`]); `progress` gets each case's name first.
pub fn run_suite(quick: bool, mut progress: impl FnMut(&str)) -> StressReport {
    run_suite_filtered(quick, "", |r| progress(&r.name))
}
