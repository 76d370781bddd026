//! Timing and counting one structure on one ray set, the same way for every experiment:
//! a warm-up pass, then timed repeats of the uncounted query (see [`crate::timing`]),
//! then one separate counted pass of the same code, and answers checked against
//! naive before any speed is reported (tinybvh's speed test does the same).

use raylab_accel::verify::differs;
use raylab_accel::{Accelerator, Answers, AnyAccel, Counters, NoStats};
use raylab_geom::{PrimitiveSet, Ray};
use raylab_scene::RayKind;
use rayon::prelude::*;

/// The query a ray kind stands for: shadow rays ask any-hit, the others closest-hit.
pub fn query_for(kind: RayKind) -> Query {
    if kind == RayKind::Shadow {
        Query::Any
    } else {
        Query::Closest
    }
}

/// Which query is timed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Query {
    /// `closest_hit`.
    Closest,
    /// `any_hit`.
    Any,
    /// `for_each_hit` through every hit: the query the SAH's cost model assumes, rays
    /// that do not stop at the first hit.
    All,
}

/// Runs `query` for one ray; whether it hit anything.
fn run_query<A: Accelerator, S: raylab_accel::Stats>(
    accel: &A,
    r: &Ray,
    query: Query,
    stats: &mut S,
) -> bool {
    match query {
        Query::Closest => accel.closest_hit(r, stats).is_some(),
        Query::Any => accel.any_hit(r, stats),
        Query::All => {
            let mut hits = 0usize;
            let _ = accel.for_each_hit(r, stats, |_| {
                hits += 1;
                std::ops::ControlFlow::Continue(())
            });
            hits > 0
        }
    }
}

/// Traces every ray once with `threads` workers; returns the number of hits so the work
/// cannot be optimised away.
pub fn trace<A: Accelerator>(
    accel: &A,
    rays: &[Ray],
    query: Query,
    pool: &rayon::ThreadPool,
) -> usize {
    let one = |r: &Ray| run_query(accel, r, query, &mut NoStats);
    if pool.current_num_threads() == 1 {
        rays.iter().filter(|r| one(r)).count()
    } else {
        // Chunks amortise scheduling; 256 rays is well above rayon's per-task overhead.
        pool.install(|| {
            rays.par_chunks(256)
                .map(|c| c.iter().filter(|r| one(r)).count())
                .sum()
        })
    }
}

/// Work of one counted pass of the same query, on `pool`'s workers: each chunk of rays
/// counts into its own [`Counters`] and the totals are summed, which is exact for
/// integers in any order, so the counts do not depend on the thread count.
pub fn count<A: Accelerator>(
    accel: &A,
    rays: &[Ray],
    query: Query,
    pool: &rayon::ThreadPool,
) -> Counters {
    let chunk = |rays: &[Ray]| {
        let mut c = Counters::default();
        for r in rays {
            run_query(accel, r, query, &mut c);
        }
        c
    };
    pool.install(|| {
        rays.par_chunks(256)
            .map(chunk)
            .reduce(Counters::default, |mut a, b| {
                a.add(&b);
                a
            })
    })
}

/// Rays of `rays` whose answers (closest, any, all hits) differ from `reference`'s,
/// checked on every core: it is not timed.
pub fn mismatches(reference: &[Answers], accel: &AnyAccel<'_>, rays: &[Ray]) -> u64 {
    rays.par_iter()
        .zip(reference)
        .filter(|(r, want)| differs(accel, r, want))
        .count() as u64
}

/// Naive's answers (closest, any, all hits) to `rays`, the reference every structure is
/// checked against, computed on every core: it is not timed.
pub fn reference(prims: &PrimitiveSet, rays: &[Ray]) -> Vec<Answers> {
    let naive = raylab_accel::Built::naive(prims);
    rays.par_iter()
        .map(|r| Answers::of(&naive.accel, r))
        .collect()
}

/// The naive structure tests every primitive; above this many ray/primitive tests it is
/// used as the reference on a prefix of the ray set only.
pub const NAIVE_TEST_BUDGET: u64 = 50_000_000;

/// Ray/primitive tests per timed pass of the naive structure (an experiment's
/// `naive_tests`; `--quick` takes a tenth): it is timed in every interleaved round, so
/// its prefix is kept to a small part of a round.
pub const NAIVE_TIMED_TESTS: u64 = 5_000_000;

/// Ray/primitive tests of naive's reference answers, against which a cell checks every
/// structure: ten times its timed prefix's (`naive_tests`), so [`NAIVE_TEST_BUDGET`]
/// by default and a tenth of it with `--quick`.
pub fn verify_budget(naive_tests: u64) -> u64 {
    naive_tests.saturating_mul(NAIVE_TEST_BUDGET / NAIVE_TIMED_TESTS)
}

/// How many rays naive can afford on a scene of `prims` primitives within `budget`
/// ray/primitive tests per pass (at least 64).
pub fn naive_sample(prims: usize, rays: usize, budget: u64) -> usize {
    let affordable = (budget / (prims.max(1) as u64)).max(64) as usize;
    affordable.min(rays)
}

/// A rayon pool with exactly `threads` workers.
pub fn pool(threads: usize) -> anyhow::Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start {threads} threads: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use raylab_accel::{AnyAccel, Built};

    #[test]
    fn counts_are_identical_across_runs_and_thread_counts_for_every_structure() {
        let scene = raylab_datasets::resolve("builtin:soup?n=2000&seed=3").unwrap();
        let naive = Built::naive(&scene.prims);
        let (one, two) = (pool(1).unwrap(), pool(2).unwrap());
        for kind in [RayKind::Random, RayKind::Shadow] {
            let rays = raylab_scene::generate_rays(&scene, &naive.accel, kind, 3000, 5);
            let query = query_for(kind);
            for config in raylab_accel::AccelConfig::all_forms() {
                let built = AnyAccel::build(&config, &scene.prims).unwrap();
                let first = count(&built.accel, &rays, query, &one);
                assert!(first.prims_tested > 0, "{config}: {first:?}");
                assert_eq!(count(&built.accel, &rays, query, &one), first, "{config}");
                assert_eq!(count(&built.accel, &rays, query, &two), first, "{config}");
            }
        }
    }

    #[test]
    fn threads_do_not_change_what_is_traced() {
        let scene = raylab_datasets::resolve("builtin:soup?n=300&seed=2").unwrap();
        let naive = Built::naive(&scene.prims);
        let rays = raylab_scene::generate_rays(&scene, &naive.accel, RayKind::Random, 1000, 1);
        let one = trace(&naive.accel, &rays, Query::Closest, &pool(1).unwrap());
        let two = trace(&naive.accel, &rays, Query::Closest, &pool(2).unwrap());
        assert_eq!(one, two);
        assert!(one > 0);
        assert_eq!(
            count(&naive.accel, &rays, Query::Closest, &pool(1).unwrap()).prims_tested,
            300 * 1000
        );
        assert!(
            count(&naive.accel, &rays, Query::Any, &pool(1).unwrap()).prims_tested < 300 * 1000,
            "any-hit stops early"
        );
        assert_eq!(naive_sample(1_000_000, 10_000, NAIVE_TEST_BUDGET), 64);
        assert_eq!(naive_sample(1000, 10_000, NAIVE_TEST_BUDGET), 10_000);
        assert_eq!(naive_sample(10_000, 10_000, 5_000_000), 500);
    }
}
