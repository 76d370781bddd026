//! The structure experiments of a run (`scaling`, `scenes`, `params`, `sah-vs-measured`),
//! measured in blocks.
//!
//! A cell is a scene, a ray kind and a thread count, timed for every structure of its
//! experiment. Every cell is timed in [`timing::BLOCKS`] blocks, each block in a process
//! of its own (`raylab run` starts them one after another, see `crate::run`), over
//! structures that process built, and every interval is taken over the blocks
//! ([`timing::Interval::of_blocks`]): passes inside one process agree better than
//! processes do. Ray sets are seeded, so every process traces the same rays. Counts and
//! the check against naive come from one more build in the parent process.
//!
//! A cell that two experiments share (the same scene, ray kind, threads, rays, repeats
//! and structures) is measured once, by the first, and the second copies its rows, so
//! two tables of one report cannot disagree about it. A shard (`crate::shard`) keeps only
//! some units; the rows it gives are those of its units, copies included.

use crate::cost;
use crate::measure::{self, query_for};
use crate::record::Record;
use crate::spec::{Experiment, Kind};
use crate::timing::{self, Pass, Schedule};
use anyhow::Result;
use indicatif::ProgressBar;
use raylab_accel::{AccelConfig, Accelerator, Answers, AnyAccel, Built, SahConstants};
use raylab_geom::{PrimitiveSet, Ray};
use raylab_scene::{RayKind, Scene, generate_rays};
use std::collections::HashMap;
use std::hint::black_box;
use std::time::Duration;

/// The experiments that time structures on ray sets; the others time renders or kernels.
pub fn times_structures(kind: Kind) -> bool {
    !matches!(kind, Kind::TimeVsError | Kind::RenderError | Kind::Ablation)
}

/// What makes two experiments' measurements of a cell the same measurement.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
struct CellKey {
    scene: String,
    kind: RayKind,
    rays: usize,
    threads: usize,
    repeats: usize,
    structures: Vec<String>,
    rel_to: String,
    /// `sah-vs-measured` also counts all-hits queries, which the others do not.
    all_hits: bool,
}

/// One experiment's structures on one scene and thread count, over the ray kinds it
/// measures itself.
struct Unit<'e> {
    exp: &'e Experiment,
    seed: u64,
    configs: Vec<AccelConfig>,
    scene: String,
    threads: usize,
    kinds: Vec<RayKind>,
    sets: Vec<RaySet>,
    /// `passes[set][structure][block]`.
    passes: Vec<Vec<Vec<Vec<Pass>>>>,
    /// `build_ms[structure]`, one per block and more from the last builds.
    build_ms: Vec<Vec<f64>>,
    /// Rows per ray kind, once the last sweep is done.
    rows: Vec<Vec<Record>>,
}

/// A ray set of a cell.
struct RaySet {
    kind: RayKind,
    rays: Vec<Ray>,
}

/// Every structure cell of a run, measured together.
pub struct Cells<'e> {
    units: Vec<Unit<'e>>,
    /// Where each experiment's (scene, threads, kind) rows come from: a unit and the
    /// index of the kind in it.
    sources: HashMap<(usize, String, usize, RayKind), (usize, usize)>,
    seed: u64,
}

impl<'e> Cells<'e> {
    /// The cells of `experiments` (the others are skipped), each owned by the first
    /// experiment that names it.
    pub fn plan(experiments: &'e [Experiment], seed: u64) -> Result<Cells<'e>> {
        let mut units = Vec::new();
        let mut owner: HashMap<CellKey, (usize, usize)> = HashMap::new();
        let mut sources = HashMap::new();
        for (e, exp) in experiments.iter().enumerate() {
            if !times_structures(exp.kind) {
                continue;
            }
            let configs = exp.configs()?;
            let labels: Vec<String> = configs.iter().map(AccelConfig::label).collect();
            for scene in exp.scene_names(seed) {
                for &threads in &exp.threads {
                    let mut unit = Unit {
                        exp,
                        seed,
                        configs: configs.clone(),
                        scene: scene.clone(),
                        threads,
                        kinds: Vec::new(),
                        sets: Vec::new(),
                        passes: Vec::new(),
                        build_ms: vec![Vec::new(); configs.len()],
                        rows: Vec::new(),
                    };
                    for &kind in &exp.ray_kinds {
                        let key = CellKey {
                            scene: scene.clone(),
                            kind,
                            rays: exp.rays,
                            threads,
                            repeats: exp.repeats,
                            structures: labels.clone(),
                            rel_to: exp.rel_to.clone(),
                            all_hits: exp.kind == Kind::SahVsMeasured,
                        };
                        let source = *owner.entry(key).or_insert_with(|| {
                            unit.kinds.push(kind);
                            (units.len(), unit.kinds.len() - 1)
                        });
                        sources.insert((e, scene.clone(), threads, kind), source);
                    }
                    if !unit.kinds.is_empty() {
                        units.push(unit);
                    }
                }
            }
        }
        Ok(Cells {
            units,
            sources,
            seed,
        })
    }

    /// The scenes the cells are on.
    pub fn scene_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.units.iter().map(|u| u.scene.clone()).collect();
        names.dedup();
        names
    }

