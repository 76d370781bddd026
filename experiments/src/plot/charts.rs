//! Which charts each experiment kind gets, and from which columns of its records.

use super::draw::{Chart, Series, Whisker};
use crate::record::Record;
use std::collections::BTreeMap;

/// The charts that fit one experiment's records, named by file stem.
pub fn charts_for(records: &[Record]) -> Vec<(String, Chart)> {
    let Some(first) = records.first() else {
        return Vec::new();
    };
    let by_kind = group(records, |r| r.ray_kind.clone());
    let mut out = Vec::new();
    match first.experiment.as_str() {
        "scaling" => {
            for (kind, rows) in &by_kind {
                let series = |f: &dyn Fn(&Record) -> Option<f64>| -> Vec<Series> {
                    group(rows, label)
                        .into_iter()
                        .map(|(name, rs)| {
                            let mut p: Vec<_> = rs
                                .iter()
                                .filter_map(|r| f(r).map(|v| (r.prims as f64, v)))
                                .collect();
                            p.sort_by(|a, b| a.0.total_cmp(&b.0));
                            (name, p)
                        })
                        .collect()
                };
                // The same grouping and order as `series`, for the timings' intervals.
                let whiskers = |f: &Interval3| -> Vec<Vec<Whisker>> {
                    group(rows, label)
                        .into_values()
                        .map(|rs| {
                            rs.iter()
                                .filter_map(|r| {
                                    let (y, lo, hi) = f(r)?;
                                    Some(Whisker {
                                        x: r.prims as f64,
                                        y,
                                        lo,
                                        hi,
                                        vertical: true,
                                    })
                                })
                                .collect()
                        })
                        .collect()
                };
                let x = "primitives".to_string();
                out.push((
                    format!("scaling-{kind}-build"),
                    Chart::LogLog {
                        title: format!("Build time against scene size ({kind} rays)"),
                        x: x.clone(),
                        y: "build time (ms)".into(),
                        series: series(&|r| r.build_ms),
                        whiskers: whiskers(&|r| {
                            Some((r.build_ms?, r.build_ms_ci_lo?, r.build_ms_ci_hi?))
                        }),
                    },
                ));
                out.push((
                    format!("scaling-{kind}-trace"),
                    Chart::LogLog {
                        title: format!("Trace time per ray against scene size ({kind} rays)"),
                        x: x.clone(),
                        y: "trace time per ray (µs)".into(),
                        series: series(&|r| per_ray_us(r)),
                        whiskers: whiskers(&trace_interval_per_ray_us),
                    },
                ));
                out.push((
                    format!("scaling-{kind}-work"),
                    Chart::LogLog {
                        title: format!("Primitive tests per ray against scene size ({kind} rays)"),
                        x: x.clone(),
                        y: "primitive tests per ray".into(),
                        series: series(&|r| r.prims_per_ray),
                        whiskers: Vec::new(),
                    },
                ));
                out.push((
                    format!("scaling-{kind}-memory"),
                    Chart::LogLog {
                        title: "Structure memory against scene size".into(),
                        x,
                        y: "memory (bytes)".into(),
                        series: series(&|r| r.mem_bytes.map(|m| m as f64)),
                        whiskers: Vec::new(),
                    },
                ));
            }
        }
        "scenes" => {
            out.extend(matrices(records));
            out.extend(payoffs(records));
        }
        "threads" => out.extend(thread_charts(records)),
        "bench" => {
            // One chart per scene: throughputs differ by orders of magnitude between
            // scenes, so a shared axis would flatten the large ones.
            let name_of = short_labels(records);
            for (scene, rows) in group(records, |r| r.scene.clone()) {
                let structures: Vec<String> = unique(rows.iter().map(&name_of));
                let kinds = group(&rows, |r| r.ray_kind.clone());
                let find = |rs: &[Record], a: &String| -> Option<Record> {
                    rs.iter().find(|r| &name_of(r) == a).cloned()
                };
                let series = kinds
                    .iter()
                    .map(|(kind, rs)| {
                        let v = structures
                            .iter()
                            .map(|a| find(rs, a).and_then(|r| r.mrays_per_s))
                            .collect();
                        (format!("{kind} rays"), v)
                    })
                    .collect();
                let whiskers = kinds
                    .values()
                    .map(|rs| {
                        structures
                            .iter()
                            .map(|a| find(rs, a).and_then(|r| throughput_interval(&r)))
                            .collect()
                    })
                    .collect();
                out.push((
                    format!(
                        "{}-{}",
                        first.experiment,
                        file_safe(scene.strip_prefix("builtin:").unwrap_or(&scene))
                    ),
                    Chart::Bars {
                        title: format!(
                            "Throughput on {}",
                            scene.strip_prefix("builtin:").unwrap_or(&scene)
                        ),
                        y: "million rays per second".into(),
                        groups: structures,
                        series,
                        whiskers,
                    },
                ));
            }
        }
        "params" => {
            for (accel, rows) in group(records, |r| r.accel.clone()) {
                let variants = group(&rows, |r| r.variant.clone());
                let series = variants
                    .iter()
                    .map(|(variant, rs)| {
                        (
                            variant.clone(),
                            rs.iter()
                                .filter_map(|r| Some((r.build_ms?, r.trace_ms_median?)))
                                .collect(),
                        )
                    })
                    .collect();
                let whiskers = variants
                    .values()
                    .map(|rs| {
                        rs.iter()
                            .filter_map(|r| {
                                Some(Whisker {
                                    x: r.build_ms?,
                                    y: r.trace_ms_median?,
                                    lo: r.trace_ms_ci_lo?,
                                    hi: r.trace_ms_ci_hi?,
                                    vertical: true,
                                })
                            })
                            .collect()
                    })
                    .collect();
                out.push((
                    format!("params-{accel}"),
                    Chart::Scatter {
                        title: format!(
                            "{accel}: build time against trace time, per parameter value"
                        ),
                        x: "build time (ms)".into(),
                        y: "trace time (ms)".into(),
                        series,
                        whiskers,
                        pareto: true,
                    },
                ));
            }
        }
        "sah-vs-measured" => {
            let series = group(records, |r| r.accel.clone())
                .into_iter()
                .map(|(a, rs)| {
                    (
                        a,
                        rs.iter()
                            .filter_map(|r| Some((r.sah_cost?, r.measured_cost?)))
                            .collect(),
                    )
                })
                .collect();
            out.push((
                "sah-vs-measured".into(),
                Chart::Scatter {
                    title: "Predicted SAH cost against measured cost per ray".into(),
                    x: "SAH cost (C_t = C_i = 1)".into(),
                    y: "measured box + primitive tests per ray".into(),
                    series,
                    whiskers: Vec::new(),
                    pareto: false,
                },
            ));
        }
        "ablation" => {
            let scenes: Vec<String> = group(records, |r| r.scene.clone()).into_keys().collect();
            let bars = |value: fn(&Record) -> Option<f64>| -> Vec<(String, Vec<Option<f64>>)> {
                group(records, |r| format!("{} {}", r.accel, r.variant))
                    .into_iter()
                    .map(|(name, rs)| {
                        let v = scenes
                            .iter()
                            .map(|s| rs.iter().find(|r| &r.scene == s).and_then(value))
                            .collect();
                        (name, v)
                    })
                    .collect()
            };
            let groups: Vec<String> = scenes.iter().map(|s| short_scene(s)).collect();
            out.push((
                "ablation".into(),
                Chart::Bars {
                    title: "Render time, each skip rule off alone and all off (identical images)"
                        .into(),
                    y: "render time (ms)".into(),
                    groups: groups.clone(),
                    series: bars(|r| r.trace_ms_median),
                    whiskers: bars(|r| r.trace_ms_ci_lo)
                        .into_iter()
                        .zip(bars(|r| r.trace_ms_ci_hi))
                        .map(|((_, lo), (_, hi))| {
                            lo.into_iter().zip(hi).map(|(l, h)| l.zip(h)).collect()
                        })
                        .collect(),
                },
            ));
            out.push((
                "ablation-rays".into(),
                Chart::Bars {
                    title: "Rays traced, each skip rule off alone and all off".into(),
                    y: "rays traced".into(),
                    groups,
                    series: bars(|r| Some(r.rays as f64)),
                    whiskers: Vec::new(),
                },
            ));
        }
        "kernel-precision" | "offset-epsilon" | "render-termination" => {
            for (metric, rows) in group(records, |r| r.error_metric.clone()) {
                let settings = group(&rows, |r| format!("{} {}", r.accel, r.variant));
                let series = settings
                    .iter()
                    .map(|(a, rs)| {
                        (
                            a.clone(),
                            rs.iter()
                                .filter_map(|r| Some((r.trace_ms_median?, r.error?)))
                                .collect(),
                        )
                    })
                    .collect();
                let whiskers = settings
                    .values()
                    .map(|rs| {
                        rs.iter()
                            .filter_map(|r| {
                                Some(Whisker {
                                    x: r.trace_ms_median?,
                                    y: r.error?,
                                    lo: r.trace_ms_ci_lo?,
                                    hi: r.trace_ms_ci_hi?,
                                    vertical: false,
                                })
                            })
                            .collect()
                    })
                    .collect();
                let name = if metric.is_empty() {
                    "time".to_string()
                } else {
                    metric.clone()
                };
                out.push((
                    format!("{}-{name}", first.experiment),
                    Chart::Scatter {
                        title: format!("Run time against {name}"),
                        x: "time (ms)".into(),
                        y: name.clone(),
                        series,
                        whiskers,
                        pareto: true,
                    },
                ));
            }
        }
        _ => {}
    }
    out
}

