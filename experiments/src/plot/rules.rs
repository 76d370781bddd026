//! The rules that keep a chart from misleading, kept apart from the drawing so that each
//! can be tested without looking at pixels: when an axis is logarithmic and where its
//! ticks go, how a zero is shown on it, which points form a Pareto front, when a series
//! says "0 everywhere" instead of being drawn, and how a chart with too many series
//! splits.

use super::draw::{Bars, Better, Chart, Colour, Xy};
use std::collections::BTreeMap;

/// The most series one chart holds: the Okabe–Ito palette has eight colours that people
/// with any common colour-vision deficiency can tell apart.
pub const MAX_SERIES: usize = 8;

/// The ratio of largest to smallest positive value from which an axis is logarithmic:
/// two decades. Below it a linear axis shows differences more plainly.
const LOG_RATIO: f64 = 100.0;

/// The largest ratio of largest to smallest value that a linear axis of positive values
/// draws from zero rather than from near its smallest value.
const NARROW: f64 = 1.5;

/// Where, in decades, the zero line sits below the smallest positive value on a log
/// axis: far enough to read as apart from the data, near enough to waste little space.
const FLOOR_GAP: f64 = 0.5;

/// Whether values of one axis are drawn on a logarithmic scale: all of them at least
/// zero and the positive ones spanning two decades or more.
pub fn log_scale(values: &[f64]) -> bool {
    let finite = || values.iter().copied().filter(|v| v.is_finite());
    if finite().any(|v| v < 0.0) {
        return false;
    }
    let (lo, hi) = finite()
        .filter(|&v| v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    hi > 0.0 && hi / lo >= LOG_RATIO
}

/// One axis as drawn: values are mapped to a display coordinate (their base-10 logarithm
/// on a log axis, themselves on a linear one) in which the ticks are placed.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisMap {
    log: bool,
    /// On a log axis that must show zeros, the display coordinate of the line they are
    /// drawn on, labelled "0".
    floor: Option<f64>,
    lo: f64,
    hi: f64,
    ticks: Vec<(f64, String)>,
    minor: Vec<f64>,
}

impl AxisMap {
    /// The axis for `data` (the values that decide the scale) that also spans `extent`
    /// (interval ends, reference lines).
    pub fn new(data: &[f64], extent: &[f64]) -> Self {
        let all: Vec<f64> = data
            .iter()
            .chain(extent)
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        if log_scale(data) {
            Self::log(&all, data.contains(&0.0))
        } else {
            let counts = !data.is_empty() && data.iter().all(|v| v.fract() == 0.0);
            Self::linear(&all, counts)
        }
    }

    /// A linear axis over `values`; whole steps only when `counts` (thread counts, say).
    fn linear(values: &[f64], counts: bool) -> Self {
        let (lo, hi) = values
            .iter()
            .fold(None, |acc: Option<(f64, f64)>, &v| match acc {
                None => Some((v, v)),
                Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
            })
            .unwrap_or((0.0, 1.0));
        // Positive values that differ by less than half their size are drawn from zero,
        // so that noise does not look like an effect.
        let lo = if lo > 0.0 && hi <= NARROW * lo {
            0.0
        } else {
            lo
        };
        let (lo, hi) = if hi > lo {
            let pad = (hi - lo) * 0.06;
            // Data that cannot be negative gets no negative room worth a tick.
            let bottom = if lo >= 0.0 {
                (lo - pad).max(-(hi - lo) * 0.02)
            } else {
                lo - pad
            };
            (bottom, hi + pad)
        } else {
            let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
            (lo - pad, hi + pad)
        };
        let step = nice_step((hi - lo) / 7.0);
        let step = if counts { step.max(1.0) } else { step };
        let first = (lo / step).ceil() as i64;
        let last = (hi / step).floor() as i64;
        let ticks = (first..=last)
            .map(|k| {
                let v = k as f64 * step;
                (v, linear_label(v, step))
            })
            .collect();
        let minor = (first - 1..=last)
            .map(|k| (k as f64 + 0.5) * step)
            .filter(|v| (lo..=hi).contains(v))
            .collect();
        AxisMap {
            log: false,
            floor: None,
            lo,
            hi,
            ticks,
            minor,
        }
    }

