use super::*;
use crate::stats::{Counters, NoStats};
use crate::testing::{
    assert_matches_naive, near_and_far_rays, prims_tested, soup, spheres, tricky_rays,
};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use raylab_geom::{Sphere, Triangle};

fn unit() -> Aabb {
    Aabb::new(Vec3::ZERO, Vec3::ONE)
}

#[test]
fn resolution_follows_the_density_rule() {
    assert_eq!(resolution(&unit(), 1000, 1.0), [10, 10, 10]);
    assert_eq!(resolution(&unit(), 1000, 8.0), [20, 20, 20]);
    let long = Aabb::new(Vec3::ZERO, Vec3::new(4.0, 1.0, 2.0));
    // V = 8, λn = 1000: cells of side 0.2.
    assert_eq!(resolution(&long, 1000, 1.0), [20, 5, 10]);
}

#[test]
fn resolution_of_flat_linear_and_point_scenes() {
    let flat = Aabb::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0));
    assert_eq!(resolution(&flat, 100, 1.0), [10, 10, 1]);
    // Thinner than a cell is as good as flat.
    let thin = Aabb::new(Vec3::ZERO, Vec3::new(1.0, 1e-4, 1.0));
    assert_eq!(resolution(&thin, 100, 4.0), [20, 1, 20]);
    let line = Aabb::new(Vec3::ZERO, Vec3::new(0.0, 3.0, 0.0));
    assert_eq!(resolution(&line, 7, 2.0), [1, 14, 1]);
    let point = Aabb::from_points([Vec3::ONE]);
    assert_eq!(resolution(&point, 50, 4.0), [1, 1, 1]);
    assert_eq!(resolution(&Aabb::EMPTY, 0, 4.0), [1, 1, 1]);
}

#[test]
fn resolution_is_clamped_to_the_cell_budget() {
    for b in [unit(), Aabb::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0))] {
        let r = resolution(&b, 1_000_000, 1e6);
        let cells: usize = r.iter().map(|&x| x as usize).product();
        assert!(cells <= MAX_CELLS && cells > MAX_CELLS / 8, "{r:?}");
    }
}

#[test]
fn cell_lists_are_compact_sorted_and_cover_every_primitive() {
    let prims = PrimitiveSet::new(soup(500, 0.1, 1), spheres(20, 1)).unwrap();
    let g = Grid::build(&prims, 2.0, true, 1);
    assert_eq!(g.offsets.len(), g.cells() + 1);
    assert!(g.offsets.windows(2).all(|w| w[0] <= w[1]));
    assert_eq!(*g.offsets.last().unwrap() as usize, g.ids.len());
    let mut seen = vec![false; prims.len()];
    let [nx, ny, nz] = g.resolution();
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let ids = g.cell(x, y, z);
                assert!(ids.windows(2).all(|w| w[0] < w[1]));
                ids.iter().for_each(|&i| seen[i as usize] = true);
            }
        }
    }
    assert!(seen.iter().all(|&s| s));
    let info = g.info();
    assert_eq!(info.nodes, g.cells() as u64);
    assert_eq!(info.prim_refs, g.ids.len() as u64);
    assert!(info.leaves <= info.nodes && info.sah_cost.is_none());
}

#[test]
fn every_point_of_a_triangle_is_in_the_cell_that_contains_it() {
    let prims = PrimitiveSet::new(soup(300, 0.3, 2), vec![]).unwrap();
    let g = Grid::build(&prims, 4.0, true, 1);
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    for (id, t) in prims.triangles().iter().enumerate() {
        for _ in 0..40 {
            let (mut u, mut v) = (rng.random::<f32>(), rng.random::<f32>());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let p = t.point(u, v);
            let c = [0, 1, 2].map(|a| g.cell_of(a, p[a]) as u32);
            assert!(g.cell(c[0], c[1], c[2]).contains(&(id as u32)), "{id} {p}");
        }
    }
}