    /// The estimated cost of each unit (`crate::cost`), given each scene's primitives.
    pub fn costs(&self, prims: impl Fn(&str) -> usize) -> Vec<u128> {
        self.units.iter().map(|u| u.cost(prims(&u.scene))).collect()
    }

    /// Keeps only the units `keep` says (one flag per unit, in plan order), as a shard
    /// does; the rows of every experiment then hold the kept units' cells only.
    pub fn keep(&mut self, keep: &[bool]) {
        let mut new_index = Vec::with_capacity(self.units.len());
        let mut kept = 0;
        for &k in keep {
            new_index.push(k.then_some(kept));
            kept += usize::from(k);
        }
        let mut flags = keep.iter();
        self.units
            .retain(|_| flags.next().copied().unwrap_or(false));
        self.sources
            .retain(|_, (u, _)| match new_index.get(*u).copied().flatten() {
                Some(n) => {
                    *u = n;
                    true
                }
                None => false,
            });
    }

    /// Times block `block` of every cell, in this process: builds every structure anew,
    /// then times them round robin on each ray set. Returns what it measured.
    pub fn time_block(
        &mut self,
        scenes: &HashMap<String, Scene>,
        block: usize,
    ) -> Result<Vec<UnitBlock>> {
        self.units
            .iter_mut()
            .map(|unit| unit.time_block(&scenes[&unit.scene], block))
            .collect()
    }

    /// Adds a block that another process measured with [`Cells::time_block`] on the same
    /// plan.
    pub fn add_block(&mut self, measured: Vec<UnitBlock>) -> Result<()> {
        anyhow::ensure!(
            measured.len() == self.units.len(),
            "a timing block has {} cells where the plan has {}",
            measured.len(),
            self.units.len()
        );
        for (unit, m) in self.units.iter_mut().zip(measured) {
            unit.add(m)?;
        }
        Ok(())
    }

    /// After the blocks: builds every structure again (more often while the builds took
    /// less than the cell's time cap, for the build interval), counts, checks against
    /// naive and makes the rows.
    pub fn finish(&mut self, scenes: &HashMap<String, Scene>, bar: &ProgressBar) -> Result<()> {
        for unit in &mut self.units {
            bar.set_message(unit.scene.clone());
            unit.finish(&scenes[&unit.scene])?;
            bar.inc(1);
        }
        Ok(())
    }

    /// Cells (experiment, scene, threads) to finish.
    pub fn len(&self) -> usize {
        self.units.len()
    }

    /// The rows of experiment `e` (its index in the plan's list), named after it, by
    /// slot: one per scene, thread count and ray kind, in that order ([`slot_count`]);
    /// `None` for a cell whose unit this plan does not keep.
    pub fn rows(&self, e: usize, exp: &Experiment) -> Vec<Option<Vec<Record>>> {
        let mut slots = Vec::new();
        for scene in exp.scene_names(self.seed) {
            for &threads in &exp.threads {
                for &kind in &exp.ray_kinds {
                    let source = self.sources.get(&(e, scene.clone(), threads, kind));
                    slots.push(source.map(|&(u, k)| {
                        self.units[u].rows[k]
                            .iter()
                            .cloned()
                            .map(|mut r| {
                                r.experiment = exp.kind.name().into();
                                r
                            })
                            .collect()
                    }));
                }
            }
        }
        slots
    }
}

/// The slots of a structure experiment's rows ([`Cells::rows`]): its scenes × thread
/// counts × ray kinds.
pub fn slot_count(exp: &Experiment, seed: u64) -> usize {
    exp.scene_names(seed).len() * exp.threads.len() * exp.ray_kinds.len()
}

