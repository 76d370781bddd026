//! `teapot`: Newell's Utah teapot from its 32 bicubic Bézier patches
//! ([`super::teapot_data`]), each tessellated into a k×k grid of quads, with k chosen so
//! the total is close to the requested triangle count (`64·k²`, less the triangles
//! that collapse at the lid's knob and the bottom's centre, where a patch edge shrinks to
//! a point: they are left out rather than kept as degenerate). The data is z-up; the
//! scene is y-up. The teapot is not closed: the original data leaves gaps between lid
//! and body, as Newell's did.
//!
//! `teapot-in-stadium`: that teapot, small, at the centre of a stadium about 300 times
//! its size made of few large triangles: the classic test of a structure's adaptivity
//! to very uneven density (Haines 1988).
//!
//! `teapot-mirror-box`: that teapot in glass (index 1.5) inside a closed box of six
//! mirror walls, with the camera and the lights inside too: no ray ever leaves, and
//! every hit on the glass spawns a reflected ray and, short of total internal
//! reflection, a refracted one, so the ray tree is as deep as the depth limit lets it be (the scene of the `render-termination`
//! study). The walls are triangles, so every structure holds them.

use super::teapot_data::{PATCHES, VERTICES};
use super::{Built, check_size};
use crate::{Args, Generator, ParamDoc, ResolveError};
use glam::{DVec3, Vec3};
use raylab_scene::{Camera, Material, PointLight, Scene};

/// `builtin:teapot`.
pub const TEAPOT: Generator = Generator {
    name: "teapot",
    about: "Newell's Utah teapot: its 32 Bézier patches tessellated to about n triangles",
    params: &[ParamDoc {
        name: "n",
        default: "10000",
        about: "target triangle count (64..=16000000; the result is 64·k² less a few)",
    }],
    small: "n=2000",
    build: teapot,
};

/// `builtin:teapot-in-stadium`.
pub const TEAPOT_IN_STADIUM: Generator = Generator {
    name: "teapot-in-stadium",
    about: "a small dense teapot at the centre of a large sparse stadium (the adaptivity test)",
    params: &[
        ParamDoc {
            name: "n",
            default: "4000",
            about: "target triangle count of the teapot (64..=16000000)",
        },
        ParamDoc {
            name: "segments",
            default: "64",
            about: "stadium segments around (8..=100000); the stadium has 7·segments triangles",
        },
    ],
    small: "n=1000&segments=32",
    build: teapot_in_stadium,
};

/// `builtin:teapot-mirror-box`.
pub const TEAPOT_MIRROR_BOX: Generator = Generator {
    name: "teapot-mirror-box",
    about: "a glass teapot (ior 1.5) in a closed box of mirrors, camera and lights inside",
    params: &[ParamDoc {
        name: "n",
        default: "4000",
        about: "target triangle count of the teapot (64..=16000000); the box adds 12",
    }],
    small: "n=1000",
    build: teapot_mirror_box,
};

/// The Bernstein basis of degree 3 at `t`.
fn bernstein(t: f64) -> [f64; 4] {
    let s = 1.0 - t;
    [s * s * s, 3.0 * t * s * s, 3.0 * t * t * s, t * t * t]
}

/// Point `(u, v)` of patch `p`, evaluated in f64 and converted to y-up.
fn patch_point(p: &[u16; 16], u: f64, v: f64) -> Vec3 {
    let (bu, bv) = (bernstein(u), bernstein(v));
    let mut acc = DVec3::ZERO;
    for (row, wu) in bu.iter().enumerate() {
        for (col, wv) in bv.iter().enumerate() {
            acc += Vec3::from(VERTICES[p[row * 4 + col] as usize]).as_dvec3() * (wu * wv);
        }
    }
    Vec3::new(acc.x as f32, acc.z as f32, -acc.y as f32)
}

/// Grid size per patch for about `n` triangles.
fn grid_for(n: u64) -> u32 {
    ((n as f64 / 64.0).sqrt().round() as u32).max(1)
}

