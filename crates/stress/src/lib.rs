//! The stress suite: numerically hard rays and scenes, run through every
//! registered structure and both triangle kernels. The test suite runs it at
//! [`Budget::Quick`] and asserts every required-zero count; `raylab stress` runs it at
//! either budget and prints the table. One function per case, each returning [`Row`]s.
//!
//! What must be zero, and why (the rest is reported, not required):
//! - Agreement with naive (closest, any and all hits, bit for bit) is required for every
//!   case and both kernels: it is the contract of every structure, whatever the kernel.
//! - Leaks, shared-edge misses and robust-offset self-hits are required zero only with
//!   the watertight kernel; Möller–Trumbore cracks at edges and has no error bound on t,
//!   which is what its rows measure.
//! - Disagreement with the f64 reference far from the origin is required zero only for
//!   the watertight kernel and only where the scene's size is at least 1e-4 of its
//!   distance from the origin (see [`reference_required`]); beyond that, f32 vertices
//!   are quantised to a few ulps per triangle and the rows show where it breaks down.
//! - Peak build memory is required to stay within [`BUILD_BYTES_PER_PRIM`] bytes per
//!   primitive (the `build-memory` rows).
//!
//! Rays are traced in parallel (rayon); each ray's verdict depends on that ray alone and
//! tallies are sums and maxima, so the table is the same for any thread count. Builds
//! run one at a time, which the build-memory figures need.

mod build_memory;
mod degenerate;
pub mod interior;
mod leaks;
mod memory;
mod self_hits;

pub use build_memory::{BUILD_BYTES_PER_PRIM, ProbeCommand, answer_build_probe, build_memory};
pub use degenerate::{degenerate_rays, degenerate_scenes};
pub use leaks::{FULL_LEAK_RAYS, NAIVE_LEAK_TESTS, leaks};
pub use self_hits::self_intersection;

use glam::{DVec3, Vec3};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use raylab_accel::verify::{RefOutcome, check_reference};
use raylab_accel::{AccelConfig, Accelerator, Answers, AnyAccel, NoStats, PrimitiveSet};
use raylab_geom::offset::DEFAULT_FIXED_EPSILON;
use raylab_geom::{
    Hit, Ray, Sphere, Triangle, TriangleKernel, offset_fixed, offset_ray_origin, reference,
};
use rayon::prelude::*;
use std::ops::ControlFlow;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// How many rays and how large the scenes: seconds for the test suite, minutes for the
/// command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Budget {
    Quick,
    /// The `raylab stress` size.
    Full,
}

impl Budget {
    /// `quick` or `full`, by budget.
    fn pick(self, quick: usize, full: usize) -> usize {
        match self {
            Budget::Quick => quick,
            Budget::Full => full,
        }
    }
}

/// The two triangle kernels, in table order.
pub const KERNELS: [TriangleKernel; 2] =
    [TriangleKernel::Watertight, TriangleKernel::MollerTrumbore];

/// The seed of every stress ray set and scene.
pub const SEED: u64 = 0x5747_2026;

/// One case × structure × kernel result.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Case name, `leaks/torus`, `far/t=1e6,s=1e-4`, ...
    pub case: String,
    /// Structure label.
    pub structure: String,
    /// Triangle kernel.
    pub kernel: TriangleKernel,
    /// Rays traced (0 when the build panicked).
    pub rays: u64,
    /// Rays that failed the case's check (1 when the build or a query panicked).
    pub failures: u64,
    /// The case's error measure where it has one (relative t error against the expected
    /// or f64 answer).
    pub worst_error: Option<f64>,
    /// Peak build memory in bytes, on `build-memory` rows.
    pub build_bytes: Option<u64>,
    /// Whether `failures` must be zero.
    pub required_zero: bool,
    /// Whether the case could not run here (its input is absent); `note` says why.
    pub skipped: bool,
    /// What else a reader of the row needs: why it was skipped, a smaller ray set, the
    /// bound checked. Empty when nothing.
    pub note: String,
}

impl Row {
    /// True when a required-zero count is not zero.
    pub fn failed(&self) -> bool {
        self.required_zero && self.failures > 0
    }
}

/// The groups of cases [`all`] runs, in table order: what a progress report names.
pub const GROUPS: [&str; 7] = [
    "leaks",
    "shared edges",
    "far and scaled",
    "degenerate rays",
    "degenerate scenes",
    "build memory",
    "self-intersection",
];

