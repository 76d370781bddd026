//! Building the grid: the resolution, the cell boundaries, and the cell lists.

use super::{DENSE_CELL, Grid, MAX_CELLS, MAX_REFS_PER_PRIM, NO_SUB};
use crate::prims::{PrimRef, PrimitiveSet};
use crate::spatial::Tolerance;
use raylab_geom::{Aabb, Vec3};

/// Cells per axis for `n` primitives in `bounds` by the density rule
/// `n_a = d_a · cbrt(λ·n / V)`, so that there are about `λ·n` cubic cells (λ is the grid
/// density of Havran 1999, who found λ = 1 too coarse; pbrt-v2 `GridAccel` instead
/// puts `3·cbrt(n)` cells on the longest axis).
///
/// An axis narrower than one cell gets a single cell and the rule is applied again to
/// the others with their area or length in place of the volume, so a flat or linear
/// scene still gets `λ·n` cells. The total is then clamped to [`MAX_CELLS`].
pub fn resolution(bounds: &Aabb, n: usize, lambda: f32) -> [u32; 3] {
    if bounds.is_empty() {
        return [1; 3];
    }
    let d = bounds.extent().as_dvec3().to_array();
    let target = (lambda as f64 * n as f64).max(1.0);
    let mut active = d.map(|e| e > 0.0);
    let mut res = [1.0f64; 3];
    loop {
        let k = active.iter().filter(|&&a| a).count();
        if k == 0 {
            break;
        }
        let volume: f64 = (0..3).filter(|&a| active[a]).map(|a| d[a]).product();
        let side = (volume / target).powf(1.0 / k as f64);
        let thin: Vec<usize> = (0..3).filter(|&a| active[a] && d[a] < side).collect();
        if thin.is_empty() {
            for a in (0..3).filter(|&a| active[a]) {
                res[a] = (d[a] / side).round().max(1.0);
            }
            break;
        }
        // Dropping a thin axis makes the cells of the others larger, so look again.
        for a in thin {
            active[a] = false;
        }
    }
    while res.iter().product::<f64>() > MAX_CELLS as f64 {
        let k = res.iter().filter(|&&r| r > 1.0).count() as f64;
        let f = (MAX_CELLS as f64 / res.iter().product::<f64>()).powf(1.0 / k);
        // floor(r·f) < r for every r >= 1 and f < 1, so this terminates.
        res = res.map(|r| if r > 1.0 { (r * f).floor().max(1.0) } else { r });
    }
    res.map(|r| r as u32)
}

/// Builds the grid; see [`Grid::build`].
pub(super) fn build(prims: &PrimitiveSet, lambda: f32, mailbox: bool, levels: u32) -> Grid<'_> {
    let tol = Tolerance::of(&prims.bounds());
    if prims.is_empty() {
        return Grid {
            prims,
            tol,
            bounds: Aabb::EMPTY,
            res: [0; 3],
            inv_cell: Vec3::ZERO,
            planes: [vec![], vec![], vec![]],
            offsets: vec![],
            ids: vec![],
            mailbox,
            sub_of: vec![],
            subs: vec![],
        };
    }
    let bounds = tol.pad(&prims.bounds());
    let all: Vec<u32> = (0..prims.len() as u32).collect();
    let res = resolution(&prims.bounds(), prims.len(), lambda);
    let plan = Plan {
        prims,
        tol,
        lambda,
        mailbox,
    };
    let region = Region {
        cells: bounds,
        clip: bounds,
    };
    plan.grid(region, &all, res, levels)
}

/// What every level of one grid is built with.
#[derive(Clone, Copy)]
struct Plan<'p> {
    prims: &'p PrimitiveSet,
    tol: Tolerance,
    lambda: f32,
    mailbox: bool,
}

/// Where a grid's cells lie: `cells` is split into the cells, and triangles are clipped
/// to slabs and columns of `clip` (the cells' box padded by the margin for a grid that
/// refines one cell of another, so that what lies within the margin of the refined cell
/// still reaches the sub-cells beside it).
#[derive(Clone, Copy)]
struct Region {
    cells: Aabb,
    clip: Aabb,
}

