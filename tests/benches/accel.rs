//! Build and trace micro-benchmarks of every registered structure on a small and a large
//! random triangle soup (`cargo bench -p raylab-tests --features tools --bench accel`):
//! `builtin:soup`, the scene `raylab bench --scene builtin:soup?n=...` measures.
//! `raylab bench` is the tool for reported figures; these are for quick before/after
//! comparisons while tuning.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use raylab_accel::{AccelConfig, Accelerator, AnyAccel, NoStats, PrimitiveSet};
use raylab_geom::{Ray, Vec3};
use std::hint::black_box;
use std::time::Duration;

/// A uniform point in the unit cube.
fn unit_point(rng: &mut Pcg64Mcg) -> Vec3 {
    Vec3::new(rng.random(), rng.random(), rng.random())
}

/// `n` triangles in the unit cube with edges about `n^(-1/3)` long: `builtin:soup`.
fn soup(n: usize) -> PrimitiveSet {
    raylab_datasets::resolve(&format!("builtin:soup?n={n}&seed={n}"))
        .unwrap()
        .prims
}

/// Incoherent rays: origins in the cube, directions uniform on the sphere.
fn random_rays(count: usize) -> Vec<Ray> {
    let mut rng = Pcg64Mcg::seed_from_u64(7);
    (0..count)
        .map(|_| {
            let z = rng.random::<f32>() * 2.0 - 1.0;
            let phi = rng.random::<f32>() * std::f32::consts::TAU;
            let r = (1.0 - z * z).max(0.0).sqrt();
            Ray::new(
                unit_point(&mut rng),
                Vec3::new(r * phi.cos(), r * phi.sin(), z),
            )
        })
        .collect()
}

/// Rays traced per iteration.
const RAYS: usize = 1000;

fn structures(large: bool) -> Vec<AccelConfig> {
    // Naive on the large soup would take seconds per iteration and says nothing new.
    AccelConfig::all_forms()
        .into_iter()
        .filter(|c| !(large && c.is_naive()))
        .collect()
}

fn benches(c: &mut Criterion) {
    let rays = random_rays(RAYS);
    for (name, n) in [("soup1k", 1_000), ("soup100k", 100_000)] {
        let prims = soup(n);
        let mut build = c.benchmark_group(format!("build/{name}"));
        build.sample_size(10);
        for config in structures(n > 1_000) {
            build.bench_with_input(
                BenchmarkId::from_parameter(config.label()),
                &config,
                |b, cfg| {
                    b.iter(|| black_box(AnyAccel::build(cfg, &prims).expect("builds").info.nodes))
                },
            );
        }
        build.finish();
        let mut trace = c.benchmark_group(format!("trace_closest/{name}"));
        trace.sample_size(10);
        for config in structures(n > 1_000) {
            let built = AnyAccel::build(&config, &prims).expect("builds");
            trace.bench_function(BenchmarkId::from_parameter(config.label()), |b| {
                b.iter(|| {
                    rays.iter()
                        .filter(|r| built.accel.closest_hit(r, &mut NoStats).is_some())
                        .count()
                })
            });
        }
        trace.finish();
    }
}

criterion_group! {
    name = accel;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    targets = benches
}
criterion_main!(accel);