/// Every case, in table order; `probe` is how [`build_memory`] measures builds.
/// `starting(i, GROUPS[i])` is called before each group of cases runs, so that a caller
/// can show how far a run of minutes has come.
pub fn all(
    budget: Budget,
    probe: &ProbeCommand,
    mut starting: impl FnMut(usize, &'static str),
) -> Vec<Row> {
    let groups: [&dyn Fn() -> Vec<Row>; GROUPS.len()] = [
        &|| leaks(budget),
        &|| shared_edges(budget),
        &|| far_and_scaled(budget),
        &|| degenerate_rays(budget),
        &|| degenerate_scenes(budget),
        &|| build_memory(budget, probe),
        &|| self_intersection(budget),
    ];
    let mut rows = Vec::new();
    for (i, group) in groups.into_iter().enumerate() {
        starting(i, GROUPS[i]);
        rows.extend(group());
    }
    rows
}

/// What one structure did on one case's rays.
#[derive(Clone, Copy, Debug, Default)]
struct Tally {
    rays: u64,
    failures: u64,
    worst: Option<f64>,
}

impl Tally {
    fn check(&mut self, ok: bool) {
        self.rays += 1;
        self.failures += !ok as u64;
    }

    fn error(&mut self, e: f64) {
        self.worst = Some(self.worst.map_or(e, |w| w.max(e)));
    }

    fn merge(mut self, other: Tally) -> Tally {
        self.rays += other.rays;
        self.failures += other.failures;
        if let Some(e) = other.worst {
            self.error(e);
        }
        self
    }
}

/// Tallies `check` for items `0..n` in parallel. Counts are summed and errors maximised,
/// which no order of the threads changes.
fn tally(n: usize, check: impl Fn(usize, &mut Tally) + Sync + Send) -> Tally {
    (0..n)
        .into_par_iter()
        .fold(Tally::default, |mut t, i| {
            check(i, &mut t);
            t
        })
        .reduce(Tally::default, Tally::merge)
}

/// Naive's answers to `rays`, in order.
fn naive_answers(prims: &PrimitiveSet, rays: &[Ray]) -> Vec<Answers> {
    let naive = AnyAccel::build(&AccelConfig::naive(), prims).expect("naive always builds");
    rays.par_iter()
        .map(|r| Answers::of(&naive.accel, r))
        .collect()
}

/// Builds every registered structure over `prims` and tallies `per` on it; a panic in
/// the build or in `per` is one failure, not an abort, so the table still shows it.
fn rows(
    case: &str,
    prims: &PrimitiveSet,
    required_zero: bool,
    mut per: impl FnMut(&AnyAccel) -> Tally,
) -> Vec<Row> {
    AccelConfig::all()
        .iter()
        .map(|config| {
            // A build that fails (returns an error or panics) is one failure.
            let tally = catch_unwind(AssertUnwindSafe(|| {
                AnyAccel::build(config, prims).map(|built| per(&built.accel))
            }))
            .ok()
            .and_then(Result::ok)
            .unwrap_or(Tally {
                rays: 0,
                failures: 1,
                worst: None,
            });
            Row {
                case: case.into(),
                structure: config.label(),
                kernel: prims.kernel(),
                rays: tally.rays,
                failures: tally.failures,
                worst_error: tally.worst,
                build_bytes: None,
                required_zero,
                skipped: false,
                note: String::new(),
            }
        })
        .collect()
}

/// One skipped row per structure and kernel for the leak case `case`, saying why;
/// required zero where the rows it stands for would be (the watertight kernel's).
fn skipped_rows(case: &str, note: &str) -> Vec<Row> {
    KERNELS
        .iter()
        .flat_map(|&kernel| {
            AccelConfig::all().into_iter().map(move |config| Row {
                case: case.into(),
                structure: config.label(),
                kernel,
                rays: 0,
                failures: 0,
                worst_error: None,
                build_bytes: None,
                required_zero: kernel == TriangleKernel::Watertight,
                skipped: true,
                note: note.into(),
            })
        })
        .collect()
}

fn prim_set(tris: &[Triangle], spheres: &[Sphere], kernel: TriangleKernel) -> PrimitiveSet {
    PrimitiveSet::new(tris.to_vec(), spheres.to_vec())
        .expect("stress scenes are finite")
        .with_kernel(kernel)
}

fn unit(rng: &mut Pcg64Mcg) -> Vec3 {
    loop {
        let v = Vec3::new(rng.random(), rng.random(), rng.random()) * 2.0 - Vec3::ONE;
        if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
            return v.normalize();
        }
    }
}

