use super::*;
use crate::prims::PrimRef;
use crate::stats::{Counters, NoStats};
use crate::testing::{
    assert_answers, assert_matches_naive, degenerate_scenes, geometric_planes, naive_answers,
    rays_for, soup,
};
use node::BuildNode;
use raylab_geom::{Aabb, Vec3};

fn configs() -> Vec<BvhConfig> {
    let mut out = Vec::new();
    for builder in BvhBuilder::ALL {
        for (leaf, min_leaf) in [(1, 1), (4, 1), (4, 4)] {
            for width in BvhConfig::WIDTHS {
                for quantized in [false, true] {
                    if quantized && width == 2 {
                        continue;
                    }
                    out.push(BvhConfig {
                        builder,
                        bins: 8,
                        leaf,
                        min_leaf,
                        width,
                        isa: None,
                        quantized,
                        bounds: BoundKind::Aabb,
                    });
                }
            }
            // Over the default builder's trees only: the fit reads the tree, not how it
            // was split.
            for bounds in [BoundKind::Obb, BoundKind::Dop14] {
                if builder != BvhBuilder::Binned {
                    continue;
                }
                out.push(BvhConfig {
                    builder,
                    bins: 8,
                    leaf,
                    min_leaf,
                    width: 2,
                    isa: None,
                    quantized: false,
                    bounds,
                });
            }
        }
    }
    out
}

/// Each primitive exactly once, leaves within the size limit, interior nodes'
/// boxes holding their children's, depth as reported; in either form.
fn check_structure(bvh: &Bvh<'_>) {
    let n = bvh.prims.len();
    let mut ids = bvh.prim_ids.clone();
    ids.sort_unstable();
    assert_eq!(ids, (0..n as u32).collect::<Vec<_>>());
    let mut seen = 0;
    let mut deepest = 0;
    // Every leaf's prims lie in its box.
    let mut leaf = |bounds: Aabb, first: u32, count: usize, d: u32| {
        assert!(count > 0 && count as u32 <= bvh.config.leaf);
        seen += count;
        deepest = deepest.max(d);
        for &id in &bvh.prim_ids[first as usize..][..count] {
            assert_eq!(bounds.union(bvh.prims.prim_bounds(id)), bounds);
        }
    };
    match &bvh.form {
        Form::Binary { pairs, .. } => {
            let mut work = if pairs.is_empty() {
                vec![]
            } else {
                vec![(0, 0)]
            };
            while let Some((i, d)) = work.pop() {
                let node = bvh.node(i);
                if node.is_leaf() {
                    leaf(node.bounds, node.offset, node.count as usize, d);
                } else {
                    assert_eq!(node.offset % 2, 0, "siblings share a pair");
                    for c in [node.offset as usize, node.offset as usize + 1] {
                        assert_eq!(node.bounds.union(bvh.node(c).bounds), node.bounds);
                        work.push((c, d + 1));
                    }
                }
            }
        }
        Form::Wide4(f) => check_wide(bvh, &f.nodes, true, &mut leaf),
        Form::Wide8(f) => check_wide(bvh, &f.nodes, true, &mut leaf),
        Form::Quant4(f) => check_wide(bvh, &f.nodes, false, &mut leaf),
        Form::Quant8(f) => check_wide(bvh, &f.nodes, false, &mut leaf),
        Form::Obb(f) => check_bounded(bvh, f, &mut leaf),
        Form::Dop14(f) => check_bounded(bvh, f, &mut leaf),
    }
    assert_eq!(seen, n);
    assert_eq!(deepest, bvh.depth());
}

/// What a bound promises, checked in f64 without any padding: every point of the
/// primitive lies inside (a sphere by its support along each of the bound's normals).
trait Holds {
    fn holds_prim(&self, prims: &PrimitiveSet, id: u32) -> bool;
}

/// `n·c ± r‖n‖` of a sphere, in f64.
fn sphere_support(n: Vec3, s: &raylab_geom::Sphere) -> (f64, f64) {
    let (n, c) = (n.as_dvec3(), s.center.as_dvec3());
    let reach = s.radius as f64 * n.length();
    (n.dot(c) - reach, n.dot(c) + reach)
}