#[test]
fn clipping_keeps_a_big_triangle_out_of_cells_it_misses() {
    // A big diagonal triangle among small ones: clipped it crosses about n² of the n³
    // cells of its bounds.
    let mut tris: Vec<Triangle> = soup(2000, 0.02, 4);
    tris.push(Triangle::new(
        Vec3::ZERO,
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(0.0, 1.0, 1.0),
    ));
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    let g = Grid::build(&prims, 4.0, true, 1);
    let big = prims.len() as u32 - 1;
    let cells_with_big = g.ids.iter().filter(|&&i| i == big).count();
    let [nx, ny, nz] = g.resolution();
    assert!(
        cells_with_big < (nx * ny * nz / 4) as usize,
        "{cells_with_big}"
    );
    assert!(cells_with_big >= (nx * ny) as usize);
    assert_matches_naive("grid", &g, &tricky_rays(&prims, &prims.bounds(), 400, 5));
}

#[test]
fn copies_of_a_scene_wide_triangle_are_kept_within_the_reference_budget() {
    // Each copy crosses about 2600 of the density rule's 54³ cells: 50 million references
    // unless the grid is coarsened.
    let tri = Triangle::new(
        Vec3::new(-1.0, -1.0, 0.5),
        Vec3::new(1.0, -0.5, 0.0),
        Vec3::new(0.0, 1.0, -0.5),
    );
    let prims = PrimitiveSet::new(vec![tri; 20_000], vec![]).unwrap();
    let g = Grid::build(&prims, 2.0, true, 1);
    assert!(
        g.ids.len() <= MAX_REFS_PER_PRIM * prims.len(),
        "{}",
        g.ids.len()
    );
    assert!(g.resolution() != resolution(&prims.bounds(), prims.len(), 2.0));
    assert_matches_naive("grid", &g, &tricky_rays(&prims, &prims.bounds(), 50, 8));
}

#[test]
fn matches_naive_on_tricky_rays_with_mailbox_on_and_off() {
    let prims = PrimitiveSet::new(soup(400, 0.15, 6), spheres(10, 6)).unwrap();
    let rays = tricky_rays(&prims, &prims.bounds(), 1500, 7);
    for lambda in [0.5, 2.0, 8.0] {
        for mailbox in [true, false] {
            let g = Grid::build(&prims, lambda, mailbox, 1);
            assert_matches_naive(&format!("lambda {lambda} mailbox {mailbox}"), &g, &rays);
        }
    }
}

#[test]
fn mailbox_saves_tests_without_changing_answers() {
    let prims = PrimitiveSet::new(soup(2000, 0.08, 8), vec![]).unwrap();
    let rays = tricky_rays(&prims, &prims.bounds(), 500, 9);
    let on = Grid::build(&prims, 8.0, true, 1);
    let off = Grid::build(&prims, 8.0, false, 1);
    let (mut c_on, mut c_off) = (Counters::default(), Counters::default());
    for r in &rays {
        assert_eq!(on.closest_hit(r, &mut c_on), off.closest_hit(r, &mut c_off));
    }
    assert_eq!(c_on.nodes_visited, c_off.nodes_visited);
    assert!(c_on.prims_tested < c_off.prims_tested, "{c_on:?} {c_off:?}");
}

#[test]
fn flat_scene_gets_one_cell_layer_and_exact_answers() {
    // A tessellated unit square in z = 0.5, with rays in its plane and across it.
    let mut tris = Vec::new();
    for i in 0..10 {
        for j in 0..10 {
            let p = |x: usize, y: usize| Vec3::new(x as f32 / 10.0, y as f32 / 10.0, 0.5);
            tris.push(Triangle::new(p(i, j), p(i + 1, j), p(i + 1, j + 1)));
            tris.push(Triangle::new(p(i, j), p(i + 1, j + 1), p(i, j + 1)));
        }
    }
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    let g = Grid::build(&prims, 1.0, false, 1);
    assert_eq!(g.resolution()[2], 1);
    let mut rays = tricky_rays(&prims, &prims.bounds(), 600, 10);
    rays.push(Ray::new(Vec3::new(-1.0, 0.3, 0.5), Vec3::X));
    rays.push(Ray::new(Vec3::new(0.35, 0.35, 2.0), -Vec3::Z));
    rays.push(Ray::new(
        Vec3::new(0.3, 0.3, -1.0),
        Vec3::new(0.0, 0.0, 1.0),
    ));
    assert_matches_naive("grid", &g, &rays);
    let hit = g.closest_hit(
        &Ray::new(Vec3::new(0.35, 0.35, 2.0), -Vec3::Z),
        &mut NoStats,
    );
    assert!((hit.unwrap().t - 1.5).abs() < 1e-6, "{hit:?}");
}