/// Per ray kind (and thread count, where there are several), the scenes × structures
/// matrix of time per ray relative to the fastest structure of each scene.
fn matrices(records: &[Record]) -> Vec<(String, Chart)> {
    let measured: Vec<Record> = records
        .iter()
        .filter(|r| r.skipped.is_empty())
        .cloned()
        .collect();
    let name_of = short_labels(&measured);
    let cols: Vec<String> = unique(measured.iter().map(&name_of));
    let several_threads = unique(measured.iter().map(|r| r.threads.to_string())).len() > 1;
    let mut out = Vec::new();
    for ((kind, threads), rows) in group(&measured, |r| (r.ray_kind.clone(), r.threads)) {
        let scenes = group(&rows, |r| r.scene.clone());
        let mut values = Vec::new();
        for rs in scenes.values() {
            let per_ray = |a: &String| {
                rs.iter()
                    .find(|r| &name_of(r) == a)
                    .and_then(crate::analysis::per_ray_ms)
                    .map(|t| t.0)
            };
            let times: Vec<Option<f64>> = cols.iter().map(per_ray).collect();
            let best = times
                .iter()
                .flatten()
                .copied()
                .fold(f64::INFINITY, f64::min);
            values.push(times.into_iter().map(|t| t.map(|t| t / best)).collect());
        }
        let suffix = if several_threads {
            format!("-{threads}t")
        } else {
            String::new()
        };
        out.push((
            format!("scenes-matrix-{kind}{suffix}"),
            Chart::Matrix {
                title: format!(
                    "Time per ray relative to the fastest structure of each scene ({kind} rays, {threads} thread(s))"
                ),
                rows: scenes.keys().map(|s| short_scene(s)).collect(),
                cols: cols.clone(),
                values,
                worst: 100.0,
            },
        ));
    }
    out
}

