//! The charts of the studies whose rows carry their settings in the `variant` column as
//! `key=value` pairs: `kernel-precision` (a kernel at a placement of the scene),
//! `offset-epsilon` (a self-intersection offset at a distance from the origin),
//! `render-termination` (a depth limit and a contribution cut-off) and `animation` (an
//! update at a frame).

use super::charts::{capital, file_safe, group, per_ray_us, scene_stem, short_scene, unique};
use super::draw::{Axis, Chart, Colour, Marker, Pareto, Point, Reference, Series, Xy};
use super::rules::{compact, human};
use crate::record::Record;
use std::collections::BTreeMap;

/// The value of `key` in a variant `k=v,k=v`.
fn setting<'a>(variant: &'a str, key: &str) -> Option<&'a str> {
    variant
        .split(',')
        .filter_map(|kv| kv.split_once('='))
        .find(|(k, _)| k.trim() == key)
        .map(|(_, v)| v.trim())
}

fn number(variant: &str, key: &str) -> Option<f64> {
    setting(variant, key)?.parse().ok()
}

/// `names` in the order `known` lists them, unknown ones after in their own order.
fn in_order(names: Vec<String>, known: &[&str]) -> Vec<String> {
    let rank = |n: &String| known.iter().position(|k| k == n).unwrap_or(known.len());
    let mut names = names;
    names.sort_by_key(rank);
    names
}

/// The kernels in the order their colours are given, the same in every chart.
const KERNELS: [&str; 3] = ["watertight", "moller-trumbore", "f64"];

/// Where a `kernel-precision` row's scene was: its distance from the origin and its scale.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Placement {
    shift: f64,
    scale: f64,
}

impl Placement {
    fn of(r: &Record) -> Option<Self> {
        Some(Placement {
            shift: number(&r.variant, "shift")?,
            scale: number(&r.variant, "scale").unwrap_or(1.0),
        })
    }

    /// "1e4", or "1e4 ×1e-4" for a scene scaled by 1e-4.
    fn label(self) -> String {
        if self.scale == 1.0 {
            compact(self.shift)
        } else {
            format!("{} ×{}", compact(self.shift), compact(self.scale))
        }
    }
}

/// The error measures of `kernel-precision` drawn against the time of a test: file
/// stem part, the measure's name on the axis.
const PRECISION_METRICS: [(&str, &str, &str); 2] = [
    ("leak_rate", "leak", "leak rate"),
    ("wrong_prim_rate", "wrong-prim", "wrong-primitive rate"),
];

