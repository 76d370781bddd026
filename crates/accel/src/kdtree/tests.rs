//! The k-d tree against the naive structure on degenerate and adversarial inputs, for
//! every split rule.

use super::*;
use crate::config::AccelConfig;
use crate::naive::Naive;
use crate::params::ParamError;
use crate::sah::SahNode;
use crate::stats::{Counters, NoStats};
use crate::testing::{
    assert_answers, assert_matches_naive, naive_answers, soup, spheres, unit_point,
};
use crate::verify::Answers;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use raylab_geom::{Triangle, Vec3};
use std::collections::HashSet;

/// A direction uniform in the cube `[-1, 1]³`, away from zero.
fn dir(rng: &mut Pcg64Mcg) -> Vec3 {
    loop {
        let d = unit_point(rng) * 2.0 - Vec3::ONE;
        if d.length_squared() > 1e-4 {
            return d;
        }
    }
}

fn sah(ct: f32, ci: f32, empty_bonus: f32) -> KdSplit {
    KdSplit::Sah(SahCosts {
        ct,
        ci,
        empty_bonus,
    })
}

/// Every rule with its defaults and with the settings that make the deepest trees.
fn rules() -> Vec<(KdSplit, KdLimits)> {
    let deep = KdLimits {
        max_depth: Some(MAX_DEPTH_LIMIT),
        leaf: 1,
    };
    vec![
        (KdSplit::Midpoint, KdLimits::DEFAULT),
        (KdSplit::Midpoint, deep),
        (KdSplit::Median, KdLimits::DEFAULT),
        (KdSplit::Median, deep),
        (KdSplit::Sah(SahCosts::DEFAULT), KdLimits::DEFAULT),
        (sah(15.0, 20.0, 0.1), deep),
        // pbrt-v3's KdTreeAccel settings.
        (
            sah(1.0, 80.0, 0.5),
            KdLimits {
                max_depth: None,
                leaf: 1,
            },
        ),
    ]
}

/// Asserts that every rule gives the naive answers on every ray; returns the trees' infos.
fn assert_every_rule_matches_naive(prims: &PrimitiveSet, rays: &[Ray]) -> Vec<BuildInfo> {
    let want = naive_answers(prims, rays);
    rules()
        .into_iter()
        .map(|(rule, limits)| {
            let tree = KdTree::build(prims, rule, limits);
            assert_answers(&format!("{rule:?} {limits:?}"), &tree, rays, &want);
            tree.info()
        })
        .collect()
}

fn random_rays(rng: &mut Pcg64Mcg, bounds: &Aabb, n: usize) -> Vec<Ray> {
    let lo = bounds.min - bounds.extent() * 0.25;
    let ext = bounds.extent() * 1.5;
    (0..n)
        .map(|i| {
            let o = lo + unit_point(rng) * ext;
            let d = dir(rng);
            if i % 4 == 3 {
                Ray::segment(o, d, 0.1 * rng.random::<f32>(), 0.5 + rng.random::<f32>())
            } else {
                Ray::new(o, d)
            }
        })
        .collect()
}

#[test]
fn zero_primitives_build_one_empty_leaf_and_miss() {
    let prims = PrimitiveSet::new(vec![], vec![]).unwrap();
    for (rule, limits) in rules() {
        let tree = KdTree::build(&prims, rule, limits);
        let info = tree.info();
        assert_eq!((info.nodes, info.leaves, info.prim_refs), (0, 1, 0));
        assert_eq!(info.sah_cost, Some(0.0));
        let mut c = Counters::default();
        let ray = Ray::new(Vec3::ZERO, Vec3::X);
        assert_eq!(tree.closest_hit(&ray, &mut c), None);
        assert!(!tree.any_hit(&ray, &mut c));
        assert_eq!(c.prims_tested, 0);
    }
}

#[test]
fn random_soup_and_spheres_match_naive_for_every_rule() {
    let mut rng = Pcg64Mcg::seed_from_u64(1);
    let prims = PrimitiveSet::new(soup(600, 0.15, 1), spheres(20, 1)).unwrap();
    let rays = random_rays(&mut rng, &prims.bounds(), 600);
    let infos = assert_every_rule_matches_naive(&prims, &rays);
    for info in &infos {
        assert!(info.nodes > 0 && info.prim_refs >= 620, "{info:?}");
    }
}

