//! Affine transforms of rays, points and normals: what an instance uses to test its
//! object in the object's own frame instead of moving the object into the world.
//!
//! A ray is carried into an object's frame by the inverse transform, its direction not
//! renormalised, so `t` means the same distance along the ray in both frames and a hit
//! found in the object's frame is a hit of the world ray at the same `t`. Points go back
//! by the transform, normals by its inverse transpose (Pharr, Jakob & Humphreys,
//! *Physically Based Rendering*, 4th ed., sec. 3.10.3).

use crate::{Aabb, DVec3, Ray, Vec3};
use glam::{Affine3A, DAffine3, Mat3A, Quat};

/// An invertible affine map from an object's frame to the world, with its inverse and
/// its normal matrix computed once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    to_world: Affine3A,
    to_local: Affine3A,
    /// Inverse transpose of the linear part: carries normals to the world.
    normals: Mat3A,
}

/// Why a matrix cannot place an object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the transform is not finite and invertible")]
pub struct TransformError;

impl Transform {
    /// The identity.
    pub const IDENTITY: Self = Self {
        to_world: Affine3A::IDENTITY,
        to_local: Affine3A::IDENTITY,
        normals: Mat3A::IDENTITY,
    };

    /// The map `to_world`, refused when it or its inverse is not finite.
    pub fn new(to_world: Affine3A) -> Result<Self, TransformError> {
        let det = to_world.matrix3.determinant();
        if !to_world.is_finite() || det == 0.0 || !det.is_finite() {
            return Err(TransformError);
        }
        let to_local = to_world.inverse();
        if !to_local.is_finite() {
            return Err(TransformError);
        }
        Ok(Self {
            to_world,
            to_local,
            normals: to_local.matrix3.transpose(),
        })
    }

    /// `translate · rotate · scale`, with `rotate_deg` rotations about x, then y, then z:
    /// what a scene file's `[[mesh]]` and `[[instance]]` tables mean by a placement.
    pub fn placement(
        translate: Vec3,
        rotate_deg: Vec3,
        scale: Vec3,
    ) -> Result<Self, TransformError> {
        let rotation = Quat::from_euler(
            glam::EulerRot::ZYX,
            rotate_deg.z.to_radians(),
            rotate_deg.y.to_radians(),
            rotate_deg.x.to_radians(),
        );
        Self::new(Affine3A::from_scale_rotation_translation(
            scale, rotation, translate,
        ))
    }

    /// The map from the object's frame to the world.
    pub fn to_world(&self) -> &Affine3A {
        &self.to_world
    }

    /// `self` after `inner`: an object placed by `inner` inside an object placed by
    /// `self`.
    pub fn then(&self, inner: &Transform) -> Result<Self, TransformError> {
        Self::new(self.to_world * inner.to_world)
    }

    /// True when the map mirrors (negative determinant), which reverses triangle winding.
    pub fn mirrors(&self) -> bool {
        self.to_world.matrix3.determinant() < 0.0
    }

    /// True when the map scales every direction by the same factor (rotation, mirror,
    /// translation and one scale), so that it takes spheres to spheres; the factor.
    pub fn uniform_scale(&self) -> Option<f32> {
        let m = self.to_world.matrix3;
        let lengths = [m.x_axis, m.y_axis, m.z_axis].map(|c| c.length());
        let dots = [
            m.x_axis.dot(m.y_axis),
            m.y_axis.dot(m.z_axis),
            m.z_axis.dot(m.x_axis),
        ];
        let s = lengths[0];
        let tol = 1e-5 * s * s;
        (lengths.iter().all(|l| (l - s).abs() <= 1e-5 * s) && dots.iter().all(|d| d.abs() <= tol))
            .then_some(s)
    }

    /// The world ray carried into the object's frame: origin and direction by the
    /// inverse, the interval kept, the direction not renormalised.
    #[inline]
    pub fn ray_to_local(&self, ray: &Ray) -> Ray {
        ray.transformed(&self.to_local)
    }

    /// A point of the object's frame in the world.
    #[inline]
    pub fn point_to_world(&self, p: Vec3) -> Vec3 {
        self.to_world.transform_point3(p)
    }

    /// A point of the world in the object's frame.
    #[inline]
    pub fn point_to_local(&self, p: Vec3) -> Vec3 {
        self.to_local.transform_point3(p)
    }

    /// A normal of the object's frame in the world, by the inverse transpose; not
    /// normalised.
    #[inline]
    pub fn normal_to_world(&self, n: Vec3) -> Vec3 {
        Vec3::from(self.normals * glam::Vec3A::from(n))
    }

