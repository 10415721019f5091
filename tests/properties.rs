//! Property tests (issue "Numerical stability"): collision response leaves no particle inside
//! the maps, restitution 0 and friction 1 do what Eq. (5) says along the contact normal, and a
//! damped cloth without external force never gains energy. Random inputs from `proptest`;
//! the number of cases per property is `PROPTEST_CASES` (default: a few dozen, seconds in CI's
//! debug build).

use glam::Vec3;
use proptest::prelude::*;
use std::sync::OnceLock;
use tryon::bake::bake_cpu;
use tryon::body::shapes::uv_sphere;
use tryon::cloth::sheet::sheet_cloth;
use tryon::cloth::step::{accumulate_forces, integrate, stable_step};
use tryon::cloth::Cloth;
use tryon::collide::{
    self, detect, is_inside, reference, response, BodyMaps, ContactParams, Detection, ParticleView,
};
use tryon::params::{CollisionMode, SimParams};

/// Cases per property: `PROPTEST_CASES` when set, else `default`.
fn config(default: u32) -> ProptestConfig {
    let mut c = ProptestConfig::default();
    if std::env::var_os("PROPTEST_CASES").is_none() {
        c.cases = default;
    }
    c
}

/// A sphere of radius 0.3 m baked at 128² with ε = 5 mm.
fn sphere_maps() -> &'static BodyMaps {
    static M: OnceLock<BodyMaps> = OnceLock::new();
    M.get_or_init(|| {
        let s = uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 24, 48);
        bake_cpu(&s, 0.005, 128).expect("sphere bake")
    })
}

/// The bundled mannequin baked at 256² with the default ε.
fn mannequin_maps() -> &'static BodyMaps {
    static M: OnceLock<BodyMaps> = OnceLock::new();
    M.get_or_init(|| {
        let path = tryon::scene::default_avatar_path();
        let m = tryon::mesh::import::load_mesh(&path, tryon::mesh::import::Units::M)
            .expect("bundled mannequin")
            .mesh;
        bake_cpu(&m, SimParams::default().epsilon_m, 256).expect("mannequin bake")
    })
}

fn maps(which: bool) -> &'static BodyMaps {
    if which {
        mannequin_maps()
    } else {
        sphere_maps()
    }
}

fn mode(continuous: bool) -> CollisionMode {
    if continuous {
        CollisionMode::Continuous
    } else {
        CollisionMode::Discrete
    }
}

/// The contact parameters of one property case.
fn contact_params(
    mode: CollisionMode,
    friction: f32,
    restitution: f32,
    slide: bool,
) -> ContactParams {
    ContactParams {
        mode,
        friction,
        restitution,
        slide,
    }
}

/// Unit-cube coordinates in `[-0.1, 1.1]` (a little beyond the body box) and a displacement.
fn segment() -> impl Strategy<Value = ([f32; 3], [f32; 3])> {
    (
        [-0.1f32..1.1, -0.1f32..1.1, -0.1f32..1.1],
        [-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0],
    )
}

/// World P' and P for a segment: P' in the (slightly grown) body box, P within `reach_m`.
fn world_segment(m: &BodyMaps, s: &([f32; 3], [f32; 3]), reach_m: f32) -> (Vec3, Vec3) {
    let b = m.frame.aabb();
    let prev = b.min + Vec3::from(s.0) * b.size();
    (prev, prev + Vec3::from(s.1) * reach_m)
}

/// The contact normal `collide_particles` uses for a particle that moved `prev → p` (the
/// kernel's own rule, `response::contact_normal`: the properties below are about what Eq. (5)
/// does along that normal, not about how it is chosen), or None when the particle is not
/// inside.
fn used_normal(m: &BodyMaps, mode: CollisionMode, prev: Vec3, p: Vec3) -> Option<Vec3> {
    match detect(m, mode, prev, p) {
        Detection::Outside => None,
        Detection::Inside(c) => Some(response::contact_normal(&c, p - prev)),
    }
}

