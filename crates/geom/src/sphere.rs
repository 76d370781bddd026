//! The ray/sphere kernel in its numerically careful form.

use crate::aabb::Aabb;
use crate::ray::Ray;
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// A sphere by centre and radius.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sphere {
    pub center: Vec3,
    /// Radius (> 0 for a sphere that can be hit).
    pub radius: f32,
}

impl Sphere {
    /// The sphere with the given centre and radius.
    #[inline]
    pub fn new(center: Vec3, radius: f32) -> Self {
        Self { center, radius }
    }

    /// The tightest f32 box containing the exact sphere: `centre ± radius` is formed in
    /// f64 and rounded outwards. Rounded to nearest in f32, a radius below half an ulp of
    /// the centre vanished, and a box-culling structure missed a sphere that the kernel
    /// (which works on differences) hits: found by the stress suite at 1e4 from the origin.
    #[inline]
    pub fn bounds(&self) -> Aabb {
        let r = self.radius as f64;
        let down = |c: f32| crate::float::round_down(c as f64 - r);
        let up = |c: f32| crate::float::round_up(c as f64 + r);
        Aabb::new(self.center.map(down), self.center.map(up))
    }

    /// Outward unit normal at a point on the surface.
    #[inline]
    pub fn normal_at(&self, p: Vec3) -> Vec3 {
        (p - self.center) / self.radius
    }

    /// A point near the surface moved onto it, which removes most of the error of
    /// `o + t·d` before an offset is applied (pbrt-v4 `Sphere::Intersect`).
    #[inline]
    pub fn reproject(&self, p: Vec3) -> Vec3 {
        let off = p - self.center;
        let len = off.length();
        if len == 0.0 {
            p
        } else {
            self.center + off * (self.radius / len)
        }
    }

    /// The nearest `t` in `(tmin, tmax)` where the ray meets the sphere.
    ///
    /// Follows Haines et al., "Precision Improvements for Ray/Sphere Intersection" (Ray
    /// Tracing Gems ch. 7): the discriminant is formed from the distance of the centre to
    /// the ray line (no catastrophic cancellation for distant or small spheres), and the
    /// roots come from the stable pair `c/q`, `q/a`.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<f32> {
        let f = ray.origin - self.center;
        let d = ray.dir;
        let a = d.dot(d);
        let b = -f.dot(d);
        let r2 = self.radius * self.radius;
        let l = f + d * (b / a);
        let disc = r2 - l.dot(l);
        // Tangent rays (disc = 0) and zero-radius spheres count as misses; with disc > 0
        // the stable root q is never 0.
        if !(disc > 0.0) {
            return None;
        }
        let c = f.dot(f) - r2;
        let q = b + (a * disc).sqrt().copysign(b);
        let (t0, t1) = {
            let (x, y) = (c / q, q / a);
            if x <= y { (x, y) } else { (y, x) }
        };
        if ray.contains(t0) {
            Some(t0)
        } else if ray.contains(t1) {
            Some(t1)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_contain_a_sphere_smaller_than_an_ulp_of_its_centre() {
        let s = Sphere::new(Vec3::new(1e4, -6000.0, 3500.0), 5e-5);
        let b = s.bounds();
        for axis in 0..3 {
            assert!((b.min[axis] as f64) <= s.center[axis] as f64 - 5e-5);
            assert!((b.max[axis] as f64) >= s.center[axis] as f64 + 5e-5);
        }
        // Representable bounds stay exact.
        let unit = Sphere::new(Vec3::new(0.0, 0.0, 5.0), 1.0).bounds();
        assert_eq!(
            unit,
            Aabb::new(Vec3::new(-1.0, -1.0, 4.0), Vec3::new(1.0, 1.0, 6.0))
        );
    }

    #[test]
    fn hits_front_then_back_from_inside() {
        let s = Sphere::new(Vec3::ZERO, 1.0);
        let t = s
            .intersect(&Ray::new(Vec3::new(0.0, 0.0, -3.0), Vec3::Z))
            .unwrap();
        assert!((t - 2.0).abs() < 1e-6);
        let t = s.intersect(&Ray::new(Vec3::ZERO, Vec3::Z)).unwrap();
        assert!((t - 1.0).abs() < 1e-6, "from inside the far root is taken");
        let t = s
            .intersect(&Ray::new(Vec3::new(0.0, 0.0, -3.0), Vec3::Z * 2.0))
            .unwrap();
        assert!((t - 1.0).abs() < 1e-6, "t in units of dir");
    }

    #[test]
    fn misses_and_behind() {
        let s = Sphere::new(Vec3::ZERO, 1.0);
        assert!(
            s.intersect(&Ray::new(Vec3::new(0.0, 2.0, -3.0), Vec3::Z))
                .is_none()
        );
        assert!(
            s.intersect(&Ray::new(Vec3::new(0.0, 0.0, 3.0), Vec3::Z))
                .is_none()
        );
        assert!(
            s.intersect(&Ray::segment(Vec3::new(0.0, 0.0, -3.0), Vec3::Z, 0.0, 1.5))
                .is_none()
        );
    }

    #[test]
    fn small_distant_sphere_is_hit_precisely() {
        // The textbook b² − 4ac cancels catastrophically here; the careful form does not.
        let s = Sphere::new(Vec3::new(0.0, 0.0, 1.0e4), 1.0e-2);
        let t = s.intersect(&Ray::new(Vec3::ZERO, Vec3::Z)).expect("hit");
        assert!(((t - (1.0e4 - 1.0e-2)) / 1.0e4).abs() < 1e-6);
        assert!(
            s.intersect(&Ray::new(Vec3::new(0.0, 0.011, 0.0), Vec3::Z))
                .is_none()
        );
        assert!(
            s.intersect(&Ray::new(Vec3::new(0.0, 0.009, 0.0), Vec3::Z))
                .is_some()
        );
    }

    #[test]
    fn grazing_and_degenerate_never_nan() {
        let s = Sphere::new(Vec3::ZERO, 1.0);
        for y in [1.0f32, 1.0 - 1e-7, 1.0 + 1e-7] {
            if let Some(t) = s.intersect(&Ray::new(Vec3::new(-5.0, y, 0.0), Vec3::X)) {
                assert!(t.is_finite());
            }
        }
        let point = Sphere::new(Vec3::ZERO, 0.0);
        assert!(
            point
                .intersect(&Ray::new(Vec3::new(-1.0, 0.0, 0.0), Vec3::X))
                .is_none()
        );
        assert!(
            s.intersect(&Ray::new(Vec3::new(1.0, 0.0, 0.0), Vec3::Y))
                .is_none(),
            "tangent from the surface"
        );
    }

    #[test]
    fn reproject_lands_on_the_surface() {
        let s = Sphere::new(Vec3::new(1.0, 2.0, 3.0), 2.0);
        let p = s.reproject(Vec3::new(1.0, 2.0, 5.1));
        assert!(((p - s.center).length() - 2.0).abs() < 1e-6);
    }
}
