//! The plotters drawing primitives: a [`Chart`] to PNG and SVG side by side, with labelled
//! axes and a bundled font, so that no system library is needed (plotters' bitmap and SVG
//! backends with `ab_glyph`, PNG encoding through the image crate).
//!
//! Every value is drawn through an [`AxisMap`], so that linear and logarithmic axes (and
//! the zero line of a log axis) share one coordinate type and one set of ticks chosen by
//! `rules.rs`. Legends go in a strip to the right of the plotting area, notes in a band
//! below it, so neither hides data.

use super::rules::{AxisMap, log_scale, pareto_front, wrap};
use crate::output::AtomicFile;
use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};
use std::sync::Once;

/// Width and height of the axes and plotting area of a chart, in pixels; its legend strip
/// and notes band are added to them.
const SIZE: (u32, u32) = (960, 600);

/// Width and height of a matrix, whose cells carry their values as text.
const MATRIX_SIZE: (u32, u32) = (1280, 800);

/// Height of one line of a note, in pixels.
const NOTE_LINE: u32 = 20;

/// Font size of legends, notes and tick labels, in pixels.
const TEXT: u32 = 14;

/// Font size of the labels beside points, in pixels.
const POINT_TEXT: u32 = 12;

/// The longest legend line, in characters, before it wraps.
const LEGEND_CHARS: usize = 34;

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

/// Which way a metric improves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Better {
    Lower,
    Higher,
}

/// What an axis measures; `better` is stated on it and orients the Pareto front (none
/// for a setting, such as the scene size, that is not a measure of quality).
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub quantity: String,
    /// Empty for a count or a fraction.
    pub unit: String,
    pub better: Option<Better>,
}

impl Axis {
    /// A setting or other quantity with no better direction.
    pub fn plain(quantity: &str, unit: &str) -> Self {
        Axis {
            quantity: quantity.into(),
            unit: unit.into(),
            better: None,
        }
    }

    /// A measure where lower is better.
    pub fn lower(quantity: &str, unit: &str) -> Self {
        Axis {
            better: Some(Better::Lower),
            ..Self::plain(quantity, unit)
        }
    }

    /// A measure where higher is better.
    pub fn higher(quantity: &str, unit: &str) -> Self {
        Axis {
            better: Some(Better::Higher),
            ..Self::plain(quantity, unit)
        }
    }

    /// The axis title: "trace time per ray (µs), lower is better".
    pub fn title(&self) -> String {
        let mut t = self.quantity.clone();
        if !self.unit.is_empty() {
            t = format!("{t} ({})", self.unit);
        }
        match self.better {
            Some(Better::Lower) => t + ", lower is better",
            Some(Better::Higher) => t + ", higher is better",
            None => t,
        }
    }
}

/// A series' colour: a place in the palette, or grey for a reference drawn for context.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Colour {
    Palette(usize),
    Grey,
}

/// How a series' points are joined.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Line {
    None,
    Solid,
    Dashed,
}

/// The mark at each point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Triangle,
    None,
}

/// One point, with optional 95% intervals on either axis and a short text drawn beside it.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub x_ci: Option<(f64, f64)>,
    pub y_ci: Option<(f64, f64)>,
    pub label: Option<String>,
}

impl Point {
    pub fn new(x: f64, y: f64) -> Self {
        Point {
            x,
            y,
            x_ci: None,
            y_ci: None,
            label: None,
        }
    }

    /// With the interval of x, where both ends are known.
    pub fn x_ci(mut self, ci: Option<(f64, f64)>) -> Self {
        self.x_ci = ci;
        self
    }

    /// With the interval of y, where both ends are known.
    pub fn y_ci(mut self, ci: Option<(f64, f64)>) -> Self {
        self.y_ci = ci;
        self
    }

    /// With a text beside it.
    pub fn label(mut self, text: impl Into<String>) -> Self {
        self.label = Some(text.into());
        self
    }
}

/// A named set of points. Series with the same name share one legend entry (and should
/// share the colour): several lines of one structure or kernel.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub colour: Colour,
    pub line: Line,
    pub marker: Marker,
    /// Joined in this order when there is a line.
    pub points: Vec<Point>,
}