/// Per ray set: the time of one ray/triangle test against the leak and the
/// wrong-primitive rate, one colour per kernel, each point labelled with its placement
/// and the Pareto front among the kernels at each placement (a user picks a kernel for
/// where their scene is); and the relative error of the hit distance against the
/// distance from the origin.
pub fn kernel_precision(records: &[Record]) -> Vec<(String, Chart)> {
    let kernel = |r: &Record| setting(&r.variant, "kernel").unwrap_or("").to_owned();
    let kernels = in_order(unique(records.iter().map(kernel)), &KERNELS);
    let colour = |k: &str| kernels.iter().position(|n| n == k).unwrap_or(0);
    let mut out = Vec::new();
    for (set, rows) in group(records, |r| r.ray_kind.clone()) {
        let of_metric =
            |m: &str| -> Vec<&Record> { rows.iter().filter(|r| r.error_metric == m).collect() };
        let ambiguous = ambiguity_note(&of_metric("ambiguous_rate"), &kernels, kernel);
        for (metric, stem, quantity) in PRECISION_METRICS {
            let rs = of_metric(metric);
            if rs.is_empty() {
                continue;
            }
            let series = kernels
                .iter()
                .map(|k| {
                    let points = rs
                        .iter()
                        .filter(|r| &kernel(r) == k)
                        .filter_map(|r| {
                            Some(
                                Point::new(r.test_ns?, r.error?)
                                    .x_ci(r.test_ns_ci_lo.zip(r.test_ns_ci_hi))
                                    .label(Placement::of(r)?.label()),
                            )
                        })
                        .collect();
                    Series::scatter(k, colour(k), points)
                })
                .collect();
            let mut at: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
            for r in &rs {
                let (Some(p), Some(ns), Some(e)) = (Placement::of(r), r.test_ns, r.error) else {
                    continue;
                };
                let key = p.label();
                match at.iter_mut().find(|(k, _)| *k == key) {
                    Some((_, set)) => set.push((ns, e)),
                    None => at.push((key, vec![(ns, e)])),
                }
            }
            let mut chart = Xy::new(
                format!(
                    "{} against the time of one ray/triangle test ({set} rays)",
                    capital(quantity)
                ),
                Axis::lower("time per ray/triangle test", "ns"),
                Axis::lower(quantity, "fraction of rays"),
                series,
            )
            .note(
                "point labels: the scene's distance from the origin, × its scale where it is not 1",
            );
            chart.pareto = Some(Pareto {
                label: "Pareto front among the kernels at each placement (hollow: beaten there)"
                    .into(),
                sets: at.into_iter().map(|(_, s)| s).collect(),
            });
            chart.notes.extend(ambiguous.clone());
            out.push((
                format!("kernel-precision-{stem}-{}", file_safe(&set)),
                Chart::Xy(chart),
            ));
        }
        let rel = of_metric("rel_t_error");
        if !rel.is_empty() {
            out.push((
                format!("kernel-precision-rel-t-{}", file_safe(&set)),
                Chart::Xy(relative_error(&set, &rel, &kernels, kernel)),
            ));
        }
    }
    out
}

/// The relative error of t against the distance from the origin: one colour per
/// kernel, a solid line at scale 1 and a dashed one, labelled at its end, per other scale.
fn relative_error(
    set: &str,
    rows: &[&Record],
    kernels: &[String],
    kernel: impl Fn(&Record) -> String,
) -> Xy {
    let mut series = Vec::new();
    let mut scaled = false;
    for (i, k) in kernels.iter().enumerate() {
        let mut by_scale: BTreeMap<u64, Vec<Point>> = BTreeMap::new();
        for r in rows.iter().filter(|r| &kernel(r) == k) {
            let (Some(p), Some(e)) = (Placement::of(r), r.error) else {
                continue;
            };
            by_scale
                .entry(p.scale.to_bits())
                .or_default()
                .push(Point::new(p.shift, e));
        }
        // Scale 1 first: its solid line is the one the legend shows.
        let mut by_scale: Vec<(f64, Vec<Point>)> = by_scale
            .into_iter()
            .map(|(bits, points)| (f64::from_bits(bits), points))
            .collect();
        by_scale.sort_by_key(|(scale, _)| *scale != 1.0);
        for (scale, mut points) in by_scale {
            points.sort_by(|a, b| a.x.total_cmp(&b.x));
            let s = Series::line(k, i, points);
            if scale == 1.0 {
                series.push(s);
            } else {
                scaled = true;
                let mut s = s.dashed();
                if let Some(last) = s.points.last_mut() {
                    last.label = Some(format!("×{}", compact(scale)));
                }
                series.push(s);
            }
        }
    }
    let chart = Xy::new(
        format!("Relative error of t against the distance from the origin ({set} rays)"),
        Axis::plain("the scene's distance from the origin", ""),
        Axis::lower("relative error of t", ""),
        series,
    );
    if scaled {
        chart.note("solid: the scene at scale 1; dashed: at the scale written at the line's end")
    } else {
        chart
    }
}

