//! How every experiment times: interleaved repeats, two clocks, an interval for every
//! median, and paired ratios.
//!
//! On a shared machine the speed of the whole machine drifts by more than the
//! differences between structures, so timings are only comparable when taken
//! together. [`interleave`] times repeat r of every item (structure, parameter variant,
//! kernel) before repeat r + 1 of any, rotating the order each round, so drift lands on
//! all items alike; the ratio of two items' times taken round by round ([`paired`])
//! then cancels what the machine did in that round. Each pass records the wall clock and
//! the CPU time of the threads that did the work ([`Pass`]).
//!
//! Passes taken in one process agree with each other better than with passes of another
//! process: on this kind of shared machine the ratio of two structures moved by 3-10%
//! between processes while staying within 1-2% inside one, and neither rebuilding the
//! structures nor waiting a minute inside the process reproduced the difference. An
//! interval from one process is then too narrow to predict the next run. So `raylab run`
//! times every cell in [`BLOCKS`] blocks, each block a process of its own, and the
//! interval of a median is taken over the blocks ([`Interval::of_blocks`]): it is as wide
//! as the processes disagree. One block of passes (`raylab bench`) gets the
//! distribution-free interval from order statistics ([`Interval::of`]).

use cpu_time::ThreadTime;
use statrs::distribution::{ContinuousCDF, StudentsT};
use std::time::{Duration, Instant};

/// The half-width, relative to the median, that the repeats aim for.
pub const TARGET: f64 = 0.03;

/// Beyond this half-width a timing is flagged `unstable` in the CSV and the report.
pub const UNSTABLE: f64 = 0.05;

/// The fewest repeats whose order-statistic interval of the median reaches 95%
/// coverage: with 6 samples, [min, max] covers the median with probability
/// 1 − 2·2⁻⁶ = 96.9%; with 5 it would be 93.8%.
pub const MIN_REPEATS: usize = 6;

/// One timed pass: wall time, and CPU time of the threads that traced (the calling
/// thread's own clock for a one-thread pass, the sum over the pool's workers for a
/// parallel one). CPU time below wall time means the threads waited: descheduled by
/// a neighbour on a shared machine, or idle at the end of a parallel pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pass {
    pub wall: Duration,
    pub cpu: Duration,
}

impl Pass {
    /// Times `work` on the calling thread.
    pub fn time(work: impl FnOnce()) -> Pass {
        let cpu = ThreadTime::now();
        let wall = Instant::now();
        work();
        Pass {
            wall: wall.elapsed(),
            cpu: cpu.elapsed(),
        }
    }

    /// Times `work`, which runs on `pool`'s workers, summing their CPU clocks, read
    /// before and after on every worker (outside the timed region's hot loop). With one
    /// worker the work runs on the calling thread, whose clock is read instead.
    pub fn time_on(pool: &rayon::ThreadPool, work: impl FnOnce()) -> Pass {
        if pool.current_num_threads() == 1 {
            return Pass::time(work);
        }
        let clocks = |pool: &rayon::ThreadPool| -> Vec<Duration> {
            pool.broadcast(|_| ThreadTime::now().as_duration())
        };
        let before = clocks(pool);
        let wall = Instant::now();
        work();
        let wall = wall.elapsed();
        let after = clocks(pool);
        let cpu = after
            .iter()
            .zip(&before)
            .map(|(a, b)| a.saturating_sub(*b))
            .sum();
        Pass { wall, cpu }
    }

    /// The pass of one lap of a pass that traced its set `laps` times.
    pub fn per_lap(self, laps: u32) -> Pass {
        Pass {
            wall: self.wall / laps.max(1),
            cpu: self.cpu / laps.max(1),
        }
    }

    pub fn wall_ms(&self) -> f64 {
        self.wall.as_secs_f64() * 1e3
    }

    pub fn cpu_ms(&self) -> f64 {
        self.cpu.as_secs_f64() * 1e3
    }
}