    /// A box in the world that holds the object's box `local` mapped by the transform:
    /// the eight corners mapped in f64, their box rounded outwards to f32 and grown by
    /// [`BOUNDS_PAD`] of its size and distance from the origin, so that a hit found in
    /// the object's frame lies inside it although the ray was carried there in f32.
    pub fn bounds_to_world(&self, local: &Aabb) -> Aabb {
        if local.is_empty() {
            return Aabb::EMPTY;
        }
        let m = DAffine3::from_mat3_translation(
            glam::DMat3::from_cols(
                self.to_world.matrix3.x_axis.as_dvec3(),
                self.to_world.matrix3.y_axis.as_dvec3(),
                self.to_world.matrix3.z_axis.as_dvec3(),
            ),
            self.to_world.translation.as_dvec3(),
        );
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for i in 0..8 {
            let pick = |bit: usize, a: f32, b: f32| if i & bit == 0 { a } else { b } as f64;
            let c = DVec3::new(
                pick(1, local.min.x, local.max.x),
                pick(2, local.min.y, local.max.y),
                pick(4, local.min.z, local.max.z),
            );
            let w = m.transform_point3(c);
            lo = lo.min(w);
            hi = hi.max(w);
        }
        let pad = BOUNDS_PAD * ((hi - lo).max_element() + lo.abs().max(hi.abs()).max_element());
        let down = |x: f64| crate::float::round_down(x - pad);
        let up = |x: f64| crate::float::round_up(x + pad);
        Aabb::new(
            Vec3::new(down(lo.x), down(lo.y), down(lo.z)),
            Vec3::new(up(hi.x), up(hi.y), up(hi.z)),
        )
    }
}

/// How much a world box of an instance is grown, relative to its size plus its distance
/// from the origin. A hit found in the object's frame is exact for the ray carried
/// there, which is off the world ray by the rounding of one affine map in f32: a few
/// units of 2^-24 of the coordinates involved, times the map's condition number. 2^-14
/// covers maps with a condition number up to about 100 for rays that start and travel
/// within a few box sizes of the box; a hit outside the box is never reported (the
/// instance clips its search to the box), so a larger error loses a hit at the box's
/// edge but never makes two structures disagree.
pub const BOUNDS_PAD: f64 = 1.0 / 16384.0;

impl Ray {
    /// The ray mapped by `m`: origin as a point, direction as a vector, not
    /// renormalised, with `tmin` and `tmax` kept, so a hit at `t` of the mapped ray is
    /// a hit at `t` of this one.
    #[inline]
    pub fn transformed(&self, m: &Affine3A) -> Ray {
        Ray {
            origin: m.transform_point3(self.origin),
            dir: m.transform_vector3(self.dir),
            tmin: self.tmin,
            tmax: self.tmax,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_keep_t_and_points_and_normals_come_back() {
        let xf = Transform::placement(
            Vec3::new(3.0, -2.0, 1.0),
            Vec3::new(10.0, 20.0, 30.0),
            Vec3::new(2.0, 0.5, 3.0),
        )
        .unwrap();
        let ray = Ray::segment(
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(0.2, -1.0, 0.4),
            0.5,
            9.0,
        );
        let local = xf.ray_to_local(&ray);
        assert_eq!((local.tmin, local.tmax), (0.5, 9.0));
        for t in [0.5f32, 2.0, 7.5] {
            let back = xf.point_to_world(local.at(t));
            assert!(
                (back - ray.at(t)).length() < 1e-5,
                "t = {t}: {back} vs {}",
                ray.at(t)
            );
        }
        // A normal stays perpendicular to every tangent mapped by the same transform.
        let n = Vec3::new(1.0, 1.0, 0.0);
        let tangent = Vec3::new(1.0, -1.0, 5.0);
        let wn = xf.normal_to_world(n);
        let wt = xf.to_world().transform_vector3(tangent);
        assert!(wn.dot(wt).abs() < 1e-5 * wn.length() * wt.length());
        assert!(xf.uniform_scale().is_none());
        let similar =
            Transform::placement(Vec3::ONE, Vec3::new(0.0, 45.0, 0.0), Vec3::splat(2.0)).unwrap();
        assert!((similar.uniform_scale().unwrap() - 2.0).abs() < 1e-6);
    }

    #[test]
    fn singular_or_non_finite_maps_are_refused() {
        assert_eq!(
            Transform::placement(Vec3::ZERO, Vec3::ZERO, Vec3::new(1.0, 0.0, 1.0)),
            Err(TransformError)
        );
        assert!(Transform::new(Affine3A::from_translation(Vec3::new(f32::NAN, 0.0, 0.0))).is_err());
        let mirror = Transform::placement(Vec3::ZERO, Vec3::ZERO, Vec3::new(-1.0, 1.0, 1.0));
        assert!(mirror.unwrap().mirrors());
    }

    #[test]
    fn world_bounds_hold_every_mapped_point() {
        let xf = Transform::placement(
            Vec3::new(1e3, 0.0, -5.0),
            Vec3::new(33.0, -71.0, 12.0),
            Vec3::new(0.3, 4.0, 1.0),
        )
        .unwrap();
        let local = Aabb::new(Vec3::new(-1.0, -2.0, -0.5), Vec3::new(1.0, 0.5, 2.0));
        let world = xf.bounds_to_world(&local);
        for i in 0..=10 {
            for j in 0..=10 {
                for k in 0..=10 {
                    let f = Vec3::new(i as f32, j as f32, k as f32) / 10.0;
                    let p = local.min + (local.max - local.min) * f;
                    assert!(world.contains(xf.point_to_world(p)));
                }
            }
        }
    }
}
