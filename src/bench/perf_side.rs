//! `tryon perf` area `side`: would a third (side) camera pair pay? Points just inside and just
//! outside each body, judged by the exact mesh judge, are tested with the front/back layered
//! maps and with layered maps baked from the side (the body turned 90° about the vertical);
//! the rows give what each misses, what the two together miss, the false hits the side view
//! would add, and the side bake's cost.

use super::perf::{PerfConfig, PerfRow};
use crate::bake::layers::{bake_layered, LayeredMaps};
use crate::bake::side::{surface_probes, turn, turned, PROBE_DEPTH_M as DEPTH_M};
use crate::mesh::exact::ExactBody;
use crate::mesh::import::Units;
use crate::mesh::TriMesh;
use glam::Vec3;
use std::time::Instant;

/// Map size of both views, pixels (the figure is at 1024).
pub const MAP_SIZE: u32 = 1024;

/// Runs the area on the bundled mannequin and, where `cfg.data` holds them, the MakeHuman
/// bodies.
pub fn run(cfg: &PerfConfig) -> anyhow::Result<Vec<PerfRow>> {
    let eps = crate::params::SimParams::default().epsilon_m;
    let mut bodies = vec![("mannequin".to_string(), crate::scene::default_avatar_path())];
    for name in ["makehuman-male", "makehuman-female"] {
        let p = cfg.data.join("avatars").join(format!("{name}.glb"));
        if p.exists() {
            bodies.push((name.to_string(), p));
        } else {
            eprintln!("NOTICE: perf side: {} not found, skipped", p.display());
        }
    }
    let points = if cfg.quick { 20_000 } else { 200_000 };
    let mut rows = Vec::new();
    for (name, path) in bodies {
        let body = crate::scene::load_avatar(&path, Units::M)?.mesh;
        rows.extend(measure(&name, &body, eps, points)?);
    }
    Ok(rows)
}

/// [`surface_probes`] kept where the exact judge agrees: inside (`sign` −1), or outside and
/// farther than `eps_m` + 0.5 mm from the surface (`sign` +1).
fn probes(body: &TriMesh, exact: &ExactBody, n: usize, sign: f32, eps_m: f32) -> Vec<Vec3> {
    surface_probes(body, n, sign, eps_m)
        .into_iter()
        .filter(|&p| {
            if sign < 0.0 {
                exact.is_inside(p)
            } else {
                !exact.is_inside(p) && exact.distance(p) > eps_m + 0.0005
            }
        })
        .collect()
}

/// What the two views see of the probe points ([`side_figures`]): counts of points.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SideFigures {
    /// Probe points inside the body (by the exact judge).
    pub inside: usize,
    /// Probe points outside its ε offset (by the exact judge).
    pub outside: usize,
    /// Inside points the front/back maps call outside.
    pub missed_front: usize,
    /// Inside points the side maps call outside.
    pub missed_side: usize,
    /// Inside points both views call outside.
    pub missed_both: usize,
    /// Of `missed_front`, those in the lowest tenth of the body (the feet).
    pub missed_front_feet: usize,
    /// Outside points the front/back maps call inside.
    pub false_front: usize,
    /// Outside points the side maps call inside.
    pub false_side: usize,
    /// Outside points either view calls inside.
    pub false_either: usize,
    /// Slabs of the front/back and of the side layered bake.
    pub slabs: (usize, usize),
}

/// Bakes `body`'s layered maps from the front and from the side (`map_size` pixels, offset
/// `eps_m`), and tests up to `n` probe points on each side of the surface with both; also
/// returns the two bakes' wall times, seconds.
pub fn side_figures(
    body: &TriMesh,
    eps_m: f32,
    map_size: u32,
    n: usize,
) -> anyhow::Result<(SideFigures, f64, f64)> {
    let exact = ExactBody::new(body);
    let t0 = Instant::now();
    let front = bake_layered(body, eps_m, map_size)?;
    let front_s = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let side = bake_layered(&turned(body), eps_m, map_size)?;
    let side_s = t0.elapsed().as_secs_f64();
    let q = turn();
    let judge =
        |maps: &LayeredMaps, turned: bool, p: Vec3| maps.is_inside(if turned { q * p } else { p });
    let inside = probes(body, &exact, n, -1.0, eps_m);
    let outside = probes(body, &exact, n, 1.0, eps_m);
    let b = crate::mesh::Aabb::from_points(&body.positions);
    let feet_y = b.min.y + 0.1 * (b.max.y - b.min.y);
    let mut f = SideFigures {
        inside: inside.len(),
        outside: outside.len(),
        slabs: (front.slabs.len(), side.slabs.len()),
        ..Default::default()
    };
    for &p in &inside {
        let (a, s) = (judge(&front, false, p), judge(&side, true, p));
        f.missed_front += !a as usize;
        f.missed_front_feet += (!a && p.y < feet_y) as usize;
        f.missed_side += !s as usize;
        f.missed_both += (!a && !s) as usize;
    }
    for &p in &outside {
        let (a, s) = (judge(&front, false, p), judge(&side, true, p));
        f.false_front += a as usize;
        f.false_side += s as usize;
        f.false_either += (a || s) as usize;
    }
    Ok((f, front_s, side_s))
}

fn measure(name: &str, body: &TriMesh, eps: f32, n: usize) -> anyhow::Result<Vec<PerfRow>> {
    let (f, front_s, side_s) = side_figures(body, eps, MAP_SIZE, n)?;
    let pct = |k: usize, of: usize| 100.0 * k as f64 / of.max(1) as f64;
    let case = format!(
        "{name}, {} points {}-{} mm inside the body, {} points {}-{} mm outside its ε offset, map {MAP_SIZE}",
        f.inside,
        DEPTH_M.0 * 1e3,
        DEPTH_M.1 * 1e3,
        f.outside,
        DEPTH_M.0 * 1e3,
        DEPTH_M.1 * 1e3
    );
    let row = |variant: &str, s: f64, note: String| PerfRow {
        area: "side".into(),
        case: case.clone(),
        variant: variant.into(),
        threads: rayon::current_num_threads(),
        items: 1,
        unit: "bake".into(),
        median_s: s,
        reps: 1,
        note,
    };
    Ok(vec![
        row(
            "front/back layered maps",
            front_s,
            format!(
                "missed {:.3} % of the inside points ({} of the {} misses in the lowest tenth of the body: the feet), false hits on {:.3} % of the outside ones; {} slabs",
                pct(f.missed_front, f.inside),
                f.missed_front_feet,
                f.missed_front,
                pct(f.false_front, f.outside),
                f.slabs.0
            ),
        ),
        row(
            "side layered maps",
            side_s,
            format!(
                "missed {:.3} %, false {:.3} %; {} slabs",
                pct(f.missed_side, f.inside),
                pct(f.false_side, f.outside),
                f.slabs.1
            ),
        ),
        row(
            "either view says inside (time: both bakes)",
            front_s + side_s,
            format!(
                "missed {:.3} % ({} of the front/back view's {} misses caught), false {:.3} %",
                pct(f.missed_both, f.inside),
                f.missed_front - f.missed_both,
                f.missed_front,
                pct(f.false_either, f.outside)
            ),
        ),
    ])
}
