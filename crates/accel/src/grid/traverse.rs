//! Walking the grid: the 3D-DDA of Amanatides & Woo 1987.

use super::Grid;
use crate::prims::{PreparedRay, PrimitiveSet};
use crate::spatial::{CellWalk, Segment, Tolerance};
use crate::stats::Stats;
use raylab_geom::Aabb;
use std::ops::ControlFlow;

impl Grid<'_> {
    /// The cell of coordinate `x` on axis `a`, clamped into the grid: a point on a
    /// boundary, or rounded just outside, still gets a cell, and the margin makes either
    /// neighbour a right answer.
    #[inline]
    pub(super) fn cell_of(&self, a: usize, x: f32) -> i32 {
        let f = (x - self.bounds.min[a]) * self.inv_cell[a];
        if !(f >= 0.0) {
            0
        } else {
            // `as` saturates, so +∞ lands on the last cell too.
            (f as u32).min(self.res[a] - 1) as i32
        }
    }

    /// The cells on axis `a` whose extent meets `[lo, hi]`, as an inclusive range
    /// clamped into the grid; compared against the stored boundaries, as the walk is.
    fn span(&self, a: usize, lo: f32, hi: f32) -> (usize, usize) {
        let p = &self.planes[a];
        let n = self.res[a] as usize;
        let first = p[1..=n].partition_point(|&x| x < lo).min(n - 1);
        let last = p[..n].partition_point(|&x| x <= hi).saturating_sub(1);
        (first, last.max(first))
    }

    /// The box of cell `(x, y, z)`.
    pub(super) fn cell_box(&self, i: [usize; 3]) -> Aabb {
        let [x, y, z] = i;
        Aabb::new(
            raylab_geom::Vec3::new(self.planes[0][x], self.planes[1][y], self.planes[2][z]),
            raylab_geom::Vec3::new(
                self.planes[0][x + 1],
                self.planes[1][y + 1],
                self.planes[2][z + 1],
            ),
        )
    }

    /// The parameter where the ray meets boundary `i` of axis `a`.
    #[inline]
    fn crossing(&self, pr: &PreparedRay, a: usize, i: i32, inv: f32) -> f32 {
        (self.planes[a][i as usize] - pr.ray.origin[a]) * inv
    }
}

impl Grid<'_> {
    /// The 3D-DDA over the cells the ray crosses in `[t_in, t_out]`, which the caller
    /// found inside this grid's box; a refined cell is walked by its own grid over the
    /// ray's interval in it. The first cell is where the ray is at `t_in`, clamped into
    /// the grid, so a walk always covers its whole interval whatever the rounding of that
    /// point, and a sub-grid's last crossing is the very parameter its parent computed
    /// for the same boundary.
    fn dda<S: Stats, const EMPTY: bool, F: FnMut(&[u32], f32, f32, &mut S) -> ControlFlow<()>>(
        &self,
        pr: &PreparedRay,
        t_in: f32,
        t_out: f32,
        stats: &mut S,
        visit: &mut F,
    ) -> ControlFlow<()> {
        let ray = &pr.ray;
        let inv = pr.boxes.inv_dir();
        let mut idx = [0i32; 3];
        let mut step = [0i32; 3];
        // Parameter of the next boundary on each axis: computed from the stored boundary
        // each time rather than accumulated (tMax += tDelta), so errors do not add up.
        let mut t_next = [f32::INFINITY; 3];
        for a in 0..3 {
            if inv[a].is_finite() {
                idx[a] = self.cell_of(a, ray.origin[a] + ray.dir[a] * t_in);
                step[a] = if ray.dir[a] > 0.0 { 1 } else { -1 };
                let boundary = if step[a] > 0 { idx[a] + 1 } else { idx[a] };
                t_next[a] = self.crossing(pr, a, boundary, inv[a]);
            } else {
                // Parallel to the axis (a zero or subnormal component): the coordinate
                // never changes, so the origin's is exact and no boundary is crossed.
                idx[a] = self.cell_of(a, ray.origin[a]);
            }
        }
        let [nx, ny, nz] = self.res.map(|r| r as i32);
        let mut t_enter = t_in;
        loop {
            stats.node_visited();
            // One cell step of the DDA, counted as one box test (see the k-d tree).
            stats.box_tested();
            let axis = if t_next[0] <= t_next[1] && t_next[0] <= t_next[2] {
                0
            } else if t_next[1] <= t_next[2] {
                1
            } else {
                2
            };
            let t_exit = t_next[axis].min(t_out);
            let c = (idx[0] + nx * (idx[1] + ny * idx[2])) as usize;
            let (lo, hi) = (self.offsets[c] as usize, self.offsets[c + 1] as usize);
            if let Some(sub) = self.sub(c) {
                sub.dda::<S, EMPTY, F>(pr, t_enter, t_exit, stats, visit)?;
            } else if hi > lo {
                stats.leaf_visited();
                visit(&self.ids[lo..hi], t_enter, t_exit, stats)?;
            } else if EMPTY {
                visit(&[], t_enter, t_exit, stats)?;
            }
            t_enter = t_exit;
            // t_out carries the slab test's conservative widening, so stopping when the
            // next boundary lies beyond it never drops a cell the ray reaches.
            if t_next[axis] > t_out || t_next[axis] == f32::INFINITY {
                break;
            }
            idx[axis] += step[axis];
            if idx[axis] < 0 || idx[axis] >= [nx, ny, nz][axis] {
                break;
            }
            let boundary = if step[axis] > 0 {
                idx[axis] + 1
            } else {
                idx[axis]
            };
            t_next[axis] = self.crossing(pr, axis, boundary, inv[axis]);
        }
        ControlFlow::Continue(())
    }
}

