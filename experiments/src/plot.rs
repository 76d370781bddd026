//! Plots drawn from results CSV files alone, so `raylab plot FILE.csv` redraws any past
//! run. PNG and SVG side by side, labelled axes with units, and a bundled font so no
//! system library is needed (REFERENCES.md, "Plots without system libraries").

use crate::output::AtomicFile;
use crate::record::{Record, read_csv};
use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// Width and height of every chart, in pixels.
const SIZE: (u32, u32) = (960, 600);

/// DejaVu Sans (Bitstream Vera licence, see assets/DejaVuSans-LICENSE.txt).
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn register_font() -> Result<()> {
    static ONCE: Once = Once::new();
    let mut result = Ok(());
    ONCE.call_once(|| {
        result = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| anyhow!("the bundled font does not parse"));
    });
    result
}

/// One named series of points.
pub type Series = (String, Vec<(f64, f64)>);

/// What to draw; each chart becomes `<stem>.png` and `<stem>.svg`.
pub enum Chart {
    /// Lines with markers on log–log axes (scaling plots).
    LogLog {
        /// Title.
        title: String,
        /// X axis label with unit.
        x: String,
        /// Y axis label with unit.
        y: String,
        /// One line per series.
        series: Vec<Series>,
    },
    /// Points on linear axes, optionally with the Pareto front (lower-left) drawn.
    Scatter {
        /// Title.
        title: String,
        /// X axis label with unit.
        x: String,
        /// Y axis label with unit.
        y: String,
        /// One colour per series.
        series: Vec<Series>,
        /// Draw the front of points not beaten on both axes.
        pareto: bool,
    },
    /// Grouped bars: one group per category, one bar per series.
    Bars {
        /// Title.
        title: String,
        /// Y axis label with unit.
        y: String,
        /// Group names along the x axis.
        groups: Vec<String>,
        /// Per series, one value per group (missing bars are gaps).
        series: Vec<(String, Vec<Option<f64>>)>,
    },
}

/// Draws `chart` to `<dir>/<stem>.png` and `.svg`, atomically; returns both paths.
pub fn draw(chart: &Chart, dir: &Path, stem: &str) -> Result<Vec<PathBuf>> {
    register_font()?;
    let png_path = dir.join(format!("{stem}.png"));
    let svg_path = dir.join(format!("{stem}.svg"));
    let png_file = AtomicFile::create(&png_path)?;
    let svg_file = AtomicFile::create(&svg_path)?;

    let mut pixels = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, SIZE).into_drawing_area();
        render(chart, &root)?;
        root.present().map_err(plot_err)?;
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        render(chart, &root)?;
        root.present().map_err(plot_err)?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image_rgb(&pixels, SIZE)
        .map_err(|e| anyhow!("cannot encode '{}': {e}", png_path.display()))?;
    png_file.commit(&png)?;
    svg_file.commit(svg.as_bytes())?;
    Ok(vec![png_path, svg_path])
}

/// PNG encoding through the image crate (the one image dependency of the workspace).
trait WriteRgb {
    fn write_image_rgb(self, pixels: &[u8], size: (u32, u32)) -> image::ImageResult<()>;
}

impl<W: std::io::Write> WriteRgb for image::codecs::png::PngEncoder<W> {
    fn write_image_rgb(self, pixels: &[u8], size: (u32, u32)) -> image::ImageResult<()> {
        use image::ImageEncoder;
        self.write_image(pixels, size.0, size.1, image::ExtendedColorType::Rgb8)
    }
}

fn plot_err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("plotting failed: {e:?}")
}

fn color(i: usize) -> RGBColor {
    // Okabe & Ito's colour-blind-safe palette, then plotters' own.
    const OKABE_ITO: [RGBColor; 8] = [
        RGBColor(0, 114, 178),
        RGBColor(230, 159, 0),
        RGBColor(0, 158, 115),
        RGBColor(204, 121, 167),
        RGBColor(86, 180, 233),
        RGBColor(213, 94, 0),
        RGBColor(240, 228, 66),
        RGBColor(0, 0, 0),
    ];
    OKABE_ITO.get(i).copied().unwrap_or_else(|| {
        let c = Palette99::pick(i).to_rgba();
        RGBColor(c.0, c.1, c.2)
    })
}