impl Holds for obb::Obb {
    fn holds_prim(&self, prims: &PrimitiveSet, id: u32) -> bool {
        match prims.get(id) {
            PrimRef::Triangle(t) => t.v.iter().all(|&v| self.holds(v)),
            PrimRef::Sphere(s) => self.frame().iter().zip(self.half.to_array()).all(|(a, h)| {
                let (lo, hi) = sphere_support(*a, s);
                let c = a.as_dvec3().dot(self.centre.as_dvec3());
                lo - c >= -(h as f64) && hi - c <= h as f64
            }),
            PrimRef::Shape(_) | PrimRef::Instance(_) => bounded::corners(&prims.prim_bounds(id))
                .iter()
                .all(|&p| self.holds(p)),
        }
    }
}

impl Holds for dop::Dop14 {
    fn holds_prim(&self, prims: &PrimitiveSet, id: u32) -> bool {
        match prims.get(id) {
            PrimRef::Triangle(t) => t.v.iter().all(|&v| self.holds(v)),
            PrimRef::Sphere(s) => dop::NORMALS.iter().enumerate().all(|(j, n)| {
                let (lo, hi) = sphere_support(*n, s);
                self.lo[j] as f64 <= lo && hi <= self.hi[j] as f64
            }),
            PrimRef::Shape(_) | PrimRef::Instance(_) => bounded::corners(&prims.prim_bounds(id))
                .iter()
                .all(|&p| self.holds(p)),
        }
    }
}

/// The bounded form's part of [`check_structure`]: the very tree of the box form built
/// with the same parameters (every node's links), and every node's bound holding every
/// primitive below it.
fn check_bounded<B: bounded::Bound + Holds>(
    bvh: &Bvh<'_>,
    form: &bounded::BoundedForm<B>,
    leaf: &mut impl FnMut(Aabb, u32, usize, u32),
) {
    let boxes = Bvh::build(
        bvh.prims,
        BvhConfig {
            bounds: BoundKind::Aabb,
            ..bvh.config
        },
    );
    assert_eq!(boxes.prim_ids, bvh.prim_ids, "the same leaves");
    assert_eq!(boxes.pairs().len(), form.pairs.len());
    let node = |i: usize| &form.pairs[i / 2].0[i % 2];
    let mut work = if form.pairs.is_empty() {
        vec![]
    } else {
        vec![(0, 0)]
    };
    // The primitive range below every node, children before parents.
    let mut ranges = vec![(0, 0); 2 * form.pairs.len()];
    for i in (0..ranges.len()).rev().filter(|&i| i != 1) {
        let n = node(i);
        let first = n.offset as usize;
        ranges[i] = if n.is_leaf() {
            (first, first + n.count as usize)
        } else {
            (ranges[first].0, ranges[first + 1].1)
        };
    }
    while let Some((i, d)) = work.pop() {
        let (n, b) = (node(i), boxes.node(i));
        assert_eq!((n.offset, n.count, n.axis), (b.offset, b.count, b.axis));
        let (start, end) = ranges[i];
        for &id in &bvh.prim_ids[start..end] {
            assert!(n.bound.holds_prim(bvh.prims, id), "node {i}, prim {id}");
        }
        if n.is_leaf() {
            leaf(b.bounds, n.offset, n.count as usize, d);
        } else {
            work.push((n.offset as usize, d + 1));
            work.push((n.offset as usize + 1, d + 1));
        }
    }
}

/// The wide form's part of [`check_structure`]: every node reached once, lanes in use
/// between 1 and `W`, and each lane's box holding everything below it: exactly its
/// child's box (and unused lanes empty) when `exact`, else (quantized) at least the
/// primitives' bounds.
fn check_wide<N: LaneNode<W>, const W: usize>(
    bvh: &Bvh<'_>,
    nodes: &[N],
    exact: bool,
    leaf: &mut impl FnMut(Aabb, u32, usize, u32),
) {
    let mut reached = vec![false; nodes.len()];
    // The primitives' bounds below node `i`.
    fn below<N: LaneNode<W>, const W: usize>(bvh: &Bvh<'_>, nodes: &[N], i: usize) -> Aabb {
        let n = &nodes[i];
        (0..n.children().len as usize).fold(Aabb::EMPTY, |b, lane| {
            let (child, count) = (n.children().child[lane], n.children().count[lane] as usize);
            b.union(if count > 0 {
                bvh.prim_ids[child as usize..][..count]
                    .iter()
                    .fold(Aabb::EMPTY, |b, &id| b.union(bvh.prims.prim_bounds(id)))
            } else {
                below(bvh, nodes, child as usize)
            })
        })
    }
    let mut work = if nodes.is_empty() {
        vec![]
    } else {
        vec![(0, 0)]
    };
    while let Some((i, d)) = work.pop() {
        let node = &nodes[i];
        assert!(!std::mem::replace(&mut reached[i], true), "node {i} twice");
        assert!((1..=W as u8).contains(&node.children().len));
        // Only a root over one leaf has a single lane.
        assert!(node.children().len > 1 || (i == 0 && node.children().count[0] > 0));
        for lane in 0..node.children().len as usize {
            let b = node.lane_bounds(lane);
            let (child, count) = (
                node.children().child[lane],
                node.children().count[lane] as usize,
            );
            if count > 0 {
                leaf(b, child, count, d + 1);
            } else {
                let c = child as usize;
                let inner = below(bvh, nodes, c);
                assert_eq!(b.union(inner), b, "a lane's box holds its subtree");
                if exact {
                    assert_eq!(b, nodes[c].bounds(), "a lane's box is its child's");
                }
                work.push((c, d + 1));
            }
        }
        // A quantized unused lane's planes are inverted on the grid, which a flat node's
        // zero spacing can round to a point: it is masked off by `len` either way.
        for lane in node.children().len as usize..W {
            assert!(!exact || node.lane_bounds(lane).is_empty());
        }
    }
    assert!(reached.iter().all(|&r| r), "every node reachable");
}