    fn log(values: &[f64], zeros: bool) -> Self {
        let (min, max) = values
            .iter()
            .filter(|&&v| v > 0.0)
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        // A decade line just beyond the data is brought in, so the data's ends are read
        // against a labelled tick.
        let (lmin, lmax) = (min.log10(), max.log10());
        let mut data_lo = lmin - 0.12;
        if lmin - lmin.floor() < 0.3 {
            data_lo = data_lo.min(lmin.floor() - 0.03);
        }
        let mut hi = lmax + 0.12;
        if lmax.ceil() - lmax < 0.3 {
            hi = hi.max(lmax.ceil() + 0.03);
        }
        let floor = zeros.then_some(data_lo - FLOOR_GAP);
        let lo = floor.map_or(data_lo, |f| f - 0.12);
        let decades: Vec<i32> = (data_lo.ceil() as i32..=hi.floor() as i32).collect();
        // Few decades get their 2 and 5 ticks too; many get every other decade labelled.
        let mantissas: &[f64] = if decades.len() < 3 {
            &[1.0, 2.0, 5.0]
        } else {
            &[1.0]
        };
        let every = if decades.len() > 8 { 2 } else { 1 };
        let mut ticks = Vec::new();
        for d in (data_lo.floor() as i32)..=(hi.ceil() as i32) {
            for m in mantissas {
                let v = m * 10f64.powi(d);
                let at = v.log10();
                if (data_lo..=hi).contains(&at) && (*m != 1.0 || d.rem_euclid(every) == 0) {
                    ticks.push((at, human(v)));
                }
            }
        }
        if let Some(f) = floor {
            ticks.insert(0, (f, "0".to_owned()));
        }
        let minor = if decades.len() <= 6 {
            ((data_lo.floor() as i32)..=(hi.ceil() as i32))
                .flat_map(|d| (1..10).map(move |m| (f64::from(m) * 10f64.powi(d)).log10()))
                .filter(|at| (data_lo..=hi).contains(at))
                .collect()
        } else {
            decades.iter().map(|&d| f64::from(d)).collect()
        };
        AxisMap {
            log: true,
            floor,
            lo,
            hi,
            ticks,
            minor,
        }
    }

    /// The axis of `n` categories (bar groups): category `i` spans `i..i + 1`, with an
    /// unlabelled tick at its centre (the names are drawn wrapped, by the caller).
    pub fn categories(n: usize) -> Self {
        AxisMap {
            log: false,
            floor: None,
            lo: 0.0,
            hi: n.max(1) as f64,
            ticks: (0..n).map(|i| (i as f64 + 0.5, String::new())).collect(),
            minor: Vec::new(),
        }
    }

    /// Whether the axis is logarithmic.
    pub fn is_log(&self) -> bool {
        self.log
    }

    /// The display coordinate of `v`; on a log axis a value at or below zero lies on the
    /// zero line (or at the bottom of the axis when it has none).
    pub fn pos(&self, v: f64) -> f64 {
        if !self.log {
            v
        } else if v > 0.0 {
            v.log10()
        } else {
            self.floor.unwrap_or(self.lo)
        }
    }

    /// The display range.
    pub fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }

    /// The display coordinate of the zero line of a log axis that has one.
    pub fn floor(&self) -> Option<f64> {
        self.floor
    }

    /// Labelled ticks: display coordinate and text.
    pub fn ticks(&self) -> &[(f64, String)] {
        &self.ticks
    }

    /// Light grid lines, in display coordinates.
    pub fn minor(&self) -> &[f64] {
        &self.minor
    }

    /// The text of the tick at display coordinate `at` (empty where there is none).
    pub fn label(&self, at: f64) -> String {
        let tolerance = (self.hi - self.lo).abs() * 1e-6;
        self.ticks
            .iter()
            .find(|(t, _)| (t - at).abs() <= tolerance)
            .map(|(_, s)| s.clone())
            .unwrap_or_default()
    }
}