impl Series {
    /// Unjoined circles in the palette's colour `colour`.
    pub fn scatter(name: &str, colour: usize, points: Vec<Point>) -> Self {
        Series {
            name: name.into(),
            colour: Colour::Palette(colour),
            line: Line::None,
            marker: Marker::Circle,
            points,
        }
    }

    /// Circles joined by a line in their order.
    pub fn line(name: &str, colour: usize, points: Vec<Point>) -> Self {
        Series {
            line: Line::Solid,
            ..Self::scatter(name, colour, points)
        }
    }

    /// In grey, as context rather than data: a dashed line without marks.
    pub fn grey(self) -> Self {
        Series {
            colour: Colour::Grey,
            line: Line::Dashed,
            marker: Marker::None,
            ..self
        }
    }

    pub fn dashed(self) -> Self {
        Series {
            line: Line::Dashed,
            ..self
        }
    }

    pub fn marker(self, marker: Marker) -> Self {
        Series { marker, ..self }
    }
}

/// A horizontal dashed line across the chart: a value that has no x, such as the
/// error-bounded offset's rate beside the fixed offsets' curves.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    pub label: String,
    pub y: f64,
    pub colour: Colour,
}

/// Pareto fronts: for each set of points, the front in the directions the axes state.
#[derive(Clone, Debug, PartialEq)]
pub struct Pareto {
    /// The legend entry.
    pub label: String,
    pub sets: Vec<Vec<(f64, f64)>>,
}

/// Points and lines against two axes, each linear or logarithmic as its data call for.
#[derive(Clone, Debug, PartialEq)]
pub struct Xy {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub series: Vec<Series>,
    pub references: Vec<Reference>,
    pub pareto: Option<Pareto>,
    /// Lines of text drawn below the chart.
    pub notes: Vec<String>,
}

impl Xy {
    /// A chart of `series` with nothing else on it.
    pub fn new(title: String, x: Axis, y: Axis, series: Vec<Series>) -> Self {
        Xy {
            title,
            x,
            y,
            series,
            references: Vec::new(),
            pareto: None,
            notes: Vec::new(),
        }
    }

    /// With one Pareto front over every point of its series.
    pub fn front_of_all(mut self) -> Self {
        let all = self
            .series
            .iter()
            .filter(|s| s.colour != Colour::Grey)
            .flat_map(|s| s.points.iter().map(|p| (p.x, p.y)))
            .collect();
        self.pareto = Some(Pareto {
            label: "Pareto front (hollow: beaten on both axes)".into(),
            sets: vec![all],
        });
        self
    }

    pub fn note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }
}

/// One series of bars: a value per group (missing bars are gaps) and its interval.
#[derive(Clone, Debug, PartialEq)]
pub struct BarSeries {
    pub name: String,
    pub values: Vec<Option<f64>>,
    /// Per group, `(lo, hi)`; empty where there are none.
    pub intervals: Vec<Option<(f64, f64)>>,
}

/// Grouped bars: one group per category, one bar per series.
#[derive(Clone, Debug, PartialEq)]
pub struct Bars {
    pub title: String,
    pub y: Axis,
    /// Group names along the x axis.
    pub groups: Vec<String>,
    pub series: Vec<BarSeries>,
    pub notes: Vec<String>,
}