/// A median with its 95% interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Median (the mean of the middle two for an even count).
    pub median: f64,
    /// Lower end of the interval.
    pub lo: f64,
    /// Upper end of the interval.
    pub hi: f64,
    /// Samples it was computed from.
    pub n: usize,
}

impl Interval {
    /// The median of `samples` and its distribution-free confidence interval from order
    /// statistics: the j-th smallest and j-th largest sample, with j the largest rank for
    /// which the interval still covers the true median with probability at least 95%
    /// (the number of samples below the median is Binomial(n, 1/2)). With fewer than
    /// [`MIN_REPEATS`] samples no rank reaches 95% and the interval is the range, whose
    /// coverage is 1 − 2^(1−n) (75% for 3). `None` for no samples.
    pub fn of(samples: &[f64]) -> Option<Interval> {
        let mut x: Vec<f64> = samples.to_vec();
        if x.is_empty() {
            return None;
        }
        let median = median_of(&mut x);
        let n = x.len();
        let j = order_rank(n);
        Some(Interval {
            median,
            lo: x[j - 1],
            hi: x[n - j],
            n,
        })
    }

    /// Largest deviation of the interval's ends from the median, relative to it.
    pub fn half_width(&self) -> f64 {
        if self.median == 0.0 {
            return 0.0;
        }
        ((self.median - self.lo).max(self.hi - self.median)) / self.median.abs()
    }

    /// Wider than ±[`UNSTABLE`].
    pub fn unstable(&self) -> bool {
        self.half_width() > UNSTABLE
    }
}

/// Blocks a cell of `raylab run` is timed in, each in a process of its own (see the
/// module notes), unless its experiment says otherwise (`blocks`). Five is where Student's t quantile for the blocks' spread (2.78) stops
/// dominating the interval; three would make it 4.30.
pub const BLOCKS: usize = 5;

impl Interval {
    /// The median of all samples with a 95% interval that accounts for blocks (processes)
    /// differing by more than the samples within a block: Student's t interval for the
    /// mean of the block medians (the blocks as the independent replicates; Kalibera and
    /// Jones 2013, "Rigorous benchmarking in reasonable time"), widened where needed to
    /// contain the order-statistic interval of all samples pooled, which is what remains
    /// when the blocks agree. With one non-empty block this is [`Interval::of`].
    ///
    /// When every block median is positive (times, ratios of times) the t interval is
    /// taken over their logarithms: processes move a timing by a factor, not by an
    /// amount, and on the linear scale three blocks that disagree by a few times put the
    /// lower end of a time or a ratio below zero. On the log scale it stays positive,
    /// and the interval of an inverted ratio is the inverse of the ratio's.
    pub fn of_blocks(blocks: &[Vec<f64>]) -> Option<Interval> {
        let blocks: Vec<&Vec<f64>> = blocks.iter().filter(|b| !b.is_empty()).collect();
        let pooled: Vec<f64> = blocks.iter().flat_map(|b| b.iter().copied()).collect();
        let whole = Interval::of(&pooled)?;
        if blocks.len() < 2 {
            return Some(whole);
        }
        let medians: Vec<f64> = blocks.iter().map(|b| median_of(&mut b.to_vec())).collect();
        let (lo, hi) = if medians.iter().all(|&m| m > 0.0) {
            let logs: Vec<f64> = medians.iter().map(|m| m.ln()).collect();
            let (mean, half) = t_interval(&logs);
            ((mean - half).exp(), (mean + half).exp())
        } else {
            let (mean, half) = t_interval(&medians);
            (mean - half, mean + half)
        };
        Some(Interval {
            median: whole.median,
            lo: lo.min(whole.lo),
            hi: hi.max(whole.hi),
            n: pooled.len(),
        })
    }
}

/// The mean of at least two replicates and the half-width of its 95% Student's t interval.
fn t_interval(x: &[f64]) -> (f64, f64) {
    let k = x.len() as f64;
    let mean = x.iter().sum::<f64>() / k;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1.0);
    let t = StudentsT::new(0.0, 1.0, k - 1.0)
        .expect("at least one degree of freedom")
        .inverse_cdf(0.975);
    (mean, t * (var / k).sqrt())
}