fn triangles_of(name: &str) -> Vec<Triangle> {
    raylab_datasets::resolve(name)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
        .prims
        .triangles()
        .to_vec()
}

/// Rays from outside `prims`' bounds towards random points inside them.
fn rays_into(prims: &PrimitiveSet, n: usize, rng: &mut Pcg64Mcg) -> Vec<Ray> {
    let b = prims.bounds();
    let (lo, ext) = if b.is_empty() {
        (Vec3::splat(-1.0), Vec3::splat(2.0))
    } else {
        (b.min, b.extent())
    };
    let radius = ext.length().max(1.0);
    (0..n)
        .map(|_| {
            let target = lo + ext * Vec3::new(rng.random(), rng.random(), rng.random());
            let o = lo + ext * 0.5 + unit(rng) * radius;
            Ray::new(o, target - o)
        })
        .collect()
}

/// An 8×8 tessellated square on z = 0 with integer vertices; the diagonal alternates, so
/// vertices have four or eight triangles around them.
fn tessellated_plane() -> Vec<Triangle> {
    let mut tris = Vec::new();
    for i in 0..8 {
        for j in 0..8 {
            let p = |di: i32, dj: i32| Vec3::new((i + di) as f32, (j + dj) as f32, 0.0);
            let (a, b, c, d) = (p(0, 0), p(1, 0), p(1, 1), p(0, 1));
            if (i + j) % 2 == 0 {
                tris.extend([Triangle::new(a, b, c), Triangle::new(a, c, d)]);
            } else {
                tris.extend([Triangle::new(a, b, d), Triangle::new(b, c, d)]);
            }
        }
    }
    tris
}

/// Case 2: rays exactly through shared edges and vertices of a tessellated plane. The
/// points and directions are dyadic, so `o = p − 4·d` is exact and every ray passes
/// through `p` at `t = 4`.
pub fn shared_edges(budget: Budget) -> Vec<Row> {
    let tris = tessellated_plane();
    let mut rng = Pcg64Mcg::seed_from_u64(SEED);
    let n = budget.pick(3000, 30_000);
    // Only points strictly inside the square: an edge on its border belongs to one
    // triangle, and watertightness promises nothing there.
    let inside = |p: Vec3| p.x > 0.0 && p.y > 0.0 && p.x < 8.0 && p.y < 8.0;
    let rays: Vec<Ray> = (0..n)
        .map(|i| {
            let p = loop {
                let tri = &tris[rng.random_range(0..tris.len())];
                let k = rng.random_range(0..3);
                let (a, b) = (tri.v[k], tri.v[(k + 1) % 3]);
                let p = match i % 3 {
                    0 => a,
                    1 => (a + b) * 0.5,
                    _ => a + (b - a) * (rng.random_range(1..64) as f32 / 64.0),
                };
                if inside(p) {
                    break p;
                }
            };
            let d = if i % 7 == 0 {
                -Vec3::Z
            } else {
                let s = |rng: &mut Pcg64Mcg| rng.random_range(-8..=8) as f32 / 8.0;
                let dz = if i % 5 == 0 { -0.125 } else { -1.0 };
                Vec3::new(s(&mut rng), s(&mut rng), dz)
            };
            Ray::new(p - d * 4.0, d)
        })
        .collect();
    let mut out = Vec::new();
    for kernel in KERNELS {
        let prims = prim_set(&tris, &[], kernel);
        let expected = naive_answers(&prims, &rays);
        out.extend(rows(
            "shared-edges/hit",
            &prims,
            kernel == TriangleKernel::Watertight,
            |a| {
                tally(rays.len(), |i, t| {
                    let h = a.closest_hit(&rays[i], &mut NoStats);
                    t.check(h.is_some());
                    if let Some(h) = h {
                        t.error(((h.t - 4.0) / 4.0).abs() as f64);
                    }
                })
            },
        ));
        out.extend(rows("shared-edges/tie-rule", &prims, true, |a| {
            agreement(a, &rays, &expected)
        }));
    }
    out
}