/// What to draw; each chart becomes `<stem>.png` and `<stem>.svg`.
#[derive(Clone, Debug, PartialEq)]
pub enum Chart {
    Xy(Xy),
    Bars(Bars),
    /// A table of coloured cells: one row per `rows` entry, one column per `cols` entry,
    /// each value at least 1 (a ratio to the best of its row), coloured on a log scale
    /// from 1 (bright) to `worst` (dark), and printed in its cell.
    Matrix {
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
    /// Only text: what a chart whose every value is zero says instead of its axes.
    Note {
        title: String,
        notes: Vec<String>,
    },
}

/// The parts of a chart around its axes: legend entries and the strip's width, and the
/// notes as wrapped lines.
struct Layout {
    legend: Vec<Entry>,
    legend_w: u32,
    notes: Vec<String>,
}

/// A legend entry: its sample and its (wrapped) text.
struct Entry {
    sample: Sample,
    lines: Vec<String>,
}

enum Sample {
    Series(Colour, Line, Marker),
    Reference(Colour),
    Front,
    Bar(usize),
}

impl Layout {
    fn new(legend: Vec<Entry>, notes: &[String]) -> Self {
        let widest = legend
            .iter()
            .flat_map(|e| e.lines.iter())
            .map(|l| text_width(l, TEXT))
            .max();
        let legend_w = widest.map_or(0, |w| w + 64);
        let chars = ((SIZE.0 + legend_w) as usize - 32) * 10 / (TEXT as usize * 6);
        let notes = notes.iter().flat_map(|n| wrap(n, chars)).collect();
        Layout {
            legend,
            legend_w,
            notes,
        }
    }

    fn of_xy(xy: &Xy) -> Self {
        let mut legend: Vec<Entry> = Vec::new();
        let mut named: Vec<&str> = Vec::new();
        for s in xy.series.iter().filter(|s| !s.points.is_empty()) {
            if !named.contains(&s.name.as_str()) {
                named.push(&s.name);
                legend.push(Entry {
                    sample: Sample::Series(s.colour, s.line, s.marker),
                    lines: wrap(&s.name, LEGEND_CHARS),
                });
            }
        }
        for r in &xy.references {
            legend.push(Entry {
                sample: Sample::Reference(r.colour),
                lines: wrap(&r.label, LEGEND_CHARS),
            });
        }
        if let Some(p) = &xy.pareto {
            legend.push(Entry {
                sample: Sample::Front,
                lines: wrap(&p.label, LEGEND_CHARS),
            });
        }
        Self::new(legend, &xy.notes)
    }

    fn of_bars(bars: &Bars) -> Self {
        let legend = bars
            .series
            .iter()
            .enumerate()
            .map(|(i, s)| Entry {
                sample: Sample::Bar(i),
                lines: wrap(&s.name, LEGEND_CHARS),
            })
            .collect();
        Self::new(legend, &bars.notes)
    }