#[test]
fn degenerate_scenes_build_and_answer() {
    let empty = PrimitiveSet::new(vec![], vec![]).unwrap();
    let g = Grid::build(&empty, 4.0, true, 1);
    let r = Ray::new(Vec3::ZERO, Vec3::X);
    assert_eq!(g.closest_hit(&r, &mut NoStats), None);
    assert!(!g.any_hit(&r, &mut NoStats));
    assert_eq!(g.info().prim_refs, 0);

    // Everything at one point: degenerate triangles and zero-radius spheres, which no
    // ray hits, and tiny triangles around the point, which some do.
    let c = Vec3::splat(0.25);
    let mut tris = vec![Triangle::new(c, c, c); 100];
    for i in 0..100 {
        let e = 1e-3 * (1.0 + i as f32 / 100.0);
        tris.push(Triangle::new(
            c - Vec3::X * e,
            c + Vec3::Y * e,
            c + Vec3::Z * e,
        ));
    }
    let point = PrimitiveSet::new(tris, vec![Sphere::new(c, 0.0); 10]).unwrap();
    let g = Grid::build(&point, 4.0, true, 1);
    let rays = tricky_rays(&point, &Aabb::new(c - 0.01, c + 0.01), 400, 11);
    assert_matches_naive("grid", &g, &rays);
    assert!(rays.iter().any(|r| g.any_hit(r, &mut NoStats)));

    let origin = PrimitiveSet::new(
        vec![Triangle::new(Vec3::ZERO, Vec3::ZERO, Vec3::ZERO)],
        vec![],
    );
    let origin = origin.unwrap();
    let g = Grid::build(&origin, 4.0, true, 1);
    assert_matches_naive("grid", &g, &tricky_rays(&origin, &unit(), 50, 12));
}

#[test]
fn far_origins_walk_only_the_cells_near_the_ray() {
    let prims = PrimitiveSet::new(soup(3000, 0.05, 13), spheres(5, 13)).unwrap();
    crate::spatial::assert_far_rays_walk_near_cells("grid", &Grid::build(&prims, 2.0, true, 1));
}

#[test]
fn counters_count_cells_and_tests() {
    let prims = PrimitiveSet::new(soup(1000, 0.05, 14), vec![]).unwrap();
    let g = Grid::build(&prims, 2.0, true, 1);
    let mut c = Counters::default();
    // Along an edge of the grid from outside: one box test, a row of cells.
    let r = Ray::new(Vec3::new(-1.0, 0.5, 0.5), Vec3::X);
    assert!(
        g.for_each_hit(&r, &mut c, |_| ControlFlow::Continue(()))
            .is_continue()
    );
    // The grid's box, then one step per cell.
    assert_eq!(c.boxes_tested, 1 + c.nodes_visited);
    assert_eq!(c.nodes_visited, g.resolution()[0] as u64);
    assert!(c.leaves_visited <= c.nodes_visited);
    assert!(c.prims_tested > 0 && c.prims_tested < prims.len() as u64);
}

