//! Estimated run time of the pieces of a spec, so that `raylab run --shard K/N` can split
//! a spec into parts that take about as long as each other (`crate::shard`).
//!
//! The estimates only rank pieces against each other; they are not predictions of a
//! machine's time. The constants come from the default suite's committed results
//! (`results/default/`, commit e3e790c), and each piece's estimate follows the
//! schedule its timing code really runs (rounds, caps, laps, naive's prefixes), taken
//! from the same functions, so that a change of schedule moves the estimate with it.
//! Over the default suite they add up to 8.7 minutes, where its committed run took 8
//! (the million-triangle scaling cell, the largest piece, 164 s).
//!
//! Everything is integer nanoseconds, with no floating-point function whose last bit a
//! machine's maths library decides: every process of every shard, on whatever host,
//! must compute the very same costs, or two shards would split the spec differently.

use crate::timing::Schedule;
use raylab_accel::AccelConfig;

/// One build of a structure, per primitive: the structures that build took 1 to 5.6 µs
/// per primitive on the million-triangle soup of `scaling.csv`.
const BUILD_NS_PER_PRIM: u128 = 2_000;

/// One ray/primitive test of the naive structure: 5·10⁶ tests took 125 ms in
/// `scaling.csv`'s naive rows, at every size.
const TEST_NS: u128 = 25;

/// One ray through a tree, grid or octree, per level of log2 of the primitives: from
/// 0.4–1 µs per ray at a thousand primitives to 4–11 µs at a million in `scaling.csv`,
/// which a cost logarithmic in the scene size follows well enough to rank pieces.
const LEVEL_NS: u128 = 200;

/// One build of `config` over `prims` primitives (naive builds nothing).
pub fn build(config: &AccelConfig, prims: usize) -> u128 {
    if config.is_naive() {
        0
    } else {
        prims as u128 * BUILD_NS_PER_PRIM
    }
}

/// One pass of `rays` rays through `config` over `prims` primitives on `threads`
/// workers.
pub fn trace(config: &AccelConfig, prims: usize, rays: usize, threads: usize) -> u128 {
    let per_ray = if config.is_naive() {
        prims as u128 * TEST_NS
    } else {
        u128::from((prims.max(2) as u64).ilog2()) * LEVEL_NS
    };
    rays as u128 * per_ray / threads.max(1) as u128
}

/// `tests` ray/primitive tests of the naive structure, as reference answers take them.
pub fn naive_tests(tests: u128) -> u128 {
    tests * TEST_NS
}

/// Timing by `schedule` a round whose passes take `round` together: one warm-up round,
/// then the rounds it always makes, then more until the cap, as when the interval never
/// settles (on a shared machine, often).
pub fn timed(schedule: &Schedule, round: u128) -> u128 {
    let least = schedule.min_rounds as u128 * round;
    let most = schedule.max_rounds as u128 * round;
    round + least.max(schedule.cap.as_nanos().min(most))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn a_round_is_timed_at_least_min_rounds_and_at_most_until_the_cap() {
        let schedule = Schedule {
            min_rounds: 6,
            max_rounds: 50,
            cap: Duration::from_secs(3),
        };
        let second = 1_000_000_000;
        // Slow rounds: the rounds always made exceed the cap.
        assert_eq!(timed(&schedule, second), 7 * second);
        // Fast rounds: until the cap, not beyond the last round.
        assert_eq!(timed(&schedule, second / 10), second / 10 + 3 * second);
        assert_eq!(timed(&schedule, 1000), 51 * 1000);
    }

    #[test]
    fn naive_costs_grow_with_the_scene_and_trees_with_its_logarithm() {
        let naive = AccelConfig::parse("naive").unwrap();
        let bvh = AccelConfig::parse("bvh").unwrap();
        assert_eq!(build(&naive, 1_000_000), 0);
        assert_eq!(trace(&naive, 1000, 10, 1), 1000 * trace(&naive, 1, 10, 1));
        assert_eq!(trace(&bvh, 1 << 20, 10, 1), 2 * trace(&bvh, 1 << 10, 10, 1));
        assert_eq!(trace(&bvh, 1 << 20, 10, 4), trace(&bvh, 1 << 20, 10, 1) / 4);
    }
}