    fn size(&self) -> (u32, u32) {
        (
            SIZE.0 + self.legend_w,
            SIZE.1
                + NOTE_LINE * self.notes.len() as u32
                + if self.notes.is_empty() { 0 } else { 8 },
        )
    }
}

/// The width of `text` in the bundled font at `px`, or an estimate where it cannot be
/// laid out.
fn text_width(text: &str, px: u32) -> u32 {
    ("sans-serif", px)
        .into_font()
        .box_size(text)
        .map_or(text.chars().count() as u32 * px * 6 / 10, |b| b.0)
}

impl Chart {
    fn size(&self) -> (u32, u32) {
        match self {
            Chart::Matrix { .. } => MATRIX_SIZE,
            Chart::Xy(xy) => Layout::of_xy(xy).size(),
            Chart::Bars(b) => Layout::of_bars(b).size(),
            Chart::Note { notes, .. } => {
                let lines = Layout::new(Vec::new(), notes).notes.len() as u32;
                (SIZE.0, 120 + NOTE_LINE * lines)
            }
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

/// Okabe & Ito's colour-blind-safe palette; charts hold at most its eight colours
/// (`rules::finish` splits larger ones), so the index wraps only for a chart built
/// without it.
fn palette(i: usize) -> RGBColor {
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
    OKABE_ITO[i % OKABE_ITO.len()]
}

fn rgb(c: Colour) -> RGBColor {
    match c {
        Colour::Palette(i) => palette(i),
        Colour::Grey => RGBColor(140, 140, 140),
    }
}

/// Text that is not data: notes, point labels.
const INK: RGBColor = RGBColor(50, 50, 50);

type Coords = Cartesian2d<AxisMap, AxisMap>;

/// An axis in plotters' terms: linear in display coordinates, with the ticks and grid
/// lines `rules.rs` chose rather than plotters' own.
impl Ranged for AxisMap {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let r = self.range();
        let t = (v - r.start) / (r.end - r.start);
        limit.0 + (t * f64::from(limit.1 - limit.0)).round() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor().to_vec()
        } else {
            self.ticks().iter().map(|t| t.0).collect()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        AxisMap::range(self)
    }
}

fn render<DB: DrawingBackend>(chart: &Chart, root: &DrawingArea<DB, Shift>) -> Result<()> {
    root.fill(&WHITE).map_err(plot_err)?;
    match chart {
        Chart::Xy(xy) => render_xy(xy, root),
        Chart::Bars(bars) => render_bars(bars, root),
        Chart::Matrix {
            title,
            rows,
            cols,
            values,
            worst,
        } => render_matrix(root, title, rows, cols, values, *worst),
        Chart::Note { title, notes } => {
            let body = titled(root, title)?;
            let lines = Layout::new(Vec::new(), notes).notes;
            let style = TextStyle::from(("sans-serif", TEXT + 2).into_font())
                .color(&INK)
                .pos(Pos::new(HPos::Center, VPos::Top));
            let (w, _) = body.dim_in_pixel();
            for (i, l) in lines.iter().enumerate() {
                body.draw_text(
                    l,
                    &style,
                    (w as i32 / 2, 24 + (NOTE_LINE * i as u32) as i32),
                )
                .map_err(plot_err)?;
            }
            Ok(())
        }
    }
}

/// Draws `title`, wrapped to the width, and returns the area below it.
fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>> {
    const PX: u32 = 22;
    let (w, _) = root.dim_in_pixel();
    let lines = wrap(title, (w as usize - 40) * 10 / (PX as usize * 6));
    let style =
        TextStyle::from(("sans-serif", PX).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
    for (i, l) in lines.iter().enumerate() {
        root.draw_text(l, &style, (w as i32 / 2, 10 + 28 * i as i32))
            .map_err(plot_err)?;
    }
    Ok(root.split_vertically(16 + 28 * lines.len() as i32).1)
}

/// The plotting area with its axes, the legend strip to its right and the notes band
/// below both.
type Areas<DB> = (
    DrawingArea<DB, Shift>,
    DrawingArea<DB, Shift>,
    DrawingArea<DB, Shift>,
);

fn areas<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    layout: &Layout,
) -> Result<Areas<DB>> {
    let body = titled(root, title)?;
    let (w, h) = body.dim_in_pixel();
    let notes_h = if layout.notes.is_empty() {
        0
    } else {
        NOTE_LINE * layout.notes.len() as u32 + 8
    };
    let (main, notes) = body.split_vertically((h - notes_h) as i32);
    let (plot, legend) = main.split_horizontally((w - layout.legend_w) as i32);
    Ok((plot, legend, notes))
}

/// Axes over `area` in the display coordinates of `xm` and `ym`, with their ticks.
fn axes<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    (xm, x_desc): (&AxisMap, &str),
    (ym, y_desc): (&AxisMap, &str),
    x_mesh: bool,
) -> Result<ChartContext<'a, DB, Coords>> {
    let mut ch = ChartBuilder::on(area)
        .margin(16)
        .x_label_area_size(56)
        .y_label_area_size(84)
        .build_cartesian_2d(xm.clone(), ym.clone())
        .map_err(plot_err)?;
    let mut mesh = ch.configure_mesh();
    if !x_mesh {
        mesh.disable_x_mesh();
    }
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&|v| xm.label(*v))
        .y_label_formatter(&|v| ym.label(*v))
        .label_style(("sans-serif", TEXT))
        .axis_desc_style(("sans-serif", TEXT + 1))
        .bold_line_style(BLACK.mix(0.15))
        .light_line_style(BLACK.mix(0.05))
        .draw()
        .map_err(plot_err)?;
    Ok(ch)
}

