//! The classic picture of a structure's cost: per pixel, the nodes it visited or the
//! primitives it tested for all of that pixel's rays, in a colour scale. The map is
//! exactly the picture's size, so the two can be laid over each other; the scale's
//! legend is a picture of its own (the command line draws it, with text).

use image::{Rgb, RgbImage};
use raylab_accel::Counters;

/// Which count a heat map shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeatMetric {
    /// Nodes (or cells) entered.
    NodesVisited,
    /// Ray/primitive kernel calls.
    PrimsTested,
}

impl HeatMetric {
    /// The metric's count in `c`.
    pub fn of(self, c: &Counters) -> u64 {
        match self {
            HeatMetric::NodesVisited => c.nodes_visited,
            HeatMetric::PrimsTested => c.prims_tested,
        }
    }

    /// The legend's title.
    pub fn title(self) -> &'static str {
        match self {
            HeatMetric::NodesVisited => "nodes visited per pixel",
            HeatMetric::PrimsTested => "primitives tested per pixel",
        }
    }

    /// A short name for summaries.
    pub fn name(self) -> &'static str {
        match self {
            HeatMetric::NodesVisited => "nodes visited",
            HeatMetric::PrimsTested => "primitives tested",
        }
    }
}

/// A heat map image with the range of its counts.
#[derive(Clone, Debug)]
pub struct HeatMap {
    /// The map, one pixel per pixel of the picture.
    pub image: RgbImage,
    pub min: u64,
    /// Largest per-pixel count; the top of the scale.
    pub max: u64,
}

/// The colour of `t` in [0, 1] (clamped; NaN is 0) on matplotlib's viridis (van der
/// Walt & Smith 2015): perceptually uniform, readable in grey and by colour-blind
/// viewers. colorous carries its full 256-entry table.
pub fn colour_scale(t: f32) -> Rgb<u8> {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let c = colorous::VIRIDIS.eval_continuous(f64::from(t));
    Rgb([c.r, c.g, c.b])
}

/// The heat map of `metric` over a `width × height` image's per-pixel counts, scaled
/// linearly from 0 to the largest count.
pub fn heat_map(work: &[Counters], width: u32, height: u32, metric: HeatMetric) -> HeatMap {
    assert_eq!(
        work.len(),
        width as usize * height as usize,
        "one count a pixel"
    );
    let counts: Vec<u64> = work.iter().map(|c| metric.of(c)).collect();
    let min = counts.iter().copied().min().unwrap_or(0);
    let max = counts.iter().copied().max().unwrap_or(0);
    let top = max.max(1) as f64;
    let image = scaled_map(&counts, width, height, |&c| (c as f64 / top) as f32);
    HeatMap { image, min, max }
}

/// A `width × height` map of per-pixel `values` (row-major) in [`colour_scale`]'s
/// colours, `place` putting each value on the scale (0 the bottom, 1 the top): what a
/// heat map of any per-pixel quantity is drawn with, so that all of them read alike.
pub fn scaled_map<T>(values: &[T], width: u32, height: u32, place: impl Fn(&T) -> f32) -> RgbImage {
    assert_eq!(
        values.len(),
        width as usize * height as usize,
        "one value a pixel"
    );
    RgbImage::from_fn(width, height, |x, y| {
        colour_scale(place(&values[y as usize * width as usize + x as usize]))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_is_viridis() {
        // matplotlib's viridis: its first and last entries exactly (#440154, #fde725);
        // between entries colorous interpolates a spline, within a unit of the entry
        // (#3b528b, a quarter of the way; #21918c, the middle; #5ec962, three quarters).
        assert_eq!(colour_scale(0.0), Rgb([68, 1, 84]));
        assert_eq!(colour_scale(1.0), Rgb([253, 231, 37]));
        for (entry, want) in [
            (64, [59, 82, 139]),
            (128, [33, 145, 140]),
            (192, [94, 201, 98]),
        ] {
            let got = colour_scale(entry as f32 / 255.0).0;
            let near = got.iter().zip(want).all(|(&g, w)| g.abs_diff(w) <= 1);
            assert!(near, "entry {entry}: {got:?}, not {want:?}");
        }
        assert_eq!(colour_scale(-3.0), colour_scale(0.0));
        assert_eq!(colour_scale(f32::NAN), colour_scale(0.0));
    }

    #[test]
    fn map_is_the_picture_s_size_and_has_the_range() {
        let work: Vec<Counters> = (0..48u64)
            .map(|i| Counters {
                prims_tested: i * 10,
                nodes_visited: 7,
                ..Counters::default()
            })
            .collect();
        let h = heat_map(&work, 8, 6, HeatMetric::PrimsTested);
        assert_eq!((h.min, h.max), (0, 470));
        assert_eq!(h.image.dimensions(), (8, 6));
        assert_eq!(*h.image.get_pixel(0, 0), colour_scale(0.0));
        assert_eq!(*h.image.get_pixel(7, 5), colour_scale(1.0));
        assert_eq!(*h.image.get_pixel(1, 2), colour_scale(170.0 / 470.0));
        let flat = heat_map(&work, 8, 6, HeatMetric::NodesVisited);
        assert_eq!((flat.min, flat.max), (7, 7));
        assert_eq!(*flat.image.get_pixel(3, 3), colour_scale(1.0));
        // An all-zero map (a structure that visits no nodes) is all the bottom colour.
        let zero = heat_map(&[Counters::default(); 4], 2, 2, HeatMetric::NodesVisited);
        assert_eq!(*zero.image.get_pixel(1, 1), colour_scale(0.0));
    }

    #[test]
    fn scaled_maps_place_each_pixel_on_the_scale() {
        let m = scaled_map(&[0.0f32, 2.0, 4.0, 8.0, 6.0, 5.0], 3, 2, |&v| v / 4.0);
        assert_eq!(m.dimensions(), (3, 2));
        assert_eq!(*m.get_pixel(0, 0), colour_scale(0.0));
        assert_eq!(*m.get_pixel(1, 0), colour_scale(0.5));
        assert_eq!(*m.get_pixel(2, 0), colour_scale(1.0));
        assert_eq!(*m.get_pixel(0, 1), colour_scale(1.0), "clamped at the top");
        assert_eq!(*m.get_pixel(2, 1), colour_scale(1.25));
    }
}
