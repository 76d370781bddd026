//! Ray/triangle kernels: the watertight test of Woop, Benthin & Wald (2013) as the
//! default, and Möller–Trumbore (1997) for the precision experiments.

use crate::aabb::Aabb;
use crate::float::gamma;
use crate::ray::Ray;
use glam::{DVec3, Vec3};
use serde::{Deserialize, Serialize};

/// A triangle by its three vertices; the winding does not matter (both sides hit).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Triangle {
    /// The vertices `p0, p1, p2`.
    pub v: [Vec3; 3],
}

/// Which ray/triangle test a primitive set uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TriangleKernel {
    /// Woop, Benthin & Wald 2013: no cracks at shared edges, no epsilon.
    #[default]
    Watertight,
    /// Möller & Trumbore 1997: the classic test, with a relative determinant epsilon.
    MollerTrumbore,
    /// The watertight test computed in f64 throughout (the f64 reference's own
    /// arithmetic, `t` rounded to f32): slower, and exact enough that far from the
    /// origin it still finds the primitive the f32 tests lose.
    F64,
}

impl TriangleKernel {
    /// Every kernel, in the order tables list them.
    pub const ALL: [TriangleKernel; 3] = [Self::Watertight, Self::MollerTrumbore, Self::F64];

    /// The name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Watertight => "watertight",
            Self::MollerTrumbore => "moller-trumbore",
            Self::F64 => "f64",
        }
    }
}

impl std::str::FromStr for TriangleKernel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "watertight" => Ok(Self::Watertight),
            "moller-trumbore" | "mt" => Ok(Self::MollerTrumbore),
            "f64" => Ok(Self::F64),
            _ => Err(format!(
                "unknown triangle kernel '{s}' (valid: watertight, moller-trumbore, f64)"
            )),
        }
    }
}

/// A triangle hit before it is given a primitive id.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriHit {
    pub t: f32,
    /// Barycentric weight of `p1`.
    pub u: f32,
    /// Barycentric weight of `p2`.
    pub v: f32,
}

impl Triangle {
    /// The triangle with vertices `a, b, c`.
    #[inline]
    pub fn new(a: Vec3, b: Vec3, c: Vec3) -> Self {
        Self { v: [a, b, c] }
    }