/// 10k copies of one triangle: no plane separates them, so the bad-refine bound must
/// keep the tree tiny, and the tie rule must pick id 0 among 10k equal hits.
#[test]
fn ten_thousand_copies_of_one_triangle() {
    let t = Triangle::new(
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.2, 0.3),
        Vec3::new(0.3, 1.0, 0.7),
    );
    let prims = PrimitiveSet::new(vec![t; 10_000], vec![]).unwrap();
    let ray = Ray::new(Vec3::new(0.4, 0.4, -2.0), Vec3::new(0.0, 0.0, 1.0));
    let mut rng = Pcg64Mcg::seed_from_u64(7);
    let mut rays = random_rays(&mut rng, &prims.bounds(), 40);
    rays.push(ray);
    let infos = assert_every_rule_matches_naive(&prims, &rays);
    for info in infos {
        assert!(
            info.prim_refs <= 10_000 << MAX_BAD_REFINES,
            "refs blew up: {info:?}"
        );
    }
    let tree = KdTree::build(&prims, KdSplit::Sah(SahCosts::DEFAULT), KdLimits::DEFAULT);
    assert_eq!(tree.closest_hit(&ray, &mut NoStats).unwrap().prim, 0);
}

#[test]
fn coincident_primitives_in_a_larger_scene() {
    let mut rng = Pcg64Mcg::seed_from_u64(11);
    let mut tris = soup(300, 0.2, 11);
    let dup: Vec<Triangle> = tris.iter().step_by(3).copied().collect();
    tris.extend(dup.iter().copied());
    tris.extend(dup);
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    let rays = random_rays(&mut rng, &prims.bounds(), 500);
    assert_every_rule_matches_naive(&prims, &rays);
}

/// Every triangle in z = 0.5: the root cell is flat, z offers no planes, and rays along
/// z hit exactly at the cell's faces.
#[test]
fn a_scene_flat_in_one_axis() {
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    let tris: Vec<Triangle> = soup(400, 0.2, 3)
        .into_iter()
        .map(|t| {
            let flat = |p: Vec3| Vec3::new(p.x, p.y, 0.5);
            Triangle::new(flat(t.v[0]), flat(t.v[1]), flat(t.v[2]))
        })
        .collect();
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    assert_eq!(prims.bounds().extent().z, 0.0);
    let mut rays = random_rays(&mut rng, &prims.bounds(), 400);
    for _ in 0..200 {
        let o = Vec3::new(rng.random::<f32>(), rng.random::<f32>(), -1.0);
        rays.push(Ray::new(o, Vec3::Z));
        rays.push(Ray::new(o + Vec3::Z * 3.0, -Vec3::Z));
        // Lying in the plane of every triangle: the kernel misses them all.
        rays.push(Ray::new(Vec3::new(o.x, o.y, 0.5), Vec3::new(1.0, 0.3, 0.0)));
    }
    let infos = assert_every_rule_matches_naive(&prims, &rays);
    assert!(infos.iter().all(|i| i.nodes > 0));
}

/// A floor of 2·32² triangles in y = 0, the root cell's bottom face, under one upright
/// triangle that makes the cell 4 tall: the SAH cuts the floor off into flat cells, so a
/// ray flying level over it tests none of its triangles. A plane in the face is the only
/// one that separates the floor from the empty space above it; without it, every cell
/// holding floor reaches the top of the scene and such a ray tests about a hundred.
#[test]
fn a_floor_in_the_cells_face_is_cut_off_from_the_space_above() {
    let k = 32;
    let at = |i: u32, j: u32| Vec3::new(i as f32 / 4.0, 0.0, j as f32 / 4.0);
    let mut tris: Vec<Triangle> = (0..k * k)
        .flat_map(|c| {
            let (i, j) = (c % k, c / k);
            [
                Triangle::new(at(i, j), at(i, j + 1), at(i + 1, j + 1)),
                Triangle::new(at(i, j), at(i + 1, j + 1), at(i + 1, j)),
            ]
        })
        .collect();
    tris.push(Triangle::new(
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(0.2, 4.0, 0.0),
        Vec3::new(0.2, 0.0, 0.0),
    ));
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(41);
    let level: Vec<Ray> = (0..500)
        .map(|_| {
            let o = Vec3::new(
                1.0 + 6.0 * rng.random::<f32>(),
                0.5 + 3.0 * rng.random::<f32>(),
                1.0 + 6.0 * rng.random::<f32>(),
            );
            let a = std::f32::consts::TAU * rng.random::<f32>();
            Ray::new(o, Vec3::new(a.cos(), 0.0, a.sin()))
        })
        .collect();
    let tree = KdTree::build(&prims, KdSplit::Sah(SahCosts::DEFAULT), KdLimits::DEFAULT);
    let mut c = Counters::default();
    for ray in &level {
        tree.closest_hit(ray, &mut c);
    }
    // Only the upright triangle is ever in the way.
    assert!(c.prims_tested <= level.len() as u64, "{c:?}");
    // Down onto the floor, grazing it, and level over it, against naive.
    let mut rays = level;
    for _ in 0..500 {
        let o = Vec3::new(8.0 * rng.random::<f32>(), 4.0, 8.0 * rng.random::<f32>());
        let d = dir(&mut rng);
        rays.push(Ray::new(o, Vec3::new(d.x, -d.y.abs() - 1e-3, d.z)));
        rays.push(Ray::new(o, Vec3::new(d.x, -1e-4, d.z)));
    }
    assert_every_rule_matches_naive(&prims, &rays);
}