#[test]
fn every_form_matches_naive_under_every_instruction_set_of_this_cpu() {
    let soup = PrimitiveSet::new(soup(2000, 0.08, 11), vec![]).unwrap();
    let mut scenes = degenerate_scenes();
    scenes.push(("soup", soup));
    for (name, prims) in &scenes {
        let rays = rays_for(prims, 300, 5);
        let want = naive_answers(prims, &rays);
        for isa in crate::simd::Isa::available() {
            let forms = [
                (2, false, BoundKind::Aabb),
                (4, false, BoundKind::Aabb),
                (8, false, BoundKind::Aabb),
                (4, true, BoundKind::Aabb),
                (8, true, BoundKind::Aabb),
                (2, false, BoundKind::Obb),
                (2, false, BoundKind::Dop14),
            ];
            for (width, quantized, bounds) in forms {
                // The other bounds' tests are scalar: the soup shows they compile to the
                // same answers under every set; the degenerate inputs are in `configs`.
                if bounds != BoundKind::Aabb && *name != "soup" {
                    continue;
                }
                let config = BvhConfig {
                    width,
                    isa: Some(isa),
                    quantized,
                    bounds,
                    ..BvhConfig::default()
                };
                let bvh = Bvh::build(prims, config);
                assert_eq!(bvh.isa(), isa);
                assert_eq!(bvh.info().isa, Some(isa));
                check_structure(&bvh);
                assert_answers(&format!("{name} {config:?}"), &bvh, &rays, &want);
            }
        }
    }
}

#[test]
fn every_builder_matches_naive_on_degenerate_inputs() {
    for (name, prims) in degenerate_scenes() {
        let rays = rays_for(&prims, 200, 1);
        let want = naive_answers(&prims, &rays);
        for config in configs() {
            let bvh = Bvh::build(&prims, config);
            check_structure(&bvh);
            assert_answers(&format!("{name} {config:?}"), &bvh, &rays, &want);
        }
    }
}

/// Where every split costs the same, each builder still halves: copies of one triangle
/// give no rule a reason to prefer any split, and a tree that peeled one copy per level
/// would be as deep as there are copies.
#[test]
fn copies_of_one_triangle_make_a_balanced_tree_for_every_builder() {
    let tri = soup(1, 0.5, 3)[0];
    let n = 4096;
    let prims = PrimitiveSet::new(vec![tri; n], vec![]).unwrap();
    for builder in BvhBuilder::ALL {
        for leaf in [1, 4] {
            let bvh = Bvh::build(
                &prims,
                BvhConfig {
                    builder,
                    leaf,
                    width: 2,
                    ..BvhConfig::default()
                },
            );
            let balanced = (n / leaf as usize).ilog2();
            assert!(
                bvh.depth() <= balanced + 1,
                "{builder:?} leaf {leaf}: depth {} for {n} copies",
                bvh.depth()
            );
        }
    }
}

#[test]
fn every_builder_matches_naive_on_a_soup_and_finds_hits() {
    let prims = PrimitiveSet::new(soup(3000, 0.08, 5), vec![]).unwrap();
    let rays = rays_for(&prims, 400, 2);
    let want = naive_answers(&prims, &rays);
    for config in configs() {
        let bvh = Bvh::build(&prims, config);
        check_structure(&bvh);
        let hits = assert_answers(&format!("{config:?}"), &bvh, &rays, &want);
        assert!(hits > 100, "{config:?}: {hits}");
    }
}

