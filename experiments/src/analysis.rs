//! What the comparison study concludes from its rows: which structure wins each cell,
//! after how many rays a build pays off, how builds and traces scale with threads, and
//! how well the SAH predicts the measured cost. Everything here reads `Record`s alone,
//! so a merged or an old results file gives the same tables as the run that wrote it.

use crate::record::Record;
use crate::report::short_scene;
use std::collections::BTreeMap;
use std::fmt::Write;

/// Time per ray in milliseconds with its 95% interval, `(median, lo, hi)`, over the rays
/// the row's passes traced.
pub fn per_ray_ms(r: &Record) -> Option<(f64, f64, f64)> {
    let rays = r.sample.unwrap_or(r.rays) as f64;
    (rays > 0.0).then_some((
        r.trace_ms_median? / rays,
        r.trace_ms_ci_lo? / rays,
        r.trace_ms_ci_hi? / rays,
    ))
}

/// A structure with its parameters: what tells two rows of one cell apart.
fn structure(r: &Record) -> String {
    if r.params.is_empty() {
        r.accel.clone()
    } else {
        format!("{}:{}", r.accel, r.params)
    }
}

/// A count for a sentence: 950, 12k, 3.4M, 1.2G.
pub fn count(n: f64) -> String {
    match n {
        n if !n.is_finite() => "∞".into(),
        n if n < 1e3 => format!("{n:.0}"),
        n if n < 1e4 => format!("{:.1}k", n / 1e3),
        n if n < 1e6 => format!("{:.0}k", n / 1e3),
        n if n < 1e7 => format!("{:.1}M", n / 1e6),
        n if n < 1e9 => format!("{:.0}M", n / 1e6),
        n => format!("{:.1}G", n / 1e9),
    }
}

fn two(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| {
        if x >= 100.0 {
            format!("{x:.0}")
        } else {
            format!("{x:.1}")
        }
    })
}

/// The rows of each cell (scene, ray kind, threads) that were timed, in row order.
fn cells(rows: &[Record]) -> BTreeMap<(String, String, u32), Vec<&Record>> {
    let mut out: BTreeMap<_, Vec<&Record>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.skipped.is_empty()) {
        out.entry((r.scene.clone(), r.ray_kind.clone(), r.threads))
            .or_default()
            .push(r);
    }
    out
}

/// The winners table: per scene, ray kind and thread count, the fastest structure, its
/// paired ratio to the runner-up with the 95% interval (a tie when the interval holds
/// 1), and the work per ray of both that explains the gap.
pub fn winners_table(rows: &[Record]) -> String {
    let mut out = String::from(
        "| scene | rays | threads | fastest | Mrays/s | time ÷ runner-up (95% CI) | runner-up | nodes/ray | prims/ray |\n|---|---|---:|---|---:|---|---|---:|---:|\n",
    );
    let mut any = false;
    // Bare names where each structure appears in one configuration, as the other tables.
    let name_of = crate::plot::short_labels(rows);
    for ((scene, kind, threads), cell) in cells(rows) {
        let by_rank = |k: u64| cell.iter().find(|r| r.rank == Some(k)).copied();
        let Some(best) = by_rank(1) else { continue };
        any = true;
        let next = by_rank(2);
        let ratio = match (
            best.rel_next_median,
            best.rel_next_ci_lo,
            best.rel_next_ci_hi,
        ) {
            (Some(m), Some(lo), Some(hi)) => {
                let tie = if hi >= 1.0 { ", tie" } else { "" };
                format!("{m:.2} ({lo:.2}–{hi:.2}){tie}")
            }
            _ => String::new(),
        };
        let pair = |f: fn(&Record) -> Option<f64>| match next {
            Some(n) => format!("{} vs {}", two(f(best)), two(f(n))),
            None => two(f(best)),
        };
        let _ = writeln!(
            out,
            "| {} | {kind} | {threads} | {} | {} | {ratio} | {} | {} | {} |",
            short_scene(&scene),
            name_of(best),
            two(best.mrays_per_s),
            next.map(&name_of).unwrap_or_default(),
            pair(|r| r.nodes_per_ray),
            pair(|r| r.prims_per_ray),
        );
    }
    if any { out } else { String::new() }
}