/// A fan: every triangle shares the vertex at the origin, so every cell around it holds
/// them all and every split near it straddles.
#[test]
fn all_triangles_share_one_vertex() {
    let mut rng = Pcg64Mcg::seed_from_u64(5);
    let tris: Vec<Triangle> = (0..500)
        .map(|_| Triangle::new(Vec3::ZERO, dir(&mut rng), dir(&mut rng)))
        .collect();
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    let mut rays = random_rays(&mut rng, &prims.bounds(), 400);
    for _ in 0..100 {
        // Through the shared vertex, and starting on it.
        let d = dir(&mut rng);
        rays.push(Ray::new(-d * 2.0, d));
        rays.push(Ray::new(Vec3::ZERO, d));
    }
    assert_every_rule_matches_naive(&prims, &rays);
}

/// Unit cubes, twelve triangles each, with their lowest corners at the integer points
/// `cells`: neighbouring cubes' faces coincide, and every face lies in a plane that the
/// builds may split on.
fn lattice_cubes(cells: impl IntoIterator<Item = (i32, i32, i32)>) -> Vec<Triangle> {
    let mut tris = Vec::new();
    for (x, y, z) in cells {
        let o = Vec3::new(x as f32, y as f32, z as f32);
        for axis in 0..3 {
            for side in [0.0, 1.0] {
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                let corner = |a: f32, b: f32| {
                    let mut p = o;
                    p[axis] += side;
                    p[u] += a;
                    p[v] += b;
                    p
                };
                tris.push(Triangle::new(
                    corner(0.0, 0.0),
                    corner(1.0, 0.0),
                    corner(1.0, 1.0),
                ));
                tris.push(Triangle::new(
                    corner(0.0, 0.0),
                    corner(1.0, 1.0),
                    corner(0.0, 1.0),
                ));
            }
        }
    }
    tris
}

/// Unit cubes on an integer lattice and rays with integer origins and axis directions:
/// rays lie in split planes, cross them exactly at vertices and edges, and have zero
/// direction components everywhere.
#[test]
fn rays_in_split_planes_and_zero_direction_components() {
    let tris = lattice_cubes([(0, 0, 0), (1, 0, 0), (0, 2, 1), (2, 1, 2), (1, 1, 1)]);
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    let mut rays = Vec::new();
    let coords = [-1.0, 0.0, 0.5, 1.0, 2.0, 3.0, 4.0];
    let dirs = [
        Vec3::X,
        -Vec3::X,
        Vec3::Y,
        -Vec3::Y,
        Vec3::Z,
        -Vec3::Z,
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(1.0, -1.0, 1.0),
        Vec3::new(-0.0, 1.0, -1.0),
    ];
    for &x in &coords {
        for &y in &coords {
            for &z in &[-1.0, 1.0, 2.0, 2.5] {
                for d in dirs {
                    rays.push(Ray::new(Vec3::new(x, y, z), d));
                }
            }
        }
    }
    rays.push(Ray::segment(Vec3::new(0.5, 0.5, -1.0), Vec3::Z, 1.0, 2.0));
    rays.push(Ray::segment(Vec3::new(0.5, 0.5, -1.0), Vec3::Z, 0.0, 1.0));
    assert_every_rule_matches_naive(&prims, &rays);
}

