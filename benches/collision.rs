//! Criterion kernels of the collision methods on trajectories recorded from a real drape (the
//! GarmentCode t-shirt on the MakeHuman male, falling back to the bunny sheet): one step of
//! collision + response for continuous and discrete at several map sizes (the parallel
//! `collide_particles`, through the packed map view), the same kernel through the plain maps at
//! 1024 and the exact reference, and the CPU bake. `tryon perf --only collide` gives the side-by-side ratios.
//! `cargo bench --no-default-features --bench collision`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use tryon::bake::bake_cpu;
use tryon::bench::queries::{self, DrapeCollider, QuerySet};
use tryon::bench::{Collider, ExactRef};
use tryon::collide::{collide_particles_with, ContactParams, ParticleView};
use tryon::params::{CollisionMode, SimParams};

fn kernels(c: &mut Criterion) {
    let params = SimParams::default();
    let (scenes, notes) = queries::load_scenes(&queries::default_data_dir(), &params);
    for n in notes {
        eprintln!("note: {n}");
    }
    let Some(scene) = scenes
        .iter()
        .find(|s| s.name == "human")
        .or_else(|| scenes.first())
    else {
        eprintln!("skipping: no benchmark scene (../shared/data absent)");
        return;
    };
    let eps = params.epsilon_m;
    let maps_1024 = bake_cpu(&scene.body, eps, 1024).expect("bake");
    let rec = queries::drape(
        scene,
        &DrapeCollider::Plain(Collider::Image(&maps_1024, CollisionMode::Continuous)),
        if scene.name == "bunny" { 40 } else { 10 },
        8,
        &mut || {},
    );
    let exact = ExactRef::new(&scene.body, eps);
    let near = rec.queries.near(&exact.aabb);
    let snap = QuerySet::resample(&near, 20_000);
    let mut g = c.benchmark_group(format!("collide_step_20k_{}", scene.name));
    g.throughput(Throughput::Elements(snap.pos.len() as u64));
    g.sample_size(20);
    for size in [256u32, 1024, 4096] {
        let maps = bake_cpu(&scene.body, eps, size).expect("bake");
        for mode in [CollisionMode::Continuous, CollisionMode::Discrete] {
            let col = Collider::Image(&maps, mode);
            g.bench_with_input(BenchmarkId::new(mode.name(), size), &size, |b, _| {
                let mut in_contact = vec![false; snap.pos.len()];
                b.iter_batched(
                    || (snap.pos.clone(), snap.vel.clone()),
                    |(mut pos, mut vel)| {
                        col.collide(
                            &params,
                            &snap.prev,
                            &mut pos,
                            &mut vel,
                            &snap.pinned,
                            &mut in_contact,
                        )
                    },
                    criterion::BatchSize::LargeInput,
                )
            });
        }
    }
    // the same kernel through the plain maps (no packed view)
    g.bench_function("continuous_plain_maps_1024", |b| {
        let mut in_contact = vec![false; snap.pos.len()];
        let contact = ContactParams::from(&params);
        b.iter_batched(
            || (snap.pos.clone(), snap.vel.clone()),
            |(mut pos, mut vel)| {
                collide_particles_with(
                    &maps_1024,
                    &contact,
                    ParticleView {
                        prev: &snap.prev,
                        pos: &mut pos,
                        vel: &mut vel,
                        pinned: &snap.pinned,
                        in_contact: &mut in_contact,
                    },
                )
            },
            criterion::BatchSize::LargeInput,
        )
    });
    let col = Collider::Exact(&exact);
    g.sample_size(10);
    g.bench_function("exact", |b| {
        let mut in_contact = vec![false; snap.pos.len()];
        b.iter_batched(
            || (snap.pos.clone(), snap.vel.clone()),
            |(mut pos, mut vel)| {
                col.collide(
                    &params,
                    &snap.prev,
                    &mut pos,
                    &mut vel,
                    &snap.pinned,
                    &mut in_contact,
                )
            },
            criterion::BatchSize::LargeInput,
        )
    });
    g.finish();
    let mut g = c.benchmark_group(format!("bake_cpu_{}", scene.name));
    g.sample_size(10);
    for size in [256u32, 1024] {
        g.bench_with_input(BenchmarkId::from_parameter(size), &size, |b, &s| {
            b.iter(|| bake_cpu(&scene.body, eps, s).expect("bake"))
        });
    }
    g.finish();
}

criterion_group!(benches, kernels);
criterion_main!(benches);