/// The ambiguous rate of each kernel as a note: rays whose answer is a tie on an edge or
/// a vertex, the context of the error rates rather than an error.
fn ambiguity_note(
    rows: &[&Record],
    kernels: &[String],
    kernel: impl Fn(&Record) -> String,
) -> Vec<String> {
    let parts: Vec<String> = kernels
        .iter()
        .filter_map(|k| {
            let values: Vec<f64> = rows
                .iter()
                .filter(|r| &kernel(r) == k)
                .filter_map(|r| r.error)
                .collect();
            let lo = values.iter().copied().reduce(f64::min)?;
            let hi = values.iter().copied().reduce(f64::max)?;
            Some(if lo == hi {
                format!("{k} {}", human(lo))
            } else {
                format!("{k} {}–{}", human(lo), human(hi))
            })
        })
        .collect();
    let what = "ambiguous rays (ties on an edge or vertex; context, not an error)";
    let same = parts
        .iter()
        .map(|p| p.split_once(' ').map(|x| x.1))
        .collect::<Vec<_>>();
    if parts.is_empty() {
        Vec::new()
    } else if same.windows(2).all(|w| w[0] == w[1]) {
        vec![format!(
            "{what}: {} for every kernel, over the placements",
            same[0].unwrap_or_default()
        )]
    } else {
        vec![format!("{what}, over the placements: {}", parts.join(", "))]
    }
}

/// An `offset-epsilon` row's offset: a fixed ε (a fraction of the scene's extent), or
/// the error-bounded offset, which has none.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Offset {
    Fixed(f64),
    ErrorBounded,
}

impl Offset {
    fn of(r: &Record) -> Option<Self> {
        let o = setting(&r.variant, "offset")?;
        if o == "error-bounded" {
            Some(Offset::ErrorBounded)
        } else {
            o.strip_prefix("fixed:")?.parse().ok().map(Offset::Fixed)
        }
    }
}

/// The error measures of `offset-epsilon`, in the order their colours are given.
const OFFSET_METRICS: [(&str, &str); 3] = [
    ("self_hit_rate", "self-hit rate"),
    ("missed_contact_rate", "missed-contact rate"),
    ("tunnel_rate", "tunnel rate"),
];

const OFFSET_RAYS: [&str; 2] = ["outgoing", "inward"];

fn offset_quantity(metric: &str) -> String {
    OFFSET_METRICS
        .iter()
        .find(|m| m.0 == metric)
        .map_or_else(|| metric.replace('_', " "), |m| m.1.to_owned())
}