/// Build and per-ray time of one structure on one scene: the line `build + N × ray`.
#[derive(Clone, Debug)]
pub struct Cost {
    pub name: String,
    /// Build time in ms: median, lo, hi.
    pub build: (f64, f64, f64),
    /// Time per ray in ms: median, lo, hi.
    pub ray: (f64, f64, f64),
}

impl Cost {
    fn of(r: &Record, name: String) -> Option<Cost> {
        Some(Cost {
            name,
            build: (
                r.build_ms?,
                r.build_ms_ci_lo.unwrap_or(r.build_ms?),
                r.build_ms_ci_hi.unwrap_or(r.build_ms?),
            ),
            ray: per_ray_ms(r)?,
        })
    }

    /// Total time of building and then tracing `n` rays, in ms.
    pub fn total(&self, n: f64) -> f64 {
        self.build.0 + n * self.ray.0
    }
}

/// After how many rays `a`'s build pays off over `b`'s: `Some((n, lo, hi))` with the
/// interval from the ends of both intervals (`hi` infinite when the per-ray intervals
/// overlap), `Some(0…)` when `a` is ahead from the first ray, `None` when it never is
/// (it traces no faster).
pub fn pays_off(a: &Cost, b: &Cost) -> Option<(f64, f64, f64)> {
    let gain = b.ray.0 - a.ray.0;
    if gain <= 0.0 {
        return None;
    }
    let extra = a.build.0 - b.build.0;
    if extra <= 0.0 {
        return Some((0.0, 0.0, 0.0));
    }
    let lo = (a.build.1 - b.build.2).max(0.0) / (b.ray.2 - a.ray.1);
    let slow_gain = b.ray.1 - a.ray.2;
    let hi = if slow_gain > 0.0 {
        (a.build.2 - b.build.1) / slow_gain
    } else {
        f64::INFINITY
    };
    Some((extra / gain, lo, hi))
}

/// The lower envelope of the structures' total-time lines: which structure makes an
/// image of N rays soonest, as `(structure, from N)`, N rising from 0.
pub fn envelope(costs: &[Cost]) -> Vec<(String, f64)> {
    let Some(first) = costs.iter().min_by(|a, b| {
        a.build
            .0
            .total_cmp(&b.build.0)
            .then(a.ray.0.total_cmp(&b.ray.0))
    }) else {
        return Vec::new();
    };
    let mut out = vec![(first.name.clone(), 0.0)];
    let mut current = first;
    let mut from = 0.0;
    loop {
        // The next line to cross below the current one, the soonest after `from`.
        let next = costs
            .iter()
            .filter(|c| c.ray.0 < current.ray.0)
            .map(|c| (c, (c.build.0 - current.build.0) / (current.ray.0 - c.ray.0)))
            .filter(|(_, n)| *n >= from)
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.ray.0.total_cmp(&b.0.ray.0)));
        let Some((c, n)) = next else { break };
        out.push((c.name.clone(), n));
        current = c;
        from = n;
    }
    out
}

/// The cells whose build-payoff is analysed: per scene and thread count, the camera's
/// primary rays (the first image's rays), or the scene's first ray kind without them.
pub fn payoff_cells(rows: &[Record]) -> Vec<((String, u32), String, Vec<Cost>)> {
    let name_of = crate::plot::short_labels(rows);
    let mut by_scene: BTreeMap<(String, u32), BTreeMap<String, Vec<&Record>>> = BTreeMap::new();
    for ((scene, kind, threads), cell) in cells(rows) {
        by_scene
            .entry((scene, threads))
            .or_default()
            .insert(kind, cell);
    }
    by_scene
        .into_iter()
        .filter_map(|(key, kinds)| {
            let (kind, cell) = kinds
                .get_key_value("primary")
                .or_else(|| kinds.iter().next())?;
            let costs: Vec<Cost> = cell
                .iter()
                .filter_map(|r| Cost::of(r, name_of(r)))
                .collect();
            (!costs.is_empty()).then(|| (key, kind.clone(), costs))
        })
        .collect()
}