/// How a block of a cell times each structure: its share of the cell's time cap and of
/// the repeats, at least 3, so that every block has a median of its own.
fn block_schedule(exp: &Experiment) -> Schedule {
    let blocks = timing::BLOCKS;
    Schedule {
        min_rounds: exp.repeats.max(timing::MIN_REPEATS).div_ceil(blocks).max(3),
        max_rounds: timing::MAX_ROUNDS.max(exp.repeats).div_ceil(blocks),
        cap: Duration::from_secs_f64(exp.cell_seconds / blocks as f64),
    }
}

/// Laps of a pass over the `timed` rays of a set of `rays`: they follow from the set's
/// size, the same for every structure and run; naive's prefix is sized by its budget
/// and traced once.
fn laps(timed: usize, rays: usize) -> u32 {
    if timed < rays {
        1
    } else {
        timing::laps_for(timed)
    }
}

/// What one process measured of one unit in one block: `passes[set][structure]` and
/// the build time of each structure in milliseconds.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct UnitBlock {
    passes: Vec<Vec<Vec<Pass>>>,
    build_ms: Vec<f64>,
}

impl Unit<'_> {
    /// The unit's ray sets: the same rays in every process, since generation is seeded.
    /// Shadow and secondary rays start at primary hits, which any structure finds alike
    /// (the conformance suite proves it) and a BVH finds fast.
    fn ensure_sets(&mut self, scene: &Scene) -> Result<()> {
        let seed = self.seed;
        if !self.sets.is_empty() {
            return Ok(());
        }
        let finder = AnyAccel::build(&AccelConfig::parse("bvh")?, &scene.prims)?;
        self.sets = self
            .kinds
            .iter()
            .map(|&kind| RaySet {
                kind,
                rays: generate_rays(scene, &finder.accel, kind, self.exp.rays, seed),
            })
            .collect();
        Ok(())
    }

    fn time_block(&mut self, scene: &Scene, block: usize) -> Result<UnitBlock> {
        self.ensure_sets(scene)?;
        let exp = self.exp;
        let pool = measure::pool(self.threads)?;
        let mut build_ms = vec![Vec::new(); self.configs.len()];
        let built = build_round(&self.configs, &scene.prims, block, &mut build_ms, &pool)?;
        let schedule = block_schedule(exp);
        let indices: Vec<usize> = (0..self.configs.len()).collect();
        let mut passes = Vec::new();
        for set in &self.sets {
            let query = query_for(set.kind);
            let timed = self.timed(scene, set);
            passes.push(timing::interleave(&indices, schedule, |&i| {
                let laps = laps(timed[i].len(), set.rays.len());
                Pass::time_on(&pool, || {
                    for _ in 0..laps {
                        black_box(measure::trace(&built[i].accel, timed[i], query, &pool));
                    }
                })
                .per_lap(laps)
            }));
        }
        Ok(UnitBlock {
            passes,
            build_ms: build_ms.into_iter().flatten().collect(),
        })
    }

    fn add(&mut self, m: UnitBlock) -> Result<()> {
        let n = self.configs.len();
        anyhow::ensure!(
            m.build_ms.len() == n && m.passes.len() == self.kinds.len(),
            "a timing block does not match the plan of {}",
            self.scene
        );
        if self.passes.is_empty() {
            self.passes = vec![vec![Vec::new(); n]; self.kinds.len()];
        }
        for (i, ms) in m.build_ms.into_iter().enumerate() {
            self.build_ms[i].push(ms);
        }
        for (s, per) in m.passes.into_iter().enumerate() {
            anyhow::ensure!(
                per.len() == n,
                "a timing block does not match the plan of {}",
                self.scene
            );
            for (i, p) in per.into_iter().enumerate() {
                self.passes[s][i].push(p);
            }
        }
        Ok(())
    }

    fn finish(&mut self, scene: &Scene) -> Result<()> {
        self.ensure_sets(scene)?;
        let exp = self.exp;
        let pool = measure::pool(self.threads)?;
        let blocks = self.build_ms.first().map_or(0, Vec::len);
        let mut built = build_round(
            &self.configs,
            &scene.prims,
            blocks,
            &mut self.build_ms,
            &pool,
        )?;
        for round in blocks + 1..timing::MIN_REPEATS {
            let spent: f64 = self.build_ms.iter().flatten().sum::<f64>() / 1e3;
            if spent >= exp.cell_seconds {
                break;
            }
            drop(built);
            built = build_round(
                &self.configs,
                &scene.prims,
                round,
                &mut self.build_ms,
                &pool,
            )?;
        }
        let naive = Built::naive(&scene.prims);
        self.rows = self
            .sets
            .iter()
            .enumerate()
            .map(|(s, set)| {
                let verified = measure::naive_sample(
                    scene.prims.len(),
                    set.rays.len(),
                    measure::NAIVE_TEST_BUDGET,
                );
                let reference: Vec<Answers> = set.rays[..verified]
                    .iter()
                    .map(|r| Answers::of(&naive.accel, r))
                    .collect();
                self.cell_rows(scene, set, &reference, &self.passes[s], &built, &pool)
            })
            .collect::<Result<_>>()?;
        Ok(())
    }

    /// The estimated cost of the unit over a scene of `prims` primitives: every process
    /// builds the structures (and the BVH that finds primary hits for the ray sets), each
    /// block times every ray kind, and the run's own process counts every structure once
    /// and checks its answers (closest, any and all hits) against naive's.
    fn cost(&self, prims: usize) -> u128 {
        let exp = self.exp;
        let processes = (timing::BLOCKS + 1) as u128;
        let finder = AccelConfig::parse("bvh").map_or(0, |bvh| cost::build(&bvh, prims));
        let builds: u128 = self.configs.iter().map(|c| cost::build(c, prims)).sum();
        let round: u128 = self
            .configs
            .iter()
            .map(|c| {
                let timed = self.timed_len(c, prims, exp.rays);
                let laps = laps(timed, exp.rays) as usize;
                cost::trace(c, prims, timed * laps, self.threads)
            })
            .sum();
        // The counted pass traces what was timed (naive, its prefix); the check asks the
        // three queries of every verified ray, as naive's reference answers do.
        let verified = measure::naive_sample(prims, exp.rays, measure::NAIVE_TEST_BUDGET);
        let counted_and_checked: u128 = self
            .configs
            .iter()
            .map(|c| {
                let counted = self.timed_len(c, prims, exp.rays);
                cost::trace(c, prims, counted, self.threads)
                    + 3 * cost::trace(c, prims, verified, 1)
            })
            .sum();
        let reference = cost::naive_tests(3 * verified as u128 * prims as u128);
        let per_kind = timing::BLOCKS as u128 * cost::timed(&block_schedule(exp), round)
            + counted_and_checked
            + reference;
        processes * (builds + finder) + self.kinds.len() as u128 * per_kind
    }

    /// The rays each structure is timed on: the whole set, but for naive a prefix within
    /// `naive_tests` ray/primitive tests per pass (every round times every structure, and
    /// a full naive pass would take most of each round).
    fn timed<'s>(&self, scene: &Scene, set: &'s RaySet) -> Vec<&'s [Ray]> {
        self.configs
            .iter()
            .map(|c| &set.rays[..self.timed_len(c, scene.prims.len(), set.rays.len())])
            .collect()
    }

    /// How many of a set of `rays` rays [`Unit::timed`] times `config` on, over a scene
    /// of `prims` primitives.
    fn timed_len(&self, config: &AccelConfig, prims: usize, rays: usize) -> usize {
        if config.is_naive() {
            measure::naive_sample(prims, rays, self.exp.naive_tests)
        } else {
            rays
        }
    }

    /// One row per structure of a finished cell: timings and ratios over all blocks,
    /// counts from one counted pass, mismatches against naive.
    fn cell_rows(
        &self,
        scene: &Scene,
        set: &RaySet,
        reference: &[Answers],
        passes: &[Vec<Vec<Pass>>],
        built: &[Built<'_>],
        pool: &rayon::ThreadPool,
    ) -> Result<Vec<Record>> {
        let seed = self.seed;
        let exp = self.exp;
        let query = query_for(set.kind);
        let timed = self.timed(scene, set);
        let rel = AccelConfig::parse(&exp.rel_to)?.label();
        let rel_index = self.configs.iter().position(|c| c.label() == rel);
        let mut cell = Vec::new();
        for (i, config) in self.configs.iter().enumerate() {
            let b = &built[i];
            let rays = timed[i];
            let wall = timing::wall(&passes[i]);
            let ratio = rel_index.and_then(|r| {
                timing::paired(
                    &passes[i],
                    rays.len() as f64,
                    &passes[r],
                    timed[r].len() as f64,
                )
            });
            let counters = measure::count(&b.accel, rays, query, pool);
            let n = rays.len().max(1) as f64;
            // Structures that cannot count something report it as empty, never as 0.
            let counted = b.accel.counted();
            let nodes = counted.nodes_visited(&counters);
            let boxes = counted.boxes_tested(&counters);
            let prims = counted.prims_tested(&counters);
            let mut row = Record {
                experiment: exp.kind.name().into(),
                scene: scene.name.clone(),
                prims: scene.prims.len() as u64,
                accel: config.name().into(),
                params: config.params_string(),
                ray_kind: set.kind.name().into(),
                rays: set.rays.len() as u64,
                sample: (rays.len() < set.rays.len()).then_some(rays.len() as u64),
                threads: self.threads as u32,
                variant: config.params_string(),
                mrays_per_s: wall
                    .filter(|w| w.median > 0.0)
                    .map(|w| rays.len() as f64 / (w.median * 1e3)),
                nodes_per_ray: nodes.map(|c| c as f64 / n),
                boxes_per_ray: boxes.map(|c| c as f64 / n),
                prims_per_ray: prims.map(|c| c as f64 / n),
                mem_bytes: Some(b.info.bytes),
                bytes_per_prim: crate::record::per_prim(b.info.bytes, scene.prims.len() as u64),
                sah_cost: b.info.sah_cost,
                isa: crate::record::isa_column(b.info.isa),
                parallel_build: Some(b.info.parallel_build),
                // Only where both terms were counted: a missing count is not a zero.
                measured_cost: (boxes.is_some() && prims.is_some())
                    .then(|| SahConstants::SCORING.measured_cost(&counters, rays.len() as u64)),
                measured_cost_all: (exp.kind == Kind::SahVsMeasured
                    && boxes.is_some()
                    && prims.is_some())
                .then(|| {
                    let all = measure::count(&b.accel, rays, measure::Query::All, pool);
                    SahConstants::SCORING.measured_cost(&all, rays.len() as u64)
                }),
                mismatches: Some(measure::mismatches(
                    reference,
                    &b.accel,
                    &set.rays[..reference.len()],
                )),
                verified: Some(reference.len() as u64),
                seed,
                ..Record::default()
            };
            row.set_build(&self.build_ms[i]);
            row.set_trace(&passes[i]);
            row.set_rel(&rel, ratio);
            cell.push(row);
        }
        let per: Vec<f64> = timed.iter().map(|r| r.len() as f64).collect();
        rank(&mut cell, passes, &per);
        Ok(cell)
    }
}