/// Per scene and distance from the origin, every rate against ε on one chart, so that
/// where too small an offset's self-hits cross too large an offset's missed contacts
/// (or tunnels) can be read: that is the ε to choose. The error-bounded offset's rates
/// are dashed lines in the matching colours. Per scene, the time per ray against ε.
pub fn offset_epsilon(records: &[Record]) -> Vec<(String, Chart)> {
    let metrics: Vec<&str> = OFFSET_METRICS.iter().map(|m| m.0).collect();
    let mut out = Vec::new();
    for (scene, rows) in group(records, |r| r.scene.clone()) {
        let short = short_scene(&scene);
        let stem = format!("offset-epsilon-{}", file_safe(&scene_stem(&scene)));
        // One colour per (measure, ray kind) in the scene, the same at every distance.
        let keys: Vec<(String, String)> = {
            let ms = in_order(
                unique(rows.iter().map(|r| r.error_metric.clone())),
                &metrics,
            );
            let ks = in_order(
                unique(rows.iter().map(|r| r.ray_kind.clone())),
                &OFFSET_RAYS,
            );
            ms.iter()
                .flat_map(|m| ks.iter().map(move |k| (m.clone(), k.clone())))
                .filter(|(m, k)| {
                    rows.iter()
                        .any(|r| &r.error_metric == m && &r.ray_kind == k)
                })
                .collect()
        };
        let marker = |kind: &str| {
            if kind == "inward" {
                Marker::Triangle
            } else {
                Marker::Circle
            }
        };
        let shift = |r: &Record| number(&r.variant, "shift").unwrap_or(0.0);
        let shifts = group(&rows, |r| shift(r).to_bits());
        for (bits, at) in &shifts {
            let s = f64::from_bits(*bits);
            let mut series = Vec::new();
            let mut references = Vec::new();
            for (i, (metric, kind)) in keys.iter().enumerate() {
                let these = at
                    .iter()
                    .filter(|r| &r.error_metric == metric && &r.ray_kind == kind);
                let name = format!("{}, {kind} rays", offset_quantity(metric));
                let mut points = Vec::new();
                for r in these {
                    match (Offset::of(r), r.error) {
                        (Some(Offset::Fixed(e)), Some(v)) => points.push(Point::new(e, v)),
                        (Some(Offset::ErrorBounded), Some(v)) => references.push(Reference {
                            label: format!("error-bounded: {name} = {}", human(v)),
                            y: v,
                            colour: Colour::Palette(i),
                        }),
                        _ => {}
                    }
                }
                points.sort_by(|a, b| a.x.total_cmp(&b.x));
                series.push(Series::line(&name, i, points).marker(marker(kind)));
            }
            let mut chart = Xy::new(
                format!("Offset errors against ε on {short}, {}", distance(s)),
                Axis::plain("fixed offset ε", "fraction of the scene's extent"),
                Axis::lower("rate", "fraction of rays"),
                series,
            )
            .note("where the self-hit rate crosses the missed-contact (or tunnel) rate is the ε to choose")
            .note("dashed: the error-bounded offset, which has no ε, in the colour of its measure");
            chart.references = references;
            out.push((
                format!("{stem}-at-{}", file_safe(&compact(s))),
                Chart::Xy(chart),
            ));
        }
        out.push((
            format!("{stem}-time"),
            Chart::Xy(offset_times(&short, &rows)),
        ));
    }
    out
}

/// Time per ray against ε, one line per ray kind and distance; the error-bounded offset
/// as dashed lines. Every measure of a setting shares one timing, so the first is taken.
fn offset_times(scene: &str, rows: &[Record]) -> Xy {
    let shift = |r: &Record| number(&r.variant, "shift").unwrap_or(0.0);
    let several = unique(rows.iter().map(|r| shift(r).to_string())).len() > 1;
    let kinds = in_order(
        unique(rows.iter().map(|r| r.ray_kind.clone())),
        &OFFSET_RAYS,
    );
    let mut series = Vec::new();
    let mut references = Vec::new();
    let mut i = 0;
    for kind in &kinds {
        for (bits, at) in group(rows, |r| shift(r).to_bits()) {
            let s = f64::from_bits(bits);
            let name = if several {
                format!("{kind} rays, {}", distance(s))
            } else {
                format!("{kind} rays")
            };
            let mut seen: Vec<&str> = Vec::new();
            let mut points = Vec::new();
            for r in at.iter().filter(|r| &r.ray_kind == kind) {
                if seen.contains(&r.variant.as_str()) {
                    continue;
                }
                seen.push(&r.variant);
                let Some((us, factor)) = per_ray_us(r) else {
                    continue;
                };
                let ci = r
                    .trace_ms_ci_lo
                    .zip(r.trace_ms_ci_hi)
                    .map(|(lo, hi)| (lo * factor, hi * factor));
                match Offset::of(r) {
                    Some(Offset::Fixed(e)) => points.push(Point::new(e, us).y_ci(ci)),
                    Some(Offset::ErrorBounded) => references.push(Reference {
                        label: format!("error-bounded: {name} = {} µs", human(us)),
                        y: us,
                        colour: Colour::Palette(i),
                    }),
                    None => {}
                }
            }
            if points.is_empty() && !references.iter().any(|r| r.colour == Colour::Palette(i)) {
                continue;
            }
            points.sort_by(|a, b| a.x.total_cmp(&b.x));
            series.push(Series::line(&name, i, points).marker(if kind == "inward" {
                Marker::Triangle
            } else {
                Marker::Circle
            }));
            i += 1;
        }
    }
    let mut chart = Xy::new(
        format!("Trace time per ray against ε on {scene}"),
        Axis::plain("fixed offset ε", "fraction of the scene's extent"),
        Axis::lower("trace time per ray", "µs"),
        series,
    )
    .note("dashed: the error-bounded offset, which has no ε");
    chart.references = references;
    chart
}