/// The payoff table: per scene, the sequence of structures that finish N rays soonest
/// as N grows, and after how many rays each structure's build pays off over naive.
pub fn payoff_table(rows: &[Record]) -> String {
    let cells = payoff_cells(rows);
    if cells.is_empty() {
        return String::new();
    }
    let mut out = String::from(
        "| scene | rays | threads | soonest to finish N rays | builds that pay off over naive, after N rays (95% CI) |\n|---|---|---:|---|---|\n",
    );
    for ((scene, threads), kind, costs) in &cells {
        let path: Vec<String> = envelope(costs)
            .iter()
            .map(|(name, from)| {
                if *from == 0.0 {
                    format!("`{name}`")
                } else {
                    format!("from {}: `{name}`", count(*from))
                }
            })
            .collect();
        let naive = costs.iter().find(|c| c.name == "naive");
        let over_naive: Vec<String> = match naive {
            Some(n) => costs
                .iter()
                .filter(|c| c.name != "naive")
                .filter_map(|c| {
                    let (m, lo, hi) = pays_off(c, n)?;
                    Some(format!(
                        "{} {} ({}–{})",
                        c.name,
                        count(m),
                        count(lo),
                        count(hi)
                    ))
                })
                .collect(),
            None => Vec::new(),
        };
        let _ = writeln!(
            out,
            "| {} | {kind} | {threads} | {} | {} |",
            short_scene(scene),
            path.join(", "),
            over_naive.join("; ")
        );
    }
    out
}

/// Per scene, the ray count after which the row's structure pays off over the column's
/// ("after N rays, building the row's structure and tracing with it is done sooner"):
/// `always` when it is ahead from the first ray, empty when it never is.
pub fn crossover_matrix(costs: &[Cost]) -> String {
    let names: Vec<&str> = costs.iter().map(|c| c.name.as_str()).collect();
    let mut out = format!("| pays off over → | {} |\n", names.join(" | "));
    let _ = writeln!(out, "|---|{}", "---:|".repeat(names.len()));
    for a in costs {
        let cells: Vec<String> = costs
            .iter()
            .map(|b| {
                if a.name == b.name {
                    return "·".into();
                }
                match pays_off(a, b) {
                    Some((0.0, _, _)) => "always".into(),
                    Some((n, _, _)) => count(n),
                    None => String::new(),
                }
            })
            .collect();
        let _ = writeln!(out, "| {} | {} |", a.name, cells.join(" | "));
    }
    out
}

/// Speed-up of one structure on one scene and ray kind at one thread count over its
/// one-thread row.
pub struct Scaling {
    pub scene: String,
    pub structure: String,
    pub kind: String,
    pub threads: u32,
    pub build: Option<f64>,
    pub trace: Option<f64>,
    pub parallel_build: Option<bool>,
}

/// Every row of a thread-scaling experiment beside its one-thread row.
pub fn scalings(rows: &[Record]) -> Vec<Scaling> {
    let name_of = crate::plot::short_labels(rows);
    let naive = raylab_accel::AccelConfig::naive().name();
    let key = |r: &Record| (r.scene.clone(), structure(r), r.ray_kind.clone());
    let ones: BTreeMap<_, &Record> = rows
        .iter()
        .filter(|r| r.threads == 1 && r.skipped.is_empty())
        .map(|r| (key(r), r))
        .collect();
    rows.iter()
        .filter(|r| r.skipped.is_empty())
        .filter_map(|r| {
            let one = ones.get(&key(r))?;
            Some(Scaling {
                scene: r.scene.clone(),
                structure: name_of(r),
                kind: r.ray_kind.clone(),
                threads: r.threads,
                // The naive structure builds nothing: a ratio of two empty builds is
                // no speed-up.
                build: (r.accel != naive)
                    .then(|| Some(one.build_ms? / r.build_ms?))
                    .flatten()
                    .filter(|x| x.is_finite()),
                trace: Some(per_ray_ms(one)?.0 / per_ray_ms(r)?.0).filter(|x| x.is_finite()),
                parallel_build: r.parallel_build,
            })
        })
        .collect()
}