/// Two triangles meet the ray at exactly the same `t`, on the plane between their
/// leaves; the one of smaller id lies in the far leaf. The walk must enter the far leaf
/// although the near leaf's hit is already at its boundary.
#[test]
fn equal_t_hits_across_a_split_keep_the_smaller_id() {
    let below = Triangle::new(
        Vec3::new(0.0, 0.5, 1.0),
        Vec3::new(1.0, 0.5, 1.0),
        Vec3::new(0.5, 1.0, 0.0),
    );
    let above = Triangle::new(
        Vec3::new(0.0, 0.5, 1.0),
        Vec3::new(1.0, 0.5, 1.0),
        Vec3::new(0.5, 1.0, 2.0),
    );
    let up = Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::Z);
    let down = Ray::new(Vec3::new(0.5, 0.5, 3.0), -Vec3::Z);
    for (tris, winner) in [(vec![above, below], 0), (vec![below, above], 0)] {
        let prims = PrimitiveSet::new(tris, vec![]).unwrap();
        let naive = Naive::build(&prims);
        let h = naive.closest_hit(&up, &mut NoStats).unwrap();
        assert_eq!((h.t, h.prim), (2.0, winner));
        assert_eq!(Answers::of(&naive, &up).all.len(), 2);
        let split = KdLimits {
            max_depth: None,
            leaf: 1,
        };
        for rule in [KdSplit::Midpoint, KdSplit::Sah(SahCosts::DEFAULT)] {
            let tree = KdTree::build(&prims, rule, split);
            let root = tree.nodes()[0];
            assert!(!root.is_leaf() && root.axis() == 2 && root.split() == 1.0);
            assert_matches_naive(&format!("{rule:?}"), &tree, &[up, down]);
        }
    }
}

/// Found by the stress suite (shared-edges case): two triangles of a flat square meet at
/// y = 2, a split plane; the ray crosses the edge exactly at t = 4, but the kernel rounds
/// both hits to t = 3.9999998 while the slab test enters the far child at exactly 4. The
/// near child's hit (the larger id) used to cut the far child off, breaking the tie rule.
#[test]
fn a_tie_rounded_below_the_far_childs_entry_still_visits_it() {
    let p = |x: f32, y: f32| Vec3::new(x, y, 0.0);
    let tris = vec![
        Triangle::new(p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)),
        Triangle::new(p(0.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)),
        Triangle::new(p(0.0, 1.0), p(1.0, 1.0), p(0.0, 2.0)),
        Triangle::new(p(1.0, 1.0), p(1.0, 2.0), p(0.0, 2.0)),
        Triangle::new(p(0.0, 2.0), p(1.0, 2.0), p(1.0, 3.0)),
        Triangle::new(p(0.0, 2.0), p(1.0, 3.0), p(0.0, 3.0)),
        Triangle::new(p(0.0, 3.0), p(1.0, 3.0), p(0.0, 4.0)),
        Triangle::new(p(1.0, 3.0), p(1.0, 4.0), p(0.0, 4.0)),
    ];
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    let d = Vec3::new(-0.75, -0.5, -0.125);
    let ray = Ray::new(p(0.5, 2.0) - d * 4.0, d);
    let want = Answers::of(&Naive::build(&prims), &ray);
    assert_eq!(want.all.len(), 2, "{want:?}");
    assert_eq!(want.closest.unwrap().prim, 3);
    for (rule, limits) in rules() {
        let tree = KdTree::build(&prims, rule, limits);
        assert_eq!(Answers::of(&tree, &ray), want, "{rule:?} {limits:?}");
    }
}

/// Triangles shrinking geometrically towards one corner force the midpoint build to the
/// depth limit; the traversal stack is sized by that limit and must not overflow.
#[test]
fn the_deepest_tree_traverses_without_overflow() {
    let mut tris = Vec::new();
    let mut s = 1.0f32;
    for _ in 0..90 {
        tris.push(Triangle::new(
            Vec3::splat(s * 0.5),
            Vec3::new(s, s * 0.5, s * 0.6),
            Vec3::new(s * 0.5, s, s * 0.7),
        ));
        s *= 0.5;
    }
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    let deep = KdLimits {
        max_depth: Some(MAX_DEPTH_LIMIT),
        leaf: 1,
    };
    for rule in [
        KdSplit::Midpoint,
        KdSplit::Median,
        KdSplit::Sah(SahCosts::DEFAULT),
    ] {
        let tree = KdTree::build(&prims, rule, deep);
        let info = tree.info();
        assert!(info.max_depth <= MAX_DEPTH_LIMIT);
        if rule == KdSplit::Midpoint {
            assert_eq!(info.max_depth, MAX_DEPTH_LIMIT, "{info:?}");
        }
        let mut rng = Pcg64Mcg::seed_from_u64(99);
        // Rays into the corner, where the tree is deepest, and rays through everything.
        let mut rays: Vec<Ray> = (0..200)
            .map(|_| {
                Ray::new(
                    Vec3::splat(-1.0) + unit_point(&mut rng) * 0.01,
                    Vec3::ONE + unit_point(&mut rng) * 0.1,
                )
            })
            .collect();
        rays.extend(random_rays(&mut rng, &prims.bounds(), 200));
        assert_matches_naive(&format!("{rule:?}"), &tree, &rays);
    }
}

