//! Exact bounds of a triangle clipped to a box, for the k-d tree's perfect splits
//! (Havran 2000; Wald & Havran 2006, their "perfect splits"): split candidates come from the
//! part of each triangle inside the node, not from its bounds. pbrt-v3's k-d tree does
//! not clip; it splits on unclipped bounds.

use crate::{Aabb, DVec3, Triangle};
use smallvec::SmallVec;

/// The polygon being clipped, on the stack: a plane adds at most one vertex to a convex
/// polygon, so a triangle cut by the six planes of a box has at most 3 + 6. The computed
/// polygon is convex only up to rounding, so the bound is not taken on trust: a vertex
/// past it goes to the heap.
type Polygon = SmallVec<[DVec3; 9]>;

/// The bounds of `tri ∩ clip`: Sutherland–Hodgman against the six planes in f64, the
/// result rounded outwards to f32 and kept inside `clip`. Empty when they do not meet.
pub fn clip_triangle_bounds(tri: &Triangle, clip: &Aabb) -> Aabb {
    let mut first = Polygon::new();
    let mut second = Polygon::new();
    match clip_to_box(tri, clip, &mut first, &mut second) {
        Clipped::Inside => tri.bounds(),
        Clipped::Outside => Aabb::EMPTY,
        Clipped::Cut(poly) => {
            let (lo, hi) = poly
                .iter()
                .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(*p), hi.max(*p))
                });
            rounded_outwards(lo, hi).intersection(*clip)
        }
    }
}

/// The bounds of `tri ∩ cell` on each side of the plane `axis = pos`: what
/// [`clip_triangle_bounds`] gives for the cell's part at or below the plane and for its
/// part at or above it, from one clip to the cell. The k-d build calls it for every
/// primitive a split plane cuts, which is why the work shared by the two sides is done
/// once.
pub fn split_triangle_bounds(tri: &Triangle, cell: &Aabb, axis: usize, pos: f32) -> [Aabb; 2] {
    let mut first = Polygon::new();
    let mut second = Polygon::new();
    let poly: &[DVec3] = match clip_to_box(tri, cell, &mut first, &mut second) {
        Clipped::Outside => return [Aabb::EMPTY; 2],
        Clipped::Inside => {
            first.clear();
            first.extend(tri.v.iter().map(|p| p.as_dvec3()));
            &first
        }
        Clipped::Cut(poly) => poly,
    };
    // The last clip of each side, done for both at once: a vertex counts for the side
    // it lies on (both, if in the plane), and an edge crossing the plane strictly adds
    // the same crossing point to both, as a clip by each side's plane would.
    let plane = pos as f64;
    let mut sides = [(DVec3::INFINITY, DVec3::NEG_INFINITY); 2];
    let mut add = |side: usize, p: DVec3| {
        let (lo, hi) = &mut sides[side];
        *lo = lo.min(p);
        *hi = hi.max(p);
    };
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        if a[axis] <= plane {
            add(0, a);
        }
        if a[axis] >= plane {
            add(1, a);
        }
        if (a[axis] < plane && b[axis] > plane) || (a[axis] > plane && b[axis] < plane) {
            let p = crossing(a, b, axis, plane);
            add(0, p);
            add(1, p);
        }
    }
    let (below, above) = cell.split_at(axis, pos);
    [(sides[0], below), (sides[1], above)].map(|((lo, hi), child)| {
        if lo.x > hi.x {
            Aabb::EMPTY
        } else {
            rounded_outwards(lo, hi).intersection(child)
        }
    })
}

/// The polygon `tri ∩ clip`, or why there is none to compute.
enum Clipped<'a> {
    /// The triangle lies inside the box: the polygon is the triangle.
    Inside,
    /// They do not meet.
    Outside,
    Cut(&'a Polygon),
}

