use super::traverse::{first_child, next_child};
use super::*;
use crate::stats::{Counters, NoStats};
use crate::testing::{assert_matches_naive, soup, spheres, tricky_rays, unit_point};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use raylab_geom::{Sphere, Triangle, Vec3};

#[test]
fn node_is_eight_bytes_and_siblings_one_cache_line() {
    assert_eq!(std::mem::size_of::<OctreeNode>(), 8);
    assert_eq!(std::mem::size_of::<Siblings>(), 64);
    assert_eq!(std::mem::align_of::<Siblings>(), 64);
}

/// The octants of the unit cube a ray crosses, in order, by the tables, for a ray given
/// by origin and direction with no zero component.
fn walk_one_level(o: Vec3, d: Vec3, first: fn([f32; 3], [f32; 3]) -> u8) -> Vec<usize> {
    let mut mask = 0;
    let (mut t0, mut t1, mut tm) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    for (a, bit) in [(0, 4), (1, 2), (2, 1)] {
        let (near, far) = if d[a] < 0.0 { (1.0, 0.0) } else { (0.0, 1.0) };
        if d[a] < 0.0 {
            mask |= bit;
        }
        t0[a] = (near - o[a]) / d[a];
        t1[a] = (far - o[a]) / d[a];
        tm[a] = (0.5 - o[a]) / d[a];
    }
    let mut c = first(t0, tm);
    let mut out = Vec::new();
    while c < 8 {
        out.push((c ^ mask) as usize);
        let ct1 = [0, 1, 2].map(|a| if c & [4, 2, 1][a] == 0 { tm[a] } else { t1[a] });
        c = next_child(c, ct1);
    }
    out
}

/// The same by brute force: every octant's slab interval in f64, sorted by entry.
fn brute_force_order(o: Vec3, d: Vec3) -> Option<Vec<usize>> {
    let (o, d) = (o.as_dvec3(), d.as_dvec3());
    let mut crossed = Vec::new();
    for i in 0..8usize {
        let (mut enter, mut exit) = (f64::NEG_INFINITY, f64::INFINITY);
        for (a, bit) in [(0, 4), (1, 2), (2, 1)] {
            let lo = if i & bit != 0 { 0.5 } else { 0.0 };
            let (ta, tb) = ((lo - o[a]) / d[a], (lo + 0.5 - o[a]) / d[a]);
            enter = enter.max(ta.min(tb));
            exit = exit.min(ta.max(tb));
        }
        if (exit - enter).abs() < 1e-4 {
            return None;
        }
        if enter < exit {
            crossed.push((enter, i));
        }
    }
    crossed.sort_by(|a, b| a.0.total_cmp(&b.0));
    Some(crossed.into_iter().map(|(_, i)| i).collect())
}

/// Table 1 as first published, with the X and Z bits swapped.
fn first_child_as_published(t0: [f32; 3], tm: [f32; 3]) -> u8 {
    let c = first_child(t0, tm);
    (c & 2) | ((c & 4) >> 2) | ((c & 1) << 2)
}

#[test]
fn child_order_matches_brute_force_and_the_erratum_matters() {
    let mut rng = Pcg64Mcg::seed_from_u64(1);
    let (mut compared, mut published_wrong) = (0, 0);
    for _ in 0..3000 {
        let o = unit_point(&mut rng) * 4.0 - Vec3::splat(1.5);
        let d = unit_point(&mut rng) - o;
        if d.abs().min_element() < 1e-3 || !(o.cmplt(Vec3::ZERO) | o.cmpgt(Vec3::ONE)).any() {
            continue;
        }
        let Some(expected) = brute_force_order(o, d) else {
            continue;
        };
        if expected.is_empty() {
            continue;
        }
        compared += 1;
        // From outside, the tables give exactly the octants the ray crosses, in order:
        // a missing octant would lose hits, an extra one is work no table should cause.
        assert_eq!(walk_one_level(o, d, first_child), expected, "o={o} d={d}");
        let published = walk_one_level(o, d, first_child_as_published);
        published_wrong += (published.first() != expected.first()) as usize;
    }
    assert!(compared > 1000, "{compared}");
    assert!(published_wrong > 100, "{published_wrong}");
}

