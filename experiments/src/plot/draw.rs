//! The plotters drawing primitives: a [`Chart`] to PNG and SVG side by side, with labelled
//! axes and a bundled font, so that no system library is needed (plotters' bitmap and SVG
//! backends with `ab_glyph`, PNG encoding through the image crate).

use crate::output::AtomicFile;
use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};
use std::sync::Once;

/// Width and height of every chart but a matrix, in pixels.
const SIZE: (u32, u32) = (960, 600);

/// Width and height of a matrix, whose cells carry their values as text.
const MATRIX_SIZE: (u32, u32) = (1280, 800);

/// DejaVu Sans (Bitstream Vera licence, see assets/DejaVuSans-LICENSE.txt).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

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

/// A timing's 95% interval, drawn as an error bar through the point `(x, y)` from `lo`
/// to `hi` along the timed axis (y when `vertical`, x otherwise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Whisker {
    pub x: f64,
    pub y: f64,
    pub lo: f64,
    pub hi: f64,
    pub vertical: bool,
}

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
        /// Per series, the intervals of its points (empty where there are none).
        whiskers: Vec<Vec<Whisker>>,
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
        /// Per series, the intervals of its points (empty where there are none).
        whiskers: Vec<Vec<Whisker>>,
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
        /// Per series, the interval of each bar, `(lo, hi)` (empty where there are none).
        whiskers: Vec<Vec<Option<(f64, f64)>>>,
    },
    /// A table of coloured cells: one row per `rows` entry, one column per `cols` entry,
    /// each value at least 1 (a ratio to the best of its row), coloured on a log scale
    /// from 1 (bright) to `worst` (dark), and printed in its cell.
    Matrix {
        /// Title.
        title: String,
        /// Row labels, top to bottom.
        rows: Vec<String>,
        /// Column labels, left to right.
        cols: Vec<String>,
        /// `values[row][col]`; missing cells are left white.
        values: Vec<Vec<Option<f64>>>,
        /// The ratio the darkest colour stands for; larger ones get it too.
        worst: f64,
    },
}

impl Chart {
    fn size(&self) -> (u32, u32) {
        match self {
            Chart::Matrix { .. } => MATRIX_SIZE,
            _ => SIZE,
        }
    }
}

/// Draws `chart` to `<dir>/<stem>.png` and `.svg`, atomically; returns both paths.
pub fn draw(chart: &Chart, dir: &Path, stem: &str) -> Result<Vec<PathBuf>> {
    register_font()?;
    let png_path = dir.join(format!("{stem}.png"));
    let svg_path = dir.join(format!("{stem}.svg"));
    let png_file = AtomicFile::create(&png_path)?;
    let svg_file = AtomicFile::create(&svg_path)?;

    let size = chart.size();
    let mut pixels = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
        render(chart, &root)?;
        root.present().map_err(plot_err)?;
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        render(chart, &root)?;
        root.present().map_err(plot_err)?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image_rgb(&pixels, size)
        .map_err(|e| anyhow!("cannot encode '{}': {e}", png_path.display()))?;
    png_file.commit(&png)?;
    svg_file.commit(svg.as_bytes())?;
    Ok(vec![png_path, svg_path])
}

/// Width and height of a heat map's colour bar, in pixels: fixed rather than the map's,
/// so that the labels stay readable beside a small render.
const COLOUR_BAR_SIZE: (u32, u32) = (640, 120);