/// Where an `offset-epsilon` scene was, in scene extents from the origin.
fn distance(shift: f64) -> String {
    if shift == 0.0 {
        "at the origin".into()
    } else {
        format!("{} extents from the origin", compact(shift))
    }
}

/// A `render-termination` row's settings: its depth limit and cut-off.
fn depth_cutoff(r: &Record) -> Option<(f64, f64)> {
    Some((number(&r.variant, "depth")?, number(&r.variant, "cutoff")?))
}

/// Per scene and measure, render time against the error from the reference render, one
/// line per cut-off through its depth limits (each labelled "d=D"), and the Pareto front
/// in the directions the measure improves. The reference row is not a setting and is
/// left out.
pub fn render_termination(records: &[Record]) -> Vec<(String, Chart)> {
    let settings: Vec<&Record> = records
        .iter()
        .filter(|r| !r.variant.starts_with("reference"))
        .collect();
    let mut out = Vec::new();
    let owned: Vec<Record> = settings.iter().map(|&r| r.clone()).collect();
    for ((scene, metric), rows) in group(&owned, |r| (r.scene.clone(), r.error_metric.clone())) {
        let (y, name) = match metric.as_str() {
            "rmse_linear" => (Axis::lower("RMSE of linear radiance", ""), "RMSE"),
            "psnr_db" => (Axis::higher("PSNR", "dB"), "PSNR"),
            _ => (Axis::plain(&metric.replace('_', " "), ""), metric.as_str()),
        };
        let mut cutoffs: Vec<f64> = rows
            .iter()
            .filter_map(|r| depth_cutoff(r).map(|d| d.1))
            .collect();
        cutoffs.sort_by(f64::total_cmp);
        cutoffs.dedup();
        let mut identical: Vec<String> = Vec::new();
        let series = cutoffs
            .iter()
            .enumerate()
            .map(|(i, &c)| {
                let mut these: Vec<(f64, &Record)> = rows
                    .iter()
                    .filter_map(|r| {
                        let (d, cut) = depth_cutoff(r)?;
                        (cut == c).then_some((d, r))
                    })
                    .collect();
                these.sort_by(|a, b| a.0.total_cmp(&b.0));
                let points = these
                    .iter()
                    .filter_map(|&(d, r)| {
                        let Some(e) = r.error else {
                            identical.push(format!("d={} cut-off {}", compact(d), compact(c)));
                            return None;
                        };
                        Some(
                            Point::new(r.trace_ms_median?, e)
                                .x_ci(r.trace_ms_ci_lo.zip(r.trace_ms_ci_hi))
                                .label(format!("d={}", compact(d))),
                        )
                    })
                    .collect();
                Series::line(&format!("cut-off {}", compact(c)), i, points)
            })
            .collect();
        let short = short_scene(&scene);
        let mut chart = Xy::new(
            format!("{name} against render time on {short}, per depth limit and cut-off"),
            Axis::lower("render time", "ms"),
            y,
            series,
        )
        .front_of_all()
        .note("each line joins one cut-off's depth limits d");
        if !identical.is_empty() {
            chart = chart.note(format!(
                "identical to the reference (no error to draw): {}",
                identical.join(", ")
            ));
        }
        out.push((
            format!(
                "render-termination-{}-{}",
                file_safe(&scene_stem(&scene)),
                file_safe(&metric)
            ),
            Chart::Xy(chart),
        ));
    }
    out
}

/// The updates of `animation`, in the order their colours are given.
const UPDATES: [&str; 3] = ["rebuild", "refit", "flatten"];