/// The thread table: build and trace speed-up and efficiency per structure, serial
/// builds marked as such.
pub fn threads_table(rows: &[Record]) -> String {
    let s = scalings(rows);
    if s.is_empty() {
        return String::new();
    }
    let mut out = String::from(
        "| scene | structure | rays | threads | build speed-up | build efficiency | trace speed-up | trace efficiency |\n|---|---|---|---:|---:|---:|---:|---:|\n",
    );
    let f = |v: Option<f64>| v.map_or_else(String::new, |x| format!("{x:.2}"));
    for x in s.iter().filter(|x| x.threads > 1) {
        let n = f64::from(x.threads);
        let serial = if x.parallel_build == Some(false) {
            " (serial build)"
        } else {
            ""
        };
        let _ = writeln!(
            out,
            "| {} | {}{serial} | {} | {} | {} | {} | {} | {} |",
            short_scene(&x.scene),
            x.structure,
            x.kind,
            x.threads,
            f(x.build),
            f(x.build.map(|b| b / n)),
            f(x.trace),
            f(x.trace.map(|t| t / n)),
        );
    }
    out
}

/// Pearson's r of two equally long samples; `None` with fewer than 3 or no spread.
pub fn pearson(xs: &[f64], ys: &[f64]) -> Option<f64> {
    let n = xs.len();
    if n < 3 || n != ys.len() {
        return None;
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / n as f64;
    let (mx, my) = (mean(xs), mean(ys));
    let cov: f64 = xs.iter().zip(ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let vx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    let vy: f64 = ys.iter().map(|y| (y - my).powi(2)).sum();
    (vx > 0.0 && vy > 0.0).then(|| cov / (vx * vy).sqrt())
}

/// Ranks 1..n of `v`, ties sharing the mean of the ranks they span.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut out = vec![0.0; v.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && v[order[j + 1]] == v[order[i]] {
            j += 1;
        }
        let rank = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            out[k] = rank;
        }
        i = j + 1;
    }
    out
}

/// Spearman's ρ: Pearson's r of the ranks, so a monotone relation scores 1 whatever its
/// shape.
pub fn spearman(xs: &[f64], ys: &[f64]) -> Option<f64> {
    pearson(&ranks(xs), &ranks(ys))
}

/// The groups of structures an SAH correlation is taken over: all of them, each family
/// (k-d trees, BVHs) and each parameter sweep of one structure, wherever a group holds
/// three or more structures and is not the same set as a larger one.
fn sah_groups<'r>(rows: &[&'r Record]) -> Vec<(String, Vec<&'r Record>)> {
    let family = |accel: &str| {
        if accel.starts_with("kd-") {
            Some("k-d trees")
        } else if accel.starts_with("bvh") || accel.starts_with("obvhs") || accel == "embree" {
            Some("BVHs")
        } else {
            None
        }
    };
    let mut groups: Vec<(String, Vec<&Record>)> = vec![("all".into(), rows.to_vec())];
    let mut by_family: BTreeMap<&str, Vec<&Record>> = BTreeMap::new();
    let mut by_structure: BTreeMap<&str, Vec<&Record>> = BTreeMap::new();
    for &r in rows {
        if let Some(f) = family(&r.accel) {
            by_family.entry(f).or_default().push(r);
        }
        by_structure.entry(r.accel.as_str()).or_default().push(r);
    }
    for (name, members) in by_family.into_iter().chain(by_structure) {
        // Groups nest (a sweep in its family, a family in all), so a group as large as
        // one already listed and inside it is that group.
        let listed = groups.iter().any(|(_, g)| {
            g.len() == members.len()
                && members
                    .iter()
                    .all(|m| g.iter().any(|x| std::ptr::eq(*x, *m)))
        });
        if members.len() >= 3 && !listed {
            groups.push((name.to_owned(), members));
        }
    }
    groups
}