#[test]
fn counters_count_nodes_leaves_and_kernel_calls() {
    let prims = PrimitiveSet::new(soup(2000, 0.1, 21), vec![]).unwrap();
    let tree = KdTree::build(&prims, KdSplit::Sah(SahCosts::DEFAULT), KdLimits::DEFAULT);
    let mut c = Counters::default();
    assert!(
        tree.closest_hit(&Ray::new(Vec3::splat(-1.0), -Vec3::ONE), &mut c)
            .is_none()
    );
    assert_eq!((c.boxes_tested, c.nodes_visited, c.prims_tested), (1, 0, 0));
    let mut c = Counters::default();
    // Along x through the centroid of a triangle, so that something is hit whatever the
    // soup.
    let [a, b, d] = prims.triangles()[0].v;
    let through = (a + b + d) / 3.0;
    let ray = Ray::new(Vec3::new(-1.0, through.y, through.z), Vec3::X);
    let hit = tree.closest_hit(&ray, &mut c);
    assert!(hit.is_some());
    assert!(c.leaves_visited >= 1 && c.nodes_visited > c.leaves_visited);
    assert!(c.prims_tested >= 1 && c.prims_tested < 200, "{c:?}");
    // One leaf holding everything: one node, one leaf, every primitive once.
    let one = KdTree::build(
        &prims,
        KdSplit::Midpoint,
        KdLimits {
            max_depth: Some(0),
            leaf: 1,
        },
    );
    let mut c = Counters::default();
    assert_eq!(one.closest_hit(&ray, &mut c), hit);
    assert_eq!(
        (c.nodes_visited, c.leaves_visited, c.prims_tested),
        (1, 1, 2000)
    );
}

/// The mailbox: a triangle spanning many leaves is tested once per ray, and reported once.
#[test]
fn a_primitive_in_many_leaves_is_tested_and_reported_once() {
    let mut tris = soup(500, 0.05, 8);
    tris.push(Triangle::new(
        Vec3::new(-0.1, -0.1, 0.5),
        Vec3::new(1.1, -0.1, 0.5),
        Vec3::new(0.5, 1.2, 0.5),
    ));
    let big = tris.len() as u32 - 1;
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    let tree = KdTree::build(&prims, KdSplit::Sah(SahCosts::DEFAULT), KdLimits::DEFAULT);
    let leaves_with_big = tree
        .nodes()
        .iter()
        .filter(|n| n.is_leaf() && n.leaf_prims(&tree.ids).contains(&big))
        .count();
    assert!(leaves_with_big > 10, "{leaves_with_big}");
    // Along the big triangle's plane nearly: it is in every leaf the ray crosses.
    let ray = Ray::new(Vec3::new(-0.5, 0.3, 0.5001), Vec3::new(1.0, 0.05, 0.0));
    let mut tested = Vec::new();
    let mut c = Counters::default();
    let _ = tree.for_each_hit(&ray, &mut c, |h| {
        tested.push(h.prim);
        ControlFlow::Continue(())
    });
    let mut unique = tested.clone();
    unique.sort_unstable();
    unique.dedup();
    assert_eq!(unique.len(), tested.len());
    assert_matches_naive("mailbox", &tree, &[ray]);
}