fn render_xy<DB: DrawingBackend>(xy: &Xy, root: &DrawingArea<DB, Shift>) -> Result<()> {
    let layout = Layout::of_xy(xy);
    let (plot, legend, notes) = areas(root, &xy.title, &layout)?;
    let drawn: Vec<&Series> = xy.series.iter().filter(|s| !s.points.is_empty()).collect();
    let points = || drawn.iter().flat_map(|s| s.points.iter());
    let ends = |ci: Option<(f64, f64)>| ci.into_iter().flat_map(|(lo, hi)| [lo, hi]);
    let xs: Vec<f64> = points().map(|p| p.x).collect();
    let ys: Vec<f64> = points()
        .map(|p| p.y)
        .chain(xy.references.iter().map(|r| r.y))
        .collect();
    let x_ends: Vec<f64> = points().flat_map(|p| ends(p.x_ci)).collect();
    let y_ends: Vec<f64> = points().flat_map(|p| ends(p.y_ci)).collect();
    let (xm, ym) = (AxisMap::new(&xs, &x_ends), AxisMap::new(&ys, &y_ends));
    let mut ch = axes(&plot, (&xm, &xy.x.title()), (&ym, &xy.y.title()), true)?;
    let (xr, yr) = (xm.range(), ym.range());
    let to = |x: f64, y: f64| (xm.pos(x), ym.pos(y));
    let zero_line = BLACK.mix(0.45).stroke_width(1);
    if let Some(f) = ym.floor() {
        ch.draw_series(DashedLineSeries::new(
            [(xr.start, f), (xr.end, f)],
            6,
            4,
            zero_line,
        ))
        .map_err(plot_err)?;
    }
    if let Some(f) = xm.floor() {
        ch.draw_series(DashedLineSeries::new(
            [(f, yr.start), (f, yr.end)],
            6,
            4,
            zero_line,
        ))
        .map_err(plot_err)?;
    }
    for r in &xy.references {
        let y = ym.pos(r.y);
        let style = rgb(r.colour).stroke_width(2);
        ch.draw_series(DashedLineSeries::new(
            [(xr.start, y), (xr.end, y)],
            10,
            6,
            style,
        ))
        .map_err(plot_err)?;
    }
    // Points a front leaves out are drawn hollow.
    let mut beaten: Vec<(f64, f64)> = Vec::new();
    if let Some(p) = &xy.pareto {
        let (bx, by) = (
            xy.x.better.unwrap_or(Better::Lower),
            xy.y.better.unwrap_or(Better::Lower),
        );
        // Many fronts are drawn lighter, so that they do not cover the points.
        let style = if p.sets.len() > 1 {
            BLACK.mix(0.35).stroke_width(1)
        } else {
            BLACK.stroke_width(1)
        };
        for set in &p.sets {
            let front = pareto_front(set, bx, by);
            beaten.extend(set.iter().filter(|q| !front.contains(q)));
            ch.draw_series(LineSeries::new(front.iter().map(|q| to(q.0, q.1)), style))
                .map_err(plot_err)?;
        }
    }
    for s in &drawn {
        let c = rgb(s.colour);
        let line: Vec<(f64, f64)> = s.points.iter().map(|p| to(p.x, p.y)).collect();
        match s.line {
            Line::Solid => {
                ch.draw_series(LineSeries::new(line.clone(), c.stroke_width(2)))
                    .map_err(plot_err)?;
            }
            Line::Dashed => {
                ch.draw_series(DashedLineSeries::new(line.clone(), 8, 5, c.stroke_width(2)))
                    .map_err(plot_err)?;
            }
            Line::None => {}
        }
        let bar = c.stroke_width(1);
        ch.draw_series(s.points.iter().filter_map(|p| {
            let (lo, hi) = p.x_ci?;
            Some(ErrorBar::new_horizontal(
                ym.pos(p.y),
                xm.pos(lo),
                xm.pos(p.x),
                xm.pos(hi),
                bar,
                8,
            ))
        }))
        .map_err(plot_err)?;
        ch.draw_series(s.points.iter().filter_map(|p| {
            let (lo, hi) = p.y_ci?;
            Some(ErrorBar::new_vertical(
                xm.pos(p.x),
                ym.pos(lo),
                ym.pos(p.y),
                ym.pos(hi),
                bar,
                8,
            ))
        }))
        .map_err(plot_err)?;
        for (p, &q) in s.points.iter().zip(&line) {
            let fill = if beaten.contains(&(p.x, p.y)) {
                c.stroke_width(2)
            } else {
                c.filled()
            };
            if beaten.contains(&(p.x, p.y)) && s.marker != Marker::None {
                ch.draw_series(std::iter::once(Circle::new(q, 5, WHITE.filled())))
                    .map_err(plot_err)?;
            }
            match s.marker {
                Marker::Circle => {
                    ch.draw_series(std::iter::once(Circle::new(q, 5, fill)))
                        .map_err(plot_err)?;
                }
                Marker::Triangle => {
                    ch.draw_series(std::iter::once(TriangleMarker::new(q, 6, fill)))
                        .map_err(plot_err)?;
                }
                Marker::None => {}
            }
        }
    }
    label_points(root, &ch, &drawn, (&xm, &ym))?;
    let top = ch.plotting_area().get_pixel_range().1.start - legend.get_base_pixel().1;
    draw_legend(&legend, &layout.legend, top)?;
    draw_notes(&notes, &layout.notes)
}