#[test]
fn matches_naive_on_tricky_rays() {
    let prims = PrimitiveSet::new(soup(400, 0.15, 2), spheres(10, 2)).unwrap();
    let rays = tricky_rays(&prims, &prims.bounds(), 1500, 3);
    for (max_depth, leaf) in [(0, 4), (3, 1), (8, 4), (16, 1)] {
        let o = Octree::build(&prims, max_depth, leaf);
        assert!(o.depth() <= max_depth);
        assert_matches_naive(&format!("max_depth {max_depth} leaf {leaf}"), &o, &rays);
    }
}

#[test]
fn build_info_is_consistent_and_scored_by_the_shared_sah() {
    let prims = PrimitiveSet::new(soup(2000, 0.05, 4), vec![]).unwrap();
    let o = Octree::build(&prims, 8, 4);
    let info = o.info();
    assert_eq!(info.leaves, 7 * info.nodes + 1);
    assert_eq!(info.prim_refs, o.ids.len() as u64);
    assert_eq!(info.max_depth, o.depth());
    assert!(info.prim_refs >= prims.len() as u64);
    let sah = info.sah_cost.unwrap();
    assert!(sah > 1.0 && sah < prims.len() as f64, "{sah}");
    let single = Octree::build(&prims, 0, 4);
    assert_eq!(single.info().sah_cost, Some(prims.len() as f64));
}

#[test]
fn flat_scene_is_not_copied_along_its_thin_axis() {
    let mut rng = Pcg64Mcg::seed_from_u64(5);
    let tris: Vec<Triangle> = (0..2000)
        .map(|_| {
            let c = Vec3::new(rng.random::<f32>(), rng.random::<f32>(), 0.25);
            let e = |rng: &mut Pcg64Mcg| {
                Vec3::new(rng.random::<f32>() - 0.5, rng.random::<f32>() - 0.5, 0.0) * 0.04
            };
            Triangle::new(c + e(&mut rng), c + e(&mut rng), c + e(&mut rng))
        })
        .collect();
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    // Cut along z at every level, as a tight root box would be, each triangle would
    // be copied into both halves every time: 2^10 copies at depth 10.
    let o = Octree::build(&prims, 10, 4);
    assert!(
        o.info().prim_refs < 8 * prims.len() as u64,
        "{:?}",
        o.info()
    );
    let mut rays = tricky_rays(&prims, &prims.bounds(), 800, 6);
    rays.push(Ray::new(Vec3::new(-1.0, 0.5, 0.25), Vec3::X));
    rays.push(Ray::new(Vec3::new(0.5, 0.5, 2.0), -Vec3::Z));
    assert_matches_naive("octree", &o, &rays);
}

#[test]
fn degenerate_scenes_stay_within_the_depth_bound_and_answer() {
    let empty = PrimitiveSet::new(vec![], vec![]).unwrap();
    let o = Octree::build(&empty, 8, 4);
    let r = Ray::new(Vec3::ZERO, Vec3::X);
    assert_eq!(o.closest_hit(&r, &mut NoStats), None);
    assert!(!o.any_hit(&r, &mut NoStats));
    assert_eq!(o.info().nodes, 0);

    // Everything at one point, tiny triangles about it, one leaf allowed per primitive:
    // the deepest tree the build makes, walked with the fixed-size stack.
    let c = Vec3::splat(0.3);
    let mut tris = vec![Triangle::new(c, c, c); 50];
    for i in 0..200 {
        let e = 1e-4 * (1.0 + i as f32 / 50.0);
        tris.push(Triangle::new(
            c - Vec3::X * e,
            c + Vec3::Y * e,
            c + Vec3::Z * e,
        ));
    }
    // One big triangle far away makes the root large and the cluster deep.
    tris.push(Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y));
    let point = PrimitiveSet::new(tris, vec![Sphere::new(c, 0.0); 5]).unwrap();
    let o = Octree::build(&point, 1000, 1);
    assert!(o.depth() <= MAX_DEPTH);
    assert!(o.depth() >= 10, "{}", o.depth());
    let mut rays = tricky_rays(&point, &Aabb::new(c - 0.001, c + 0.001), 600, 7);
    rays.extend(tricky_rays(&point, &point.bounds(), 200, 8));
    assert_matches_naive("octree", &o, &rays);
    assert!(rays.iter().any(|r| o.any_hit(r, &mut NoStats)));
}

