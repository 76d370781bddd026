//! Binned SAH splits (Wald 2007, "On fast construction of SAH-based bounding volume
//! hierarchies"): centroids are counted into equal-width bins on each axis and the SAH
//! is evaluated only at the bin boundaries.
//!
//! A large node is binned chunk by chunk on the pool and the chunks' bins merged in
//! chunk order (see [`SCAN_CHUNK`]), so its bins are the same on any number of threads.

use super::build::{
    BUILD_COST, PAR_SCAN, PrimInfo, SCAN_CHUNK, SliceSplitter, Split, median_split, partition,
};
use glam::Vec3A;
use raylab_geom::Aabb;
use rayon::prelude::*;

/// The binned SAH split rule.
pub struct Binned {
    bins: usize,
    leaf: usize,
    min_leaf: usize,
}

impl Binned {
    /// The rule with `bins` bins per axis, at most `leaf` primitives per leaf, and every
    /// node of at most `min_leaf` (at least 1) a leaf.
    pub fn new(bins: usize, leaf: usize, min_leaf: usize) -> Self {
        Self {
            bins,
            leaf,
            min_leaf,
        }
    }
}

/// Where a node's bins lie on one axis: the lowest centroid and bins per unit; `None`
/// when every centroid has the same coordinate, so no plane on the axis separates them.
type Grid = [Option<(f32, f32)>; 3];

/// Which bins of one axis hold a centroid, as one bit per bin (at most
/// `BvhConfig::BINS`' 256).
#[derive(Clone, Copy, Default)]
struct Occupied([u64; 4]);

impl Occupied {
    #[inline]
    fn insert(&mut self, bin: usize) {
        self.insert_if(bin, true);
    }

    /// [`Occupied::insert`] when `on`, without a branch.
    #[inline]
    fn insert_if(&mut self, bin: usize, on: bool) {
        self.0[bin / 64] |= u64::from(on) << (bin % 64);
    }

    /// The occupied bins, lowest first.
    fn ascending(self) -> impl Iterator<Item = usize> {
        self.0.into_iter().enumerate().flat_map(|(w, mut bits)| {
            std::iter::from_fn(move || {
                (bits != 0).then(|| {
                    let b = bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    w * 64 + b
                })
            })
        })
    }

    /// The occupied bins, highest first.
    fn descending(self) -> impl Iterator<Item = usize> {
        self.0
            .into_iter()
            .enumerate()
            .rev()
            .flat_map(|(w, mut bits)| {
                std::iter::from_fn(move || {
                    (bits != 0).then(|| {
                        let b = 63 - bits.leading_zeros() as usize;
                        bits &= !(1 << b);
                        w * 64 + b
                    })
                })
            })
    }
}

/// A box in SIMD lanes, so that growing it is one min and one max; empty as
/// [`Aabb::EMPTY`] is.
#[derive(Clone, Copy)]
struct Lanes {
    min: Vec3A,
    max: Vec3A,
}

impl Lanes {
    const EMPTY: Lanes = Lanes {
        min: Vec3A::INFINITY,
        max: Vec3A::NEG_INFINITY,
    };

    #[inline]
    fn grow(&mut self, other: Lanes) {
        self.min = self.min.min(other.min);
        self.max = self.max.max(other.max);
    }

    #[inline]
    fn grow_point(&mut self, p: Vec3A) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    fn aabb(self) -> Aabb {
        Aabb::new(self.min.into(), self.max.into())
    }

    /// [`Aabb::surface_area`], by the same operations.
    #[inline]
    fn surface_area(&self) -> f32 {
        if self.min.cmpgt(self.max).any() {
            return 0.0;
        }
        let e = self.max - self.min;
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }
}

/// One bin: how many centroids fall in it and the union of their primitives' boxes.
#[derive(Clone, Copy)]
struct Bin {
    bounds: Lanes,
    count: u32,
}

impl Bin {
    const EMPTY: Bin = Bin {
        bounds: Lanes::EMPTY,
        count: 0,
    };
}

/// Per axis, the bins.
///
/// Most nodes are small (a node of 8 primitives fills at most 8 of 16 bins per axis),
/// so the bins a fill touched are remembered: only those are emptied before the next
/// fill, and the split search visits only those. A plane between two occupied bins
/// parts the primitives as the plane after the lower one does, at the same cost, and
/// the search keeps the lowest of equal costs, so skipping the empty bins changes no
/// split.
struct Bins {
    bins: [Vec<Bin>; 3],
    occupied: [Occupied; 3],
}

impl Bins {
    fn new(bins: usize) -> Self {
        Self {
            bins: std::array::from_fn(|_| vec![Bin::EMPTY; bins]),
            occupied: Default::default(),
        }
    }