/// Clips `tri` to the planes of `clip` that cut it, using the two buffers in turn.
fn clip_to_box<'a>(
    tri: &Triangle,
    clip: &Aabb,
    first: &'a mut Polygon,
    second: &'a mut Polygon,
) -> Clipped<'a> {
    let tb = tri.bounds();
    if tb.intersection(*clip).is_empty() {
        return Clipped::Outside;
    }
    if clip.contains(tb.min) && clip.contains(tb.max) {
        return Clipped::Inside;
    }
    first.clear();
    first.extend(tri.v.iter().map(|p| p.as_dvec3()));
    // Swapping the references, not the 200-byte inline buffers, after each plane.
    let (mut poly, mut next) = (first, second);
    for axis in 0..3 {
        // A plane that no vertex of the triangle lies beyond cannot cut it, and a k-d
        // cell's straddler crosses one or two of the six, so the others are skipped
        // rather than copied through.
        for (plane, keep_above, cuts) in [
            (clip.min[axis] as f64, true, tb.min[axis] < clip.min[axis]),
            (clip.max[axis] as f64, false, tb.max[axis] > clip.max[axis]),
        ] {
            if !cuts {
                continue;
            }
            next.clear();
            let inside = |p: &DVec3| {
                if keep_above {
                    p[axis] >= plane
                } else {
                    p[axis] <= plane
                }
            };
            for i in 0..poly.len() {
                let a = poly[i];
                let b = poly[(i + 1) % poly.len()];
                let (ia, ib) = (inside(&a), inside(&b));
                if ia {
                    next.push(a);
                }
                if ia != ib {
                    next.push(crossing(a, b, axis, plane));
                }
            }
            std::mem::swap(&mut poly, &mut next);
            if poly.is_empty() {
                return Clipped::Outside;
            }
        }
    }
    Clipped::Cut(poly)
}

/// Where the edge `a`–`b` meets the plane `axis = plane`, put exactly in the plane.
#[inline]
fn crossing(a: DVec3, b: DVec3, axis: usize, plane: f64) -> DVec3 {
    let s = (plane - a[axis]) / (b[axis] - a[axis]);
    let mut p = a + (b - a) * s;
    p[axis] = plane;
    p
}

