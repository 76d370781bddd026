//! Closed, watertight meshes for leak tests: `icosphere`, `torus` and `cube` (each face
//! subdivided). Neighbouring triangles share vertices bit for bit (indexed meshes, or
//! integer lattices for the cube), every edge is used by exactly two triangles in
//! opposite directions, and each scene reports `closed`, so tests can shoot rays from
//! inside and expect no escape.

use super::{Built, IndexedMesh, check_size, icosphere};
use crate::{Args, Generator, ParamDoc, ResolveError};
use glam::Vec3;
use raylab_scene::{Material, Scene};

/// `builtin:icosphere`.
pub const ICOSPHERE: Generator = Generator {
    name: "icosphere",
    about: "closed: a subdivided icosahedron on the unit sphere, 20·4^level triangles",
    params: &[ParamDoc {
        name: "level",
        default: "4",
        about: "subdivisions (0..=10; 4 gives 5120 triangles, 8 gives 1310720)",
    }],
    small: "level=3",
    build: icosphere_scene,
};

/// `builtin:torus`.
pub const TORUS: Generator = Generator {
    name: "torus",
    about: "closed: a torus (radii 1 and 0.35) of about n triangles",
    params: &[ParamDoc {
        name: "n",
        default: "10000",
        about: "target triangle count (24..=16000000; 2·u·v with u = 2v segments)",
    }],
    small: "n=2000",
    build: torus,
};

/// `builtin:cube`.
pub const CUBE: Generator = Generator {
    name: "cube",
    about: "closed: the cube [-1, 1]³ with each face split into s×s quads, 12·s² triangles",
    params: &[ParamDoc {
        name: "s",
        default: "29",
        about: "subdivisions per edge (1..=1150; 29 gives 10092 triangles)",
    }],
    small: "s=4",
    build: cube,
};

/// A matte closed scene from an indexed mesh.
pub(super) fn closed_mesh_scene(args: &Args, mesh: &IndexedMesh) -> Result<Scene, ResolveError> {
    let mut b = Built::default();
    let m = b.material(Material {
        specular: 0.3,
        ..Material::matte(Vec3::new(0.7, 0.75, 0.8))
    });
    for [p, q, r] in mesh.triangles_with(|p| p) {
        b.tri(p, q, r, m);
    }
    b.closed = true;
    b.finish(args)
}

fn icosphere_scene(args: &mut Args) -> Result<Scene, ResolveError> {
    let level: u32 = args.get_in("level", 0..=10)?;
    check_size(args, 20 * 4u64.pow(level))?;
    closed_mesh_scene(args, &icosphere(level))
}

fn torus(args: &mut Args) -> Result<Scene, ResolveError> {
    let n: u64 = args.get_in("n", 24..=16_000_000)?;
    let v = ((n as f64 / 4.0).sqrt().round() as u32).max(3);
    check_size(args, 4 * v as u64 * v as u64)?;
    closed_mesh_scene(args, &torus_mesh(n))
}

/// A closed torus of about `n` triangles (major radius 1, minor 0.35, y up), whose
/// seams share their vertices.
pub(super) fn torus_mesh(n: u64) -> IndexedMesh {
    let v = ((n as f64 / 4.0).sqrt().round() as u32).max(3);
    let u = 2 * v;
    let (major, minor) = (1.0f32, 0.35f32);
    let mut mesh = IndexedMesh::default();
    for i in 0..u {
        let a = std::f32::consts::TAU * i as f32 / u as f32;
        for j in 0..v {
            let b = std::f32::consts::TAU * j as f32 / v as f32;
            let r = major + minor * b.cos();
            mesh.vertices
                .push(Vec3::new(r * a.cos(), minor * b.sin(), r * a.sin()));
        }
    }
    // Indices wrap around both circles, so the seams share their vertices.
    let id = |i: u32, j: u32| (i % u) * v + (j % v);
    for i in 0..u {
        for j in 0..v {
            let (p, q, r, s) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            // Wound so normals point away from the tube's core circle.
            mesh.faces.push([p, s, r]);
            mesh.faces.push([p, r, q]);
        }
    }
    mesh
}

fn cube(args: &mut Args) -> Result<Scene, ResolveError> {
    let s: u32 = args.get_in("s", 1..=1150)?;
    check_size(args, 12 * (s as u64).pow(2))?;
    // Vertices on the integer lattice 0..=s per axis, one per lattice point on the
    // surface, so faces of different sides share their edge vertices exactly.
    let mut mesh = IndexedMesh::default();
    let mut index = std::collections::HashMap::new();
    let coord = |k: u32| 2.0 * k as f32 / s as f32 - 1.0;
    let mut vertex = |p: [u32; 3], mesh: &mut IndexedMesh| {
        *index.entry(p).or_insert_with(|| {
            mesh.vertices
                .push(Vec3::new(coord(p[0]), coord(p[1]), coord(p[2])));
            mesh.vertices.len() as u32 - 1
        })
    };
    for axis in 0..3 {
        let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [0, s] {
            for i in 0..s {
                for j in 0..s {
                    let at = |di: u32, dj: u32| {
                        let mut p = [0; 3];
                        p[axis] = side;
                        p[u] = i + di;
                        p[w] = j + dj;
                        p
                    };
                    let q = [at(0, 0), at(1, 0), at(1, 1), at(0, 1)].map(|p| vertex(p, &mut mesh));
                    // (u, w, axis) is right-handed: counter-clockwise in (u, w) faces +axis.
                    if side == s {
                        mesh.faces.extend([[q[0], q[1], q[2]], [q[0], q[2], q[3]]]);
                    } else {
                        mesh.faces.extend([[q[0], q[2], q[1]], [q[0], q[3], q[2]]]);
                    }
                }
            }
        }
    }
    closed_mesh_scene(args, &mesh)
}