    /// Empties every bin, then counts `items` in: on each axis, bin
    /// `⌊(centroid − lo)·scale⌋`, the maximum centroid landing in the last bin, computed
    /// for the three axes at once.
    ///
    /// The occupied bins of a node with at least as many primitives as bins are read
    /// off the counts afterwards rather than marked per primitive: marking is a
    /// read-modify-write of the same word for every primitive, a chain through memory
    /// that the fill would wait on. A node with fewer primitives marks them, which costs
    /// less than reading every bin (with 256 bins, reading them all made the bunny's
    /// build 40% slower).
    fn fill(&mut self, items: &[PrimInfo], lo: Vec3A, scale: Vec3A) {
        for (bins, occupied) in self.bins.iter_mut().zip(&mut self.occupied) {
            for b in std::mem::take(occupied).ascending() {
                bins[b] = Bin::EMPTY;
            }
        }
        let last = self.bins[0].len() - 1;
        let mark = items.len() <= last;
        for p in items {
            let bounds = Lanes {
                min: p.bounds.min.into(),
                max: p.bounds.max.into(),
            };
            let at = (Vec3A::from(p.centroid) - lo) * scale;
            for axis in 0..3 {
                let b = (at[axis] as usize).min(last);
                let bin = &mut self.bins[axis][b];
                bin.count += 1;
                bin.bounds.grow(bounds);
                if mark {
                    self.occupied[axis].insert(b);
                }
            }
        }
        if mark {
            return;
        }
        for (bins, occupied) in self.bins.iter().zip(&mut self.occupied) {
            for (b, bin) in bins.iter().enumerate() {
                occupied.insert_if(b, bin.count > 0);
            }
        }
    }

    /// Adds `other`'s primitives, whose boxes are merged after this one's.
    fn merge(&mut self, other: &Bins) {
        for axis in 0..3 {
            for b in other.occupied[axis].ascending() {
                let (bin, o) = (&mut self.bins[axis][b], &other.bins[axis][b]);
                bin.count += o.count;
                bin.bounds.grow(o.bounds);
                self.occupied[axis].insert(b);
            }
        }
    }
}

/// A thread's working memory, kept from node to node.
pub struct Scratch {
    bins: Bins,
    right_area: Vec<f32>,
}

impl SliceSplitter for Binned {
    type Scratch = Scratch;

    fn scratch(&self) -> Scratch {
        Scratch {
            bins: Bins::new(self.bins),
            right_area: vec![0.0; self.bins],
        }
    }