fn bounds(points: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    points
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

fn render<DB: DrawingBackend>(chart: &Chart, root: &DrawingArea<DB, Shift>) -> Result<()> {
    root.fill(&WHITE).map_err(plot_err)?;
    match chart {
        Chart::LogLog {
            title,
            x,
            y,
            series,
        } => {
            let pts = || {
                series
                    .iter()
                    .flat_map(|(_, p)| p.iter())
                    .filter(|(a, b)| *a > 0.0 && *b > 0.0)
            };
            let (x0, x1) = bounds(pts().map(|p| p.0)).unwrap_or((1.0, 10.0));
            let (y0, y1) = bounds(pts().map(|p| p.1)).unwrap_or((1.0, 10.0));
            let mut ch = ChartBuilder::on(root)
                .caption(title, ("sans-serif", 24))
                .margin(16)
                .x_label_area_size(48)
                .y_label_area_size(80)
                .build_cartesian_2d(
                    (x0 / 1.5..x1 * 1.5).log_scale(),
                    (y0 / 1.5..y1 * 1.5).log_scale(),
                )
                .map_err(plot_err)?;
            ch.configure_mesh()
                .x_desc(x)
                .y_desc(y)
                .x_label_formatter(&|v| human(*v))
                .y_label_formatter(&|v| human(*v))
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(plot_err)?;
            for (i, (name, p)) in series.iter().enumerate() {
                let c = color(i);
                let p: Vec<_> = p
                    .iter()
                    .copied()
                    .filter(|(a, b)| *a > 0.0 && *b > 0.0)
                    .collect();
                ch.draw_series(LineSeries::new(p.clone(), c.stroke_width(2)))
                    .map_err(plot_err)?
                    .label(name)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                    });
                ch.draw_series(p.iter().map(|&q| Circle::new(q, 4, c.filled())))
                    .map_err(plot_err)?;
            }
            legend(&mut ch, SeriesLabelPosition::UpperLeft)?;
        }
        Chart::Scatter {
            title,
            x,
            y,
            series,
            pareto,
        } => {
            let pts = || series.iter().flat_map(|(_, p)| p.iter());
            let (x0, x1) = bounds(pts().map(|p| p.0)).unwrap_or((0.0, 1.0));
            let (y0, y1) = bounds(pts().map(|p| p.1)).unwrap_or((0.0, 1.0));
            let pad = |lo: f64, hi: f64| {
                let d = (hi - lo).abs().max(hi.abs() * 0.05).max(1e-9) * 0.08;
                (lo - d)..(hi + d)
            };
            let mut ch = ChartBuilder::on(root)
                .caption(title, ("sans-serif", 24))
                .margin(16)
                .x_label_area_size(48)
                .y_label_area_size(80)
                .build_cartesian_2d(pad(x0, x1), pad(y0, y1))
                .map_err(plot_err)?;
            ch.configure_mesh()
                .x_desc(x)
                .y_desc(y)
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(plot_err)?;
            for (i, (name, p)) in series.iter().filter(|(_, p)| !p.is_empty()).enumerate() {
                let c = color(i);
                ch.draw_series(p.iter().map(|&q| Circle::new(q, 5, c.filled())))
                    .map_err(plot_err)?
                    .label(name)
                    .legend(move |(x, y)| Circle::new((x + 10, y), 5, c.filled()));
            }
            if *pareto {
                let front = pareto_front(pts().copied().collect());
                ch.draw_series(LineSeries::new(front, BLACK.stroke_width(1)))
                    .map_err(plot_err)?
                    .label("Pareto front")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
            }
            legend(&mut ch, SeriesLabelPosition::UpperRight)?;
        }
        Chart::Bars {
            title,
            y,
            groups,
            series,
        } => {
            let top = bounds(series.iter().flat_map(|(_, v)| v.iter().flatten().copied()))
                .map_or(1.0, |b| b.1);
            let n = groups.len().max(1);
            let labels = groups.clone();
            let mut ch = ChartBuilder::on(root)
                .caption(title, ("sans-serif", 24))
                .margin(16)
                .x_label_area_size(48)
                .y_label_area_size(80)
                .build_cartesian_2d(0.0..n as f64, 0.0..top * 1.15)
                .map_err(plot_err)?;
            ch.configure_mesh()
                .disable_x_mesh()
                .x_labels(2 * n + 1)
                .x_label_formatter(&move |v: &f64| {
                    let i = v.floor() as usize;
                    if (v - i as f64 - 0.5).abs() < 0.26 {
                        labels.get(i).cloned().unwrap_or_default()
                    } else {
                        String::new()
                    }
                })
                .y_desc(y)
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(plot_err)?;
            let k = series.len().max(1) as f64;
            let width = 0.8 / k;
            for (si, (name, values)) in series.iter().enumerate() {
                let c = color(si);
                let bars = values.iter().enumerate().filter_map(|(gi, v)| {
                    v.map(|v| {
                        let x0 = gi as f64 + 0.1 + si as f64 * width;
                        Rectangle::new([(x0, 0.0), (x0 + width * 0.9, v)], c.filled())
                    })
                });
                ch.draw_series(bars)
                    .map_err(plot_err)?
                    .label(name)
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.filled())
                    });
            }
            legend(&mut ch, SeriesLabelPosition::UpperRight)?;
        }
    }
    Ok(())
}