#[test]
fn config_parses_checks_and_round_trips() {
    use crate::config::AccelConfig;
    let c = AccelConfig::parse("grid:lambda=4,mailbox=off").unwrap();
    assert_eq!((c.float("lambda"), c.switch("mailbox")), (4.0, false));
    assert_eq!(c.label(), "grid:lambda=4,mailbox=off,levels=1");
    assert_eq!(AccelConfig::parse(&c.label()).unwrap(), c);
    let d = AccelConfig::parse("grid").unwrap();
    assert_eq!(
        (d.float("lambda"), d.switch("mailbox")),
        (DEFAULT_LAMBDA, DEFAULT_MAILBOX)
    );
    assert_eq!(AccelConfig::parse(&d.label()).unwrap(), d);
    for (bad, why) in [
        ("grid:lambda=0", "> 0"),
        ("grid:lambda=-1", "> 0"),
        ("grid:lambda=inf", "> 0"),
        ("grid:lambda=x", "invalid"),
        ("grid:mailbox=maybe", "on or off"),
        (
            "grid:lamda=2",
            "unknown parameter 'lamda' (valid: lambda, mailbox, levels)",
        ),
    ] {
        let e = AccelConfig::parse(bad).unwrap_err().to_string();
        assert!(e.contains(why), "{bad}: {e}");
    }
}

/// A dense cluster of small triangles inside a sparse scene a hundred times larger: the
/// cells around the cluster get grids of their own.
fn cluster_in_a_room() -> PrimitiveSet {
    let mut tris = soup(2000, 0.01, 21);
    let big = soup(60, 30.0, 22)
        .into_iter()
        .map(|t| Triangle::new(t.v[0] - 50.0, t.v[1] - 50.0, t.v[2] - 50.0));
    tris.extend(big);
    PrimitiveSet::new(tris, spheres(4, 21)).unwrap()
}

#[test]
fn a_hierarchical_grid_refines_only_dense_cells_and_answers_as_naive() {
    let prims = cluster_in_a_room();
    let flat = Grid::build(&prims, 2.0, true, 1);
    assert!(flat.subgrids().is_empty());
    for levels in [2, 3] {
        let g = Grid::build(&prims, 2.0, true, levels);
        assert!(!g.subgrids().is_empty(), "levels={levels}");
        assert_eq!(g.info().max_depth, levels - 1, "levels={levels}");
        // A refined cell's list moves to its grid: the top level keeps only the others.
        assert!(g.info().prim_refs >= flat.info().prim_refs);
        for s in g.subgrids() {
            assert!(
                s.bounds.min.cmpge(g.bounds.min).all() && s.bounds.max.cmple(g.bounds.max).all()
            );
        }
        let what = format!("grid:levels={levels}");
        let cluster = Aabb::new(Vec3::ZERO, Vec3::ONE);
        assert_matches_naive(&what, &g, &tricky_rays(&prims, &cluster, 1500, 23));
        assert_matches_naive(&what, &g, &tricky_rays(&prims, &prims.bounds(), 800, 24));
        let (near, far) = near_and_far_rays(&prims, 300, 1e4, 25);
        assert_matches_naive(&what, &g, &near);
        assert_matches_naive(&what, &g, &far);
        let rays = rays_for_cluster(&prims);
        assert!(
            prims_tested(&g, &rays) * 2 < prims_tested(&flat, &rays),
            "levels={levels}"
        );
    }
}

/// Rays from the room into the cluster.
fn rays_for_cluster(prims: &PrimitiveSet) -> Vec<Ray> {
    let mut rng = Pcg64Mcg::seed_from_u64(26);
    (0..500)
        .map(|_| {
            let o =
                prims.bounds().min + prims.bounds().extent() * crate::testing::unit_point(&mut rng);
            let target = crate::testing::unit_point(&mut rng);
            Ray::new(o, target - o)
        })
        .collect()
}

#[test]
fn levels_parse_and_are_bounded() {
    use crate::config::AccelConfig;
    let c = AccelConfig::parse("grid:levels=2").unwrap();
    assert_eq!(c.int("levels"), 2);
    assert_eq!(AccelConfig::parse("grid").unwrap().int("levels"), 1);
    for bad in ["grid:levels=0", "grid:levels=5"] {
        let e = AccelConfig::parse(bad).unwrap_err().to_string();
        assert!(e.contains("must be in 1..=4"), "{bad}: {e}");
    }
}