#[test]
fn the_node_stack_spills_beyond_its_array_in_order() {
    let mut stack = traverse::NodeStack::new();
    let n = 3 * traverse::ARRAY_STACK as u32 + 5;
    for i in 0..n {
        stack.push((i, i as f32));
    }
    // Pops cross back from the spill into the array, and pushes after pops refill it.
    for i in (n / 2..n).rev() {
        assert_eq!(stack.pop(), Some((i, i as f32)));
    }
    for i in n / 2..n {
        stack.push((i, i as f32));
    }
    for i in (0..n).rev() {
        assert_eq!(stack.pop(), Some((i, i as f32)));
    }
    assert_eq!(stack.pop(), None);
    for i in 0..n {
        stack.push((i, i as f32));
    }
    // Culled entries are skipped, whether in the spill or the array.
    assert_eq!(stack.pop_within(|| 10.5), Some(10));
    assert_eq!(stack.pop_within(|| -1.0), None);
}

#[test]
fn deep_trees_are_walked_past_the_stack_array() {
    // Two bins peel one octave per level, the midpoint two planes: deeper than the
    // stack's array holds, for every width, so walks that push a pending node per level
    // (the ray along the planes, which meets every one) spill to the heap.
    let cases = [(BvhBuilder::Binned, 2), (BvhBuilder::Midpoint, 16)];
    let planes = 250;
    let prims = geometric_planes(planes);
    let along = Ray::new(Vec3::new(0.0, 0.25, 0.25), Vec3::X);
    let mut rays = rays_for(&prims, 100, 3);
    rays.push(along);
    for ((builder, bins), width) in cases
        .into_iter()
        .flat_map(|c| BvhConfig::WIDTHS.map(|w| (c, w)))
    {
        let bvh = Bvh::build(
            &prims,
            BvhConfig {
                builder,
                bins,
                leaf: 1,
                width,
                ..BvhConfig::default()
            },
        );
        // A W-wide walk pushes up to W - 1 entries per level.
        let entries = bvh.depth() as usize * (width as usize - 1);
        assert!(
            entries > traverse::ARRAY_STACK,
            "{builder:?}: depth {}",
            bvh.depth()
        );
        check_structure(&bvh);
        assert_matches_naive(&format!("{planes} {builder:?}"), &bvh, &rays);
        let mut count = 0;
        let _ = bvh.for_each_hit(&along, &mut NoStats, |_| {
            count += 1;
            ControlFlow::Continue(())
        });
        assert_eq!(count, planes, "{builder:?}");
    }
}

#[test]
fn leaf_creation_follows_the_sah_and_respects_the_limit() {
    // Two far-apart clusters of four copies of a triangle: a leaf of all eight costs
    // 8 per ray, a split about 0.5 + 8·(tiny area share), so the SAH splits once
    // although eight fit in a leaf; splitting a cluster gains nothing (children as
    // big as the parent), so each stays one leaf.
    let t = soup(1, 0.5, 1)[0];
    let mut far = t;
    for v in &mut far.v {
        *v += Vec3::splat(10.0);
    }
    let tris = vec![t, t, t, t, far, far, far, far];
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    for builder in [BvhBuilder::Binned, BvhBuilder::Sweep] {
        let bvh = Bvh::build(
            &prims,
            BvhConfig {
                builder,
                leaf: 8,
                min_leaf: 1,
                ..BvhConfig::default()
            },
        );
        let info = bvh.info();
        assert_eq!((info.nodes, info.leaves), (1, 2), "{builder:?}");
    }
    let bvh = Bvh::build(
        &prims,
        BvhConfig {
            builder: BvhBuilder::Median,
            leaf: 8,
            ..BvhConfig::default()
        },
    );
    assert_eq!(bvh.info().leaves, 1, "median makes leaves by count only");
}

/// Primitives below each node of a build tree, in arena order.
fn subtree_sizes(tree: &build::BuildTree) -> Vec<(bool, u32)> {
    fn walk(tree: &build::BuildTree, n: u32, out: &mut Vec<(bool, u32)>) -> u32 {
        match tree.nodes[n as usize] {
            BuildNode::Leaf { count, .. } => {
                out.push((false, count));
                count
            }
            BuildNode::Interior { left, right, .. } => {
                let size = walk(tree, left, out) + walk(tree, right, out);
                out.push((true, size));
                size
            }
        }
    }
    let mut out = Vec::new();
    walk(tree, 0, &mut out);
    out
}