fn legend<'a, DB: DrawingBackend + 'a, X: Ranged, Y: Ranged>(
    ch: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    position: SeriesLabelPosition,
) -> Result<()> {
    ch.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(position)
        .draw()
        .map_err(plot_err)
}

/// A tick label a person reads at a glance: 1k, 20k, 1.5M, 0.01.
fn human(v: f64) -> String {
    let a = v.abs();
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s
        }
    };
    if a >= 1e9 {
        trim(format!("{:.1}", v / 1e9)) + "G"
    } else if a >= 1e6 {
        trim(format!("{:.1}", v / 1e6)) + "M"
    } else if a >= 1e3 {
        trim(format!("{:.1}", v / 1e3)) + "k"
    } else if a >= 1.0 || a == 0.0 {
        trim(format!("{v:.1}"))
    } else {
        format!("{v:.2e}")
    }
}

/// Points not beaten on both axes (smaller is better on each), sorted by x.
pub fn pareto_front(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    points.retain(|p| p.0.is_finite() && p.1.is_finite());
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut front: Vec<(f64, f64)> = Vec::new();
    for p in points {
        if front.last().is_none_or(|last| p.1 < last.1) {
            front.push(p);
        }
    }
    front
}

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
                let x = "primitives".to_string();
                out.push((
                    format!("scaling-{kind}-build"),
                    Chart::LogLog {
                        title: format!("Build time against scene size ({kind} rays)"),
                        x: x.clone(),
                        y: "build time (ms)".into(),
                        series: series(&|r| r.build_ms),
                    },
                ));
                out.push((
                    format!("scaling-{kind}-trace"),
                    Chart::LogLog {
                        title: format!("Trace time per ray against scene size ({kind} rays)"),
                        x: x.clone(),
                        y: "trace time per ray (µs)".into(),
                        series: series(&|r| per_ray_us(r)),
                    },
                ));
                out.push((
                    format!("scaling-{kind}-work"),
                    Chart::LogLog {
                        title: format!("Primitive tests per ray against scene size ({kind} rays)"),
                        x: x.clone(),
                        y: "primitive tests per ray".into(),
                        series: series(&|r| r.prims_per_ray),
                    },
                ));
                out.push((
                    format!("scaling-{kind}-memory"),
                    Chart::LogLog {
                        title: "Structure memory against scene size".into(),
                        x,
                        y: "memory (bytes)".into(),
                        series: series(&|r| r.mem_bytes.map(|m| m as f64)),
                    },
                ));
            }
        }
        "scenes" | "bench" => {
            // One chart per scene: throughputs differ by orders of magnitude between
            // scenes, so a shared axis would flatten the large ones.
            let name_of = short_labels(records);
            for (scene, rows) in group(records, |r| r.scene.clone()) {
                let structures: Vec<String> = unique(rows.iter().map(&name_of));
                let series = group(&rows, |r| r.ray_kind.clone())
                    .into_iter()
                    .map(|(kind, rs)| {
                        let v = structures
                            .iter()
                            .map(|a| {
                                rs.iter()
                                    .find(|r| &name_of(r) == a)
                                    .and_then(|r| r.mrays_per_s)
                            })
                            .collect();
                        (format!("{kind} rays"), v)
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
                    },
                ));
            }
        }
        "params" => {
            for (accel, rows) in group(records, |r| r.accel.clone()) {
                let series = group(&rows, |r| r.variant.clone())
                    .into_iter()
                    .map(|(variant, rs)| {
                        (
                            variant,
                            rs.iter()
                                .filter_map(|r| Some((r.build_ms?, r.trace_ms_median?)))
                                .collect(),
                        )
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
                    y: "measured nodes + primitive tests per ray".into(),
                    series,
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
                },
            ));
            out.push((
                "ablation-rays".into(),
                Chart::Bars {
                    title: "Rays traced, each skip rule off alone and all off".into(),
                    y: "rays traced".into(),
                    groups,
                    series: bars(|r| Some(r.rays as f64)),
                },
            ));
        }
        "time-vs-error" | "render-error" => {
            for (metric, rows) in group(records, |r| r.error_metric.clone()) {
                let series = group(&rows, |r| format!("{} {}", r.accel, r.variant))
                    .into_iter()
                    .map(|(a, rs)| {
                        (
                            a,
                            rs.iter()
                                .filter_map(|r| Some((r.trace_ms_median?, r.error?)))
                                .collect(),
                        )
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
                        pareto: true,
                    },
                ));
            }
        }
        _ => {}
    }
    out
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