/// 1, 2 or 5 times a power of ten, the nearest at or above `raw` (or a little below).
fn nice_step(raw: f64) -> f64 {
    if !(raw > 0.0) || !raw.is_finite() {
        return 1.0;
    }
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|&s| s >= raw * 0.9)
        .unwrap_or(10.0 * p)
}

/// A linear axis's tick: as many decimals as its step needs, thousands as `k`, never
/// `-0`.
pub fn linear_label(v: f64, step: f64) -> String {
    if v.abs() < step * 1e-6 {
        return "0".to_owned();
    }
    let decimals = |s: f64| (-s.log10().floor()).max(0.0) as usize;
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s
        }
    };
    if step >= 1e6 {
        trim(format!("{:.*}", decimals(step / 1e6), v / 1e6)) + "M"
    } else if step >= 1e3 {
        trim(format!("{:.*}", decimals(step / 1e3), v / 1e3)) + "k"
    } else if step < 1e-3 {
        human(v)
    } else {
        trim(format!("{:.*}", decimals(step), v))
    }
}

/// A number a person reads at a glance: 1k, 20k, 1.5M, 0.01, 2e-5; at most three
/// significant digits.
pub fn human(v: f64) -> String {
    let a = v.abs();
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s
        }
    };
    let sig3 = |x: f64| {
        let digits = (2 - x.abs().log10().floor() as i32).max(0) as usize;
        trim(format!("{x:.digits$}"))
    };
    if a == 0.0 || !a.is_finite() {
        if a == 0.0 {
            "0".to_owned()
        } else {
            format!("{v}")
        }
    } else if a >= 1e9 {
        sig3(v / 1e9) + "G"
    } else if a >= 1e6 {
        sig3(v / 1e6) + "M"
    } else if a >= 1e3 {
        sig3(v / 1e3) + "k"
    } else if a >= 1e-3 {
        sig3(v)
    } else {
        let s = format!("{v:.1e}");
        match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", trim(m.to_owned())),
            None => s,
        }
    }
}

/// A setting's value as written in a label: 0, 100, 0.002, 1e4, 1e-7.
pub fn compact(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e4 || v.abs() < 1e-3) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The points no other point beats on both axes, each axis improving in its direction,
/// sorted by x. Of points equal on one axis only the best on the other stays.
pub fn pareto_front(points: &[(f64, f64)], x: Better, y: Better) -> Vec<(f64, f64)> {
    let key = |v: f64, b: Better| if b == Better::Lower { v } else { -v };
    let mut ps: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    ps.sort_by(|a, b| {
        key(a.0, x)
            .total_cmp(&key(b.0, x))
            .then(key(a.1, y).total_cmp(&key(b.1, y)))
    });
    let mut front: Vec<(f64, f64)> = Vec::new();
    for p in ps {
        if front.last().is_none_or(|last| key(p.1, y) < key(last.1, y)) {
            front.push(p);
        }
    }
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    front
}

/// Whether leaving `outlier`'s values out of an axis shrinks it by a decade or more: then
/// it squeezes the others into a corner and is better drawn on its own.
pub fn stretches(outlier: &[f64], others: &[f64]) -> bool {
    let span = |vs: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = vs
            .filter(|&v| v > 0.0 && v.is_finite())
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        (hi > 0.0).then(|| (hi / lo).log10())
    };
    let Some(without) = span(&mut others.iter().copied()) else {
        return false;
    };
    span(&mut outlier.iter().chain(others).copied()).is_some_and(|with| with - without >= 1.0)
}

/// Wraps `text` into lines of at most about `width` characters, breaking after commas,
/// colons (between a structure and its parameters) or at spaces.
pub fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split_inclusive([',', ' ', ':']) {
        if !line.is_empty() && line.chars().count() + word.trim_end().chars().count() > width {
            lines.push(line.trim_end().to_owned());
            line.clear();
        }
        line.push_str(word);
    }
    if !line.trim().is_empty() {
        lines.push(line.trim_end().to_owned());
    }
    lines
}