/// The SAH table: per scene and ray kind (never pooled across scenes, where the
/// cost's scale changes with the scene) and per group of structures ([`sah_groups`]),
/// Pearson's r and Spearman's ρ of the predicted SAH cost against the measured cost of
/// closest-hit (or any-hit) queries, against the measured cost of all-hits queries, and
/// against the time per ray.
pub fn sah_table(rows: &[Record]) -> String {
    let mut cells: BTreeMap<(String, String), Vec<&Record>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.sah_cost.is_some()) {
        cells
            .entry((r.scene.clone(), r.ray_kind.clone()))
            .or_default()
            .push(r);
    }
    if cells.is_empty() {
        return String::new();
    }
    let mut out = String::from(
        "| scene | rays | structures | r, ρ: measured cost | r, ρ: all-hits cost | r, ρ: time per ray |\n|---|---|---|---|---|---|\n",
    );
    for ((scene, kind), rs) in &cells {
        for (group, members) in sah_groups(rs) {
            let pair = |y: fn(&Record) -> Option<f64>| {
                let (xs, ys): (Vec<f64>, Vec<f64>) = members
                    .iter()
                    .filter_map(|r| Some((r.sah_cost?, y(r)?)))
                    .unzip();
                match (pearson(&xs, &ys), spearman(&xs, &ys)) {
                    (Some(p), Some(s)) => format!("{p:.2}, {s:.2}"),
                    _ => "too few".into(),
                }
            };
            let _ = writeln!(
                out,
                "| {} | {kind} | {group} ({}) | {} | {} | {} |",
                short_scene(scene),
                members.len(),
                pair(|r| r.measured_cost),
                pair(|r| r.measured_cost_all),
                pair(|r| per_ray_ms(r).map(|t| t.0)),
            );
        }
    }
    out
}