/// Ranks a cell's rows by median time per ray (`per[i]`: the rays row i's passes
/// traced), the fastest first, and gives each row its paired ratio to the row ranked
/// next: the winners table's "ahead of the runner-up by".
fn rank(cell: &mut [Record], passes: &[Vec<Vec<Pass>>], per: &[f64]) {
    let per_ray: Vec<Option<f64>> = passes
        .iter()
        .zip(per)
        .map(|(p, &n)| timing::wall(p).map(|w| w.median / n.max(1.0)))
        .collect();
    let mut order: Vec<(usize, f64)> = per_ray
        .iter()
        .enumerate()
        .filter_map(|(i, t)| Some((i, (*t)?)))
        .collect();
    order.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    for (k, &(i, _)) in order.iter().enumerate() {
        cell[i].rank = Some(k as u64 + 1);
        if let Some(&(next, _)) = order.get(k + 1)
            && let Some(r) = timing::paired(&passes[i], per[i], &passes[next], per[next])
        {
            cell[i].rel_next_median = Some(r.median);
            cell[i].rel_next_ci_lo = Some(r.lo);
            cell[i].rel_next_ci_hi = Some(r.hi);
        }
    }
}

/// Builds every structure once, round robin with the rotation starting at `round`, and
/// records the build times in milliseconds. The first build of each is timed too: a build
/// has no cache to warm that a second would find. Builds run inside `pool`, so a
/// parallel build uses the cell's thread count, as its tracing does.
fn build_round<'p>(
    configs: &[AccelConfig],
    prims: &'p PrimitiveSet,
    round: usize,
    ms: &mut [Vec<f64>],
    pool: &rayon::ThreadPool,
) -> Result<Vec<Built<'p>>> {
    let n = configs.len();
    let mut built: Vec<Option<Built<'p>>> = configs.iter().map(|_| None).collect();
    for k in 0..n {
        let i = (k + round) % n;
        let b = pool.install(|| AnyAccel::build(&configs[i], prims))?;
        ms[i].push(b.info.build_time.as_secs_f64() * 1e3);
        built[i] = Some(b);
    }
    Ok(built
        .into_iter()
        .map(|b| b.expect("every structure was built"))
        .collect())
}