/// The last step before drawing, for every chart: a series zero in every row gets a
/// note saying so, a chart where every series is zero (or that has no point) becomes a
/// note alone, and a chart with more than [`MAX_SERIES`] series splits into parts
/// (`<stem>-1`, `-2`, ...).
pub fn finish(stem: String, chart: Chart) -> Vec<(String, Chart)> {
    let parts = match chart {
        Chart::Xy(xy) => split_xy(xy).into_iter().map(Chart::Xy).collect(),
        Chart::Bars(bars) => split_bars(bars).into_iter().map(Chart::Bars).collect(),
        other => vec![other],
    };
    let n = parts.len();
    parts
        .into_iter()
        .enumerate()
        .map(|(i, c)| {
            let stem = if n > 1 {
                format!("{stem}-{}", i + 1)
            } else {
                stem.clone()
            };
            (stem, note_zeros(c))
        })
        .collect()
}

/// Adds the notes of all-zero series, or turns an all-zero (or empty) chart into a note.
fn note_zeros(chart: Chart) -> Chart {
    match chart {
        Chart::Xy(mut xy) => {
            let zero: Vec<(String, usize)> = zero_series(
                xy.series
                    .iter()
                    .map(|s| (s.name.as_str(), s.points.iter().map(|p| p.y).collect())),
            );
            let drawn = xy.series.iter().filter(|s| !s.points.is_empty()).count();
            if drawn == 0 {
                // Empty axes would say nothing; the notes may say why (a render
                // identical to its reference has no PSNR).
                let mut notes = vec!["no row has a value for both axes".to_owned()];
                notes.extend(xy.notes);
                return Chart::Note {
                    title: xy.title,
                    notes,
                };
            }
            let all_zero =
                drawn > 0 && zero.len() == drawn && xy.references.iter().all(|r| r.y == 0.0);
            if all_zero {
                let rows: usize = zero.iter().map(|z| z.1).sum();
                let names: Vec<&str> = zero.iter().map(|z| z.0.as_str()).collect();
                // The chart's own notes tell how to read what is no longer drawn.
                return Chart::Note {
                    title: xy.title,
                    notes: vec![format!(
                        "{}: 0 in all {rows} rows ({})",
                        xy.y.quantity,
                        names.join(", ")
                    )],
                };
            }
            let quantity = xy.y.quantity.clone();
            xy.notes.extend(
                zero.iter()
                    .map(|(name, rows)| format!("{name}: {quantity} 0 in all {rows} rows")),
            );
            Chart::Xy(xy)
        }
        Chart::Bars(mut bars) => {
            let zero = zero_series(bars.series.iter().map(|s| {
                (
                    s.name.as_str(),
                    s.values.iter().flatten().copied().collect(),
                )
            }));
            let drawn = bars
                .series
                .iter()
                .filter(|s| s.values.iter().any(Option::is_some))
                .count();
            if drawn > 0 && zero.len() == drawn {
                let rows: usize = zero.iter().map(|z| z.1).sum();
                return Chart::Note {
                    title: bars.title,
                    notes: vec![format!("{}: 0 in all {rows} rows", bars.y.quantity)],
                };
            }
            let quantity = bars.y.quantity.clone();
            bars.notes.extend(
                zero.iter()
                    .map(|(name, rows)| format!("{name}: {quantity} 0 in all {rows} rows")),
            );
            Chart::Bars(bars)
        }
        other => other,
    }
}

/// The series (by name, with their number of values) whose every value is zero; series
/// sharing a name count as one.
pub fn zero_series<'a>(series: impl Iterator<Item = (&'a str, Vec<f64>)>) -> Vec<(String, usize)> {
    let mut by_name: Vec<(String, Vec<f64>)> = Vec::new();
    for (name, values) in series {
        match by_name.iter_mut().find(|(n, _)| n == name) {
            Some((_, vs)) => vs.extend(values),
            None => by_name.push((name.to_owned(), values)),
        }
    }
    by_name
        .into_iter()
        .filter(|(_, vs)| !vs.is_empty() && vs.iter().all(|&v| v == 0.0))
        .map(|(n, vs)| (n, vs.len()))
        .collect()
}