impl<'p> Plan<'p> {
    /// The grid over `region` of the primitives `ids` (ascending), about `res` cells,
    /// and, when `levels > 1`, a grid of its own in every cell holding more than
    /// [`DENSE_CELL`] of them.
    fn grid(self, region: Region, ids: &[u32], mut res: [u32; 3], levels: u32) -> Grid<'p> {
        let Self {
            prims,
            tol,
            mailbox,
            ..
        } = self;
        let bounds = region.cells;
        let limit = MAX_REFS_PER_PRIM.saturating_mul(ids.len());
        // (cell, id) pairs in id order, then a counting sort: each cell's ids stay
        // ascending. Too many pairs: halve the resolution and start again; one cell
        // holds each primitive once, so this ends.
        let (planes, pairs) = loop {
            let planes = [0, 1, 2].map(|a| boundaries(bounds.min[a], bounds.max[a], res[a]));
            let layout = CellLayout {
                planes: &planes,
                res,
                margin: tol.margin,
                bounds: region.clip,
            };
            let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(ids.len());
            let fits = ids.iter().all(|&id| {
                layout.cells_of(prims, id, |cell| pairs.push((cell, id)));
                pairs.len() <= limit
            });
            if fits || res == [1; 3] {
                break (planes, pairs);
            }
            res = res.map(|r| r.div_ceil(2));
        };
        let inv_cell = Vec3::from_array([0, 1, 2].map(|a| res[a] as f32 / bounds.extent()[a]));
        let cells = res.iter().map(|&r| r as usize).product::<usize>();
        let mut offsets = vec![0u32; cells + 1];
        for &(c, _) in &pairs {
            offsets[c as usize + 1] += 1;
        }
        for c in 0..cells {
            offsets[c + 1] = offsets[c]
                .checked_add(offsets[c + 1])
                .expect("grid: more than 2^32 primitive references");
        }
        let mut fill = offsets.clone();
        let mut ids = vec![0u32; pairs.len()];
        for (c, id) in pairs {
            let slot = &mut fill[c as usize];
            ids[*slot as usize] = id;
            *slot += 1;
        }
        let mut grid = Grid {
            prims,
            tol,
            bounds,
            res,
            inv_cell,
            planes,
            offsets,
            ids,
            mailbox,
            sub_of: vec![],
            subs: vec![],
        };
        if levels > 1 {
            self.refine(&mut grid, levels - 1);
        }
        grid
    }

    /// Gives every cell of `grid` holding more than [`DENSE_CELL`] primitives a grid of
    /// its own with `levels` levels, by the same density rule over its primitives, and
    /// drops those cells' lists from `grid`'s, which then only the sub-grid walks.
    fn refine(self, grid: &mut Grid<'p>, levels: u32) {
        let cells = grid.cells();
        let mut sub_of = vec![NO_SUB; cells];
        let mut subs = Vec::new();
        let mut offsets = Vec::with_capacity(cells + 1);
        let mut ids = Vec::with_capacity(grid.ids.len());
        offsets.push(0);
        let [nx, ny, _] = grid.res.map(|r| r as usize);
        for (c, sub) in sub_of.iter_mut().enumerate() {
            let list = &grid.ids[grid.offsets[c] as usize..grid.offsets[c + 1] as usize];
            if list.len() > DENSE_CELL {
                let cell = grid.cell_box([c % nx, c / nx % ny, c / (nx * ny)]);
                let region = Region {
                    cells: cell,
                    clip: self.tol.pad(&cell),
                };
                let res = resolution(&cell, list.len(), self.lambda);
                *sub = subs.len() as u32;
                subs.push(self.grid(region, list, res, levels));
            } else {
                ids.extend_from_slice(list);
            }
            offsets.push(ids.len() as u32);
        }
        if !subs.is_empty() {
            grid.sub_of = sub_of;
            grid.subs = subs;
            grid.offsets = offsets;
            grid.ids = ids;
        }
    }
}

/// The `n + 1` boundaries of `n` equal cells from `lo` to `hi`, exactly `lo` and `hi` at
/// the ends and never decreasing.
fn boundaries(lo: f32, hi: f32, n: u32) -> Vec<f32> {
    let mut p: Vec<f32> = (0..=n)
        .map(|i| (lo + (hi - lo) * (i as f32 / n as f32)).min(hi))
        .collect();
    p[n as usize] = hi;
    p
}

/// What assigning a primitive to cells needs to know.
struct CellLayout<'a> {
    planes: &'a [Vec<f32>; 3],
    res: [u32; 3],
    margin: f32,
    bounds: Aabb,
}

impl CellLayout<'_> {
    /// The cells on axis `a` whose padded extent `[p_i − m, p_{i+1} + m]` meets
    /// `[lo, hi]`, as an inclusive range. Comparisons against the stored boundaries make
    /// this agree with the walk, whatever the rounding of a division would have said.
    fn range(&self, a: usize, lo: f32, hi: f32) -> (u32, u32) {
        let p = &self.planes[a];
        let n = self.res[a] as usize;
        let m = self.margin;
        let first = p[1..=n].partition_point(|&x| x + m < lo);
        let end = p[..n].partition_point(|&x| x - m <= hi);
        let first = first.min(n - 1);
        (first as u32, end.saturating_sub(1).max(first) as u32)
    }

    /// The box of cell column or slab `i` on axis `a`, padded by the margin, inside `b`.
    fn slab(&self, b: Aabb, a: usize, i: u32) -> Aabb {
        let mut out = b;
        out.min[a] = self.planes[a][i as usize] - self.margin;
        out.max[a] = self.planes[a][i as usize + 1] + self.margin;
        out
    }

    /// Calls `push` with the index of every cell primitive `id` is assigned to: every
    /// cell whose padded box the primitive meets. Triangles that span cells on two or
    /// more axes are clipped to slabs and then columns (the part of a triangle in a
    /// column is convex, so its z range is exact); everything else is assigned by its
    /// bounds, which is exact for a box that spans cells on at most one axis.
    fn cells_of(&self, prims: &PrimitiveSet, id: u32, mut push: impl FnMut(u32)) {
        let b = prims.prim_bounds(id);
        let r = [0, 1, 2].map(|a| self.range(a, b.min[a], b.max[a]));
        let spanned = r.iter().filter(|(lo, hi)| hi > lo).count();
        let index = |x: u32, y: u32, z: u32| x + self.res[0] * (y + self.res[1] * z);
        if spanned < 2 || !matches!(prims.get(id), PrimRef::Triangle(_)) {
            for z in r[2].0..=r[2].1 {
                for y in r[1].0..=r[1].1 {
                    for x in r[0].0..=r[0].1 {
                        push(index(x, y, z));
                    }
                }
            }
            return;
        }
        for x in r[0].0..=r[0].1 {
            let slab = self.slab(self.bounds, 0, x);
            let sb = prims.clipped_bounds(id, &slab);
            if sb.is_empty() {
                continue;
            }
            let (y0, y1) = self.range(1, sb.min.y, sb.max.y);
            for y in y0..=y1 {
                let column = self.slab(slab, 1, y);
                let cb = prims.clipped_bounds(id, &column);
                if cb.is_empty() {
                    continue;
                }
                let (z0, z1) = self.range(2, cb.min.z, cb.max.z);
                for z in z0..=z1 {
                    push(index(x, y, z));
                }
            }
        }
    }
}