/// No SAH builder splits a node of `min_leaf` primitives or fewer, and `min_leaf` is
/// capped at `leaf`; with it at 1 the same soup has interior nodes over four or fewer,
/// so the bound is the parameter's doing, not the soup's.
#[test]
fn nodes_of_at_most_min_leaf_primitives_are_leaves() {
    let prims = PrimitiveSet::new(soup(2000, 0.05, 12), vec![]).unwrap();
    for builder in [BvhBuilder::Binned, BvhBuilder::Sweep] {
        for (leaf, min_leaf, smallest_split) in [(4, 4, 5), (8, 4, 5), (8, 6, 7), (2, 4, 3)] {
            let config = BvhConfig {
                builder,
                leaf,
                min_leaf,
                ..BvhConfig::default()
            };
            let sizes = subtree_sizes(&build::build(&prims, &config));
            let split = sizes.iter().filter(|&&(interior, _)| interior);
            assert_eq!(
                split.map(|&(_, n)| n).min(),
                Some(smallest_split),
                "{builder:?} leaf={leaf} min_leaf={min_leaf}"
            );
            assert!(sizes.iter().all(|&(_, n)| n > 0));
            assert!(sizes.iter().all(|&(interior, n)| interior || n <= leaf));
        }
        let config = BvhConfig {
            builder,
            min_leaf: 1,
            ..BvhConfig::default()
        };
        let sizes = subtree_sizes(&build::build(&prims, &config));
        assert!(
            sizes.iter().any(|&(interior, n)| interior && n <= 4),
            "{builder:?}"
        );
    }
}

#[test]
fn counters_count_the_traversal() {
    let prims = PrimitiveSet::new(soup(500, 0.1, 9), vec![]).unwrap();
    let rays = rays_for(&prims, 50, 4);
    let mut leaves_of = Vec::new();
    for width in BvhConfig::WIDTHS {
        let bvh = Bvh::build(
            &prims,
            BvhConfig {
                width,
                ..BvhConfig::default()
            },
        );
        let mut c = Counters::default();
        for r in &rays {
            bvh.closest_hit(r, &mut c);
        }
        assert!(c.nodes_visited >= rays.len() as u64);
        // Every child's box at each interior node reached.
        assert!(c.boxes_tested > c.nodes_visited, "{c:?}");
        assert!(c.leaves_visited > 0 && c.prims_tested >= c.leaves_visited);
        assert!(c.prims_tested < 500 * rays.len() as u64 / 4, "{c:?}");
        let info = bvh.info();
        assert_eq!(info.prim_refs, 500);
        assert!(info.sah_cost.unwrap() > 1.0);
        let (node_bytes, interior) = if width == 2 {
            (64 * bvh.pairs().len(), info.leaves - 1)
        } else {
            // At least two lanes per node except a lone leaf root; a tree of
            // `l` leaves has at most `l - 1` binary interior nodes, so fewer wide.
            assert!(info.nodes < info.leaves, "{info:?}");
            let nodes = match &bvh.form {
                Form::Wide4(f) => 128 * f.nodes.len(),
                Form::Wide8(f) => 256 * f.nodes.len(),
                _ => unreachable!("width {width} is an exact wide form"),
            };
            (nodes, info.nodes)
        };
        assert_eq!(info.nodes, interior, "width {width}");
        // The wide form adds its triangles in blocks of four, in id-list order.
        let block_bytes = bvh.blocks().map_or(0, |b| {
            assert_eq!(b.blocks.len(), 500usize.div_ceil(4));
            b.bytes()
        });
        assert_eq!(
            info.bytes as usize,
            std::mem::size_of::<Bvh<'_>>() + node_bytes + 4 * 500 + block_bytes
        );
        leaves_of.push(info.leaves);
    }
    assert_eq!(
        leaves_of[0], leaves_of[1],
        "the 4-wide form keeps the leaves"
    );
    assert_eq!(
        leaves_of[0], leaves_of[2],
        "the 8-wide form keeps the leaves"
    );
}