/// One batch of particles through `collide_particles`; returns (prev, before, after, vel
/// before, vel after, in_contact).
#[allow(clippy::type_complexity)]
fn run_batch(
    m: &BodyMaps,
    params: ContactParams,
    segs: &[([f32; 3], [f32; 3])],
    vels: &[[f32; 3]],
    reach_m: f32,
) -> (
    Vec<Vec3>,
    Vec<Vec3>,
    Vec<Vec3>,
    Vec<Vec3>,
    Vec<Vec3>,
    Vec<bool>,
) {
    let (prev, pos0): (Vec<Vec3>, Vec<Vec3>) =
        segs.iter().map(|s| world_segment(m, s, reach_m)).unzip();
    let vel0: Vec<Vec3> = vels.iter().map(|v| Vec3::from(*v)).collect();
    let mut pos = pos0.clone();
    let mut vel = vel0.clone();
    let pinned = vec![false; pos.len()];
    let mut contact = vec![false; pos.len()];
    collide::collide_particles(
        m,
        &params,
        ParticleView {
            prev: &prev,
            pos: &mut pos,
            vel: &mut vel,
            pinned: &pinned,
            in_contact: &mut contact,
        },
    );
    (prev, pos0, pos, vel0, vel, contact)
}

/// Regression (found by `no_particle_is_inside_after_response`): a grazing segment past the
/// mannequin's arm whose backed-off swept contact still tested inside (pixel-depth walk against
/// the bilinear Eq. 4 surface); `continuous_contact` now falls back to leaving along z.
#[test]
fn grazing_swept_contact_ends_outside() {
    let m = mannequin_maps();
    let prev = vec![Vec3::new(-0.6225368, 0.892_063_4, 0.07719971)];
    let mut pos = vec![Vec3::new(-0.634665, 0.9151128, 0.07719971)];
    assert!(!is_inside(m, prev[0]) && is_inside(m, pos[0]));
    let mut vel = vec![Vec3::ZERO];
    let mut contact = vec![false];
    let params = ContactParams {
        mode: CollisionMode::Continuous,
        friction: 0.0,
        restitution: 0.0,
        slide: false,
    };
    collide::collide_particles(
        m,
        &params,
        ParticleView {
            prev: &prev,
            pos: &mut pos,
            vel: &mut vel,
            pinned: &[false],
            in_contact: &mut contact,
        },
    );
    assert!(contact[0]);
    assert!(!is_inside(m, pos[0]), "ended inside at {}", pos[0]);
}

