//! Mirror reflection, Snell refraction and the Schlick approximation of Fresnel's
//! equations: the directions and weights of Whitted's secondary rays.

use glam::Vec3;

/// The mirror direction `r = d − 2(d·n)n` of `d` about the unit normal `n` (either side).
#[inline]
pub fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - 2.0 * d.dot(n) * n
}

/// The refracted direction of the unit direction `d` at a surface with unit normal `n`
/// facing against `d` (`d·n ≤ 0`), where `eta = n₁/n₂` is the ratio of the indices of
/// refraction of the medium left to the medium entered; `None` beyond the critical angle
/// (total internal reflection).
///
/// Snell's law `n₁ sin θ₁ = n₂ sin θ₂` in vector form (de Greve 2006, "Reflections and
/// Refractions in Ray Tracing"): `t = η d + (η cos θ₁ − cos θ₂) n`, with
/// `cos² θ₂ = 1 − η²(1 − cos² θ₁)`; the result has unit length.
#[inline]
pub fn refract(d: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = -d.dot(n);
    let cos2_t = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    if cos2_t < 0.0 {
        return None;
    }
    Some(eta * d + (eta * cos_i - cos2_t.sqrt()) * n)
}

/// The share of light reflected at a dielectric boundary by Schlick's approximation
/// (Schlick 1994, "An Inexpensive BRDF Model for Physically-based Rendering"):
/// `F = F₀ + (1 − F₀)(1 − cos θ)⁵` with `F₀ = ((n₁ − n₂)/(n₁ + n₂))²`.
///
/// `cos_i` is the cosine of the angle of incidence in the medium of index `n1`. Going
/// into a lower index the approximation needs the angle on the low-index side, the
/// transmitted one, and beyond the critical angle everything is reflected and the result
/// is 1 (de Greve 2006, "Reflections and Refractions in Ray Tracing").
pub fn schlick(cos_i: f32, n1: f32, n2: f32) -> f32 {
    let r0 = ((n1 - n2) / (n1 + n2)).powi(2);
    let cos = if n1 > n2 {
        let sin2_t = (n1 / n2).powi(2) * (1.0 - cos_i * cos_i);
        if sin2_t >= 1.0 {
            return 1.0;
        }
        (1.0 - sin2_t).sqrt()
    } else {
        cos_i
    };
    r0 + (1.0 - r0) * (1.0 - cos.clamp(0.0, 1.0)).powi(5)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-6
    }

    #[test]
    fn reflection_mirrors_the_normal_component() {
        let d = Vec3::new(1.0, -1.0, 0.0).normalize();
        assert!(close(
            reflect(d, Vec3::Y),
            Vec3::new(1.0, 1.0, 0.0).normalize()
        ));
        // The side of the normal does not matter.
        assert!(close(reflect(d, -Vec3::Y), reflect(d, Vec3::Y)));
        assert!(close(reflect(-Vec3::Y, Vec3::Y), Vec3::Y));
    }

    #[test]
    fn refraction_obeys_snells_law() {
        for deg in [0.0f32, 10.0, 30.0, 45.0, 60.0, 89.0] {
            let (s, c) = deg.to_radians().sin_cos();
            let d = Vec3::new(s, -c, 0.0);
            let t = refract(d, Vec3::Y, 1.0 / 1.5).unwrap();
            assert!((t.length() - 1.0).abs() < 1e-6, "{deg}°: unit length");
            assert!(t.y < 0.0 && t.z == 0.0, "{deg}°: goes on, in the plane");
            // sin θ₂ = sin θ₁ / 1.5
            assert!(
                (t.x - s / 1.5).abs() < 1e-6,
                "{deg}°: {} vs {}",
                t.x,
                s / 1.5
            );
        }
        let straight = refract(-Vec3::Y, Vec3::Y, 1.0 / 1.5).unwrap();
        assert!(close(straight, -Vec3::Y));
        // Index 1 on both sides: no bend.
        let d = Vec3::new(0.6, -0.8, 0.0);
        assert!(close(refract(d, Vec3::Y, 1.0).unwrap(), d));
    }

    #[test]
    fn beyond_the_critical_angle_nothing_refracts() {
        // Leaving glass of index 1.5: critical angle asin(1/1.5) = 41.81°.
        let critical = (1.0f32 / 1.5).asin().to_degrees();
        for (deg, refracts) in [
            (critical - 0.5, true),
            (critical + 0.5, false),
            (80.0, false),
        ] {
            let (s, c) = deg.to_radians().sin_cos();
            let d = Vec3::new(s, c, 0.0); // upwards, from inside, normal facing the ray
            assert_eq!(refract(d, -Vec3::Y, 1.5).is_some(), refracts, "{deg}°");
        }
    }

    #[test]
    fn schlick_end_points() {
        let r0 = (0.5f32 / 2.5).powi(2);
        assert!(
            (schlick(1.0, 1.0, 1.5) - r0).abs() < 1e-7,
            "normal incidence"
        );
        assert!((schlick(0.0, 1.0, 1.5) - 1.0).abs() < 1e-7, "grazing");
        assert_eq!(schlick(0.2, 1.5, 1.0), 1.0, "beyond the critical angle");
        assert!(
            (schlick(1.0, 1.5, 1.0) - r0).abs() < 1e-7,
            "symmetric at normal"
        );
        let mid = schlick(0.5, 1.0, 1.5);
        assert!(mid > r0 && mid < 1.0);
    }
}