impl CellWalk for Grid<'_> {
    fn prims(&self) -> &PrimitiveSet {
        self.prims
    }

    fn tolerance(&self) -> &Tolerance {
        &self.tol
    }

    fn root(&self) -> Aabb {
        self.bounds
    }

    fn walk<S: Stats, const EMPTY: bool>(
        &self,
        pr: &PreparedRay,
        stats: &mut S,
        mut visit: impl FnMut(&[u32], f32, f32, &mut S) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        if self.offsets.is_empty() {
            return ControlFlow::Continue(());
        }
        let ray = &pr.ray;
        stats.box_tested();
        let Some((t_in, t_out)) = self.bounds.intersect(&pr.boxes, ray.tmin, ray.tmax) else {
            return ControlFlow::Continue(());
        };
        self.dda::<S, EMPTY, _>(pr, t_in, t_out, stats, &mut visit)
    }

    fn cells_near<S: Stats>(
        &self,
        seg: &Segment,
        stats: &mut S,
        mut visit: impl FnMut(&[u32], &mut S) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        self.near(seg, stats, &mut visit)
    }
}

impl Grid<'_> {
    /// [`CellWalk::cells_near`] over this grid and the grids refining its cells.
    fn near<S: Stats, F: FnMut(&[u32], &mut S) -> ControlFlow<()>>(
        &self,
        seg: &Segment,
        stats: &mut S,
        visit: &mut F,
    ) -> ControlFlow<()> {
        if self.offsets.is_empty() {
            return ControlFlow::Continue(());
        }
        // A cell entered within the segment holds the entry point, which lies in the
        // segment's grown box.
        let reach = seg.reach();
        let span = [0, 1, 2].map(|a| self.span(a, reach.min[a], reach.max[a]));
        for z in span[2].0..=span[2].1 {
            for y in span[1].0..=span[1].1 {
                for x in span[0].0..=span[0].1 {
                    let c = x + self.res[0] as usize * (y + self.res[1] as usize * z);
                    let (lo, hi) = (self.offsets[c] as usize, self.offsets[c + 1] as usize);
                    if let Some(sub) = self.sub(c) {
                        // Its cells may be entered later than it is: ask it whenever
                        // the segment comes near.
                        stats.box_tested();
                        if seg.meets(&self.cell_box([x, y, z])) {
                            sub.near(seg, stats, visit)?;
                        }
                        continue;
                    }
                    if hi == lo {
                        continue;
                    }
                    stats.box_tested();
                    if seg.enters(&self.cell_box([x, y, z])) {
                        stats.leaf_visited();
                        visit(&self.ids[lo..hi], stats)?;
                    }
                }
            }
        }
        ControlFlow::Continue(())
    }
}
