//! `tryon perf` area `bake`: the optimised CPU baker against the original one
//! (`bake::cpu::reference`), bunny and mannequin at 256², 1024² and 4096², on 1 and 2 threads.

use super::perf::{median_time, with_threads, PerfConfig, PerfRow};
use crate::bake::{bake_cpu, bake_cpu_reference};
use crate::collide::maps::{decode_normal, BodyMaps};
use crate::mesh::import::{load_mesh, Units};
use crate::mesh::TriMesh;
use crate::params::SimParams;

/// On-CPU time of the calling thread, seconds (Linux `/proc/thread-self/schedstat`), None
/// elsewhere. Unlike wall time it does not count the time other processes hold the cores.
fn thread_cpu_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Median on-CPU time of `reps` single-threaded calls of `f` on this thread, seconds.
fn median_cpu(reps: usize, mut f: impl FnMut()) -> Option<f64> {
    let mut t = Vec::with_capacity(reps);
    for _ in 0..reps.max(1) {
        let t0 = thread_cpu_s()?;
        f();
        t.push(thread_cpu_s()? - t0);
    }
    t.sort_unstable_by(f64::total_cmp);
    Some(t[t.len() / 2])
}

/// `"; on-CPU X ms"` for a note, or nothing when thread CPU time is unavailable.
fn cpu_note(t: Option<f64>) -> String {
    t.map(|t| format!("on-CPU median {:.2} ms (1 thread)", t * 1e3))
        .unwrap_or_default()
}

/// Same covered pixels and depth bits on both sides, normals within 0.01°.
fn equivalent(a: &BodyMaps, b: &BodyMaps) -> bool {
    let angle_deg = |p: [i16; 2], q: [i16; 2]| {
        let (p, q) = (decode_normal(p).as_dvec3(), decode_normal(q).as_dvec3());
        p.cross(q).length().atan2(p.dot(q)).to_degrees()
    };
    a.size == b.size
        && [(&a.front, &b.front), (&a.back, &b.back)]
            .iter()
            .all(|(x, y)| {
                x.depth
                    .iter()
                    .zip(&y.depth)
                    .all(|(p, q)| p.to_bits() == q.to_bits())
                    && x.normal.iter().zip(&y.normal).all(|(p, q)| {
                        p == q || (*p != [0, 0] && *q != [0, 0] && angle_deg(*p, *q) <= 0.01)
                    })
            })
}

/// Times both bakers on every body and size (the reference only on one thread: it is serial).
pub fn run(cfg: &PerfConfig) -> anyhow::Result<Vec<PerfRow>> {
    let eps = SimParams::default().epsilon_m;
    let mut bodies: Vec<(String, TriMesh)> = Vec::new();
    let bunny = cfg.data.join("objects/stanford-bunny.obj");
    if bunny.exists() {
        bodies.push(("bunny".into(), load_mesh(&bunny, Units::M)?.mesh));
    } else {
        eprintln!("perf bake: {} not found, bunny skipped", bunny.display());
    }
    let mannequin = crate::scene::default_avatar_path();
    bodies.push(("mannequin".into(), load_mesh(&mannequin, Units::M)?.mesh));
    let sizes: &[u32] = if cfg.quick {
        &[256, 1024]
    } else {
        &[256, 1024, 4096]
    };
    let mut rows = Vec::new();
    for (name, body) in &bodies {
        for &size in sizes {
            let reps = match (cfg.quick, size) {
                (true, _) => 3,
                (false, s) if s >= 4096 => 5,
                _ => 21,
            };
            let case = format!("{name} {size}² ({} tris)", body.triangles.len());
            let reference = bake_cpu_reference(body, eps, size)?;
            let row = |variant: &str, threads: usize, median_s: f64, note: String| PerfRow {
                area: "bake".into(),
                case: case.clone(),
                variant: variant.into(),
                threads,
                items: 1,
                unit: "bake (4 maps)".into(),
                median_s,
                reps,
                note,
            };
            let t = median_time(reps, || {
                std::hint::black_box(bake_cpu_reference(body, eps, size).ok());
            });
            let cpu = median_cpu(reps, || {
                std::hint::black_box(bake_cpu_reference(body, eps, size).ok());
            });
            rows.push(row("reference", 1, t, cpu_note(cpu)));
            for threads in [1, 2] {
                let (t, same, cpu) = with_threads(threads, || {
                    let same = bake_cpu(body, eps, size)
                        .ok()
                        .is_some_and(|m| equivalent(&m, &reference));
                    let t = median_time(reps, || {
                        std::hint::black_box(bake_cpu(body, eps, size).ok());
                    });
                    // on one worker everything runs on this thread, so its CPU time is the bake's
                    let cpu = (threads == 1)
                        .then(|| {
                            median_cpu(reps, || {
                                std::hint::black_box(bake_cpu(body, eps, size).ok());
                            })
                        })
                        .flatten();
                    (t, same, cpu)
                })?;
                let mut note = if same {
                    "maps equal the reference (depth bits, normals < 0.01°)".to_string()
                } else {
                    "MAPS DIFFER from the reference".to_string()
                };
                if cpu.is_some() {
                    note = format!("{note}; {}", cpu_note(cpu));
                }
                rows.push(row("optimised", threads, t, note));
            }
        }
    }
    Ok(rows)
}