/// The median of `x` (sorted in place; the mean of the middle two for an even count).
fn median_of(x: &mut [f64]) -> f64 {
    x.sort_by(f64::total_cmp);
    let n = x.len();
    if n % 2 == 1 {
        x[n / 2]
    } else {
        (x[n / 2 - 1] + x[n / 2]) * 0.5
    }
}

/// The 1-based rank j of the order-statistic interval [x_(j), x_(n+1−j)] for the median
/// at 95%: the largest j with P(Binomial(n, 1/2) ≤ j − 1) ≤ 2.5%, at least 1.
fn order_rank(n: usize) -> usize {
    // P(B <= k) summed in f64: exact enough for any repeat count an experiment makes.
    let mut below = 0.0;
    let mut term = 0.5f64.powi(n as i32);
    let mut j = 0;
    loop {
        // `below` becomes P(B <= j): rank j + 1 is allowed when it is at most 2.5%.
        below += term;
        if below > 0.025 || 2 * (j + 1) > n {
            return j.max(1);
        }
        j += 1;
        // P(B = j) from P(B = j - 1).
        term *= (n + 1 - j) as f64 / j as f64;
    }
}

/// Rays a timed pass traces at least, unless an experiment says otherwise (its
/// `pass_rays`): a smaller set is traced [`laps_for`] times per pass. A pass of a few hundred rays lasts tens of microseconds, where what the previous
/// structure left in the caches and branch predictors decides the time. The lap count
/// follows from the set's size alone, never from a timing, so two runs time the same
/// work.
pub const MIN_PASS_RAYS: usize = 20_000;

/// How many times a pass traces a set of `rays` rays to reach `pass_rays`.
pub fn laps_for(rays: usize, pass_rays: usize) -> u32 {
    pass_rays.div_ceil(rays.max(1)).min(10_000) as u32
}

/// Rounds never exceeded unless an experiment asks for more repeats: past it the interval
/// narrows by little for the time it costs.
pub const MAX_ROUNDS: usize = 50;

/// How long to go on repeating.
#[derive(Clone, Copy, Debug)]
pub struct Schedule {
    /// Rounds always made (at least [`MIN_REPEATS`] is what gives a 95% interval).
    pub min_rounds: usize,
    /// Rounds never exceeded.
    pub max_rounds: usize,
    /// Once `min_rounds` are done, no new round starts after this much time in the cell.
    pub cap: Duration,
}

impl Schedule {
    /// The schedule of one item timed on its own (a kernel, an offset, a render): at
    /// least `repeats` rounds and as many as give the median a 95% interval, more until
    /// it is within ±[`TARGET`] or `cap` is spent.
    pub fn alone(repeats: usize, cap: Duration) -> Schedule {
        let min_rounds = repeats.max(MIN_REPEATS);
        Schedule {
            min_rounds,
            max_rounds: MAX_ROUNDS.max(min_rounds),
            cap,
        }
    }
}

/// Times every item round robin: one warm-up pass each, then rounds of one pass of every
/// item, the order rotated by one each round (so no item always follows the same
/// neighbour or always goes first after a pause), until every item's wall-time interval
/// is within ±[`TARGET`] and `min_rounds` are done, or the schedule's cap. Returns, per
/// item, its passes in round order (so index r of two items is one pair).
pub fn interleave<T>(
    items: &[T],
    schedule: Schedule,
    mut pass: impl FnMut(&T) -> Pass,
) -> Vec<Vec<Pass>> {
    for item in items {
        pass(item);
    }
    let n = items.len();
    let mut passes: Vec<Vec<Pass>> = vec![Vec::new(); n];
    let started = Instant::now();
    for round in 0..schedule.max_rounds.max(1) {
        if round >= schedule.min_rounds {
            let settled = passes.iter().all(|p| {
                let ms: Vec<f64> = p.iter().map(Pass::wall_ms).collect();
                Interval::of(&ms).is_some_and(|i| i.half_width() <= TARGET)
            });
            if settled || started.elapsed() >= schedule.cap {
                break;
            }
        }
        for k in 0..n {
            let i = (k + round) % n;
            let p = pass(&items[i]);
            passes[i].push(p);
        }
    }
    passes
}