/// A row's value and its interval where both ends are known.
type Valued = dyn Fn(&Record) -> Option<(f64, Option<(f64, f64)>)>;

/// Per scene, structure and ray kind: the trace time per ray after each update against
/// the frame (refitting's degradation shows as its line rising away from rebuilding's),
/// and the update's own time against the frame, both with their intervals.
pub fn animation(records: &[Record]) -> Vec<(String, Chart)> {
    let mut out = Vec::new();
    let cells = group(records, |r| {
        (
            r.scene.clone(),
            r.accel.clone(),
            r.params.clone(),
            r.ray_kind.clone(),
        )
    });
    for ((scene, accel, params, kind), rows) in cells {
        let label = if params.is_empty() {
            accel.clone()
        } else {
            format!("{accel}:{params}")
        };
        let stem = format!(
            "animation-{}-{}-{kind}",
            file_safe(&scene_stem(&scene)),
            file_safe(&label)
        );
        let updates = in_order(
            unique(
                rows.iter()
                    .filter_map(|r| crate::animation::frame_of(r).map(|f| f.0)),
            ),
            &UPDATES,
        );
        let series_of = |value: &Valued| {
            updates
                .iter()
                .enumerate()
                .map(|(i, u)| {
                    let mut points: Vec<(usize, Point)> = rows
                        .iter()
                        .filter_map(|r| {
                            let (ru, f) = crate::animation::frame_of(r)?;
                            let (v, ci) = value(r)?;
                            (&ru == u).then(|| (f, Point::new(f as f64, v).y_ci(ci)))
                        })
                        .collect();
                    points.sort_by_key(|p| p.0);
                    Series::line(u, i, points.into_iter().map(|p| p.1).collect())
                })
                .collect::<Vec<_>>()
        };
        let trace = series_of(&|r| {
            let (us, factor) = per_ray_us(r)?;
            let ci = r
                .trace_ms_ci_lo
                .zip(r.trace_ms_ci_hi)
                .map(|(lo, hi)| (lo * factor, hi * factor));
            Some((us, ci))
        });
        let update = series_of(&|r| Some((r.build_ms?, r.build_ms_ci_lo.zip(r.build_ms_ci_hi))));
        let where_ = format!("{}, {label}, {kind} rays", short_scene(&scene));
        out.push((
            format!("{stem}-trace"),
            Chart::Xy(Xy::new(
                format!("Trace time after each update: {where_}"),
                Axis::plain("frame", ""),
                Axis::lower("trace time per ray", "µs"),
                trace,
            )),
        ));
        out.push((
            format!("{stem}-update"),
            Chart::Xy(Xy::new(
                format!("Time to update the structure: {where_}"),
                Axis::plain("frame", ""),
                Axis::lower("update time", "ms"),
                update,
            )),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_parse_from_the_variant() {
        let v = "kernel=moller-trumbore,shift=1e4,scale=1e-4";
        assert_eq!(setting(v, "kernel"), Some("moller-trumbore"));
        assert_eq!(number(v, "shift"), Some(1e4));
        assert_eq!(setting(v, "offset"), None);
        let p = Placement {
            shift: 1e6,
            scale: 1e-4,
        };
        assert_eq!(p.label(), "1e6 ×1e-4");
        let p = Placement {
            shift: 100.0,
            scale: 1.0,
        };
        assert_eq!(p.label(), "100");
        let r = |variant: &str| Record {
            variant: variant.into(),
            ..Record::default()
        };
        assert_eq!(
            Offset::of(&r("offset=fixed:1e-5,shift=0")),
            Some(Offset::Fixed(1e-5))
        );
        assert_eq!(
            Offset::of(&r("offset=error-bounded,shift=1e4")),
            Some(Offset::ErrorBounded)
        );
        assert_eq!(depth_cutoff(&r("depth=5,cutoff=0.02")), Some((5.0, 0.02)));
        assert_eq!(depth_cutoff(&r("reference depth=16")), None);
    }
}