/// The f32 box around the f64 one.
fn rounded_outwards(lo: DVec3, hi: DVec3) -> Aabb {
    let (down, up) = (crate::float::round_down, crate::float::round_up);
    Aabb::new(
        glam::Vec3::new(down(lo.x), down(lo.y), down(lo.z)),
        glam::Vec3::new(up(hi.x), up(hi.y), up(hi.z)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use proptest::prelude::*;

    fn unit() -> Aabb {
        Aabb::new(Vec3::ZERO, Vec3::ONE)
    }

    #[test]
    fn inside_triangle_keeps_its_bounds() {
        let t = Triangle::new(
            Vec3::splat(0.1),
            Vec3::new(0.9, 0.1, 0.2),
            Vec3::new(0.5, 0.8, 0.3),
        );
        assert_eq!(clip_triangle_bounds(&t, &unit()), t.bounds());
    }

    #[test]
    fn disjoint_triangle_is_empty() {
        let t = Triangle::new(
            Vec3::splat(2.0),
            Vec3::new(3.0, 2.0, 2.0),
            Vec3::new(2.0, 3.0, 2.0),
        );
        assert!(clip_triangle_bounds(&t, &unit()).is_empty());
        // Bounds overlap the box but the triangle itself passes outside its corner.
        let t = Triangle::new(
            Vec3::new(0.5, 2.0, 0.5),
            Vec3::new(2.0, 0.5, 0.5),
            Vec3::new(2.0, 2.0, 0.5),
        );
        assert!(!t.bounds().intersection(unit()).is_empty());
        assert!(clip_triangle_bounds(&t, &unit()).is_empty());
    }

    #[test]
    fn straddling_triangle_is_cut_exactly() {
        // The triangle (0,0)-(2,0)-(0,2) at z=0.5: inside the unit box it is the whole
        // unit square's lower-left half plus more; clipped bounds are the full [0,1]².
        let t = Triangle::new(
            Vec3::new(0.0, 0.0, 0.5),
            Vec3::new(2.0, 0.0, 0.5),
            Vec3::new(0.0, 2.0, 0.5),
        );
        let b = clip_triangle_bounds(&t, &unit());
        assert_eq!(
            b,
            Aabb::new(Vec3::new(0.0, 0.0, 0.5), Vec3::new(1.0, 1.0, 0.5))
        );
        // A thin sliver crossing x = 1 only near y = 0: clipped y range shrinks.
        let t = Triangle::new(
            Vec3::new(0.5, 0.0, 0.5),
            Vec3::new(1.5, 0.0, 0.5),
            Vec3::new(1.5, 1.0, 0.5),
        );
        let b = clip_triangle_bounds(&t, &unit());
        assert_eq!(b.max.x, 1.0);
        assert!((b.max.y - 0.5).abs() < 1e-6, "{b:?}");
        assert!(b.min.x == 0.5 && b.min.y == 0.0);
    }

    #[test]
    fn clipped_bounds_contain_every_point_of_the_triangle_in_the_box() {
        let t = Triangle::new(
            Vec3::new(-0.3, 0.2, 0.1),
            Vec3::new(1.7, 0.4, 0.9),
            Vec3::new(0.6, 1.9, -0.4),
        );
        let clip = Aabb::new(Vec3::splat(0.0), Vec3::splat(1.0));
        let b = clip_triangle_bounds(&t, &clip);
        for i in 0..=50 {
            for j in 0..=(50 - i) {
                let p = t.point(i as f32 / 50.0, j as f32 / 50.0);
                if clip.contains(p) {
                    assert!(b.contains(p), "{p} outside {b:?}");
                }
            }
        }
    }

    /// Coordinates that make edges pass through box corners and lie in box planes: a few
    /// shared values (signed zeros among them), and any value in the box's range.
    fn coord() -> impl Strategy<Value = f32> {
        prop_oneof![
            Just(0.0f32),
            Just(-0.0),
            Just(0.1),
            Just(0.3),
            Just(1.0),
            -0.5f32..1.5,
        ]
    }

    fn point() -> impl Strategy<Value = Vec3> {
        [coord(), coord(), coord()].prop_map(Vec3::from_array)
    }

    /// `got`, the computed bounds of `tri ∩ clip`, lies inside both boxes and holds every
    /// point of the triangle in `clip` (sampled in f64, so that the points are on it).
    fn conservative_and_inside(
        tri: &Triangle,
        clip: &Aabb,
        got: &Aabb,
    ) -> Result<(), TestCaseError> {
        if !got.is_empty() {
            let outer = clip.intersection(tri.bounds());
            prop_assert!(got.min.cmpge(outer.min).all() && got.max.cmple(outer.max).all());
        }
        let [a, b, c] = tri.v.map(|v| v.as_dvec3());
        let inside =
            |b: &Aabb, x: DVec3| x.cmpge(b.min.as_dvec3()).all() && x.cmple(b.max.as_dvec3()).all();
        for i in 0..=16 {
            for j in 0..=(16 - i) {
                let x = a + (b - a) * (i as f64 / 16.0) + (c - a) * (j as f64 / 16.0);
                if inside(clip, x) {
                    prop_assert!(inside(got, x), "{x} outside {got:?}");
                }
            }
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 4096,
            rng_seed: proptest::test_runner::RngSeed::Fixed(2026),
            ..ProptestConfig::default()
        })]
        /// The bounds hold every point of the triangle inside the box, and lie inside
        /// both the box and the triangle's own bounds.
        #[test]
        fn clipped_bounds_are_conservative_and_inside_both_boxes(
            a in point(),
            b in point(),
            c in point(),
            p in point(),
            q in point(),
        ) {
            let tri = Triangle::new(a, b, c);
            let clip = Aabb::new(p.min(q), p.max(q));
            conservative_and_inside(&tri, &clip, &clip_triangle_bounds(&tri, &clip))?;
        }

        /// Splitting the clipped polygon at a plane gives each half of the box what a
        /// clip to that half gives, but for the rounding of the planes' other order:
        /// bounds that hold every point of the triangle in the half, lie inside it, and
        /// differ from the clip's by a few ulps at most.
        #[test]
        fn split_bounds_are_the_clipped_bounds_of_each_half(
            a in point(),
            b in point(),
            c in point(),
            p in point(),
            q in point(),
            axis in 0usize..3,
            at in 0.0f32..=1.0,
        ) {
            let tri = Triangle::new(a, b, c);
            let cell = Aabb::new(p.min(q), p.max(q));
            let pos = cell.min[axis] + (cell.max[axis] - cell.min[axis]) * at;
            let (below, above) = cell.split_at(axis, pos);
            let halves = split_triangle_bounds(&tri, &cell, axis, pos);
            for (got, half) in halves.into_iter().zip([below, above]) {
                let want = clip_triangle_bounds(&tri, &half);
                prop_assert_eq!(got.is_empty(), want.is_empty(), "{:?} {:?}", got, want);
                conservative_and_inside(&tri, &half, &got)?;
                if got.is_empty() {
                    continue;
                }
                let ulps = |x: f32, y: f32| (x.to_bits() as i64 - y.to_bits() as i64).abs();
                for i in 0..3 {
                    for (x, y) in [(got.min[i], want.min[i]), (got.max[i], want.max[i])] {
                        prop_assert!(x == y || ulps(x, y) <= 4, "{:?} against {:?}", got, want);
                    }
                }
            }
        }
    }
}