fn group<K: Ord>(records: &[Record], key: impl Fn(&Record) -> K) -> BTreeMap<K, Vec<Record>> {
    let mut map: BTreeMap<K, Vec<Record>> = BTreeMap::new();
    for r in records {
        map.entry(key(r)).or_default().push(r.clone());
    }
    map
}

/// `raylab plot FILE.csv [--out DIR]`: redraws the charts of a results file.
pub fn plot_file(csv: &Path, out_dir: &Path) -> Result<Vec<PathBuf>> {
    let records = read_csv(csv)?;
    std::fs::create_dir_all(out_dir)
        .map_err(|e| anyhow!("cannot create '{}': {e}", out_dir.display()))?;
    let mut written = Vec::new();
    for (experiment, rows) in group(&records, |r| r.experiment.clone()) {
        let charts = charts_for(&rows);
        if charts.is_empty() {
            return Err(anyhow!(
                "{}: no plots are defined for experiment '{experiment}'",
                csv.display()
            ));
        }
        for (stem, chart) in charts {
            written.extend(draw(&chart, out_dir, &stem)?);
        }
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(human(1000.0), "1k");
        assert_eq!(human(1_500_000.0), "1.5M");
        assert_eq!(human(20.0), "20");
        assert_eq!(human(0.0), "0");
        assert_eq!(human(0.005), "5.00e-3");
    }

    #[test]
    fn pareto_front_keeps_only_unbeaten_points() {
        let f = pareto_front(vec![
            (3.0, 1.0),
            (1.0, 5.0),
            (2.0, 2.0),
            (2.5, 3.0),
            (4.0, 0.5),
            (f64::NAN, 0.0),
        ]);
        assert_eq!(f, vec![(1.0, 5.0), (2.0, 2.0), (3.0, 1.0), (4.0, 0.5)]);
    }

    #[test]
    fn scaling_records_draw_png_and_svg() {
        let rows: Vec<Record> = [1000u64, 10000, 100000]
            .iter()
            .flat_map(|&n| {
                ["naive", "bvh"].map(|a| Record {
                    experiment: "scaling".into(),
                    scene: format!("builtin:soup?n={n}"),
                    prims: n,
                    accel: a.into(),
                    ray_kind: "random".into(),
                    rays: 100,
                    build_ms: Some(n as f64 / 1000.0),
                    trace_ms_median: Some(n as f64 / 100.0),
                    prims_per_ray: Some(n as f64),
                    mem_bytes: Some(n * 32),
                    ..Record::default()
                })
            })
            .collect();
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("scaling.csv");
        std::fs::write(&csv, crate::record::to_csv(&rows).unwrap()).unwrap();
        let files = plot_file(&csv, dir.path()).unwrap();
        assert_eq!(files.len(), 8, "{files:?}");
        for f in &files {
            let bytes = std::fs::read(f).unwrap();
            assert!(bytes.len() > 1000, "{} is suspiciously small", f.display());
        }
        let png = std::fs::read(dir.path().join("scaling-random-build.png")).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let svg = std::fs::read_to_string(dir.path().join("scaling-random-build.svg")).unwrap();
        assert!(
            svg.contains("build time (ms)") && svg.contains("naive"),
            "labels drawn as text"
        );
    }

    #[test]
    fn unknown_experiments_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("x.csv");
        let r = Record {
            experiment: "astrology".into(),
            ..Record::default()
        };
        std::fs::write(&csv, crate::record::to_csv(&[r]).unwrap()).unwrap();
        let e = format!("{:#}", plot_file(&csv, dir.path()).unwrap_err());
        assert!(e.contains("astrology"), "{e}");
    }
}