#[test]
fn equal_t_ties_resolve_to_the_smaller_id_whatever_the_tree() {
    // Two copies of a triangle far apart in id, one more in front of a third: the
    // closest must be the copy with the smaller id, with exactly naive's bits.
    let t = soup(1, 0.5, 4)[0];
    let mut tris = soup(300, 0.05, 8);
    tris.insert(7, t);
    tris.push(t);
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    let c = (t.v[0] + t.v[1] + t.v[2]) / 3.0;
    let ray = Ray::new(c + Vec3::new(0.0, 0.0, 3.0), Vec3::new(0.0, 0.0, -1.0));
    for config in configs() {
        let bvh = Bvh::build(&prims, config);
        let naive = crate::naive::Naive::build(&prims);
        let want = naive.closest_hit(&ray, &mut NoStats);
        assert_eq!(bvh.closest_hit(&ray, &mut NoStats), want, "{config:?}");
    }
}

/// Every bit of a build tree: each node's bounds by `to_bits` (`==` would equate -0.0
/// and +0.0), its kind and its links, and the primitive order.
fn tree_bits(tree: &build::BuildTree) -> (Vec<[u32; 9]>, Vec<u32>) {
    let nodes = tree
        .nodes
        .iter()
        .map(|node| {
            let (kind, a, b) = match *node {
                node::BuildNode::Leaf { first, count, .. } => (u32::MAX, first, count),
                node::BuildNode::Interior {
                    axis, left, right, ..
                } => (u32::from(axis), left, right),
            };
            let bounds = node.bounds();
            let [x0, y0, z0] = bounds.min.to_array().map(f32::to_bits);
            let [x1, y1, z1] = bounds.max.to_array().map(f32::to_bits);
            [x0, y0, z0, x1, y1, z1, kind, a, b]
        })
        .collect();
    (nodes, tree.prim_ids.clone())
}

#[test]
fn parallel_builds_are_the_same_tree_on_any_number_of_threads() {
    let soup = raylab_datasets::resolve("builtin:soup?n=200000&seed=3").unwrap();
    let tri = soup.prims.triangles()[0];
    let scenes = [
        ("soup", soup.prims),
        // No plane separates coincident centroids: every node is halved by id.
        (
            "100k copies of one triangle",
            PrimitiveSet::new(vec![tri; 100_000], vec![]).unwrap(),
        ),
        // Lopsided splits all the way down: no node has two large children, so
        // this is the serial loop alone, whatever the pool.
        ("geometric planes", geometric_planes(250)),
    ];
    for (name, prims) in &scenes {
        for builder in [BvhBuilder::Binned, BvhBuilder::Median, BvhBuilder::Midpoint] {
            let config = BvhConfig {
                builder,
                ..BvhConfig::default()
            };
            let on = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| build::build(prims, &config))
            };
            let one = on(1);
            if prims.len() >= 2 * build::PAR_SUBTREE {
                // The right child's slot is twice the left child's primitives past the
                // root's: both children are large enough to be built by the join.
                let node::BuildNode::Interior { left, right, .. } = one.nodes[0] else {
                    panic!("{name} {builder:?}: the root is a leaf");
                };
                assert_eq!(left, 1, "{name} {builder:?}");
                let low = right as usize / 2;
                assert!(
                    low >= build::PAR_SUBTREE && prims.len() - low >= build::PAR_SUBTREE,
                    "{name} {builder:?}: no join at the root ({low} of {} on the left)",
                    prims.len()
                );
            }
            let want = tree_bits(&one);
            for threads in [2, 3, 8] {
                assert!(
                    tree_bits(&on(threads)) == want,
                    "{name} {builder:?}: {threads} threads build another tree than one"
                );
            }
        }
    }
    // The parallel build is a correct one, too.
    let bvh = Bvh::build(&scenes[0].1, BvhConfig::default());
    check_structure(&bvh);
    assert_matches_naive("soup, parallel", &bvh, &rays_for(&scenes[0].1, 100, 6));
}

#[test]
fn quantized_forms_keep_the_leaves_in_half_the_node_memory_and_test_more_boxes() {
    let prims = PrimitiveSet::new(soup(2000, 0.05, 12), vec![]).unwrap();
    let rays = rays_for(&prims, 200, 6);
    for width in [4, 8] {
        let exact = Bvh::build(
            &prims,
            BvhConfig {
                width,
                ..BvhConfig::default()
            },
        );
        let quantized = Bvh::build(
            &prims,
            BvhConfig {
                width,
                quantized: true,
                ..BvhConfig::default()
            },
        );
        let (e, q) = (exact.info(), quantized.info());
        assert_eq!((e.nodes, e.leaves), (q.nodes, q.leaves), "width {width}");
        let node_bytes = |b: &Bvh<'_>| b.info().bytes - b.blocks().unwrap().bytes() as u64;
        let node_size = (128 * width as u64 / 4, 64 * width as u64 / 4);
        assert_eq!(
            node_bytes(&exact) - node_bytes(&quantized),
            e.nodes * (node_size.0 - node_size.1),
            "width {width}"
        );
        let (mut ce, mut cq) = (Counters::default(), Counters::default());
        for r in &rays {
            assert_eq!(
                exact.closest_hit(r, &mut ce),
                quantized.closest_hit(r, &mut cq)
            );
        }
        // Looser boxes are entered at least as often, never less.
        assert!(cq.nodes_visited >= ce.nodes_visited, "{ce:?} {cq:?}");
    }
}