/// Rays where `a` differs from naive's answers, or the answers break the tie rule or
/// report a primitive twice.
fn agreement(a: &AnyAccel, rays: &[Ray], expected: &[Answers]) -> Tally {
    tally(rays.len(), |i, t| {
        let got = Answers::of(a, &rays[i]);
        t.check(got.is_consistent() && !got.compare(&expected[i]).any_difference());
    })
}

/// Whether the f64 reference must be matched at translation `shift` and scale `scale`
/// (base scene about 6 units across): where the scene spans at least 1e-4 of its distance
/// from the origin, i.e. at least ~1000 f32 ulps, the watertight kernel's t bound holds.
pub fn reference_required(shift: f64, scale: f64) -> bool {
    6.0 * scale >= 1e-4 * shift
}

/// Case 3: a scene translated by 1e2 … 1e6 and scaled by 1e-4 … 1e4, rays transformed
/// alike, against the f64 reference; and every structure against naive there.
pub fn far_and_scaled(budget: Budget) -> Vec<Row> {
    let mut tris = triangles_of("builtin:icosphere?level=2");
    tris.extend(triangles_of("builtin:soup?n=150&seed=3&size=3"));
    let spheres = [
        Sphere::new(Vec3::new(2.5, 0.0, 0.0), 0.5),
        Sphere::new(Vec3::new(0.0, 2.5, 0.0), 0.7),
        Sphere::new(Vec3::new(-2.0, -2.0, 1.0), 0.3),
    ];
    let base = PrimitiveSet::new(tris.clone(), spheres.to_vec()).expect("finite");
    let mut rng = Pcg64Mcg::seed_from_u64(SEED);
    let base_rays = rays_into(&base, budget.pick(150, 1000), &mut rng);
    let dir = DVec3::new(1.0, -0.6, 0.35);
    let mut out = Vec::new();
    for shift in [0.0, 1e2, 1e4, 1e6] {
        for scale in [1e-4, 1.0, 1e4] {
            let map = |p: Vec3| (p.as_dvec3() * scale + dir * shift).as_vec3();
            let t_tris: Vec<Triangle> = tris.iter().map(|t| Triangle { v: t.v.map(map) }).collect();
            let t_spheres: Vec<Sphere> = spheres
                .iter()
                .map(|s| Sphere::new(map(s.center), (s.radius as f64 * scale) as f32))
                .collect();
            let rays: Vec<Ray> = base_rays
                .iter()
                .map(|r| Ray::new(map(r.origin), (r.dir.as_dvec3() * scale).as_vec3()))
                .collect();
            let case = format!("far/t={shift:e},s={scale:e}");
            for kernel in KERNELS {
                let prims = prim_set(&t_tris, &t_spheres, kernel);
                let expected = naive_answers(&prims, &rays);
                let judged = judge_all(&prims, &rays, &expected);
                let required =
                    kernel == TriangleKernel::Watertight && reference_required(shift, scale);
                out.extend(rows(&format!("{case}/f64"), &prims, required, |a| {
                    tally(rays.len(), |i, t| {
                        let r = &rays[i];
                        let got = a.closest_hit(r, &mut NoStats);
                        // Equal to naive's answer: reuse its verdict (the f64 check is
                        // O(primitives) per ray).
                        let (ok, err) = if got == expected[i].closest {
                            judged[i]
                        } else {
                            judge(&prims, r, got)
                        };
                        t.check(ok);
                        if let Some(err) = err {
                            t.error(err);
                        }
                    })
                }));
                out.extend(rows(&format!("{case}/naive"), &prims, true, |a| {
                    agreement(a, &rays, &expected)
                }));
            }
        }
    }
    out
}

/// The f64 verdict on `got` and, where it hit the primitive the reference names, the
/// relative t error.
/// [`judge`] of naive's closest hit for every ray, in parallel.
fn judge_all(prims: &PrimitiveSet, rays: &[Ray], expected: &[Answers]) -> Vec<(bool, Option<f64>)> {
    rays.par_iter()
        .zip(expected)
        .map(|(r, e)| judge(prims, r, e.closest))
        .collect()
}

fn judge(prims: &PrimitiveSet, ray: &Ray, got: Option<Hit>) -> (bool, Option<f64>) {
    let ok = !matches!(check_reference(prims, ray, got), RefOutcome::Disagree(_));
    let err = got.and_then(|g| {
        reference::primitive(prims, g.prim, ray)
            .t
            .map(|rt| (g.t as f64 - rt).abs() / rt.abs().max(f64::MIN_POSITIVE))
    });
    (ok, err)
}