/// The wall-time interval of passes taken in blocks (one block for a single spell).
pub fn wall(blocks: &[Vec<Pass>]) -> Option<Interval> {
    Interval::of_blocks(&map_blocks(blocks, Pass::wall_ms))
}

/// The median CPU time of passes taken in blocks, in milliseconds.
pub fn cpu_median(blocks: &[Vec<Pass>]) -> Option<f64> {
    Interval::of(&map_blocks(blocks, Pass::cpu_ms).concat()).map(|i| i.median)
}

/// The paired ratio of `a`'s wall time to `b`'s, taken pass by pass within each block
/// over the passes both have, each pass divided by its `per` (the rays it traced, when
/// the two traced different numbers), with the interval of its median.
pub fn paired(a: &[Vec<Pass>], a_per: f64, b: &[Vec<Pass>], b_per: f64) -> Option<Interval> {
    let ratios: Vec<Vec<f64>> = a
        .iter()
        .zip(b)
        .map(|(a, b)| {
            a.iter()
                .zip(b)
                .filter(|(_, pb)| pb.wall > Duration::ZERO)
                .map(|(pa, pb)| (pa.wall.as_secs_f64() / a_per) / (pb.wall.as_secs_f64() / b_per))
                .collect()
        })
        .collect();
    Interval::of_blocks(&ratios)
}