#[test]
fn build_info_and_sah_cost() {
    let prims = PrimitiveSet::new(soup(3000, 0.1, 13), vec![]).unwrap();
    let one = KdTree::build(
        &prims,
        KdSplit::Median,
        KdLimits {
            max_depth: Some(0),
            leaf: 1,
        },
    );
    assert_eq!(one.info().sah_cost, Some(3000.0));
    let mut costs = Vec::new();
    for (rule, limits) in [
        (KdSplit::Midpoint, KdLimits::DEFAULT),
        (KdSplit::Median, KdLimits::DEFAULT),
        (KdSplit::Sah(SahCosts::DEFAULT), KdLimits::DEFAULT),
        (sah(1.0, 1.0, 0.0), KdLimits::DEFAULT),
    ] {
        let tree = KdTree::build(&prims, rule, limits);
        let info = tree.info();
        assert_eq!(info.nodes + info.leaves, tree.nodes().len() as u64);
        assert_eq!(info.leaves, info.nodes + 1, "a binary tree");
        let refs: u64 = tree
            .nodes()
            .iter()
            .filter(|n| n.is_leaf())
            .map(|n| n.prim_count() as u64)
            .sum();
        assert_eq!(info.prim_refs, refs);
        assert!(info.bytes >= 8 * tree.nodes().len() as u64);
        assert!(info.max_depth <= default_max_depth(3000));
        let flat = FlatTree {
            nodes: tree.nodes.clone(),
            ..FlatTree::default()
        };
        let recount = tree_cost(
            prims.bounds().surface_area() as f64,
            flat.sah_nodes(prims.bounds()),
            SahConstants::SCORING,
        );
        assert_eq!(info.sah_cost, Some(recount));
        let interiors = flat
            .sah_nodes(prims.bounds())
            .filter(|n| matches!(n, SahNode::Interior { .. }))
            .count();
        assert_eq!(interiors as u64, info.nodes);
        costs.push(recount);
    }
    // Built with the scoring constants, the SAH tree wins on the score it optimises.
    assert!(costs[3] < costs[0] && costs[3] < costs[1], "{costs:?}");
}

#[test]
fn default_depth_follows_pbrt() {
    assert_eq!(default_max_depth(0), 8);
    assert_eq!(default_max_depth(1), 8);
    assert_eq!(default_max_depth(10_000), 25);
    assert_eq!(default_max_depth(1_000_000), 34);
    assert!(default_max_depth(u32::MAX as usize) < MAX_DEPTH_LIMIT);
}

#[test]
fn configs_parse_validate_and_print_back() {
    let c = AccelConfig::parse("kd-sah:ct=2,ci=3.5,empty_bonus=0.25,max_depth=12,leaf=2").unwrap();
    assert_eq!(
        (c.float("ct"), c.float("ci"), c.float("empty_bonus")),
        (2.0, 3.5, 0.25)
    );
    assert_eq!((c.int_or_auto("max_depth"), c.int("leaf")), (Some(12), 2));
    assert_eq!(
        c.label(),
        "kd-sah:ct=2,ci=3.5,empty_bonus=0.25,max_depth=12,leaf=2"
    );
    assert_eq!(
        AccelConfig::parse("kd-sah").unwrap().label(),
        "kd-sah:ct=1,ci=0.8,empty_bonus=0.2,max_depth=auto,leaf=4"
    );
    assert_eq!(
        AccelConfig::parse("kd-midpoint").unwrap().label(),
        "kd-midpoint:max_depth=auto,leaf=4"
    );
    let c = AccelConfig::parse("kd-median:max_depth=auto,leaf=3").unwrap();
    assert_eq!((c.int_or_auto("max_depth"), c.int("leaf")), (None, 3));
    for bad in [
        "kd-sah:empty_bonus=1.5",
        "kd-sah:ct=0",
        "kd-sah:ci=-1",
        "kd-sah:ci=inf",
        "kd-sah:max_depth=65",
        "kd-median:max_depth=deep",
        "kd-midpoint:leaf=0",
    ] {
        let e = AccelConfig::parse(bad).unwrap_err();
        assert!(
            matches!(e, crate::ConfigError::Param(ParamError::BadValue { .. })),
            "{bad}: {e}"
        );
    }
    let e = AccelConfig::parse("kd-midpoint:ct=1")
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "kd-midpoint: unknown parameter 'ct' (valid: max_depth, leaf)"
    );
}

/// FNV-1a (64-bit) over the little-endian bytes of every node's two words, then of every
/// id: with the two lengths, a fingerprint of the tree's exact layout.
fn fingerprint(tree: &KdTree) -> (usize, usize, u64) {
    let words = tree.nodes.iter().flat_map(|n| n.words());
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for byte in words
        .chain(tree.ids.iter().copied())
        .flat_map(u32::to_le_bytes)
    {
        h = (h ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3);
    }
    (tree.nodes.len(), tree.ids.len(), h)
}