/// A heat map's colour bar as PNG bytes: `title` above a gradient from 0 to `max`, the
/// colours `colour` gives for each fraction of the way, with labelled ticks below.
pub fn colour_bar(title: &str, max: u64, colour: impl Fn(f32) -> [u8; 3]) -> Result<Vec<u8>> {
    register_font()?;
    let size = COLOUR_BAR_SIZE;
    let top = max.max(1) as f64;
    let mut pixels = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut ch = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin_left(16)
            .margin_right(24)
            .x_label_area_size(28)
            .build_cartesian_2d(0.0..top, 0.0..1.0)
            .map_err(plot_err)?;
        ch.configure_mesh()
            .disable_mesh()
            .disable_y_axis()
            .x_labels(5)
            .x_label_formatter(&|v| format!("{}", v.round() as u64))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(plot_err)?;
        // One band per pixel column of the plotting area, so the gradient has no steps.
        let steps = ch.plotting_area().dim_in_pixel().0.max(1);
        ch.draw_series((0..steps).map(|i| {
            let (a, b) = (i as f64 / steps as f64, (i + 1) as f64 / steps as f64);
            let [r, g, b8] = colour(((a + b) / 2.0) as f32);
            Rectangle::new(
                [(a * top, 0.0), (b * top, 1.0)],
                RGBColor(r, g, b8).filled(),
            )
        }))
        .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image_rgb(&pixels, size)
        .map_err(|e| anyhow!("cannot encode the colour bar: {e}"))?;
    Ok(png)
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
            whiskers,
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
                let positive = |w: &&Whisker| w.lo > 0.0 && w.hi > 0.0 && w.x > 0.0 && w.y > 0.0;
                if let Some(ws) = whiskers.get(i) {
                    error_bars(&mut ch, ws.iter().filter(positive).copied(), c)?;
                }
            }
            legend(&mut ch, SeriesLabelPosition::UpperLeft)?;
        }
        Chart::Scatter {
            title,
            x,
            y,
            series,
            whiskers,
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
            let drawn = series
                .iter()
                .zip(whiskers.iter().map(Some).chain(std::iter::repeat(None)))
                .filter(|((_, p), _)| !p.is_empty());
            for (i, ((name, p), ws)) in drawn.enumerate() {
                let c = color(i);
                ch.draw_series(p.iter().map(|&q| Circle::new(q, 5, c.filled())))
                    .map_err(plot_err)?
                    .label(name)
                    .legend(move |(x, y)| Circle::new((x + 10, y), 5, c.filled()));
                if let Some(ws) = ws {
                    error_bars(&mut ch, ws.iter().copied(), c)?;
                }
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
            whiskers,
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
                let ends = whiskers.get(si).into_iter().flatten().enumerate();
                let bars = ends.filter_map(|(gi, e)| {
                    let ((lo, hi), v) = (e.as_ref()?, values.get(gi).copied().flatten()?);
                    let x = gi as f64 + 0.1 + si as f64 * width + width * 0.45;
                    Some(ErrorBar::new_vertical(
                        x,
                        *lo,
                        v,
                        *hi,
                        BLACK.stroke_width(1),
                        6,
                    ))
                });
                ch.draw_series(bars).map_err(plot_err)?;
            }
            legend(&mut ch, SeriesLabelPosition::UpperRight)?;
        }
        Chart::Matrix {
            title,
            rows,
            cols,
            values,
            worst,
        } => {
            let (nr, nc) = (rows.len().max(1), cols.len().max(1));
            let (row_labels, col_labels) = (rows.clone(), cols.clone());
            let mut ch = ChartBuilder::on(root)
                .caption(title, ("sans-serif", 24))
                .margin(16)
                .x_label_area_size(40)
                .y_label_area_size(190)
                .build_cartesian_2d(0.0..nc as f64, 0.0..nr as f64)
                .map_err(plot_err)?;
            // Labels at the cells' centres; row 0 at the top.
            let centre = |v: f64, n: usize| {
                let i = v.floor() as usize;
                ((v - i as f64 - 0.5).abs() < 0.26 && i < n).then_some(i)
            };
            ch.configure_mesh()
                .disable_mesh()
                .x_labels(2 * nc + 1)
                .y_labels(2 * nr + 1)
                .x_label_formatter(&move |v: &f64| {
                    centre(*v, nc)
                        .and_then(|i| col_labels.get(i).cloned())
                        .unwrap_or_default()
                })
                .y_label_formatter(&move |v: &f64| {
                    centre(*v, nr)
                        .and_then(|i| row_labels.get(nr - 1 - i).cloned())
                        .unwrap_or_default()
                })
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(plot_err)?;
            let span = worst.max(1.0 + 1e-9).ln();
            for (ri, row) in values.iter().enumerate() {
                let y = (nr - 1 - ri) as f64;
                for (ci, v) in row.iter().enumerate() {
                    let Some(v) = *v else { continue };
                    let t = (v.max(1.0).ln() / span).min(1.0);
                    let [r, g, b] = raylab_render::colour_scale(1.0 - t as f32).0;
                    let x = ci as f64;
                    ch.draw_series(std::iter::once(Rectangle::new(
                        [(x, y), (x + 1.0, y + 1.0)],
                        RGBColor(r, g, b).filled(),
                    )))
                    .map_err(plot_err)?;
                    // Dark text on the bright end of viridis, light on the dark end.
                    let ink = if t < 0.6 { BLACK } else { WHITE };
                    let text = if v < 10.0 {
                        format!("{v:.2}")
                    } else {
                        format!("{v:.0}")
                    };
                    let style = TextStyle::from(("sans-serif", 14).into_font())
                        .color(&ink)
                        .pos(Pos::new(HPos::Center, VPos::Center));
                    ch.draw_series(std::iter::once(Text::new(text, (x + 0.5, y + 0.5), style)))
                        .map_err(plot_err)?;
                }
            }
        }
    }
    Ok(())
}

/// Draws the intervals of one series as error bars, in its colour.
fn error_bars<'a, DB: DrawingBackend + 'a, X, Y>(
    ch: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    whiskers: impl Iterator<Item = Whisker> + Clone,
    c: RGBColor,
) -> Result<()>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let style = c.stroke_width(1);
    ch.draw_series(
        whiskers
            .clone()
            .filter(|w| w.vertical)
            .map(|w| ErrorBar::new_vertical(w.x, w.lo, w.y, w.hi, style, 8)),
    )
    .map_err(plot_err)?;
    ch.draw_series(
        whiskers
            .filter(|w| !w.vertical)
            .map(|w| ErrorBar::new_horizontal(w.y, w.lo, w.x, w.hi, style, 8)),
    )
    .map_err(plot_err)?;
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
fn pareto_front(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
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
}
