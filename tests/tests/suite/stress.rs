//! The quick stress suite: every case, every registered structure, both
//! triangle kernels; every required-zero count must be zero. The full-size run is
//! `raylab stress`.

use raylab_geom::TriangleKernel;
use raylab_stress::{self as stress, Budget, Row};

/// Asserts that no required-zero count of `rows` is non-zero and that rays were traced.
fn assert_clean(rows: &[Row]) {
    assert!(!rows.is_empty());
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| r.failed())
        .map(|r| {
            format!(
                "{} {} {}: {} of {}",
                r.case,
                r.structure,
                r.kernel.name(),
                r.failures,
                r.rays
            )
        })
        .collect();
    assert!(
        failed.is_empty(),
        "required-zero failures:\n{}",
        failed.join("\n")
    );
    for r in rows {
        // A skipped row traced nothing by definition, a build-memory row measures a build.
        assert!(
            r.rays > 0 || r.skipped || r.build_bytes.is_some(),
            "{} {}: no rays traced",
            r.case,
            r.structure
        );
    }
}

#[test]
fn leaks() {
    let rows = stress::leaks(Budget::Quick);
    assert_clean(&rows);
    let mt: Vec<_> = rows
        .iter()
        .filter(|r| r.kernel == TriangleKernel::MollerTrumbore)
        .collect();
    // icosphere, torus, cube, the placed icosphere and the bunny (skipped when it is not
    // fetched).
    assert_eq!(mt.len(), 5 * raylab_accel::AccelConfig::all().len());
    let placed: Vec<_> = rows
        .iter()
        .filter(|r| r.case == "leaks/icosphere-placed" && r.kernel == TriangleKernel::Watertight)
        .collect();
    assert_eq!(placed.len(), raylab_accel::AccelConfig::all().len());
    assert!(
        placed
            .iter()
            .all(|r| r.required_zero && r.failures == 0 && r.rays >= 1000),
        "an instanced, turned, non-uniformly scaled closed mesh does not leak: {placed:?}"
    );
    assert!(
        mt.iter()
            .all(|r| (r.skipped || r.rays >= 1000) && !r.required_zero),
        "Möller–Trumbore leak rows run rays and are reported"
    );
    let bunny: Vec<_> = rows.iter().filter(|r| r.case == "leaks/bunny").collect();
    let fetched = raylab_datasets::resolve("real:bunny").is_ok();
    assert!(
        bunny
            .iter()
            .all(|r| r.skipped != fetched && (fetched || r.note.contains("fetch-real.sh"))),
        "the bunny runs when fetched and is skipped with the fetch command otherwise"
    );
}

#[test]
fn shared_edges() {
    assert_clean(&stress::shared_edges(Budget::Quick));
}

#[test]
fn far_from_origin_and_odd_scales() {
    assert_clean(&stress::far_and_scaled(Budget::Quick));
}

#[test]
fn degenerate_rays() {
    assert_clean(&stress::degenerate_rays(Budget::Quick));
}

#[test]
fn degenerate_scenes() {
    assert_clean(&stress::degenerate_scenes(Budget::Quick));
}

#[test]
fn self_intersection() {
    assert_clean(&stress::self_intersection(Budget::Quick));
}