/// `n` long thin boxes (`length` by `length / 100`, 12 triangles each) at seeded random
/// centres in the unit cube, each turned to a random direction: where axis-aligned boxes
/// bound worst, since a diagonal stick's box is nearly a cube.
fn sticks(n: usize, length: f32, seed: u64) -> Vec<raylab_geom::Triangle> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let mut unit = || Vec3::new(rng.random(), rng.random(), rng.random());
    let mut tris = Vec::new();
    for _ in 0..n {
        let c = unit();
        let d = (unit() - Vec3::splat(0.5)).normalize_or(Vec3::X);
        let (s, t) = d.any_orthonormal_pair();
        let (half, thin) = (d * (length * 0.5), length * 0.005);
        let corner = |i: u32| {
            let f = |bit: u32| if i & bit != 0 { 1.0 } else { -1.0 };
            c + half * f(1) + s * (thin * f(2)) + t * (thin * f(4))
        };
        // The six faces of the box, two triangles each.
        for (a, b, cc, dd) in [
            (0, 1, 3, 2),
            (4, 6, 7, 5),
            (0, 4, 5, 1),
            (2, 3, 7, 6),
            (0, 2, 6, 4),
            (1, 5, 7, 3),
        ] {
            let [a, b, cc, dd] = [a, b, cc, dd].map(corner);
            tris.push(raylab_geom::Triangle::new(a, b, cc));
            tris.push(raylab_geom::Triangle::new(a, cc, dd));
        }
    }
    tris
}

/// Rays that graze `tris`: from far off, aimed at every vertex and at the middle of every
/// edge, and rays lying in each triangle's plane through a vertex: where a bound that
/// rounds inwards would lose the hit the kernel finds.
fn grazing_rays(tris: &[raylab_geom::Triangle], seed: u64) -> Vec<Ray> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let mut rays = Vec::new();
    for t in tris {
        let [a, b, c] = t.v;
        for target in [a, b, c, (a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5] {
            let from = Vec3::new(rng.random(), rng.random(), rng.random()) * 6.0 - 3.0;
            rays.push(Ray::new(from, target - from));
        }
        // Along an edge, in the face's plane, from beyond its end.
        rays.push(Ray::new(a - (b - a), b - a));
        rays.push(Ray::new(c + (c - b) * 2.0, b - c));
    }
    rays.retain(|r| r.validate().is_ok());
    rays
}

fn bounded(prims: &PrimitiveSet, bounds: BoundKind) -> Bvh<'_> {
    Bvh::build(
        prims,
        BvhConfig {
            width: 2,
            bounds,
            ..BvhConfig::default()
        },
    )
}

#[test]
fn bounded_forms_hold_spheres_instances_and_thin_rotated_sticks_exactly() {
    let mut tris = sticks(60, 0.3, 3);
    tris.extend(soup(200, 0.05, 2));
    let prims = PrimitiveSet::new(tris, crate::testing::spheres(40, 4)).unwrap();
    let mut rays = grazing_rays(&prims.triangles()[..120], 9);
    rays.extend(rays_for(&prims, 200, 8));
    for bounds in [BoundKind::Obb, BoundKind::Dop14] {
        for leaf in [1, 4] {
            let bvh = Bvh::build(
                &prims,
                BvhConfig {
                    width: 2,
                    leaf,
                    bounds,
                    ..BvhConfig::default()
                },
            );
            check_structure(&bvh);
            let hits = assert_matches_naive(&format!("{bounds:?} leaf={leaf}"), &bvh, &rays);
            assert!(
                hits > rays.len() / 2,
                "{bounds:?}: {hits} of {}",
                rays.len()
            );
        }
    }
}