/// Per scene, total time (build + N rays) against N on log–log axes, one line per
/// structure, for the cells the payoff table analyses.
fn payoffs(records: &[Record]) -> Vec<(String, Chart)> {
    let ns: Vec<f64> = (0..=28)
        .map(|k| 10f64.powf(2.0 + k as f64 * 0.25))
        .collect();
    crate::analysis::payoff_cells(records)
        .into_iter()
        .map(|((scene, threads), kind, costs)| {
            let series = costs
                .iter()
                .map(|c| {
                    (
                        c.name.clone(),
                        ns.iter().map(|&n| (n, c.total(n))).collect(),
                    )
                })
                .collect();
            (
                format!(
                    "scenes-payoff-{}-{threads}t",
                    file_safe(&short_scene(&scene))
                ),
                Chart::LogLog {
                    title: format!(
                        "Build + N × time per ray on {} ({kind} rays, {threads} thread(s))",
                        short_scene(&scene)
                    ),
                    x: "rays traced (N)".into(),
                    y: "total time (ms)".into(),
                    series,
                    whiskers: Vec::new(),
                },
            )
        })
        .collect()
}

/// Per scene, build and trace speed-up over one thread against the thread count, one
/// line per structure (and ray kind, for the trace).
fn thread_charts(records: &[Record]) -> Vec<(String, Chart)> {
    let scalings = crate::analysis::scalings(records);
    let mut out = Vec::new();
    let scenes = unique(scalings.iter().map(|s| s.scene.clone()));
    for scene in scenes {
        let of = |f: &dyn Fn(&crate::analysis::Scaling) -> Option<f64>, by_kind: bool| {
            let mut series: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
            for s in scalings.iter().filter(|s| s.scene == scene) {
                let Some(v) = f(s) else { continue };
                let serial = if s.parallel_build == Some(false) && !by_kind {
                    " (serial)"
                } else {
                    ""
                };
                let name = if by_kind {
                    format!("{} {}", s.structure, s.kind)
                } else {
                    format!("{}{serial}", s.structure)
                };
                let points = series.entry(name).or_default();
                if !points.iter().any(|p| p.0 == f64::from(s.threads)) {
                    points.push((f64::from(s.threads), v));
                }
            }
            series.into_iter().collect::<Vec<_>>()
        };
        let short = short_scene(&scene);
        for (what, series) in [
            ("build", of(&|s| s.build, false)),
            ("trace", of(&|s| s.trace, true)),
        ] {
            out.push((
                format!("threads-{what}-{}", file_safe(&short)),
                Chart::LogLog {
                    title: format!("{what} speed-up over one thread on {short}"),
                    x: "threads".into(),
                    y: "speed-up".into(),
                    series,
                    whiskers: Vec::new(),
                },
            ));
        }
    }
    out
}