    fn split(
        &self,
        items: &mut [PrimInfo],
        bounds: &Aabb,
        centroids: &Aabb,
        scratch: &mut Scratch,
    ) -> Option<Split> {
        let n = items.len();
        if n <= self.min_leaf {
            return None;
        }
        let bins = self.bins;
        // Centroids within about 2^-124 of each other (tiny coordinates) make
        // `bins / extent` overflow. An infinite scale would bin the lowest centroid at
        // `0 · ∞`, NaN, which the fill counts in bin 0 and the partition sends right: a
        // split with an empty side, chosen again for the same primitives forever. The
        // largest finite scale keeps every product finite, so fill and partition agree.
        let grid: Grid = std::array::from_fn(|axis| {
            let lo = centroids.min[axis];
            let extent = centroids.max[axis] - lo;
            (extent > 0.0).then(|| (lo, (bins as f32 / extent).min(f32::MAX)))
        });
        let Scratch {
            bins: own,
            right_area,
        } = scratch;
        // An axis without bins is filled into bin 0 and never searched.
        let lo = Vec3A::from_array(grid.map(|g| g.map_or(0.0, |(lo, _)| lo)));
        let scale = Vec3A::from_array(grid.map(|g| g.map_or(0.0, |(_, scale)| scale)));
        let merged;
        let binned = if n < PAR_SCAN {
            own.fill(items, lo, scale);
            &*own
        } else {
            let chunks: Vec<Bins> = items
                .par_chunks(SCAN_CHUNK)
                .map(|chunk| {
                    let mut b = Bins::new(bins);
                    b.fill(chunk, lo, scale);
                    b
                })
                .collect();
            let mut chunks = chunks.into_iter();
            let mut all = chunks.next().expect("a large node has a chunk");
            for c in chunks {
                all.merge(&c);
            }
            merged = all;
            &merged
        };
        // Costs are kept multiplied by the node's area, so a node of zero area (every
        // primitive a point at one place) compares without dividing by zero.
        let node_area = bounds.surface_area();
        let mut best: Option<(f32, usize, usize)> = None;
        for axis in (0..3).filter(|&a| grid[a].is_some()) {
            let (bin, occupied) = (&binned.bins[axis], binned.occupied[axis]);
            let mut grow = Lanes::EMPTY;
            for b in occupied.descending() {
                grow.grow(bin[b].bounds);
                right_area[b] = grow.surface_area();
            }
            let (mut left_box, mut left_count) = (Lanes::EMPTY, 0u32);
            let mut right_count = n as u32;
            // Split after occupied bin `b`: bins 0..=b go left, and the next occupied
            // bin starts the right side.
            let mut bins_left = occupied.ascending().peekable();
            while let Some(b) = bins_left.next() {
                let Some(&next) = bins_left.peek() else {
                    break;
                };
                left_box.grow(bin[b].bounds);
                left_count += bin[b].count;
                right_count -= bin[b].count;
                let cost = BUILD_COST.traversal as f32 * node_area
                    + BUILD_COST.intersection as f32
                        * (left_count as f32 * left_box.surface_area()
                            + right_count as f32 * right_area[next]);
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, b));
                }
            }
        }
        let leaf_cost = BUILD_COST.intersection as f32 * n as f32 * node_area;
        match best {
            Some((cost, _, _)) if n <= self.leaf && leaf_cost <= cost => None,
            Some((_, axis, b)) => {
                let (lo, scale) = grid[axis].expect("the best split is on a binned axis");
                // The primitives of bins 0..=b, without the saturating conversion of
                // `fill`: `(c - lo) * scale` is never negative, so its floor is at most
                // `b` exactly when it lies below `b + 1`; and `b` is below the last
                // bin, so the clamp into it does not matter. Each side's centroid
                // bounds are gathered on the way, and its bounds are its bins'.
                let end = (b + 1) as f32;
                let mut centroids = [Lanes::EMPTY; 2];
                let mid = partition(items, |p| {
                    let left = (p.centroid[axis] - lo) * scale < end;
                    centroids[usize::from(!left)].grow_point(p.centroid.into());
                    left
                });
                let mut boxes = [Lanes::EMPTY; 2];
                for i in binned.occupied[axis].ascending() {
                    boxes[usize::from(i > b)].grow(binned.bins[axis][i].bounds);
                }
                Some(Split {
                    axis: axis as u8,
                    mid,
                    children: [0, 1].map(|side| (boxes[side].aabb(), centroids[side].aabb())),
                })
            }
            // Every centroid at one point: no plane separates them. Small enough, it is
            // a leaf; otherwise halve by id so that `leaf` stays a hard limit.
            None if n <= self.leaf => None,
            None => {
                let axis = bounds.longest_axis();
                let mid = median_split(items, axis);
                Some(Split::measured(items, axis as u8, mid))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::build::bounds_of;
    use rand::{RngExt, SeedableRng};
    use raylab_geom::Vec3;

    /// The split the binned rule is defined to make, searched the plain way: every
    /// boundary of every binned axis, each side's primitives gathered by their bin, the
    /// first of equal costs kept.
    fn reference(items: &[PrimInfo], bins: usize) -> Option<(f32, usize, Vec<u32>)> {
        let (bounds, centroids) = bounds_of(items);
        let node_area = bounds.surface_area();
        let mut best: Option<(f32, usize, Vec<u32>)> = None;
        for axis in 0..3 {
            let lo = centroids.min[axis];
            let extent = centroids.max[axis] - lo;
            if !(extent > 0.0) {
                continue;
            }
            let scale = bins as f32 / extent;
            let bin = |p: &PrimInfo| (((p.centroid[axis] - lo) * scale) as usize).min(bins - 1);
            for b in 0..bins - 1 {
                let (left, right): (Vec<PrimInfo>, Vec<PrimInfo>) =
                    items.iter().partition(|p| bin(p) <= b);
                if left.is_empty() || right.is_empty() {
                    continue;
                }
                let area = |side: &[PrimInfo]| bounds_of(side).0.surface_area();
                let cost = BUILD_COST.traversal as f32 * node_area
                    + BUILD_COST.intersection as f32
                        * (left.len() as f32 * area(&left) + right.len() as f32 * area(&right));
                if best.as_ref().is_none_or(|(c, _, _)| cost < *c) {
                    let mut ids: Vec<u32> = left.iter().map(|p| p.id).collect();
                    ids.sort_unstable();
                    best = Some((cost, axis, ids));
                }
            }
        }
        best
    }

    /// Skipping the empty bins, binning three axes in one pass and partitioning by a
    /// comparison instead of the bin index choose exactly the reference's split: the
    /// same axis and the same primitives on the left, on nodes small and large, with
    /// centroids spread, clustered and shared, and bin counts from 2 to the 256 allowed.
    #[test]
    fn the_split_is_the_plain_search_over_every_bin() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(21);
        let mut compared = 0;
        for case in 0..600 {
            let n = [2, 3, 5, 8, 13, 40, 300][case % 7];
            let bins = [2, 5, 16, 64, 100, 256][case % 6];
            // Centroids spread, on a few shared positions, or on whole numbers from 0 to
            // `bins` with both ends taken: then one bin is one unit, and every centroid
            // lies exactly on the lower boundary of its bin.
            let layout = case % 4;
            let coord = |rng: &mut rand_pcg::Pcg64Mcg, id: u32| -> f32 {
                match layout {
                    0 => rng.random_range(-10.0..10.0),
                    1 => rng.random_range(0..3) as f32 * 0.25,
                    2 => rng.random_range(0..1000) as f32 * 0.25,
                    _ => match id {
                        0 => 0.0,
                        1 => bins as f32,
                        _ => rng.random_range(0..=bins) as f32,
                    },
                }
            };
            let items: Vec<PrimInfo> = (0..n as u32)
                .map(|id| {
                    let c = Vec3::new(
                        coord(&mut rng, id),
                        coord(&mut rng, id),
                        coord(&mut rng, id),
                    );
                    // Half-extents of a quarter or a half keep the centroid exactly `c`.
                    let h = Vec3::new(
                        rng.random_range(1..3) as f32 * 0.25,
                        rng.random_range(1..3) as f32 * 0.25,
                        rng.random_range(1..3) as f32 * 0.25,
                    );
                    let bounds = Aabb::new(c - h, c + h);
                    PrimInfo {
                        bounds,
                        centroid: bounds.center(),
                        id,
                    }
                })
                .collect();
            let want = reference(&items, bins);
            let rule = Binned::new(bins, 1, 1);
            let mut got = items.clone();
            let (bounds, centroids) = bounds_of(&got);
            let split = rule.split(&mut got, &bounds, &centroids, &mut rule.scratch());
            match (want, split) {
                (Some((_, axis, left)), Some(split)) => {
                    let mid = split.mid;
                    let mut ids: Vec<u32> = got[..mid].iter().map(|p| p.id).collect();
                    ids.sort_unstable();
                    assert_eq!((split.axis as usize, ids), (axis, left), "case {case}");
                    // The children's bounds, taken from the bins and the partition, are
                    // the ones their primitives give.
                    assert_eq!(split, Split::measured(&got, split.axis, mid), "case {case}");
                    compared += 1;
                }
                (None, _) => assert!(
                    items.iter().all(|p| p.centroid == items[0].centroid),
                    "case {case}: no binned split, yet the centroids differ"
                ),
                (Some(_), None) => panic!("case {case}: the reference splits, the rule does not"),
            }
        }
        assert!(compared > 500, "{compared} splits compared");
    }

    /// Centroids a few subnormals apart, where `bins / extent` overflows: a split leaves
    /// primitives on both sides, the lowest centroid below and the highest above. Where
    /// the capped scale still spreads the centroids over several bins, there is a split;
    /// where it cannot (1e-45 apart), no split is also an answer, and the build halves.
    #[test]
    fn centroids_too_close_to_bin_still_split_both_ways() {
        for (spacing, bins, must_split) in [
            (1e-39, 16, true),
            (1e-40, 16, false),
            (1e-45, 256, false),
            (1e-39, 2, true),
        ] {
            let mut items: Vec<PrimInfo> = (0..16u32)
                .map(|id| {
                    let c = Vec3::new(id as f32 * spacing, 0.0, 0.0);
                    PrimInfo {
                        bounds: Aabb::new(c, c),
                        centroid: c,
                        id,
                    }
                })
                .collect();
            let (bounds, centroids) = bounds_of(&items);
            assert!(centroids.max.x > 0.0, "{spacing}: the centroids differ");
            let rule = Binned::new(bins, 1, 1);
            let split = rule.split(&mut items, &bounds, &centroids, &mut rule.scratch());
            assert!(split.is_some() || !must_split, "{spacing} {bins}: no split");
            if let Some(Split { mid, .. }) = split {
                assert!(
                    0 < mid && mid < items.len(),
                    "{spacing} {bins}: split at {mid}"
                );
                assert!(items[..mid].iter().any(|p| p.id == 0), "{spacing} {bins}");
                assert!(items[mid..].iter().any(|p| p.id == 15), "{spacing} {bins}");
            }
        }
    }
}