fn map_blocks(blocks: &[Vec<Pass>], f: impl Fn(&Pass) -> f64) -> Vec<Vec<f64>> {
    blocks.iter().map(|b| b.iter().map(&f).collect()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(v: f64) -> Pass {
        Pass {
            wall: Duration::from_secs_f64(v / 1e3),
            cpu: Duration::from_secs_f64(v / 2e3),
        }
    }

    #[test]
    fn order_statistic_ranks_follow_the_binomial() {
        // j for n: the tabulated distribution-free intervals of the median at 95%
        // (for n = 10, [x(2), x(9)]: 1 − 2·P(B ≤ 1) = 97.9%; x(3) would be 89.1%).
        let ranks: Vec<usize> = [3, 5, 6, 8, 9, 10, 12, 17, 20, 30]
            .iter()
            .map(|&n| order_rank(n))
            .collect();
        assert_eq!(ranks, [1, 1, 1, 1, 2, 2, 3, 5, 6, 10]);
    }

    #[test]
    fn a_known_sample_gives_a_known_interval() {
        let x = [5.0, 1.0, 4.0, 2.0, 3.0, 6.0, 9.0, 7.0, 8.0, 10.0];
        let i = Interval::of(&x).unwrap();
        assert_eq!((i.median, i.lo, i.hi, i.n), (5.5, 2.0, 9.0, 10));
        let i = Interval::of(&[3.0, 1.0, 2.0]).unwrap();
        assert_eq!((i.median, i.lo, i.hi), (2.0, 1.0, 3.0));
        assert_eq!(i.half_width(), 0.5);
        assert!(i.unstable());
        let tight = Interval::of(&[100.0, 101.0, 99.0, 100.5, 99.5, 100.0]).unwrap();
        assert_eq!(tight.half_width(), 0.01);
        assert!(!tight.unstable());
        assert_eq!(Interval::of(&[]), None);
    }

    #[test]
    fn paired_ratios_cancel_a_shared_drift() {
        // The machine slows down by 2x over the rounds; b is always 2x faster than a.
        let drift = [1.0, 1.2, 1.5, 1.8, 2.0, 1.1];
        let a: Vec<Pass> = drift.iter().map(|d| ms(10.0 * d)).collect();
        let b: Vec<Pass> = drift.iter().map(|d| ms(5.0 * d)).collect();
        let (a, b) = (vec![a], vec![b]);
        let r = paired(&a, 1.0, &b, 1.0).unwrap();
        assert!(
            (r.median - 2.0).abs() < 1e-9 && r.half_width() < 1e-9,
            "{r:?}"
        );
        // The unpaired medians are spread by the drift, the ratio is not.
        assert!(wall(&a).unwrap().unstable());
        // Per-ray normalisation: a traced 100 rays, b 1000.
        let r = paired(&a, 100.0, &b, 1000.0).unwrap();
        assert!((r.median - 20.0).abs() < 1e-9);
        assert_eq!(cpu_median(&a).unwrap(), wall(&a).unwrap().median / 2.0);
    }

    #[test]
    fn interleaving_rotates_and_stops_when_settled_or_capped() {
        let mut order = Vec::new();
        let schedule = Schedule {
            min_rounds: 3,
            max_rounds: 50,
            cap: Duration::from_secs(60),
        };
        let passes = interleave(&[0, 1, 2], schedule, |&i| {
            order.push(i);
            ms(10.0)
        });
        // Warm-up 0 1 2, then rounds rotated: 0 1 2, 1 2 0, 2 0 1; identical passes
        // settle at the minimum.
        assert_eq!(order, [0, 1, 2, 0, 1, 2, 1, 2, 0, 2, 0, 1]);
        assert!(passes.iter().all(|p| p.len() == 3));
        // Noisy passes go on to the maximum when the cap allows.
        let mut k = 0u32;
        let noisy = interleave(&[0], schedule, |_| {
            k += 1;
            ms(if k.is_multiple_of(2) { 10.0 } else { 20.0 })
        });
        assert_eq!(noisy[0].len(), 50);
        // ... and stop at the minimum when the cap is already spent.
        let capped = Schedule {
            cap: Duration::ZERO,
            ..schedule
        };
        k = 0;
        let noisy = interleave(&[0], capped, |_| {
            k += 1;
            ms(if k.is_multiple_of(2) { 10.0 } else { 20.0 })
        });
        assert_eq!(noisy[0].len(), 3);
    }

    #[test]
    fn small_sets_are_traced_in_laps_fixed_by_their_size() {
        assert_eq!(laps_for(MIN_PASS_RAYS, MIN_PASS_RAYS), 1);
        assert_eq!(laps_for(100_000, MIN_PASS_RAYS), 1);
        assert_eq!(laps_for(1000, MIN_PASS_RAYS), 20);
        assert_eq!(laps_for(3000, MIN_PASS_RAYS), 7);
        assert_eq!(laps_for(1000, 2000), 2);
        assert_eq!(laps_for(0, MIN_PASS_RAYS), 10_000);
        assert_eq!(ms(8.0).per_lap(4), ms(2.0));
    }

    #[test]
    fn blocks_that_disagree_widen_the_interval() {
        let spell =
            |centre: f64| -> Vec<f64> { (0..8).map(|i| centre + 0.01 * i as f64).collect() };
        // One block is the order-statistic interval.
        let one = spell(1.0);
        assert_eq!(
            Interval::of_blocks(std::slice::from_ref(&one)),
            Interval::of(&one)
        );
        // Three blocks that agree give the interval of their pooled samples ...
        let agree = Interval::of_blocks(&[spell(1.0), spell(1.0), spell(1.0)]).unwrap();
        assert_eq!(
            agree,
            Interval::of(&[spell(1.0), spell(1.0), spell(1.0)].concat()).unwrap()
        );
        // ... three that do not, one spanning their disagreement, though each block on
        // its own is as tight as before.
        let apart = Interval::of_blocks(&[spell(1.0), spell(1.2), spell(1.4)]).unwrap();
        assert_eq!(apart.n, 24);
        assert!(apart.lo <= 1.04 && apart.hi >= 1.36, "{apart:?}");
        assert!(apart.lo <= apart.median && apart.median <= apart.hi);
        assert!(Interval::of(&spell(1.2)).unwrap().half_width() < 0.05);
        // Block medians 1.035, 1.235, 1.435; their logarithms have mean 0.202212 and sd
        // 0.163562, t(2) = 4.303, so exp(0.202212 ∓ 4.303 · 0.163562 / √3) (computed
        // apart from this code).
        assert!((apart.lo - 0.815_382_914_036_307).abs() < 1e-9, "{apart:?}");
        assert!((apart.hi - 1.837_713_753_137_802).abs() < 1e-9, "{apart:?}");
        // Empty blocks are ignored; no samples at all is no interval.
        assert_eq!(
            Interval::of_blocks(&[vec![], one.clone()]),
            Interval::of(&one)
        );
        assert_eq!(Interval::of_blocks(&[vec![], vec![]]), None);
    }

    #[test]
    fn blocks_a_factor_apart_keep_the_interval_positive_and_inverse_for_inverses() {
        // Three processes that put a ratio at 0.1, 1 and 10: on the linear scale the t
        // interval would be 3.7 ± 13.5, below zero; on the log scale it is
        // exp(0 ∓ 4.303 · 2.302585 / √3) = 0.00328 to 304.9.
        let ratios = [vec![0.1; 4], vec![1.0; 4], vec![10.0; 4]];
        let r = Interval::of_blocks(&ratios).unwrap();
        // Relative to 1e-9: statrs's t quantile and the one these were computed with
        // differ in the tenth digit, which the wide interval magnifies.
        assert!((r.lo / 0.003_279_912_728_070 - 1.0).abs() < 1e-9, "{r:?}");
        assert!((r.hi / 304.886_160_976_727 - 1.0).abs() < 1e-9, "{r:?}");
        // The same ratios the other way round: the interval of 1/x is 1/(that of x).
        let inverse: Vec<Vec<f64>> = ratios
            .iter()
            .map(|b| b.iter().map(|x| 1.0 / x).collect())
            .collect();
        let i = Interval::of_blocks(&inverse).unwrap();
        assert!((i.lo * r.hi - 1.0).abs() < 1e-12 && (i.hi * r.lo - 1.0).abs() < 1e-12);
        // A block median of zero (nothing measured) leaves the linear scale.
        let zero = Interval::of_blocks(&[vec![0.0; 4], vec![1.0; 4], vec![2.0; 4]]).unwrap();
        let half = 4.302_652_729_911_275 * 1.0 / 3f64.sqrt();
        assert!((zero.lo - (1.0 - half)).abs() < 1e-9, "{zero:?}");
    }

    #[test]
    fn paired_ratios_pair_within_blocks() {
        // Block 2 runs on a machine twice as slow: the ratio is the same in both.
        let a = vec![vec![ms(10.0); 4], vec![ms(20.0); 4]];
        let b = vec![vec![ms(5.0); 4], vec![ms(10.0); 4]];
        let r = paired(&a, 1.0, &b, 1.0).unwrap();
        assert_eq!((r.median, r.lo, r.hi, r.n), (2.0, 2.0, 2.0, 8));
        // Unpaired, the blocks disagree by 2x and the interval says so.
        let w = wall(&a).unwrap();
        assert!(w.lo <= 10.0 && w.hi >= 20.0, "{w:?}");
    }

    #[test]
    fn the_clocks_measure_work() {
        let spin = || {
            let mut x = 0u64;
            for i in 0..5_000_000u64 {
                x = std::hint::black_box(x.wrapping_mul(31).wrapping_add(i));
            }
            std::hint::black_box(x);
        };
        let p = Pass::time(spin);
        assert!(p.wall > Duration::ZERO && p.cpu > Duration::ZERO);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let p = Pass::time_on(&pool, || {
            pool.install(|| rayon::join(spin, spin));
        });
        assert!(p.cpu > Duration::ZERO, "{p:?}");
    }
}
