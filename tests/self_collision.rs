//! A long sheet hung off-centre over a thin bar (a pinned row) folds onto itself as its two
//! halves swing down: with self-collision on, no two of its triangles intersect at the end;
//! with it off, the halves pass through each other. Also: the result does not depend on the
//! thread count, and a flat sheet costs the stage no contacts.

use glam::Vec3;
use tryon::cloth::self_collision::self_intersections;
use tryon::cloth::Cloth;
use tryon::collide::CollisionStats;
use tryon::params::{Integrator, SimParams};
use tryon::sim::{BodyCollider, Pipeline, StageCounters};

/// Nothing to collide with but the cloth itself.
struct NoBody;

impl BodyCollider for NoBody {
    fn collide(&self, _p: &SimParams, _c: &mut Cloth, _skip: &[bool]) -> CollisionStats {
        CollisionStats::default()
    }
    fn floor_y_m(&self) -> Option<f32> {
        None
    }
}

const SPACING_M: f32 = 0.02;
const ALONG: usize = 31; // 0.6 m
const ACROSS: usize = 11; // 0.2 m
const BAR_AT: usize = 12; // the bar 0.24 m from one end: halves of 0.24 and 0.36 m

/// The sheet, horizontal at 1 m, pinned along the bar's row.
fn sheet(p: &SimParams) -> Cloth {
    let mut pos = Vec::new();
    for r in 0..ACROSS {
        for k in 0..ALONG {
            pos.push(Vec3::new(k as f32 * SPACING_M, 1.0, r as f32 * SPACING_M));
        }
    }
    let mut tris = Vec::new();
    for r in 0..ACROSS - 1 {
        for k in 0..ALONG - 1 {
            let i = (r * ALONG + k) as u32;
            let (a, b, c, d) = (i, i + 1, i + ALONG as u32, i + ALONG as u32 + 1);
            if (r + k) % 2 == 0 {
                tris.extend([[a, c, b], [b, c, d]]);
            } else {
                tris.extend([[a, c, d], [a, d, b]]);
            }
        }
    }
    let mut cloth = Cloth::from_mesh(pos, tris, p.density_kg_per_m2);
    for r in 0..ACROSS {
        cloth.pinned[r * ALONG + BAR_AT] = true;
    }
    cloth
}

/// Drapes for `frames` frames; the final cloth, the stage totals, the self-contacts of the
/// first frame and the most intersecting triangle pairs seen at any frame from the tenth.
fn drape(self_thickness_m: f32, frames: usize) -> (Cloth, StageCounters, u64, usize) {
    // explicit Euler: the scene was made for it. Under Projective Dynamics (two steps a frame)
    // the halves hang apart below the bar and never come within the thickness (0 self-contacts
    // in 75 frames), so the scene would not test the stage, which is the same for every
    // integrator
    let p = SimParams {
        integrator: Integrator::ExplicitEuler,
        self_thickness_m,
        ground: false,
        gravity_ease_s: 0.0,
        sleep_speed_m_per_s: 0.0,
        ..SimParams::default()
    };
    let mut pipe = Pipeline::new(sheet(&p), &p);
    let first = pipe
        .step_frame(&p, &NoBody, &mut |_| {})
        .stages
        .self_contacts;
    let mut most = 0;
    for f in 1..frames {
        let fs = pipe.step_frame(&p, &NoBody, &mut |_| {});
        assert!(!fs.stopped, "the guard stopped: {:?}", fs.fault);
        if f >= 10 {
            most = most.max(self_intersections(&pipe.state.cloth));
        }
    }
    let totals = pipe.state.totals.stages;
    (pipe.state.cloth.clone(), totals, first, most)
}

const FRAMES: usize = 75;
/// Self-collision thickness of the runs with it on, metres (half the spacing would be 10 mm).
const THICKNESS_M: f32 = 0.003;

#[test]
fn a_sheet_folding_over_a_bar_does_not_pass_through_itself() {
    let (on, stages, first, most) = drape(THICKNESS_M, FRAMES);
    assert!(!on.has_nan());
    assert_eq!(first, 0, "a flat sheet has no self-contacts");
    assert!(stages.self_contacts > 0, "{stages:?}");
    // the halves hang down, folded onto each other
    let lowest = on.pos.iter().map(|p| p.y).fold(f32::MAX, f32::min);
    assert!(lowest < 0.75, "lowest particle at {lowest} m");
    assert_eq!(
        most, 0,
        "self-collision on: intersecting pairs at some frame"
    );
    assert_eq!(self_intersections(&on), 0);

    let (_, stages_off, _, most_off) = drape(0.0, FRAMES);
    assert_eq!(stages_off.self_passes, 0);
    assert!(
        most_off > 0,
        "without self-collision the halves should cross"
    );
}

#[test]
fn self_collision_gives_the_same_cloth_on_one_and_two_threads() {
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a rayon pool")
            .install(|| drape(THICKNESS_M, 40).0.pos)
    };
    assert_eq!(run(1), run(2));
}