/// The scenes of `rows` that were skipped, with why.
pub fn skipped_lines(rows: &[Record]) -> String {
    let mut seen = BTreeMap::new();
    for r in rows.iter().filter(|r| !r.skipped.is_empty()) {
        seen.insert(r.scene.as_str(), r.skipped.as_str());
    }
    seen.iter()
        .map(|(scene, why)| format!("- `{scene}` was skipped: {why}.\n"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cost(name: &str, build: f64, ray: f64) -> Cost {
        Cost {
            name: name.into(),
            build: (build, build * 0.9, build * 1.1),
            ray: (ray, ray * 0.95, ray * 1.05),
        }
    }

    #[test]
    fn pearson_of_a_line_is_one_and_spearman_sees_any_monotone_relation() {
        let xs = [1.0, 2.0, 3.0, 4.0];
        assert!((pearson(&xs, &[2.0, 4.0, 6.0, 8.0]).unwrap() - 1.0).abs() < 1e-12);
        assert!((pearson(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]).unwrap() + 1.0).abs() < 1e-12);
        assert_eq!(pearson(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]), None);
        assert_eq!(pearson(&[1.0, 2.0], &[1.0, 2.0]), None);
        let cubed = [1.0, 8.0, 27.0, 1000.0];
        assert!(pearson(&xs, &cubed).unwrap() < 0.9);
        assert!((spearman(&xs, &cubed).unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(ranks(&[5.0, 1.0, 5.0, 3.0]), vec![3.5, 1.0, 3.5, 2.0]);
    }

    #[test]
    fn thread_speed_ups_are_over_the_one_thread_row_and_naive_has_no_build_speed_up() {
        let row = |accel: &str, threads: u32, build: f64, trace: f64| Record {
            scene: "builtin:teapot".into(),
            accel: accel.into(),
            ray_kind: "primary".into(),
            rays: 1000,
            threads,
            build_ms: Some(build),
            trace_ms_median: Some(trace),
            trace_ms_ci_lo: Some(trace),
            trace_ms_ci_hi: Some(trace),
            ..Record::default()
        };
        let rows = [
            row("naive", 1, 3e-4, 50.0),
            row("naive", 2, 5e-4, 26.0),
            row("bvh", 1, 30.0, 4.0),
            row("bvh", 2, 20.0, 2.5),
        ];
        let s = scalings(&rows);
        let two: Vec<&Scaling> = s.iter().filter(|x| x.threads == 2).collect();
        assert_eq!(two.len(), 2);
        assert_eq!(two[0].build, None);
        assert!((two[0].trace.unwrap() - 50.0 / 26.0).abs() < 1e-12);
        assert!((two[1].build.unwrap() - 1.5).abs() < 1e-12);
        assert!((two[1].trace.unwrap() - 1.6).abs() < 1e-12);
        assert!(threads_table(&rows).contains("| naive | primary | 2 |  |  |"));
    }

    #[test]
    fn sah_correlations_are_per_scene_over_all_structures_each_family_and_each_sweep() {
        let row = |accel: &str, sah: f64, measured: f64| Record {
            scene: "builtin:soup".into(),
            accel: accel.into(),
            ray_kind: "random".into(),
            sah_cost: Some(sah),
            measured_cost: Some(measured),
            ..Record::default()
        };
        let rows = [
            row("kd-sah", 1.0, 1.0),
            row("kd-sah", 2.0, 2.0),
            row("kd-sah", 3.0, 3.0),
            row("kd-midpoint", 4.0, 5.0),
            row("bvh", 1.0, 3.0),
            row("bvh", 2.0, 2.0),
            row("bvh", 3.0, 1.0),
            row("octree", 2.0, 2.0),
        ];
        let table = sah_table(&rows);
        let groups: Vec<&str> = table
            .lines()
            .skip(2)
            .map(|l| l.split(" | ").nth(2).unwrap())
            .collect();
        // The BVH sweep is the whole BVH family here, and one octree is no group.
        assert_eq!(
            groups,
            ["all (8)", "BVHs (3)", "k-d trees (4)", "kd-sah (3)"]
        );
        assert!(
            table.contains("| BVHs (3) | -1.00, -1.00 | too few | too few |"),
            "{table}"
        );
        assert!(table.contains("| kd-sah (3) | 1.00, 1.00 |"), "{table}");
    }

    #[test]
    fn a_build_pays_off_where_the_lines_cross() {
        let naive = cost("naive", 0.0, 1.0);
        let grid = cost("grid", 10.0, 0.1);
        let (n, lo, hi) = pays_off(&grid, &naive).unwrap();
        assert!((n - 10.0 / 0.9).abs() < 1e-9, "{n}");
        assert!(lo < n && n < hi, "{lo} {n} {hi}");
        // Naive is ahead only for few rays: it never pays off over a structure.
        assert_eq!(pays_off(&naive, &grid), None);
        let cheap_and_fast = cost("cheap", 5.0, 0.05);
        assert_eq!(pays_off(&cheap_and_fast, &grid), Some((0.0, 0.0, 0.0)));
        assert_eq!(pays_off(&cost("slow", 5.0, 2.0), &naive), None);
        // Overlapping per-ray intervals: the upper end is unbounded.
        let close = cost("close", 10.0, 0.98);
        assert_eq!(pays_off(&close, &naive).unwrap().2, f64::INFINITY);
    }

    #[test]
    fn the_envelope_follows_the_soonest_structure() {
        let costs = [
            cost("naive", 0.0, 1.0),
            cost("grid", 10.0, 0.1),
            cost("kd", 100.0, 0.01),
            cost("worse", 200.0, 0.5),
        ];
        let path = envelope(&costs);
        let names: Vec<&str> = path.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["naive", "grid", "kd"]);
        assert!((path[1].1 - 10.0 / 0.9).abs() < 1e-9);
        assert!((path[2].1 - 90.0 / 0.09).abs() < 1e-6);
        for w in path.windows(2) {
            let n = w[1].1 * 1.01;
            let best = costs
                .iter()
                .min_by(|a, b| a.total(n).total_cmp(&b.total(n)))
                .unwrap();
            assert_eq!(best.name, w[1].0, "just after {}", w[1].1);
        }
    }

    #[test]
    fn winners_name_the_fastest_and_call_an_interval_over_one_a_tie() {
        let row = |accel: &str, rank: u64, ratio: Option<(f64, f64, f64)>| Record {
            scene: "builtin:teapot".into(),
            accel: accel.into(),
            ray_kind: "primary".into(),
            threads: 1,
            rank: Some(rank),
            rel_next_median: ratio.map(|r| r.0),
            rel_next_ci_lo: ratio.map(|r| r.1),
            rel_next_ci_hi: ratio.map(|r| r.2),
            prims_per_ray: Some(rank as f64),
            ..Record::default()
        };
        let t = winners_table(&[row("grid", 2, None), row("bvh", 1, Some((0.8, 0.75, 0.85)))]);
        let line = t.lines().nth(2).unwrap();
        assert!(line.starts_with("| teapot | primary | 1 | bvh |"), "{line}");
        assert!(line.contains("0.80 (0.75–0.85) | grid |"), "{line}");
        assert!(line.contains("| 1.0 vs 2.0 |"), "{line}");
        let t = winners_table(&[
            row("bvh", 1, Some((0.98, 0.95, 1.02))),
            row("grid", 2, None),
        ]);
        assert!(t.contains("1.02), tie"), "{t}");
    }
}