/// Two seeded scenes of 16k to 20k primitives: a soup with spheres, and half the cubes of
/// a 14³ lattice (coincident faces, planar primitives in every split plane).
fn fingerprinted_scenes() -> [(&'static str, PrimitiveSet); 2] {
    let mut rng = Pcg64Mcg::seed_from_u64(32);
    let cells: Vec<_> = (0..14 * 14 * 14)
        .map(|i| (i % 14, i / 14 % 14, i / 196))
        .filter(|_| rng.random::<f32>() < 0.5)
        .collect();
    [
        (
            "soup",
            PrimitiveSet::new(soup(20_000, 0.04, 31), spheres(40, 31)).unwrap(),
        ),
        (
            "lattice",
            PrimitiveSet::new(lattice_cubes(cells), vec![]).unwrap(),
        ),
    ]
}

/// Every rule builds exactly the tree it built before the builds were made allocation-free
/// and parallel. `WANT` holds, per scene and index into [`rules`], the node count, the id
/// count and [`fingerprint`]'s hash. They were obtained by running this test on the serial
/// builds of commit b902921 (before any build change): its failure message prints every
/// actual fingerprint in the form of `WANT`, which was pasted in. A change that is meant
/// to change trees updates them the same way, and says so: the SAH's planes in a cell's
/// face, which cut planar primitives off into flat cells, changed the lattice's SAH trees;
/// counting a midpoint or median split that keeps every primitive in one child as a bad
/// refine only when the other child holds more than a sixteenth of them changed the
/// soup's midpoint trees.
#[test]
fn trees_keep_their_exact_layout() {
    #[rustfmt::skip]
    const WANT: [(&str, usize, usize, usize, u64); 14] = [
        ("soup", 0, 47553, 72598, 0x0a814257e152ec28),
        ("soup", 1, 257003, 75678, 0x9806caef44e07d99),
        ("soup", 2, 57653, 101969, 0x239050a3c833b0ce),
        ("soup", 3, 403803, 264913, 0x3f8b3837f733a205),
        ("soup", 4, 30675, 36056, 0x8b2dc96842030a45),
        ("soup", 5, 108051, 24765, 0x8f56372720cf8a9b),
        ("soup", 6, 152879, 36174, 0x348aa78c4ba59191),
        ("lattice", 0, 59919, 143406, 0x48d37f856060ad64),
        ("lattice", 1, 156579, 178785, 0x147bc81b0b315963),
        ("lattice", 2, 43801, 93850, 0xaa81977116d7c8e4),
        ("lattice", 3, 152617, 145626, 0x1a2a6b91a3c59a38),
        ("lattice", 4, 10187, 16752, 0x055b013ca11215cf),
        ("lattice", 5, 17915, 16752, 0xc6987542411a3c0c),
        ("lattice", 6, 17911, 16752, 0xb8e84e5c2afded54),
    ];
    let mut got = Vec::new();
    for (name, prims) in fingerprinted_scenes() {
        for (i, (rule, limits)) in rules().into_iter().enumerate() {
            let (nodes, ids, hash) = fingerprint(&KdTree::build(&prims, rule, limits));
            got.push((name, i, nodes, ids, hash));
        }
    }
    let table: String = got
        .iter()
        .map(|(name, i, nodes, ids, hash)| {
            format!("        (\"{name}\", {i}, {nodes}, {ids}, {hash:#018x}),\n")
        })
        .collect();
    assert!(got == WANT, "fingerprints changed; now:\n{table}");
}

/// Every rule builds the same tree on a pool of one thread as on a pool of four, and on
/// both scenes the root's two children are large enough to have been built by a join.
#[test]
fn parallel_builds_are_the_same_tree_on_any_number_of_threads() {
    for (name, prims) in fingerprinted_scenes() {
        for (rule, limits) in rules() {
            let on = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| KdTree::build(&prims, rule, limits))
            };
            let one = on(1);
            let root = one.nodes[0];
            assert!(!root.is_leaf(), "{name} {rule:?} {limits:?}");
            // In depth-first order the below subtree is the nodes up to the above child.
            let distinct = |nodes: &[KdNode]| {
                let leaves = nodes.iter().filter(|n| n.is_leaf());
                let ids: HashSet<u32> = leaves
                    .flat_map(|n| n.leaf_prims(&one.ids))
                    .copied()
                    .collect();
                ids.len()
            };
            let (below, above) = one.nodes[1..].split_at(root.above_child() as usize - 1);
            assert!(
                distinct(below) >= PAR_SUBTREE && distinct(above) >= PAR_SUBTREE,
                "{name} {rule:?} {limits:?}: the root's children were not joined"
            );
            let four = on(4);
            assert!(
                four.nodes == one.nodes && four.ids == one.ids,
                "{name} {rule:?} {limits:?}: four threads build another tree than one"
            );
        }
    }
}