/// Splits `n` items into the fewest runs of at most [`MAX_SERIES`], as even as can be:
/// the half-open index ranges of the runs.
pub fn runs(n: usize) -> Vec<std::ops::Range<usize>> {
    let parts = n.div_ceil(MAX_SERIES).max(1);
    (0..parts)
        .map(|i| (i * n / parts)..((i + 1) * n / parts))
        .collect()
}

/// An [`Xy`] with more palette colours than [`MAX_SERIES`] among its non-empty series as
/// several, each with its own colours from the start of the palette; grey series (references such as an envelope)
/// go into every part, and a Pareto set keeps the points of the part.
fn split_xy(xy: Xy) -> Vec<Xy> {
    let colours: Vec<usize> = {
        let mut cs = Vec::new();
        for s in xy.series.iter().filter(|s| !s.points.is_empty()) {
            if let Colour::Palette(c) = s.colour
                && !cs.contains(&c)
            {
                cs.push(c);
            }
        }
        cs
    };
    if colours.len() <= MAX_SERIES {
        return vec![xy];
    }
    let ranges = runs(colours.len());
    let parts = ranges.len();
    ranges
        .into_iter()
        .enumerate()
        .map(|(k, range)| {
            let recolour: BTreeMap<usize, usize> = colours[range]
                .iter()
                .enumerate()
                .map(|(new, &old)| (old, new))
                .collect();
            let mut part = xy.clone();
            part.title = format!("{} (part {} of {parts})", xy.title, k + 1);
            part.series.retain_mut(|s| match s.colour {
                Colour::Palette(c) => recolour.get(&c).is_some_and(|&n| {
                    s.colour = Colour::Palette(n);
                    true
                }),
                Colour::Grey => true,
            });
            part.references.retain_mut(|r| match r.colour {
                Colour::Palette(c) => recolour.get(&c).is_some_and(|&n| {
                    r.colour = Colour::Palette(n);
                    true
                }),
                Colour::Grey => true,
            });
            if let Some(p) = &mut part.pareto {
                let kept: Vec<(f64, f64)> = part
                    .series
                    .iter()
                    .flat_map(|s| s.points.iter().map(|p| (p.x, p.y)))
                    .collect();
                for set in &mut p.sets {
                    set.retain(|q| kept.contains(q));
                }
            }
            part
        })
        .collect()
}