    /// Bounding box of the three vertices.
    #[inline]
    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(self.v)
    }

    /// Unnormalised geometric normal `(p1 − p0) × (p2 − p0)`.
    #[inline]
    pub fn normal(&self) -> Vec3 {
        (self.v[1] - self.v[0]).cross(self.v[2] - self.v[0])
    }

    /// True when the triangle has zero area (repeated or collinear vertices).
    pub fn is_degenerate(&self) -> bool {
        let [a, b, c] = self.v.map(|p| p.as_dvec3());
        (b - a).cross(c - a) == DVec3::ZERO
    }

    /// The point with barycentrics `(u, v)`: more precise than `o + t·d` for offsets.
    #[inline]
    pub fn point(&self, u: f32, v: f32) -> Vec3 {
        self.v[0] * (1.0 - u - v) + self.v[1] * u + self.v[2] * v
    }

    /// Intersects with the chosen kernel; `wt` is the ray prepared for the watertight test.
    #[inline]
    pub fn intersect(
        &self,
        kernel: TriangleKernel,
        ray: &Ray,
        wt: &WatertightRay,
    ) -> Option<TriHit> {
        match kernel {
            TriangleKernel::Watertight => self.intersect_watertight(wt, ray.tmin, ray.tmax),
            TriangleKernel::MollerTrumbore => self.intersect_moller_trumbore(ray),
            TriangleKernel::F64 => self.intersect_f64(ray),
        }
    }

    /// The f64 watertight test; its `t` rounded to f32 must still lie inside the ray's
    /// open interval, so that the hit means the same to every f32 comparison after it.
    #[inline]
    pub fn intersect_f64(&self, ray: &Ray) -> Option<TriHit> {
        let (t, u, v) = crate::reference::triangle_uv(self, ray)?;
        let t = t as f32;
        ray.contains(t).then_some(TriHit {
            t,
            u: u as f32,
            v: v as f32,
        })
    }

    /// The watertight test (Woop, Benthin & Wald 2013, JCGT 2(1); pbrt-v4
    /// `IntersectTriangle`): translate to the ray origin, permute so the dominant
    /// direction axis is z, shear onto the ray, and test 2D edge functions. An edge
    /// function that rounds to exactly 0 is recomputed in f64, so that a ray through a
    /// shared edge is never missed by both neighbours.
    #[inline]
    pub fn intersect_watertight(&self, wt: &WatertightRay, tmin: f32, tmax: f32) -> Option<TriHit> {
        let [a, b, c] = self.v.map(|p| wt.permute(p - wt.origin));
        let s = wt.shear;
        let (ax, ay) = (a.x + s.x * a.z, a.y + s.y * a.z);
        let (bx, by) = (b.x + s.x * b.z, b.y + s.y * b.z);
        let (cx, cy) = (c.x + s.x * c.z, c.y + s.y * c.z);

        let mut e0 = bx * cy - by * cx;
        let mut e1 = cx * ay - cy * ax;
        let mut e2 = ax * by - ay * bx;
        if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
            e0 = edge_f64(bx, by, cx, cy);
            e1 = edge_f64(cx, cy, ax, ay);
            e2 = edge_f64(ax, ay, bx, by);
        }
        if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
            return None;
        }
        let det = e0 + e1 + e2;
        if det == 0.0 {
            return None;
        }
        let t_scaled = (e0 * a.z + e1 * b.z + e2 * c.z) * s.z;
        let inv_det = 1.0 / det;
        let t = t_scaled * inv_det;
        if !(t > tmin && t < tmax) {
            return None;
        }
        if !beyond_error_bound(
            t,
            det,
            [e0, e1, e2],
            [ax, bx, cx],
            [ay, by, cy],
            [a.z, b.z, c.z],
            s,
        ) {
            return None;
        }
        Some(TriHit {
            t,
            u: e1 * inv_det,
            v: e2 * inv_det,
        })
    }

    /// Möller & Trumbore 1997. The determinant test is relative, `|det| ≤ 1e-7·|e1||e2||d|`,
    /// because the paper's absolute 1e-6 rejects every triangle of a finely tessellated
    /// mesh; the kernel still cracks at shared edges and loses precision far from the
    /// origin, which is what the precision experiments measure.
    #[inline]
    pub fn intersect_moller_trumbore(&self, ray: &Ray) -> Option<TriHit> {
        const REL_EPS: f32 = 1e-7;
        let e1 = self.v[1] - self.v[0];
        let e2 = self.v[2] - self.v[0];
        let p = ray.dir.cross(e2);
        let det = e1.dot(p);
        let scale2 = e1.length_squared() * e2.length_squared() * ray.dir.length_squared();
        if !(det * det > REL_EPS * REL_EPS * scale2) {
            return None;
        }
        let inv_det = 1.0 / det;
        let s = ray.origin - self.v[0];
        let u = s.dot(p) * inv_det;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let q = s.cross(e1);
        let v = ray.dir.dot(q) * inv_det;
        if !(v >= 0.0 && u + v <= 1.0) {
            return None;
        }
        let t = e2.dot(q) * inv_det;
        ray.contains(t).then_some(TriHit { t, u, v })
    }
}

/// An edge function of the watertight test recomputed in f64 (the products of two f32
/// are exact there), for when the f32 one rounds to exactly 0.
#[inline]
pub(crate) fn edge_f64(px: f32, py: f32, qx: f32, qy: f32) -> f32 {
    (px as f64 * qy as f64 - py as f64 * qx as f64) as f32
}