#[test]
fn bounded_forms_lose_no_grazing_hit_far_from_the_origin() {
    // Far from the origin the rounding of the ray's projections grows with the
    // coordinates: the pads must grow with them.
    for shift in [1.0e3f32, 1.0e5] {
        let mut tris = sticks(30, 0.3, 5);
        for t in &mut tris {
            for v in &mut t.v {
                *v += Vec3::new(shift, -shift, 0.5 * shift);
            }
        }
        let prims = PrimitiveSet::new(tris, vec![]).unwrap();
        let mut rays = grazing_rays(prims.triangles(), 6);
        for r in &mut rays {
            r.origin += Vec3::new(shift, -shift, 0.5 * shift);
        }
        rays.retain(|r| r.validate().is_ok());
        for bounds in [BoundKind::Obb, BoundKind::Dop14] {
            let bvh = bounded(&prims, bounds);
            check_structure(&bvh);
            assert_matches_naive(&format!("{bounds:?} at {shift}"), &bvh, &rays);
        }
    }
}

#[test]
fn tighter_bounds_test_less_on_thin_rotated_sticks_over_the_same_tree() {
    let prims = PrimitiveSet::new(sticks(400, 0.2, 7), vec![]).unwrap();
    let rays = rays_for(&prims, 400, 3);
    let count = |bvh: &Bvh<'_>| {
        let mut c = Counters::default();
        for r in &rays {
            bvh.closest_hit(r, &mut c);
        }
        c
    };
    let [aabb, obb, dop] = BoundKind::ALL.map(|b| bounded(&prims, b));
    let [ca, co, cd] = [&aabb, &obb, &dop].map(count);
    // A 14-DOP is its node's box cut by four more slab pairs: over the same tree it
    // never enters a node the box form skips.
    assert!(cd.nodes_visited <= ca.nodes_visited, "{cd:?} {ca:?}");
    assert!(cd.prims_tested <= ca.prims_tested, "{cd:?} {ca:?}");
    // A stick's oriented box is the stick itself.
    assert!(co.prims_tested * 2 < ca.prims_tested, "{co:?} {ca:?}");
    // The same tree: node counts and depth agree; the nodes are twice as large.
    let (ia, io, id) = (aabb.info(), obb.info(), dop.info());
    assert_eq!(
        (ia.nodes, ia.leaves, ia.max_depth),
        (io.nodes, io.leaves, io.max_depth)
    );
    assert_eq!(
        (ia.nodes, ia.leaves, ia.max_depth),
        (id.nodes, id.leaves, id.max_depth)
    );
    let overhead = (std::mem::size_of::<Bvh<'_>>() + 4 * prims.len()) as u64;
    assert_eq!(ia.bytes - overhead, 64 * aabb.pairs().len() as u64);
    for bounded in [&io, &id] {
        assert_eq!(bounded.bytes - overhead, 2 * (ia.bytes - overhead));
    }
    assert!(io.sah_cost.unwrap() < ia.sah_cost.unwrap());
    assert_eq!(id.sah_cost, None, "a 14-DOP's area has no closed form");
}

#[test]
fn other_bounds_are_binary_only_and_do_not_refit() {
    let prims = PrimitiveSet::new(soup(50, 0.1, 1), vec![]).unwrap();
    for width in [4, 8] {
        let e = Bvh::try_build(
            &prims,
            BvhConfig {
                width,
                bounds: BoundKind::Obb,
                ..BvhConfig::default()
            },
        )
        .unwrap_err();
        assert!(e.contains("bounds=obb") && e.contains("width=2"), "{e}");
    }
    let e = bounded(&prims, BoundKind::Dop14)
        .refitted(&prims)
        .unwrap_err();
    assert!(e.contains("bounds=aabb"), "{e}");
    assert!(bounded(&prims, BoundKind::Aabb).refitted(&prims).is_ok());
}

/// The binned builder's bins are a bit set of 256 (and a split needs two), so a
/// configuration built in code outside 2..=256 is refused with the reason, not a panic;
/// the other builders ignore `bins`.
#[test]
fn bins_outside_their_range_are_refused() {
    let prims = PrimitiveSet::new(soup(50, 0.1, 1), vec![]).unwrap();
    let with = |builder, bins| {
        Bvh::try_build(
            &prims,
            BvhConfig {
                builder,
                bins,
                ..BvhConfig::default()
            },
        )
    };
    for bins in [0, 1, 257, 10_000] {
        let e = with(BvhBuilder::Binned, bins).unwrap_err();
        assert_eq!(e, format!("bins={bins}: not in 2..=256"));
        assert!(with(BvhBuilder::Median, bins).is_ok());
    }
    for bins in [2, 256] {
        assert!(with(BvhBuilder::Binned, bins).is_ok());
    }
}