/// A value with its interval, `(value, lo, hi)`, read from a row.
type Interval3 = dyn Fn(&Record) -> Option<(f64, f64, f64)>;

/// The trace interval per ray, in µs: (median, lo, hi).
fn trace_interval_per_ray_us(r: &Record) -> Option<(f64, f64, f64)> {
    let rays = r.sample.unwrap_or(r.rays);
    let us = |ms: f64| ms * 1000.0 / rays as f64;
    (rays > 0).then_some((
        us(r.trace_ms_median?),
        us(r.trace_ms_ci_lo?),
        us(r.trace_ms_ci_hi?),
    ))
}

/// The throughput's interval in Mrays/s, from the trace interval (the slow end of the
/// trace time is the low end of the throughput).
fn throughput_interval(r: &Record) -> Option<(f64, f64)> {
    let rays = r.sample.unwrap_or(r.rays) as f64;
    let mrays = |ms: f64| (ms > 0.0).then(|| rays / (ms * 1e3));
    Some((mrays(r.trace_ms_ci_hi?)?, mrays(r.trace_ms_ci_lo?)?))
}

fn per_ray_us(r: &Record) -> Option<f64> {
    let rays = r.sample.unwrap_or(r.rays);
    (rays > 0).then_some(r.trace_ms_median? * 1000.0 / rays as f64)
}

/// Labels for structures: the bare name where the records hold one configuration of it,
/// `name:params` where several configurations of one structure must be told apart.
pub fn short_labels(records: &[Record]) -> impl Fn(&Record) -> String + use<> {
    let mut params: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for r in records {
        let p = params.entry(r.accel.clone()).or_default();
        if !p.contains(&r.params) {
            p.push(r.params.clone());
        }
    }
    move |r: &Record| {
        if params.get(&r.accel).is_some_and(|p| p.len() > 1) {
            label(r)
        } else {
            r.accel.clone()
        }
    }
}

/// Values in first-seen order, without repeats.
fn unique(values: impl Iterator<Item = String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for v in values {
        if !out.contains(&v) {
            out.push(v);
        }
    }
    out
}

/// A scene name usable in a file name.
fn file_safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A structure's legend label: its name, with parameters when they are not the default.
fn label(r: &Record) -> String {
    if r.params.is_empty() {
        r.accel.clone()
    } else {
        format!("{}:{}", r.accel, r.params)
    }
}

fn short_scene(s: &str) -> String {
    s.strip_prefix("builtin:")
        .unwrap_or(s)
        .split('?')
        .next()
        .unwrap_or(s)
        .to_owned()
}

pub(super) fn group<K: Ord>(
    records: &[Record],
    key: impl Fn(&Record) -> K,
) -> BTreeMap<K, Vec<Record>> {
    let mut map: BTreeMap<K, Vec<Record>> = BTreeMap::new();
    for r in records {
        map.entry(key(r)).or_default().push(r.clone());
    }
    map
}