/// Draws the points' labels beside them, each where it covers no other label, mark or
/// interval (right, left, above, below, then diagonally), or not at all. Points of one
/// series in a crowded row share one label: theirs listed, or a count where more than
/// three would not be read.
fn label_points<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    ch: &ChartContext<'_, DB, Coords>,
    series: &[&Series],
    (xm, ym): (&AxisMap, &AxisMap),
) -> Result<()> {
    type Box4 = (i32, i32, i32, i32);
    let overlaps = |a: &Box4, b: &Box4| a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3;
    let px = |x: f64, y: f64| ch.backend_coord(&(xm.pos(x), ym.pos(y)));
    let (xs, ys) = ch.plotting_area().get_pixel_range();
    let mut taken: Vec<Box4> = Vec::new();
    for p in series.iter().flat_map(|s| s.points.iter()) {
        let (x, y) = px(p.x, p.y);
        taken.push((x - 5, y - 5, x + 6, y + 6));
        if let Some((lo, hi)) = p.x_ci {
            taken.push((px(lo, p.y).0, y - 4, px(hi, p.y).0 + 1, y + 5));
        }
        if let Some((lo, hi)) = p.y_ci {
            taken.push((x - 4, px(p.x, hi).1, x + 5, px(p.x, lo).1 + 1));
        }
    }
    let style = TextStyle::from(("sans-serif", POINT_TEXT).into_font())
        .color(&INK)
        .pos(Pos::new(HPos::Left, VPos::Top));
    for s in series {
        // Clusters of labelled points in a row, each within a few pixels of the next
        // (a series' zeros on the zero line, say): their bounding box and labels.
        // Each cluster also keeps the box of its marks and intervals, which its label
        // goes beside.
        let mut clusters: Vec<(Box4, Box4, Vec<String>)> = Vec::new();
        // Left to right, so that a row grows from one end.
        let mut labelled: Vec<(&Point, &String)> = s
            .points
            .iter()
            .filter_map(|p| Some((p, p.label.as_ref()?)))
            .collect();
        labelled.sort_by(|a, b| xm.pos(a.0.x).total_cmp(&xm.pos(b.0.x)));
        for &(p, label) in &labelled {
            let (x, y) = px(p.x, p.y);
            let (l, r) = p
                .x_ci
                .map_or((x, x), |(lo, hi)| (px(lo, p.y).0, px(hi, p.y).0));
            let (t, u) = p
                .y_ci
                .map_or((y, y), |(lo, hi)| (px(p.x, hi).1, px(p.x, lo).1));
            let extent = (l.min(x - 5), t.min(y - 5), r.max(x + 6), u.max(y + 6));
            let near = |b: &Box4| x >= b.0 - 24 && x <= b.2 + 24 && y >= b.1 - 3 && y <= b.3 + 3;
            match clusters.iter_mut().find(|(b, _, _)| near(b)) {
                Some((b, e, ls)) => {
                    *b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
                    *e = (
                        e.0.min(extent.0),
                        e.1.min(extent.1),
                        e.2.max(extent.2),
                        e.3.max(extent.3),
                    );
                    if !ls.contains(label) {
                        ls.push(label.clone());
                    }
                }
                None => clusters.push(((x, y, x, y), extent, vec![label.clone()])),
            }
        }
        for (b, e, labels) in clusters {
            let text = match labels.len() {
                0..=3 => labels.join(", "),
                n if n == labelled.len() => format!("all {n}"),
                n => format!("{}, {} and {} more", labels[0], labels[1], n - 2),
            };
            let (w, h) = root.estimate_text_size(&text, &style).map_err(plot_err)?;
            let (w, h) = (w as i32, h as i32);
            let (cx, cy) = ((b.0 + b.2) / 2, (b.1 + b.3) / 2);
            let candidates = [
                (e.2 + 3, cy - h / 2),
                (e.0 - 3 - w, cy - h / 2),
                (cx - w / 2, b.1 - 7 - h),
                (cx - w / 2, b.3 + 7),
                (e.2 + 3, cy - h - 2),
                (e.2 + 3, cy + 2),
                (e.0 - 3 - w, cy - h - 2),
                (e.0 - 3 - w, cy + 2),
            ];
            let free = candidates
                .into_iter()
                .map(|(l, t)| (l, t, l + w, t + h))
                .find(|c| {
                    c.0 >= xs.start
                        && c.2 <= xs.end
                        && c.1 >= ys.start
                        && c.3 <= ys.end
                        && !taken.iter().any(|o| overlaps(o, c))
                });
            if let Some(c) = free {
                root.draw_text(&text, &style, (c.0, c.1))
                    .map_err(plot_err)?;
                taken.push(c);
            }
        }
    }
    Ok(())
}