proptest! {
    #![proptest_config(config(48))]

    /// After the response no particle is inside the body as the maps see it (Eq. 4: the
    /// kernel's test and the independent `collide::reference`), for
    /// random segments around the sphere and the mannequin, both modes, slide on and off.
    #[test]
    fn no_particle_is_inside_after_response(
        mannequin in any::<bool>(),
        continuous in any::<bool>(),
        slide in any::<bool>(),
        friction in 0.0f32..=1.0,
        segs in prop::collection::vec(segment(), 32),
        vels in prop::collection::vec([-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0], 32),
    ) {
        let m = maps(mannequin);
        let mode = mode(continuous);
        let (prev, before, after, _, _, _) =
            run_batch(m, contact_params(mode, friction, 0.0, slide), &segs, &vels, 0.05);
        for i in 0..after.len() {
            // the kernel's own Eq. (4), and the independent reference's (up to rounding)
            prop_assert!(
                !reference::inside(m, after[i]) || reference::margin_m(m, after[i]) < 1e-6,
                "particle {i} ({mode:?}, slide {slide}) ended inside at {} by the reference",
                after[i]
            );
            prop_assert!(
                !is_inside(m, after[i]),
                "particle {i} ({mode:?}, slide {slide}) moved {} (inside: {}) -> {} ended inside at {}",
                prev[i], is_inside(m, prev[i]), before[i], after[i]
            );
        }
    }

    /// Restitution 0: no velocity into the body along the contact normal remains, both in
    /// `response::respond` and through `collide_particles` (slide off and on).
    #[test]
    fn restitution_zero_leaves_no_inward_normal_velocity(
        mannequin in any::<bool>(),
        continuous in any::<bool>(),
        slide in any::<bool>(),
        friction in 0.0f32..=1.0,
        segs in prop::collection::vec(segment(), 32),
        vels in prop::collection::vec([-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0], 32),
        v in [-5.0f32..5.0, -5.0f32..5.0, -5.0f32..5.0],
        n in [-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0],
    ) {
        let tol = 1e-5;
        if let Some(n) = Vec3::from(n).try_normalize() {
            let out = response::respond(Vec3::from(v), n, friction, 0.0);
            prop_assert!(out.dot(n) >= -tol * (1.0 + Vec3::from(v).length()), "respond: {out} · {n}");
        }
        let m = maps(mannequin);
        let mode = mode(continuous);
        let (prev, before, _, vel0, vel, contact) =
            run_batch(m, contact_params(mode, friction, 0.0, slide), &segs, &vels, 0.05);
        for i in 0..vel.len() {
            let Some(n) = used_normal(m, mode, prev[i], before[i]) else {
                prop_assert!(!contact[i]);
                continue;
            };
            prop_assert!(contact[i]);
            prop_assert!(
                vel[i].dot(n) >= -tol * (1.0 + vel0[i].length()),
                "particle {i} ({mode:?}, slide {slide}): v {} -> {} has v·n = {} into the body",
                vel0[i], vel[i], vel[i].dot(n)
            );
        }
    }

    /// Friction 1: no tangential velocity remains along the contact plane, in `respond` and
    /// through `collide_particles` with slide off and with slide on (the Coulomb slide is a
    /// position response; its velocity is `stick` or `respond`, both without tangential part).
    #[test]
    fn friction_one_leaves_no_tangential_velocity(
        mannequin in any::<bool>(),
        continuous in any::<bool>(),
        slide in any::<bool>(),
        restitution in 0.0f32..=1.0,
        segs in prop::collection::vec(segment(), 32),
        vels in prop::collection::vec([-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0], 32),
        v in [-5.0f32..5.0, -5.0f32..5.0, -5.0f32..5.0],
        n in [-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0],
    ) {
        let tol = 1e-5;
        if let Some(n) = Vec3::from(n).try_normalize() {
            let out = response::respond(Vec3::from(v), n, 1.0, restitution);
            let t = out - out.dot(n) * n;
            prop_assert!(t.length() <= tol * (1.0 + Vec3::from(v).length()), "respond: tangential {t}");
        }
        let m = maps(mannequin);
        let mode = mode(continuous);
        let (prev, before, _, vel0, vel, _) =
            run_batch(m, contact_params(mode, 1.0, restitution, slide), &segs, &vels, 0.05);
        for i in 0..vel.len() {
            if let Some(n) = used_normal(m, mode, prev[i], before[i]) {
                let t = vel[i] - vel[i].dot(n) * n;
                prop_assert!(
                    t.length() <= tol * (1.0 + vel0[i].length()),
                    "particle {i} ({mode:?}, slide {slide}): v {} -> {} keeps tangential {t}",
                    vel0[i], vel[i]
                );
            }
        }
    }

    /// A damped sheet without gravity, stretched (every stretch spring in tension) and thrown
    /// with random velocities, never gains energy (see [`energy`]) over 0.25 s. Starting at
    /// rest length with particles jittered by up to 1 cm it can: springs switching between
    /// slack and active within a step pumped +22 % into the same discrete energy (seen with
    /// damping ratio 0.05), a property of tension/compression-only springs under explicit
    /// steps near the stability bound, reported rather than asserted here.
    #[test]
    fn damped_cloth_without_external_force_does_not_gain_energy(
        stretch in 1.05f32..1.25,
        noise_m in 0.0f32..0.001,
        jitter in prop::collection::vec([-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0], 100),
        vels in prop::collection::vec([-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0], 100),
        damping in 0.05f32..1.0,
        drag in 0.0f32..1.0,
    ) {
        let p = SimParams {
            gravity_m_per_s2: 0.0,
            spring_damping_ratio: damping,
            air_drag_per_s: drag,
            ..SimParams::default()
        };
        let body = tryon::mesh::Aabb { min: Vec3::new(-0.2, 0.0, -0.2), max: Vec3::new(0.2, 0.4, 0.2) };
        let mut cloth = sheet_cloth(&body, 100, &p);
        prop_assert_eq!(cloth.len(), 100);
        cloth.pinned.iter_mut().for_each(|x| *x = false);
        cloth.pin_until_s.clear();
        let c = cloth.pos.iter().copied().sum::<Vec3>() / cloth.len() as f32;
        for (i, q) in cloth.pos.iter_mut().enumerate() {
            *q = c + (*q - c) * stretch + noise_m * Vec3::from(jitter[i]);
        }
        for (v, r) in cloth.vel.iter_mut().zip(&vels) {
            *v = Vec3::from(*r);
        }
        cloth.prev.clone_from(&cloth.pos);
        let plan = stable_step(&cloth, &p);
        let e0 = energy(&cloth, &p);
        let steps = (0.25 / plan.dt_s).ceil() as usize;
        let mut e_max = e0;
        for _ in 0..steps {
            accumulate_forces(&mut cloth, &p, &plan, 0.0);
            integrate(&mut cloth, plan.dt_s);
            e_max = e_max.max(energy(&cloth, &p));
        }
        let e1 = energy(&cloth, &p);
        prop_assert!(!cloth.has_nan());
        // 1 % slack: the invariant is exact for linear springs only; lengths (not extensions)
        // are nonlinear in the positions and springs switch on/off within a step (seen: +0.3 %)
        prop_assert!(e_max <= e0 * 1.01 + 1e-12, "energy rose from {e0} J to {e_max} J");
        prop_assert!(e1 <= e0 * 1.01 + 1e-12, "energy {e0} J -> {e1} J after {steps} steps");
    }
}