#[test]
fn primitives_that_overlap_everywhere_do_not_fill_every_cell() {
    // 300 triangles each spanning most of the box and centred on its middle, so that each
    // crosses most of the root's eight children: subdividing does not pay, and the SAH
    // stop keeps the tree small however deep it may go. (A random soup is not enough: its
    // triangles cross about half the children, where the greedy stop goes either way.)
    let mut rng = Pcg64Mcg::seed_from_u64(9);
    let m = Vec3::splat(0.5);
    let tris = (0..300)
        .map(|_| {
            let a = unit_point(&mut rng) * 2.0 - Vec3::ONE;
            let b = unit_point(&mut rng) * 2.0 - Vec3::ONE;
            Triangle::new(m + a, m + b, m - a - b)
        })
        .collect();
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    let o = Octree::build(&prims, MAX_DEPTH, 1);
    let info = o.info();
    assert!(info.prim_refs < 100 * prims.len() as u64, "{info:?}");
    assert_matches_naive("octree", &o, &tricky_rays(&prims, &prims.bounds(), 400, 10));
}

#[test]
fn one_huge_triangle_among_tiny_ones() {
    let mut tris: Vec<Triangle> = soup(3000, 0.01, 11);
    tris.push(Triangle::new(
        Vec3::new(-5.0, -5.0, 0.5),
        Vec3::new(6.0, -5.0, 0.5),
        Vec3::new(0.5, 6.0, 0.5),
    ));
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    let o = Octree::build(&prims, 10, 4);
    assert_matches_naive(
        "around the scene",
        &o,
        &tricky_rays(&prims, &prims.bounds(), 600, 12),
    );
    assert_matches_naive(
        "around the tiny ones",
        &o,
        &tricky_rays(&prims, &Aabb::new(Vec3::ZERO, Vec3::ONE), 600, 13),
    );
}

#[test]
fn far_origins_walk_only_the_cells_near_the_ray() {
    let prims = PrimitiveSet::new(soup(3000, 0.05, 13), spheres(5, 13)).unwrap();
    crate::spatial::assert_far_rays_walk_near_cells("octree", &Octree::build(&prims, 8, 4));
}

#[test]
fn counters_count_nodes_and_tests() {
    let prims = PrimitiveSet::new(soup(2000, 0.05, 15), vec![]).unwrap();
    let o = Octree::build(&prims, 8, 4);
    let mut c = Counters::default();
    let r = Ray::new(Vec3::new(-1.0, 0.43, 0.61), Vec3::new(1.0, 0.1, -0.05));
    assert!(
        o.for_each_hit(&r, &mut c, |_| ControlFlow::Continue(()))
            .is_continue()
    );
    // The root box, then one child step per interior node visited.
    assert!(
        c.boxes_tested > 1 && c.boxes_tested <= 1 + c.nodes_visited - c.leaves_visited,
        "{c:?}"
    );
    assert!(
        c.nodes_visited > c.leaves_visited && c.leaves_visited > 0,
        "{c:?}"
    );
    assert!(
        c.prims_tested > 0 && c.prims_tested < prims.len() as u64 / 4,
        "{c:?}"
    );
}

#[test]
fn config_parses_checks_and_round_trips() {
    use crate::config::AccelConfig;
    let c = AccelConfig::parse("octree:max_depth=6,leaf=2").unwrap();
    assert_eq!((c.int("max_depth"), c.int("leaf")), (6, 2));
    assert_eq!(c.label(), "octree:max_depth=6,leaf=2");
    let d = AccelConfig::parse("octree").unwrap();
    assert_eq!(AccelConfig::parse(&d.label()).unwrap(), d);
    let list = AccelConfig::parse_list("grid:lambda=2,octree:leaf=8").unwrap();
    assert_eq!(
        (list[1].int("max_depth"), list[1].int("leaf")),
        (DEFAULT_MAX_DEPTH as i64, 8)
    );
    for (bad, why) in [
        ("octree:max_depth=17", "must be in 0..=16"),
        ("octree:leaf=0", ">= 1"),
        ("octree:leaf=-2", ">= 1"),
        ("octree:leaf=x", "invalid"),
        (
            "octree:depth=3",
            "unknown parameter 'depth' (valid: max_depth, leaf)",
        ),
    ] {
        let e = AccelConfig::parse(bad).unwrap_err().to_string();
        assert!(e.contains(why), "{bad}: {e}");
    }
}
