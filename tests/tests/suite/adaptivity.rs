//! What adaptive structures are for: on a small dense object in a large sparse scene
//! (Haines's "teapot in a stadium"), refining the dense cells of a grid cuts the
//! primitives each ray tests, and it cuts them without changing an answer.

use raylab_accel::{AccelConfig, Accelerator, AnyAccel, Built, Counters};
use raylab_geom::Ray;
use raylab_scene::{RayKind, generate_rays};
use raylab_tests::{SEED, check_structures};

/// Primitive tests per ray of `built` over `rays`, by closest-hit queries.
fn prims_per_ray(built: &Built, rays: &[Ray]) -> f64 {
    let mut c = Counters::default();
    for r in rays {
        built.accel.closest_hit(r, &mut c);
    }
    c.prims_tested as f64 / rays.len() as f64
}

/// The two-level grid's primitive tests per ray over the uniform grid's, per ray kind.
fn ratios(scene: &str) -> Vec<(RayKind, f64)> {
    let scene = raylab_datasets::resolve(scene).unwrap();
    let build = |c: &str| AnyAccel::build(&AccelConfig::parse(c).unwrap(), &scene.prims).unwrap();
    let (uniform, two) = (build("grid"), build("grid:levels=2"));
    let naive = Built::naive(&scene.prims);
    [RayKind::Primary, RayKind::Random, RayKind::Shadow]
        .into_iter()
        .map(|kind| {
            let rays = generate_rays(&scene, &naive.accel, kind, 2000, SEED);
            (
                kind,
                prims_per_ray(&two, &rays) / prims_per_ray(&uniform, &rays),
            )
        })
        .collect()
}

#[test]
fn a_two_level_grid_tests_a_fifth_of_the_uniform_grids_primitives_around_a_dense_teapot() {
    // A 40k-triangle teapot: the uniform grid's density rule, spread over the stadium,
    // crowds it into a few cells.
    for (kind, ratio) in ratios("builtin:teapot-in-stadium?n=40000") {
        assert!(
            ratio <= 0.2,
            "{kind}: {ratio:.3} of the uniform grid's tests"
        );
    }
    // At the scene's defaults the teapot is coarser and the stadium's own cells carry
    // much of the cost, which refining dense cells still cuts, by less.
    for (kind, ratio) in ratios("builtin:teapot-in-stadium") {
        assert!(
            ratio < 0.6,
            "{kind}: {ratio:.3} of the uniform grid's tests"
        );
    }
}

#[test]
fn a_two_level_grid_answers_as_naive_in_the_stadium() {
    let scene = raylab_datasets::resolve("builtin:teapot-in-stadium?n=10000").unwrap();
    let configs =
        ["grid:levels=2", "grid:levels=3,lambda=0.5"].map(|c| AccelConfig::parse(c).unwrap());
    let (failures, compared) = check_structures(&scene, &configs);
    assert!(compared > 0);
    assert!(
        failures.is_empty(),
        "{} mismatches, first {:?}",
        failures.len(),
        failures.first()
    );
}