/// Whether the watertight test's `t` lies beyond the bound on its rounding error: a hit
/// this close to the origin may be rounding alone (pbrt-v4's conservative bound, Pharr,
/// Jakob & Humphreys, 4th ed., sec. 6.8.7). Without it a ray leaving a large triangle
/// "hits" it again at t ≈ 1e-5, which the f64 reference rejects and a box test may cull,
/// so structures would disagree. `e` are the edge functions, `x`, `y` the sheared and
/// `z` the unsheared permuted vertex coordinates, `s` the ray's shear. In f64: the
/// products below overflow f32 for coordinates near 1e19, where honest hits would then
/// be rejected.
#[inline]
pub(crate) fn beyond_error_bound(
    t: f32,
    det: f32,
    e: [f32; 3],
    x: [f32; 3],
    y: [f32; 3],
    z: [f32; 3],
    s: Vec3,
) -> bool {
    let g = |n: i32| gamma(n) as f64;
    let m3 = |[p, q, r]: [f32; 3]| p.abs().max(q.abs()).max(r.abs()) as f64;
    let raw_z = m3(z);
    let max_z = raw_z * (s.z as f64).abs();
    let (max_x, max_y) = (m3(x), m3(y));
    let delta_z = g(3) * max_z;
    // pbrt bounds the shear's share of the error by the scaled max_z, which assumes a
    // unit direction; the share is |Sx|·|z| in world units, which also keeps
    // axis-parallel rays to far triangles exact.
    let delta_x = g(5) * (max_x + (s.x as f64).abs() * raw_z);
    let delta_y = g(5) * (max_y + (s.y as f64).abs() * raw_z);
    let delta_e = 2.0 * (g(2) * max_x * max_y + delta_y * max_x + delta_x * max_y);
    let max_e = m3(e);
    let delta_t =
        3.0 * (g(3) * max_e * max_z + delta_e * max_z + delta_z * max_e) / (det as f64).abs();
    (t as f64) > delta_t
}

/// A ray prepared once for many watertight triangle tests: the axis permutation and the
/// shear constants `Sx = −dx/dz, Sy = −dy/dz, Sz = 1/dz`.
#[derive(Clone, Copy, Debug)]
pub struct WatertightRay {
    origin: Vec3,
    kz: u8,
    shear: Vec3,
}

impl WatertightRay {
    /// Precomputes the permutation and shear for `ray`.
    #[inline]
    pub fn new(ray: &Ray) -> Self {
        let ad = ray.dir.abs();
        let kz = if ad.x > ad.y && ad.x > ad.z {
            0
        } else if ad.y > ad.z {
            1
        } else {
            2
        };
        let mut wt = Self {
            origin: ray.origin,
            kz,
            shear: Vec3::ZERO,
        };
        let d = wt.permute(ray.dir);
        wt.shear = Vec3::new(-d.x / d.z, -d.y / d.z, 1.0 / d.z);
        wt
    }

    /// The ray's origin.
    #[inline]
    pub(crate) fn origin(&self) -> Vec3 {
        self.origin
    }

    /// The shear constants `(Sx, Sy, Sz)`.
    #[inline]
    pub(crate) fn shear(&self) -> Vec3 {
        self.shear
    }

    /// The axes `[kx, ky, kz]` that [`WatertightRay::permute`] moves to x, y and z.
    #[inline]
    pub(crate) fn axes(&self) -> [usize; 3] {
        let kz = self.kz as usize;
        let kx = (kz + 1) % 3;
        [kx, (kx + 1) % 3, kz]
    }