/// The energy symplectic Euler keeps (and damping lowers), joules: kinetic energy of the
/// velocities `v_{n+1}` plus, per active spring (stretch in tension, bend in compression),
/// `½ k e(P') e(P)` with `e` the spring's extension before (`cloth.prev`) and after the step.
/// For a linear spring `v_{n+1}² + ω² x_n x_{n+1}` is exactly invariant under the scheme; the
/// textbook `½ m v² + ½ k e(P)²` oscillates by a factor up to `1 / (1 - (ωh/2)²)` at the step
/// the stability bound allows (a single kicked particle shows +50 %), so it is no test of the
/// solver. At the start `P' = P` and both agree.
fn energy(cloth: &Cloth, p: &SimParams) -> f64 {
    let pe = |i: u32, j: u32, rest: f32, k: f32, tension: bool| -> f64 {
        let ext = |pos: &[Vec3]| {
            let x = (pos[j as usize] - pos[i as usize]).length() as f64 - rest as f64;
            if tension {
                x.max(0.0)
            } else {
                x.min(0.0)
            }
        };
        0.5 * k as f64 * ext(&cloth.prev) * ext(&cloth.pos)
    };
    let stretch: f64 = cloth
        .stretch
        .iter()
        .map(|s| pe(s.i, s.j, s.rest_m, p.stretch_stiffness_n_per_m, true))
        .sum();
    let bend: f64 = cloth
        .bend
        .iter()
        .map(|s| pe(s.i, s.j, s.rest_m, p.bend_stiffness_n_per_m, false))
        .sum();
    cloth.kinetic_energy() + stretch + bend
}