/// [`Bars`] with more series than [`MAX_SERIES`] as several.
fn split_bars(bars: Bars) -> Vec<Bars> {
    if bars.series.len() <= MAX_SERIES {
        return vec![bars];
    }
    let ranges = runs(bars.series.len());
    let parts = ranges.len();
    ranges
        .into_iter()
        .enumerate()
        .map(|(k, range)| Bars {
            title: format!("{} (part {} of {parts})", bars.title, k + 1),
            series: bars.series[range].to_vec(),
            ..bars.clone()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::draw::{Axis, BarSeries, Point, Series};

    #[test]
    fn numbers_read_at_a_glance() {
        assert_eq!(human(1000.0), "1k");
        assert_eq!(human(1_500_000.0), "1.5M");
        assert_eq!(human(20.0), "20");
        assert_eq!(human(0.0), "0");
        assert_eq!(human(-0.0), "0");
        assert_eq!(human(0.005), "0.005");
        assert_eq!(human(0.25), "0.25");
        assert_eq!(human(2e-5), "2e-5");
        assert_eq!(human(1e-7), "1e-7");
        assert_eq!(compact(10000.0), "1e4");
        assert_eq!(compact(100.0), "100");
        assert_eq!(compact(0.0), "0");
        assert_eq!(compact(1e-4), "1e-4");
        assert_eq!(compact(0.002), "0.002");
    }

    #[test]
    fn linear_ticks_never_read_minus_zero_nor_repeat() {
        for (lo, hi) in [
            (-0.0, 0.0),
            (0.0, 0.0),
            (-1e-9, 1e-9),
            (11.2, 17.4),
            (0.0, 3e-4),
        ] {
            let axis = AxisMap::new(&[lo, hi], &[]);
            let labels: Vec<&str> = axis.ticks().iter().map(|t| t.1.as_str()).collect();
            assert!(labels.len() >= 3, "{lo}..{hi}: {labels:?}");
            let minus_zero = |l: &str| l.parse::<f64>().is_ok_and(|v| v == 0.0 && l != "0");
            assert!(!labels.iter().any(|l| minus_zero(l)), "{labels:?}");
            let mut unique = labels.clone();
            unique.dedup();
            assert_eq!(unique, labels, "{lo}..{hi}");
        }
        let labels: Vec<String> = AxisMap::new(&[0.0, 0.35], &[])
            .ticks()
            .iter()
            .map(|t| t.1.clone())
            .collect();
        assert_eq!(
            labels,
            ["0", "0.05", "0.1", "0.15", "0.2", "0.25", "0.3", "0.35"]
        );
        let times = AxisMap::new(&[0.54, 0.56, 0.59], &[]);
        assert!(
            times.range().start <= 0.0,
            "a narrow spread is drawn from zero"
        );
        let times = AxisMap::new(&[11.0, 17.4], &[]);
        assert!(times.range().start > 10.0, "a wide one is not");
        let threads: Vec<String> = AxisMap::new(&[1.0, 2.0], &[])
            .ticks()
            .iter()
            .map(|t| t.1.clone())
            .collect();
        assert_eq!(threads, ["1", "2"], "counts get whole ticks");
        assert_eq!(linear_label(20000.0, 5000.0), "20k");
        assert_eq!(linear_label(12.5, 0.5), "12.5");
    }

    #[test]
    fn log_axes_for_more_than_two_decades_of_values_not_below_zero() {
        assert!(log_scale(&[1.0, 100.0]));
        assert!(!log_scale(&[1.0, 99.0]));
        assert!(log_scale(&[0.0, 1e-5, 0.3]), "zeros go on the floor line");
        assert!(!log_scale(&[0.0, 0.1, 0.3]));
        assert!(!log_scale(&[-1.0, 1.0, 1000.0]));
        assert!(!log_scale(&[0.0, 0.0]));
        assert!(!log_scale(&[f64::NAN, 5.0]));
    }

    #[test]
    fn a_log_axis_with_zeros_draws_them_on_a_line_labelled_zero() {
        let axis = AxisMap::new(&[0.0, 1e-5, 0.2], &[]);
        assert!(axis.is_log());
        let floor = axis.floor().unwrap();
        assert_eq!(axis.pos(0.0), floor);
        assert!(floor < axis.pos(1e-5) - 0.4, "apart from the data");
        assert_eq!(axis.label(floor), "0");
        let labels: Vec<&str> = axis.ticks().iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["0", "1e-5", "1e-4", "0.001", "0.01", "0.1"]);
        assert!(AxisMap::new(&[1e-5, 0.2], &[]).floor().is_none());
    }

    #[test]
    fn pareto_fronts_follow_each_axis_direction() {
        let points = [
            (3.0, 1.0),
            (1.0, 5.0),
            (2.0, 2.0),
            (2.5, 3.0),
            (4.0, 0.5),
            (f64::NAN, 0.0),
        ];
        assert_eq!(
            pareto_front(&points, Better::Lower, Better::Lower),
            [(1.0, 5.0), (2.0, 2.0), (3.0, 1.0), (4.0, 0.5)]
        );
        // Time lower is better, PSNR higher is better: the cheapest, then each point
        // that buys more PSNR for its time.
        assert_eq!(
            pareto_front(&points, Better::Lower, Better::Higher),
            [(1.0, 5.0)]
        );
        let psnr = [(10.0, 30.0), (12.0, 40.0), (11.0, 25.0), (15.0, 38.0)];
        assert_eq!(
            pareto_front(&psnr, Better::Lower, Better::Higher),
            [(10.0, 30.0), (12.0, 40.0)]
        );
        let ties = [(6.0, 0.0), (9.0, 0.0), (4.0, 0.01)];
        assert_eq!(
            pareto_front(&ties, Better::Lower, Better::Lower),
            [(4.0, 0.01), (6.0, 0.0)]
        );
    }

    #[test]
    fn an_outlier_stretching_the_axis_by_a_decade_is_told_apart() {
        let others = [0.3, 1.0, 4.0];
        assert!(stretches(&[20.0, 2000.0], &others));
        assert!(stretches(&[0.0002], &others));
        assert!(!stretches(&[2.0, 8.0], &others));
        assert!(!stretches(&[5.0], &[]));
    }

    #[test]
    fn long_labels_wrap_after_commas() {
        assert_eq!(
            wrap("builder=binned,bins=16,leaf=4,width=4", 16),
            ["builder=binned,", "bins=16,leaf=4,", "width=4"]
        );
        assert_eq!(wrap("short", 16), ["short"]);
        assert_eq!(wrap("embree:robust=off", 10), ["embree:", "robust=off"]);
    }

    fn xy(series: Vec<Series>) -> Xy {
        Xy {
            title: "t".into(),
            x: Axis::lower("time", "ns"),
            y: Axis::lower("leak rate", ""),
            series,
            references: Vec::new(),
            pareto: None,
            notes: Vec::new(),
        }
    }

    fn pts(ys: &[f64]) -> Vec<Point> {
        ys.iter()
            .enumerate()
            .map(|(i, &y)| Point::new(i as f64 + 1.0, y))
            .collect()
    }

    #[test]
    fn a_series_zero_everywhere_is_noted_and_an_all_zero_chart_is_a_note() {
        let some = xy(vec![
            Series::scatter("watertight", 0, pts(&[0.0; 24])),
            Series::scatter("moller-trumbore", 1, pts(&[0.0, 0.01])),
        ]);
        let [(_, Chart::Xy(c))] = &finish("s".into(), Chart::Xy(some))[..] else {
            panic!("one chart");
        };
        assert_eq!(c.notes, ["watertight: leak rate 0 in all 24 rows"]);
        let none = xy(vec![
            Series::scatter("watertight", 0, pts(&[0.0; 12])),
            Series::scatter("f64", 1, pts(&[0.0; 12])),
        ]);
        let [(_, Chart::Note { notes, .. })] = &finish("s".into(), Chart::Xy(none))[..] else {
            panic!("a note");
        };
        assert_eq!(notes[0], "leak rate: 0 in all 24 rows (watertight, f64)");
        let empty = xy(vec![Series::scatter("a", 0, Vec::new())]).note("why");
        let [(_, Chart::Note { notes, .. })] = &finish("e".into(), Chart::Xy(empty))[..] else {
            panic!("a note");
        };
        assert_eq!(notes[1], "why");
        let bars = Bars {
            title: "b".into(),
            y: Axis::lower("rays", ""),
            groups: vec!["a".into()],
            series: vec![BarSeries {
                name: "x".into(),
                values: vec![Some(0.0)],
                intervals: Vec::new(),
            }],
            notes: Vec::new(),
        };
        assert!(matches!(
            &finish("b".into(), Chart::Bars(bars))[..],
            [(_, Chart::Note { .. })]
        ));
    }

    #[test]
    fn more_than_eight_series_split_into_even_parts_with_their_own_colours() {
        assert_eq!(runs(8).len(), 1);
        assert_eq!(runs(8)[0], 0..8);
        assert_eq!(runs(9), [0..4, 4..9]);
        assert_eq!(runs(17), [0..5, 5..11, 11..17]);
        let mut series: Vec<Series> = (0..9)
            .map(|i| Series::line(&format!("s{i}"), i, pts(&[1.0, 2.0])))
            .collect();
        series.push(Series::line("envelope", 0, pts(&[1.0, 1.0])).grey());
        let parts = finish("scaling".into(), Chart::Xy(xy(series)));
        let stems: Vec<&str> = parts.iter().map(|p| p.0.as_str()).collect();
        assert_eq!(stems, ["scaling-1", "scaling-2"]);
        for (_, c) in &parts {
            let Chart::Xy(c) = c else { panic!() };
            let colours: Vec<Colour> = c.series.iter().map(|s| s.colour).collect();
            assert!(colours.len() <= MAX_SERIES + 1, "{colours:?}");
            assert_eq!(colours[0], Colour::Palette(0));
            assert_eq!(colours.last(), Some(&Colour::Grey), "the envelope in each");
        }
    }
}