/// A ray that starts on a split plane, inside the tree, walks only the side it moves
/// into, as one started an ulp into that side does: the plane is "at the origin", not
/// crossed ahead, so the child behind it is never pushed.
#[test]
fn a_ray_from_a_split_plane_walks_only_the_side_it_moves_into() {
    let prims = PrimitiveSet::new(soup(4000, 0.05, 33), vec![]).unwrap();
    let tree = KdTree::build(&prims, KdSplit::Sah(SahCosts::DEFAULT), KdLimits::DEFAULT);
    let root = tree.nodes()[0];
    assert!(!root.is_leaf());
    let (axis, split) = (root.axis(), root.split());
    let mut rng = Pcg64Mcg::seed_from_u64(8);
    let bounds = prims.bounds();
    let mut compared = 0;
    for _ in 0..200 {
        let mut o = bounds.min + unit_point(&mut rng) * bounds.extent();
        o[axis] = split;
        let d = dir(&mut rng);
        if d[axis] == 0.0 {
            continue;
        }
        let mut nudged = o;
        nudged[axis] = if d[axis] > 0.0 {
            split.next_up()
        } else {
            split.next_down()
        };
        let count = |origin| {
            let mut c = Counters::default();
            let hit = tree.closest_hit(&Ray::new(origin, d), &mut c);
            (hit.map(|h| h.prim), c.nodes_visited)
        };
        let (on, off) = (count(o), count(nudged));
        assert!(on.1 <= off.1, "from {o} along {d}: {on:?} against {off:?}");
        compared += 1;
    }
    assert!(compared > 150);
    assert_matches_naive(
        "rays from the root plane",
        &tree,
        &(0..200)
            .map(|_| {
                let mut o = bounds.min + unit_point(&mut rng) * bounds.extent();
                o[axis] = split;
                Ray::new(o, dir(&mut rng))
            })
            .collect::<Vec<_>>(),
    );
}

/// A ground far larger than the objects on it straddles every midpoint plane across it:
/// the first planes only cut away ground, and each keeps every primitive on the objects'
/// side. Counted as splits that do not pay, three of them ended the midpoint build of
/// `builtin:balls` at its root, one leaf of every sphere. Here 500 triangles in a unit
/// cube stand on two triangles 16 units across, and every rule splits them into small
/// leaves (and still answers as naive does).
#[test]
fn a_vast_ground_does_not_stop_the_build() {
    let mut rng = Pcg64Mcg::seed_from_u64(77);
    let mut tris: Vec<Triangle> = (0..500)
        .map(|_| {
            let p = unit_point(&mut rng);
            Triangle::new(p, p + Vec3::X * 0.02, p + Vec3::Y * 0.02)
        })
        .collect();
    let g = 8.0;
    tris.push(Triangle::new(
        Vec3::new(-g, -0.5, -g),
        Vec3::new(g, -0.5, -g),
        Vec3::new(g, -0.5, g),
    ));
    tris.push(Triangle::new(
        Vec3::new(-g, -0.5, -g),
        Vec3::new(g, -0.5, g),
        Vec3::new(-g, -0.5, g),
    ));
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    let cluster = Aabb::new(Vec3::splat(-0.5), Vec3::splat(1.5));
    let rays = random_rays(&mut rng, &cluster, 300);
    assert_every_rule_matches_naive(&prims, &rays);
    for (rule, limits) in rules() {
        let tree = KdTree::build(&prims, rule, limits);
        let largest = tree
            .nodes()
            .iter()
            .filter(|n| n.is_leaf())
            .map(|n| n.leaf_prims(&tree.ids).len())
            .max()
            .unwrap();
        assert!(largest <= 40, "{rule:?} {limits:?}: a leaf of {largest}");
    }
}