/// The groups' names under their bars, wrapped to the group's width (at most three
/// lines), since structure names with parameters are longer than a bar group is wide.
fn group_names<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    ch: &ChartContext<'_, DB, Coords>,
    groups: &[String],
    bottom: f64,
) -> Result<()> {
    let (l, _) = ch.backend_coord(&(0.0, bottom));
    let (r, y) = ch.backend_coord(&(1.0, bottom));
    let chars = ((r - l).max(20) as usize * 10 / (POINT_TEXT as usize * 6)).max(4);
    let style = TextStyle::from(("sans-serif", POINT_TEXT).into_font())
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Top));
    for (i, g) in groups.iter().enumerate() {
        let (x, _) = ch.backend_coord(&(i as f64 + 0.5, bottom));
        let mut lines = wrap(g, chars);
        if lines.len() > 3 {
            lines.truncate(3);
            lines[2].push('…');
        }
        for (k, line) in lines.iter().enumerate() {
            root.draw_text(line, &style, (x, y + 8 + 15 * k as i32))
                .map_err(plot_err)?;
        }
    }
    Ok(())
}

/// The legend strip: each entry's sample and wrapped text, from `top` down.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
    top: i32,
) -> Result<()> {
    let style = TextStyle::from(("sans-serif", TEXT).into_font())
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let mut y = top + 10;
    for e in entries {
        let (x0, x1) = (8, 36);
        let mid = (x0 + x1) / 2;
        let result = match e.sample {
            Sample::Series(c, line, marker) => {
                let c = rgb(c);
                match line {
                    Line::Solid => {
                        area.draw(&PathElement::new([(x0, y), (x1, y)], c.stroke_width(2)))
                    }
                    Line::Dashed => area.draw(&DashedPathElement::new(
                        [(x0, y), (x1, y)],
                        7,
                        4,
                        c.stroke_width(2),
                    )),
                    Line::None => Ok(()),
                }
                .and_then(|()| match marker {
                    Marker::Circle => area.draw(&Circle::new((mid, y), 5, c.filled())),
                    Marker::Triangle => area.draw(&TriangleMarker::new((mid, y), 6, c.filled())),
                    Marker::None => Ok(()),
                })
            }
            Sample::Reference(c) => area.draw(&DashedPathElement::new(
                [(x0, y), (x1, y)],
                7,
                4,
                rgb(c).stroke_width(2),
            )),
            Sample::Front => {
                area.draw(&PathElement::new([(x0, y), (x1, y)], BLACK.stroke_width(1)))
            }
            Sample::Bar(i) => area.draw(&Rectangle::new(
                [(x0 + 4, y - 6), (x1 - 4, y + 6)],
                palette(i).filled(),
            )),
        };
        result.map_err(plot_err)?;
        for (i, l) in e.lines.iter().enumerate() {
            area.draw_text(l, &style, (x1 + 8, y + 17 * i as i32))
                .map_err(plot_err)?;
        }
        y += 17 * e.lines.len() as i32 + 8;
    }
    Ok(())
}