/// Appends the teapot, scaled by `scale` and moved by `offset`, with `k×k` quads per
/// patch; a quad with a collapsed edge gives only its one real triangle.
fn emit_teapot(b: &mut Built, k: u32, scale: f32, offset: Vec3, m: u32) {
    for p in &PATCHES {
        let grid: Vec<Vec3> = (0..=k)
            .flat_map(|i| (0..=k).map(move |j| (i, j)))
            .map(|(i, j)| patch_point(p, i as f64 / k as f64, j as f64 / k as f64) * scale + offset)
            .collect();
        let at = |i: u32, j: u32| grid[(i * (k + 1) + j) as usize];
        for i in 0..k {
            for j in 0..k {
                let (a, bq, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                for (x, y, z) in [(a, bq, c), (a, c, d)] {
                    if x != y && y != z && z != x {
                        b.tri(x, y, z, m);
                    }
                }
            }
        }
    }
}

fn teapot(args: &mut Args) -> Result<Scene, ResolveError> {
    let n: u64 = args.get_in("n", 64..=16_000_000)?;
    teapot_object(args, n)
}

/// The porcelain teapot of about `n` triangles, lit from above: `builtin:teapot`, and an
/// object other scenes place.
pub(super) fn teapot_object(args: &Args, n: u64) -> Result<Scene, ResolveError> {
    let k = grid_for(n);
    check_size(args, 64 * (k as u64).pow(2))?;
    let mut b = Built::default();
    let porcelain = b.material(Material {
        specular: 0.5,
        shininess: 64.0,
        reflectance: 0.1,
        ..Material::matte(Vec3::new(0.85, 0.85, 0.8))
    });
    emit_teapot(&mut b, k, 1.0, Vec3::ZERO, porcelain);
    b.lights = vec![PointLight {
        position: Vec3::new(-6.0, 10.0, 8.0),
        intensity: Vec3::ONE,
    }];
    b.finish(args)
}

fn teapot_in_stadium(args: &mut Args) -> Result<Scene, ResolveError> {
    let n: u64 = args.get_in("n", 64..=16_000_000)?;
    let segments: u32 = args.get_in("segments", 8..=100_000)?;
    let k = grid_for(n);
    check_size(args, 64 * (k as u64).pow(2) + 7 * segments as u64)?;
    let mut b = Built::default();
    let porcelain = b.material(Material {
        specular: 0.5,
        reflectance: 0.1,
        ..Material::matte(Vec3::new(0.85, 0.85, 0.8))
    });
    let grass = b.material(Material::matte(Vec3::new(0.3, 0.6, 0.3)));
    let stands = b.material(Material::matte(Vec3::new(0.6, 0.6, 0.65)));
    emit_teapot(&mut b, k, 1.0, Vec3::ZERO, porcelain);
    // Pitch radius, then three rising tiers of stands.
    let rings: [(f32, f32); 4] = [(600.0, 0.0), (700.0, 80.0), (800.0, 200.0), (900.0, 350.0)];
    let at = |s: u32, (r, y): (f32, f32)| {
        let a = std::f32::consts::TAU * (s % segments) as f32 / segments as f32;
        Vec3::new(r * a.cos(), y, -r * a.sin())
    };
    for s in 0..segments {
        // The pitch as a fan around the centre, facing up.
        b.tri(Vec3::ZERO, at(s, rings[0]), at(s + 1, rings[0]), grass);
        for t in 0..3 {
            // Each tier faces inwards and up, towards the pitch.
            b.quad(
                at(s, rings[t]),
                at(s + 1, rings[t]),
                at(s + 1, rings[t + 1]),
                at(s, rings[t + 1]),
                stands,
            );
        }
    }
    b.camera = Some(Camera {
        eye: Vec3::new(0.0, 300.0, 850.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        vfov_deg: 50.0,
    });
    b.lights = vec![PointLight {
        position: Vec3::new(-300.0, 1500.0, 500.0),
        intensity: Vec3::ONE,
    }];
    b.background = Some(Vec3::new(0.4, 0.5, 0.8));
    b.finish(args)
}

/// The mirror box's inner corners: wider and deeper than the teapot (x in -3..3.525,
/// z in -2..2) by about three teapot radii, and its floor below the teapot's base (at
/// y = 0), so that no wall touches the glass.
const BOX_MIN: Vec3 = Vec3::new(-6.0, -1.0, -6.0);
const BOX_MAX: Vec3 = Vec3::new(6.0, 7.0, 6.0);

/// Appends the closed box `[lo, hi]` as 12 triangles facing inwards, one material per
/// pair of opposite walls (x, y, z). Corners are taken from `lo` and `hi` alone, so
/// walls that meet share their edge vertices bit for bit, and every edge is used by
/// two triangles in opposite directions: nothing can leak between walls.
fn emit_box(b: &mut Built, lo: Vec3, hi: Vec3, walls: [u32; 3]) {
    let corner = |p: [bool; 3]| {
        Vec3::new(
            if p[0] { hi.x } else { lo.x },
            if p[1] { hi.y } else { lo.y },
            if p[2] { hi.z } else { lo.z },
        )
    };
    for axis in 0..3 {
        let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [false, true] {
            let at = |du: bool, dw: bool| {
                let mut p = [false; 3];
                p[axis] = side;
                p[u] = du;
                p[w] = dw;
                corner(p)
            };
            let q = [
                at(false, false),
                at(true, false),
                at(true, true),
                at(false, true),
            ];
            // (u, w, axis) is right-handed: counter-clockwise in (u, w) faces +axis,
            // which is inwards on the low side.
            if side {
                b.quad(q[0], q[3], q[2], q[1], walls[axis]);
            } else {
                b.quad(q[0], q[1], q[2], q[3], walls[axis]);
            }
        }
    }
}

fn teapot_mirror_box(args: &mut Args) -> Result<Scene, ResolveError> {
    let n: u64 = args.get_in("n", 64..=16_000_000)?;
    let k = grid_for(n);
    check_size(args, 64 * (k as u64).pow(2) + 12)?;
    let mut b = Built::default();
    let glass = b.material(Material::glass(1.5));
    // Tinted mirrors, so that the walls and their images can be told apart, with dim
    // highlights, since each wall shows every other's many times over.
    let wall = |color: Vec3| Material {
        color,
        specular: 0.2,
        shininess: 64.0,
        ..Material::mirror()
    };
    let walls = [
        b.material(wall(Vec3::new(0.9, 0.45, 0.35))),
        b.material(wall(Vec3::splat(0.8))),
        b.material(wall(Vec3::new(0.35, 0.5, 0.9))),
    ];
    emit_teapot(&mut b, k, 1.0, Vec3::ZERO, glass);
    emit_box(&mut b, BOX_MIN, BOX_MAX, walls);
    b.camera = Some(Camera {
        eye: Vec3::new(2.0, 4.5, 5.0),
        target: Vec3::new(0.0, 1.2, 0.0),
        up: Vec3::Y,
        vfov_deg: 60.0,
    });
    b.lights = vec![
        PointLight {
            position: Vec3::new(-4.0, 6.0, 4.0),
            intensity: Vec3::splat(0.4),
        },
        PointLight {
            position: Vec3::new(4.5, 5.5, -3.5),
            intensity: Vec3::splat(0.25),
        },
    ];
    b.finish(args)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rotating a control point a quarter turn about the (z-up) axis.
    fn quarter(p: [f32; 3]) -> [f32; 3] {
        [-p[1], p[0], p[2]]
    }

    fn close(a: [f32; 3], b: [f32; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6)
    }

    /// Transcription checks of the patch data: every index in range, the known
    /// extents, and the symmetries of the shape (rim, body, lid and bottom come in four
    /// quarter-turn copies; handle and spout patches come in mirror pairs about y = 0).
    #[test]
    fn patch_data_is_consistent() {
        assert!(
            PATCHES
                .iter()
                .flatten()
                .all(|&i| (i as usize) < VERTICES.len())
        );
        let axis = |a: usize| VERTICES.iter().map(move |v| v[a]);
        let lo = [0, 1, 2].map(|a| axis(a).fold(f32::MAX, f32::min));
        let hi = [0, 1, 2].map(|a| axis(a).fold(f32::MIN, f32::max));
        assert_eq!((lo, hi), ([-3.0, -2.0, 0.0], [3.525, 2.0, 3.15]));
        for group in [0, 4, 8, 20, 24, 28] {
            for q in 0..3 {
                let (a, b) = (&PATCHES[group + q], &PATCHES[group + q + 1]);
                let pairs = || {
                    a.iter()
                        .zip(b)
                        .map(|(i, j)| (VERTICES[*i as usize], VERTICES[*j as usize]))
                };
                // Each group turns one way round the axis, a quarter turn per patch.
                let clockwise = pairs().all(|(p, r)| close(quarter(r), p));
                let counter = pairs().all(|(p, r)| close(quarter(p), r));
                assert!(
                    clockwise || counter,
                    "patches {} and {} are a quarter turn apart",
                    group + q,
                    group + q + 1
                );
            }
        }
        for pair in [12, 16] {
            for half in [0, 2] {
                let (a, b) = (&PATCHES[pair + half], &PATCHES[pair + half + 1]);
                let mirrored = |p: [f32; 3]| [p[0], -p[1], p[2]];
                let ok = a.iter().all(|i| {
                    let p = VERTICES[*i as usize];
                    b.iter().any(|j| close(mirrored(VERTICES[*j as usize]), p))
                });
                assert!(
                    ok,
                    "patches {} and {} mirror each other",
                    pair + half,
                    pair + half + 1
                );
            }
        }
    }

    #[test]
    fn tessellation_hits_the_target_and_leaves_out_collapsed_triangles() {
        let mut b = Built::default();
        emit_teapot(&mut b, 4, 1.0, Vec3::ZERO, 0);
        // 8 patches (lid top, bottom) have one collapsed edge: k triangles each fewer.
        assert_eq!(b.triangles.len(), 64 * 16 - 8 * 4);
        assert!(b.triangles.iter().all(|t| !t.is_degenerate()));
        assert_eq!(grid_for(10_000), 13);
        assert_eq!(grid_for(1), 1);
    }
}