    /// Permutes `(x, y, z)` to `(kx, ky, kz)` with `kx = kz+1`, `ky = kx+1` (mod 3).
    #[inline]
    fn permute(&self, v: Vec3) -> Vec3 {
        match self.kz {
            0 => Vec3::new(v.y, v.z, v.x),
            1 => Vec3::new(v.z, v.x, v.y),
            _ => v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(o: [f32; 3], d: [f32; 3]) -> Ray {
        Ray::new(Vec3::from(o), Vec3::from(d))
    }

    /// The answers of every kernel.
    fn both(tri: &Triangle, r: &Ray) -> [Option<TriHit>; 3] {
        let wt = WatertightRay::new(r);
        TriangleKernel::ALL.map(|k| tri.intersect(k, r, &wt))
    }

    fn xy_tri() -> Triangle {
        Triangle::new(
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        )
    }

    #[test]
    fn hits_inside_with_barycentrics_and_t() {
        let r = ray([0.25, 0.5, 2.0], [0.0, 0.0, -1.0]);
        for h in both(&xy_tri(), &r) {
            let h = h.unwrap();
            assert!((h.t - 2.0).abs() < 1e-6);
            assert!(
                (h.u - 0.25).abs() < 1e-6 && (h.v - 0.5).abs() < 1e-6,
                "{h:?}"
            );
        }
    }

    #[test]
    fn both_sides_hit_and_t_uses_unnormalised_dir() {
        let r = ray([0.25, 0.25, -1.0], [0.0, 0.0, 4.0]);
        for h in both(&xy_tri(), &r) {
            assert!((h.unwrap().t - 0.25).abs() < 1e-7);
        }
    }

    #[test]
    fn misses_outside_and_outside_interval() {
        for h in both(&xy_tri(), &ray([0.75, 0.75, 1.0], [0.0, 0.0, -1.0])) {
            assert!(h.is_none());
        }
        let behind = ray([0.25, 0.25, 1.0], [0.0, 0.0, 1.0]);
        assert_eq!(both(&xy_tri(), &behind), [None; 3]);
        let short = Ray::segment(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z, 0.0, 0.5);
        assert_eq!(both(&xy_tri(), &short), [None; 3]);
        let at_tmax = Ray::segment(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z, 0.0, 1.0);
        assert_eq!(both(&xy_tri(), &at_tmax), [None; 3], "the interval is open");
    }

    #[test]
    fn rays_along_each_axis() {
        for axis in 0..3 {
            let mut v = [Vec3::ZERO; 3];
            for (i, p) in v.iter_mut().enumerate() {
                let mut q = [0.0f32; 3];
                q[(axis + 1) % 3] = if i == 1 { 1.0 } else { 0.0 };
                q[(axis + 2) % 3] = if i == 2 { 1.0 } else { 0.0 };
                q[axis] = 3.0;
                *p = Vec3::from(q);
            }
            let tri = Triangle { v };
            let mut o = [0.0f32; 3];
            o[(axis + 1) % 3] = 0.2;
            o[(axis + 2) % 3] = 0.3;
            let mut d = [0.0f32; 3];
            d[axis] = 1.0;
            for h in both(&tri, &ray(o, d)) {
                assert!((h.unwrap().t - 3.0).abs() < 1e-6, "axis {axis}");
            }
        }
    }

    #[test]
    fn shared_edge_and_vertex_are_never_missed_by_the_watertight_kernels() {
        // A square split along its diagonal; rays through points on the diagonal and on
        // the shared vertices, from skewed directions, must hit at least one half.
        let a = Vec3::new(0.0, 0.0, 0.0);
        let b = Vec3::new(1.0, 0.0, 0.0);
        let c = Vec3::new(1.0, 1.0, 0.0);
        let d = Vec3::new(0.0, 1.0, 0.0);
        let t0 = Triangle::new(a, b, c);
        let t1 = Triangle::new(a, c, d);
        let mut points: Vec<Vec3> = (1..100)
            .map(|i| Vec3::new(i as f32 / 100.0, i as f32 / 100.0, 0.0))
            .collect();
        points.extend([a, c]);
        for p in points {
            for dir in [
                Vec3::new(0.1, 0.3, -1.0),
                Vec3::new(-0.7, 0.2, -0.3),
                Vec3::new(0.0, 0.0, -1.0),
            ] {
                let o = p - dir * 3.0;
                let r = Ray::new(o, dir);
                let wt = WatertightRay::new(&r);
                let h0 = t0.intersect_watertight(&wt, r.tmin, r.tmax);
                let h1 = t1.intersect_watertight(&wt, r.tmin, r.tmax);
                assert!(h0.is_some() || h1.is_some(), "leak at {p} dir {dir}");
                // The origin is rounded, so a ray aimed at a corner of the square may
                // pass just outside it, which f64 resolves and f32 rounds onto the edge.
                let f64_hit = t0.intersect_f64(&r).or(t1.intersect_f64(&r));
                let corner = p == a || p == c;
                assert!(corner || f64_hit.is_some(), "f64 leak at {p} dir {dir}");
            }
        }
    }

    #[test]
    fn grazing_ray_in_the_triangle_plane_never_hits_or_nans() {
        let r = ray([-1.0, 0.25, 0.0], [1.0, 0.0, 0.0]);
        assert_eq!(both(&xy_tri(), &r), [None; 3]);
        let r = ray([-1.0, 0.25, 1e-7], [1.0, 0.0, -1e-7]);
        for h in both(&xy_tri(), &r).into_iter().flatten() {
            assert!(h.t.is_finite() && h.u.is_finite() && h.v.is_finite());
        }
    }

    #[test]
    fn degenerate_triangles_never_hit_and_never_nan() {
        let p = Vec3::new(0.3, 0.3, 0.0);
        let degenerate = [
            Triangle::new(p, p, p),
            Triangle::new(Vec3::ZERO, Vec3::ZERO, Vec3::X),
            Triangle::new(Vec3::ZERO, Vec3::X, Vec3::X * 2.0),
            Triangle::new(
                Vec3::ZERO,
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.5, 0.5, 0.0),
            ),
        ];
        let dirs = [
            Vec3::new(0.0, 0.0, -1.0),
            Vec3::new(0.1, 0.2, -1.0),
            Vec3::new(-1.0, 1.0, 0.0),
            Vec3::X,
        ];
        for tri in degenerate {
            assert!(tri.is_degenerate());
            for d in dirs {
                for o in [
                    Vec3::new(0.3, 0.3, 1.0),
                    Vec3::new(0.5, 0.0, 1.0),
                    Vec3::new(-1.0, 0.5, 0.0),
                ] {
                    assert_eq!(both(&tri, &Ray::new(o, d)), [None; 3], "{tri:?} {o} {d}");
                }
            }
        }
        assert!(!xy_tri().is_degenerate());
    }

    #[test]
    fn origin_on_the_triangle_is_excluded_by_the_open_interval() {
        let r = ray([0.25, 0.25, 0.0], [0.0, 0.0, -1.0]);
        assert_eq!(both(&xy_tri(), &r), [None; 3]);
    }

    #[test]
    fn leaving_a_large_triangle_does_not_hit_it_again() {
        // A floor 600 units wide; a ray leaves it from a point a hair above it. Rounding
        // in the sheared vertices is far larger than the gap, so only the error bound
        // keeps the kernel from reporting a hit at t ≈ 1e-5.
        let floor = Triangle::new(
            Vec3::new(-600.0, 0.0, -600.0),
            Vec3::new(600.0, 0.0, -600.0),
            Vec3::new(0.0, 0.0, 600.0),
        );
        let mut false_hits = 0;
        for i in 0..200 {
            let x = -110.0 + i as f32 * 0.731;
            let o = Vec3::new(x, 1.0 / 65536.0, 247.68 - i as f32 * 0.37);
            let r = Ray::new(o, Vec3::new(-0.16, 0.44, -0.88));
            let wt = WatertightRay::new(&r);
            false_hits += floor.intersect_watertight(&wt, r.tmin, r.tmax).is_some() as u32;
        }
        assert_eq!(false_hits, 0);
        // The bound does not reject honest hits at a small distance.
        let r = Ray::new(Vec3::new(1.0, 1e-3, 2.0), Vec3::new(0.0, -1.0, 0.0));
        let h = floor
            .intersect_watertight(&WatertightRay::new(&r), r.tmin, r.tmax)
            .unwrap();
        assert!((h.t - 1e-3).abs() < 1e-6);
    }

    #[test]
    fn kernel_names_parse() {
        assert_eq!("watertight".parse(), Ok(TriangleKernel::Watertight));
        assert_eq!("mt".parse(), Ok(TriangleKernel::MollerTrumbore));
        for k in TriangleKernel::ALL {
            assert_eq!(k.name().parse(), Ok(k));
        }
        assert!(
            "woop"
                .parse::<TriangleKernel>()
                .unwrap_err()
                .contains("valid")
        );
    }
}
