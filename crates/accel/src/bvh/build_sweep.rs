//! Full-sweep SAH splits: the SAH evaluated between every pair of neighbouring
//! primitives in centroid order on each axis. The three orders are sorted once at the
//! root and kept sorted by stable partitioning, so a node costs O(n) and the build
//! O(n log n) (Wald 2007, sec. 3; the order-keeping of Wald & Havran 2006).
//!
//! It builds serially, on the calling thread, unlike the other rules: the orders and the
//! `goes_left` marks index positions anywhere in the whole set, so sibling subtrees do
//! not own disjoint pieces of the state that two threads could take.

use super::build::{BUILD_COST, PrimInfo, Splitter};
use raylab_geom::Aabb;
use std::ops::Range;

/// The full-sweep SAH split rule.
pub struct Sweep {
    infos: Vec<PrimInfo>,
    /// Per axis, the positions in `infos` sorted by centroid (ties by id); every node
    /// owns the same range of all three, holding the same primitives.
    order: [Vec<u32>; 3],
    leaf: usize,
    min_leaf: usize,
    /// Scratch: area of the left part for each split position.
    left_area: Vec<f32>,
    /// Scratch: which primitives go left, by position in `infos`.
    goes_left: Vec<bool>,
    /// Scratch for the stable partition.
    scratch: Vec<u32>,
}

impl Sweep {
    /// The rule over `infos` with at most `leaf` primitives per leaf, and every node of
    /// at most `min_leaf` (at least 1) a leaf.
    pub fn new(infos: Vec<PrimInfo>, leaf: usize, min_leaf: usize) -> Self {
        let order = [0, 1, 2].map(|axis| {
            let mut o: Vec<u32> = (0..infos.len() as u32).collect();
            o.sort_unstable_by(|&a, &b| {
                let (a, b) = (&infos[a as usize], &infos[b as usize]);
                a.centroid[axis]
                    .total_cmp(&b.centroid[axis])
                    .then(a.id.cmp(&b.id))
            });
            o
        });
        let n = infos.len();
        Self {
            infos,
            order,
            leaf,
            min_leaf,
            left_area: vec![0.0; n],
            goes_left: vec![false; n],
            scratch: Vec::with_capacity(n),
        }
    }
}

impl Splitter for Sweep {
    fn prim_count(&self) -> usize {
        self.infos.len()
    }

    fn bounds(&self, range: Range<usize>) -> (Aabb, Aabb) {
        self.order[0][range]
            .iter()
            .map(|&i| &self.infos[i as usize])
            .fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), p| {
                (b.union(p.bounds), c.grow(p.centroid))
            })
    }

    fn split(
        &mut self,
        range: Range<usize>,
        bounds: &Aabb,
        _centroids: &Aabb,
    ) -> Option<(u8, usize)> {
        let n = range.len();
        if n <= self.min_leaf {
            return None;
        }
        // Costs multiplied by the node's area, as in the binned rule.
        let node_area = bounds.surface_area();
        let mut best: Option<(f32, usize, usize)> = None;
        for axis in 0..3 {
            let ord = &self.order[axis][range.clone()];
            let mut grow = Aabb::EMPTY;
            for (i, &p) in ord.iter().enumerate().take(n - 1) {
                grow = grow.union(self.infos[p as usize].bounds);
                self.left_area[i] = grow.surface_area();
            }
            grow = Aabb::EMPTY;
            let mut axis_best: Option<(f32, usize)> = None;
            // Split before position `i`: ord[..i] goes left.
            for i in (1..n).rev() {
                grow = grow.union(self.infos[ord[i] as usize].bounds);
                let cost = BUILD_COST.traversal as f32 * node_area
                    + BUILD_COST.intersection as f32
                        * (i as f32 * self.left_area[i - 1] + (n - i) as f32 * grow.surface_area());
                // Among equal costs the most even split wins, the lower position of two
                // equally even ones. Where every split costs the same (copies of one
                // primitive), the first position would peel off one primitive per
                // level: a chain as deep as there are primitives, built in quadratic
                // time.
                let better = |(c, j): (f32, usize)| {
                    cost < c || (cost == c && (2 * i).abs_diff(n) <= (2 * j).abs_diff(n))
                };
                if axis_best.is_none_or(better) {
                    axis_best = Some((cost, i));
                }
            }
            // Strictly better only: among equal costs the first axis stays.
            if let Some((cost, i)) = axis_best
                && best.is_none_or(|(c, _, _)| cost < c)
            {
                best = Some((cost, axis, i));
            }
        }
        let (cost, axis, i) = best.expect("n >= 2 gives a split position");
        let leaf_cost = BUILD_COST.intersection as f32 * n as f32 * node_area;
        if n <= self.leaf && leaf_cost <= cost {
            return None;
        }
        let (start, mid) = (range.start, range.start + i);
        for &p in &self.order[axis][range.clone()] {
            self.goes_left[p as usize] = false;
        }
        for &p in &self.order[axis][start..mid] {
            self.goes_left[p as usize] = true;
        }
        for other in (0..3).filter(|&a| a != axis) {
            let ord = &mut self.order[other][range.clone()];
            self.scratch.clear();
            self.scratch
                .extend(ord.iter().copied().filter(|&p| self.goes_left[p as usize]));
            self.scratch
                .extend(ord.iter().copied().filter(|&p| !self.goes_left[p as usize]));
            ord.copy_from_slice(&self.scratch);
        }
        Some((axis as u8, mid))
    }

    fn into_ids(self) -> Vec<u32> {
        self.order[0]
            .iter()
            .map(|&p| self.infos[p as usize].id)
            .collect()
    }
}