fn draw_notes<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, notes: &[String]) -> Result<()> {
    let style = TextStyle::from(("sans-serif", TEXT).into_font())
        .color(&INK)
        .pos(Pos::new(HPos::Left, VPos::Top));
    for (i, n) in notes.iter().enumerate() {
        area.draw_text(n, &style, (24, (NOTE_LINE * i as u32) as i32))
            .map_err(plot_err)?;
    }
    Ok(())
}

fn render_bars<DB: DrawingBackend>(bars: &Bars, root: &DrawingArea<DB, Shift>) -> Result<()> {
    let layout = Layout::of_bars(bars);
    let (plot, legend, notes) = areas(root, &bars.title, &layout)?;
    let values: Vec<f64> = bars
        .series
        .iter()
        .flat_map(|s| s.values.iter().flatten().copied())
        .collect();
    let mut ends: Vec<f64> = bars
        .series
        .iter()
        .flat_map(|s| s.intervals.iter().flatten().flat_map(|&(lo, hi)| [lo, hi]))
        .collect();
    // A linear bar starts at zero, so zero is on the axis; a log bar starts at the
    // bottom of the axis.
    if !log_scale(&values) {
        ends.push(0.0);
    }
    let ym = AxisMap::new(&values, &ends);
    let n = bars.groups.len().max(1);
    let xm = AxisMap::categories(bars.groups.len());
    let mut ch = axes(&plot, (&xm, ""), (&ym, &bars.y.title()), false)?;
    group_names(root, &ch, &bars.groups, ym.range().start)?;
    let base = if ym.is_log() { ym.range().start } else { 0.0 };
    let k = bars.series.len().max(1) as f64;
    let width = 0.8 / k;
    for (si, s) in bars.series.iter().enumerate() {
        let c = palette(si);
        let left = |gi: usize| gi as f64 + 0.1 + si as f64 * width;
        ch.draw_series(s.values.iter().enumerate().filter_map(|(gi, v)| {
            let x0 = left(gi);
            v.map(|v| Rectangle::new([(x0, base), (x0 + width * 0.9, ym.pos(v))], c.filled()))
        }))
        .map_err(plot_err)?;
        ch.draw_series(s.intervals.iter().enumerate().filter_map(|(gi, e)| {
            let ((lo, hi), v) = (e.as_ref()?, s.values.get(gi).copied().flatten()?);
            Some(ErrorBar::new_vertical(
                left(gi) + width * 0.45,
                ym.pos(*lo),
                ym.pos(v),
                ym.pos(*hi),
                BLACK.stroke_width(1),
                6,
            ))
        }))
        .map_err(plot_err)?;
    }
    if let Some(f) = ym.floor() {
        ch.draw_series(DashedLineSeries::new(
            [(0.0, f), (n as f64, f)],
            6,
            4,
            BLACK.mix(0.45).stroke_width(1),
        ))
        .map_err(plot_err)?;
    }
    let top = ch.plotting_area().get_pixel_range().1.start - legend.get_base_pixel().1;
    draw_legend(&legend, &layout.legend, top)?;
    draw_notes(&notes, &layout.notes)
}

fn render_matrix<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    rows: &[String],
    cols: &[String],
    values: &[Vec<Option<f64>>],
    worst: f64,
) -> Result<()> {
    let (nr, nc) = (rows.len().max(1), cols.len().max(1));
    let (row_labels, col_labels) = (rows.to_vec(), cols.to_vec());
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
    Ok(())
}
