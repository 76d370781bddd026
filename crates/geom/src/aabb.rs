//! Axis-aligned boxes and the robust ray/box slab test.

use crate::float::gamma;
use crate::ray::Ray;
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// An axis-aligned box. The empty box has `min = +∞`, `max = −∞`, so that growing it by
/// any point gives that point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Aabb {
    /// The box that contains nothing.
    pub const EMPTY: Self = Self {
        min: Vec3::INFINITY,
        max: Vec3::NEG_INFINITY,
    };

    /// The box with the given corners.
    #[inline]
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }

    /// The smallest box holding every point.
    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Self {
        points.into_iter().fold(Self::EMPTY, |b, p| b.grow(p))
    }

    /// This box grown to hold `p`.
    #[inline]
    pub fn grow(self, p: Vec3) -> Self {
        Self {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// The smallest box holding both.
    #[inline]
    pub fn union(self, other: Self) -> Self {
        Self {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// The overlap of both boxes (empty when they are disjoint).
    #[inline]
    pub fn intersection(self, other: Self) -> Self {
        Self {
            min: self.min.max(other.min),
            max: self.max.min(other.max),
        }
    }

    /// The two halves of the box at or below and at or above the plane `axis = pos`.
    #[inline]
    pub fn split_at(&self, axis: usize, pos: f32) -> (Self, Self) {
        let (mut below, mut above) = (*self, *self);
        below.max[axis] = pos;
        above.min[axis] = pos;
        (below, above)
    }

    /// True when the box holds no point.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// Extent on each axis (negative for the empty box).
    #[inline]
    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }

    #[inline]
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// Surface area; 0 for the empty box, so it weighs nothing in SAH sums.
    #[inline]
    pub fn surface_area(&self) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let e = self.extent();
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }

    /// Index of the longest axis (0, 1 or 2; the first on ties).
    #[inline]
    pub fn longest_axis(&self) -> usize {
        let e = self.extent();
        if e.x >= e.y && e.x >= e.z {
            0
        } else if e.y >= e.z {
            1
        } else {
            2
        }
    }

    /// Whether `p` lies in the closed box.
    #[inline]
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// The slab test: the parametric interval `[t_enter, t_exit]` of the ray inside the
    /// closed box, clipped to `[tmin, tmax]`, or `None` when there is none.
    #[inline]
    pub fn intersect(&self, ray: &RayBoxTest, tmin: f32, tmax: f32) -> Option<(f32, f32)> {
        ray.intersect(self, tmin, tmax)
    }
}

/// A ray prepared for many box tests: the reciprocal direction and the per-axis sign
/// that picks the near and far planes (Williams et al. 2005).
///
/// Robustness (Ize 2013, "Robust BVH Ray Traversal"): a zero direction component gives
/// an infinite reciprocal; when the origin lies exactly on that slab's plane the product
/// is `0·∞ = NaN`, and `f32::max`/`f32::min` (which return the non-NaN operand) drop it,
/// so a ray parallel to a face and lying in it counts as inside that slab. The far
/// distances are scaled by `1 + 2γ(3)` so that rounding never makes a box that the ray
/// crosses look missed.
#[derive(Clone, Copy, Debug)]
pub struct RayBoxTest {
    origin: Vec3,
    inv_dir: Vec3,
    neg: [bool; 3],
}

/// Conservative widening of the exit distance, Ize 2013 / pbrt-v4 `Bounds3::IntersectP`;
/// the BVH's lane-parallel slab tests use it too, so that they compute the same intervals.
pub const FAR_SCALE: f32 = 1.0 + 2.0 * gamma(3);

impl RayBoxTest {
    /// Precomputes the reciprocal direction of `ray`.
    #[inline]
    pub fn new(ray: &Ray) -> Self {
        let inv_dir = ray.dir.recip();
        Self {
            origin: ray.origin,
            inv_dir,
            neg: [
                inv_dir.x.is_sign_negative(),
                inv_dir.y.is_sign_negative(),
                inv_dir.z.is_sign_negative(),
            ],
        }
    }

    /// The reciprocal direction, `±∞` on zero components.
    #[inline]
    pub fn inv_dir(&self) -> Vec3 {
        self.inv_dir
    }

    /// Whether each direction component is negative (including `-0.0`).
    #[inline]
    pub fn neg(&self) -> [bool; 3] {
        self.neg
    }

    #[inline]
    pub fn intersect(&self, b: &Aabb, tmin: f32, tmax: f32) -> Option<(f32, f32)> {
        let (mut t0, mut t1) = (tmin, tmax);
        for axis in 0..3 {
            let (near, far) = if self.neg[axis] {
                (b.max[axis], b.min[axis])
            } else {
                (b.min[axis], b.max[axis])
            };
            let o = self.origin[axis];
            let inv = self.inv_dir[axis];
            let t_near = (near - o) * inv;
            let t_far = (far - o) * inv * FAR_SCALE;
            t0 = t0.max(t_near);
            t1 = t1.min(t_far);
        }
        (t0 <= t1).then_some((t0, t1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Aabb {
        Aabb::new(Vec3::ZERO, Vec3::ONE)
    }

    fn hit(b: &Aabb, o: Vec3, d: Vec3) -> Option<(f32, f32)> {
        let r = Ray::new(o, d);
        b.intersect(&RayBoxTest::new(&r), r.tmin, r.tmax)
    }

    #[test]
    fn ray_through_centre_enters_and_exits() {
        let (t0, t1) = hit(&unit(), Vec3::new(-1.0, 0.5, 0.5), Vec3::X).unwrap();
        assert_eq!(t0, 1.0);
        assert!((2.0..2.0001).contains(&t1));
    }

    #[test]
    fn t_is_in_units_of_an_unnormalised_direction() {
        let (t0, _) = hit(&unit(), Vec3::new(-1.0, 0.5, 0.5), Vec3::X * 4.0).unwrap();
        assert_eq!(t0, 0.25);
    }

    #[test]
    fn axis_parallel_rays_inside_and_outside_the_slab() {
        assert!(hit(&unit(), Vec3::new(-1.0, 0.5, 0.5), Vec3::X).is_some());
        assert!(hit(&unit(), Vec3::new(-1.0, 1.5, 0.5), Vec3::X).is_none());
        assert!(hit(&unit(), Vec3::new(-1.0, -0.5, 0.5), Vec3::X).is_none());
        assert!(hit(&unit(), Vec3::new(0.5, 0.5, 5.0), -Vec3::Z).is_some());
    }

    #[test]
    fn ray_lying_in_a_face_plane_counts_as_inside() {
        // y = 0 is the box's lower face; dir.y = 0 makes (0 - 0) * inf = NaN.
        for y in [0.0f32, 1.0] {
            for d in [Vec3::X, -Vec3::X, Vec3::new(1.0, -0.0, 0.0)] {
                let o = Vec3::new(if d.x > 0.0 { -1.0 } else { 2.0 }, y, 0.5);
                assert!(hit(&unit(), o, d).is_some(), "y={y} d={d}");
            }
        }
        // Along an edge: both y and z are on faces.
        assert!(hit(&unit(), Vec3::new(-1.0, 0.0, 1.0), Vec3::X).is_some());
    }

    #[test]
    fn origin_on_a_face_or_inside() {
        let (t0, t1) = hit(&unit(), Vec3::new(0.0, 0.5, 0.5), Vec3::X).unwrap();
        assert_eq!(t0, 0.0);
        assert!(t1 >= 1.0);
        let (t0, _) = hit(&unit(), Vec3::splat(0.5), Vec3::new(0.3, -0.2, 0.9)).unwrap();
        assert_eq!(t0, 0.0, "inside: the interval starts at tmin");
        assert!(
            hit(&unit(), Vec3::new(0.0, 0.5, 0.5), -Vec3::X).is_some(),
            "leaving through the face it starts on"
        );
    }

    #[test]
    fn respects_the_ray_interval() {
        let r = Ray::segment(Vec3::new(-1.0, 0.5, 0.5), Vec3::X, 0.0, 0.5);
        assert!(
            unit()
                .intersect(&RayBoxTest::new(&r), r.tmin, r.tmax)
                .is_none()
        );
        let r = Ray::segment(Vec3::new(-1.0, 0.5, 0.5), Vec3::X, 3.0, 4.0);
        assert!(
            unit()
                .intersect(&RayBoxTest::new(&r), r.tmin, r.tmax)
                .is_none()
        );
    }

    #[test]
    fn flat_box_is_hit() {
        let flat = Aabb::new(Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 1.0, 0.0));
        assert!(hit(&flat, Vec3::new(0.5, 0.5, 1.0), -Vec3::Z).is_some());
        assert!(hit(&flat, Vec3::new(0.5, 0.5, 1.0), Vec3::new(0.1, 0.2, -1.0)).is_some());
    }

    #[test]
    fn empty_box_is_never_hit() {
        assert!(hit(&Aabb::EMPTY, Vec3::ZERO, Vec3::X).is_none());
        assert!(hit(&Aabb::EMPTY, Vec3::ZERO, Vec3::new(0.0, 0.0, 1.0)).is_none());
    }

    #[test]
    fn far_from_origin_box_is_not_missed_by_rounding() {
        // A thin box crossed at a steep angle far from the origin: exit and entry are
        // nearly equal and rounding alone could order them wrongly without the scaling.
        let c = Vec3::splat(1.0e5);
        let b = Aabb::new(c, c + Vec3::new(1e-2, 1e-2, 1e-2));
        let o = Vec3::ZERO;
        let d = (b.center() - o) * 1.0;
        assert!(hit(&b, o, d).is_some());
    }

    #[test]
    fn surface_area_and_axes() {
        assert_eq!(unit().surface_area(), 6.0);
        assert_eq!(Aabb::EMPTY.surface_area(), 0.0);
        assert_eq!(
            Aabb::new(Vec3::ZERO, Vec3::new(1.0, 3.0, 2.0)).longest_axis(),
            1
        );
        assert!(Aabb::EMPTY.is_empty());
        assert!(!Aabb::from_points([Vec3::ONE]).is_empty());
    }
}
