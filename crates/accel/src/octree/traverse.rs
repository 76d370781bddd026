//! Walking the octree: the parametric method of Revelles, Ureña & Lastra 2000.
//!
//! Every node is described by the parameters `t0`, `t1` where the ray meets its entry
//! and exit planes on each axis. A negative direction component is handled by mirroring
//! (the ray's entry plane on that axis is the node's upper face) and XOR-ing child
//! indices with the mask `a`, so the walk itself only ever steps "upwards". The first
//! child comes from the entry plane (Table 1 of the paper, with the published erratum:
//! the X and Z bits of the table are swapped, here x is bit 4 and z bit 1 as in the
//! state table) and each next child from the exit plane (Table 2).

use super::build::child_cell;
use super::{MAX_DEPTH, Octree, OctreeNode, mid};
use crate::prims::{PreparedRay, PrimitiveSet};
use crate::spatial::{CellWalk, Segment, Tolerance};
use crate::stats::Stats;
use raylab_geom::Aabb;
use std::ops::ControlFlow;

/// An interior node being walked: its cell, its parameters and the next child to visit
/// (in mirrored numbering; 8 when done).
#[derive(Clone, Copy)]
struct Frame {
    group: u32,
    next: u8,
    cell: Aabb,
    t0: [f32; 3],
    t1: [f32; 3],
    tm: [f32; 3],
}

const EMPTY_FRAME: Frame = Frame {
    group: 0,
    next: 8,
    cell: Aabb::EMPTY,
    t0: [0.0; 3],
    t1: [0.0; 3],
    tm: [0.0; 3],
};

/// The bit of each axis in a child index.
const BIT: [u8; 3] = [4, 2, 1];

/// Table 1 (corrected): the first child the ray enters, from the entry parameters and
/// the midplane parameters. The entry plane is that of the largest `t0`; a midplane
/// crossed before it puts the ray in the upper half of that axis.
#[inline]
pub(super) fn first_child(t0: [f32; 3], tm: [f32; 3]) -> u8 {
    let (entry, others) = if t0[0] > t0[1] && t0[0] > t0[2] {
        (0, [1, 2])
    } else if t0[1] > t0[2] {
        (1, [0, 2])
    } else {
        (2, [0, 1])
    };
    let mut c = 0;
    for a in others {
        if tm[a] < t0[entry] {
            c |= BIT[a];
        }
    }
    c
}

/// Table 2: the child after `c`, whose exit parameters are `t1`. The ray leaves through
/// the plane of the smallest exit (x before y before z on ties); leaving through a face
/// already in the upper half leaves the parent (8).
#[inline]
pub(super) fn next_child(c: u8, t1: [f32; 3]) -> u8 {
    let a = if t1[0] <= t1[1] && t1[0] <= t1[2] {
        0
    } else if t1[1] <= t1[2] {
        1
    } else {
        2
    };
    if c & BIT[a] != 0 { 8 } else { c | BIT[a] }
}

/// The midplane parameters of `cell`. An axis the ray is parallel to has no crossing:
/// `+∞` keeps it in the lower half, `−∞` in the upper one, decided by where the origin
/// lies (on the midplane, the upper half, whose cell is closed there too).
#[inline]
fn midplanes(cell: &Aabb, pr: &PreparedRay, inv: [f32; 3], parallel: [bool; 3]) -> [f32; 3] {
    [0, 1, 2].map(|a| {
        let m = mid(cell.min[a], cell.max[a]);
        if parallel[a] {
            if pr.ray.origin[a] < m {
                f32::INFINITY
            } else {
                f32::NEG_INFINITY
            }
        } else {
            (m - pr.ray.origin[a]) * inv[a]
        }
    })
}

impl CellWalk for Octree<'_> {
    fn prims(&self) -> &PrimitiveSet {
        self.prims
    }

    fn tolerance(&self) -> &Tolerance {
        &self.tol
    }

    fn root(&self) -> Aabb {
        self.root
    }

    fn walk<S: Stats, const EMPTY: bool>(
        &self,
        pr: &PreparedRay,
        stats: &mut S,
        mut visit: impl FnMut(&[u32], f32, f32, &mut S) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        let Some(top) = self.top else {
            return ControlFlow::Continue(());
        };
        let ray = &pr.ray;
        let inv = pr.boxes.inv_dir().to_array();
        // A zero or subnormal component has an infinite reciprocal: treat it as parallel
        // so that no 0·∞ appears.
        let parallel = inv.map(|i| !i.is_finite());
        let mut mask = 0u8;
        let (mut t0, mut t1) = ([f32::NEG_INFINITY; 3], [f32::INFINITY; 3]);
        stats.box_tested();
        for a in 0..3 {
            let (lo, hi) = (self.root.min[a], self.root.max[a]);
            if parallel[a] {
                if !(lo <= ray.origin[a] && ray.origin[a] <= hi) {
                    return ControlFlow::Continue(());
                }
            } else if ray.dir[a] < 0.0 {
                mask |= BIT[a];
                t0[a] = (hi - ray.origin[a]) * inv[a];
                t1[a] = (lo - ray.origin[a]) * inv[a];
            } else {
                t0[a] = (lo - ray.origin[a]) * inv[a];
                t1[a] = (hi - ray.origin[a]) * inv[a];
            }
        }
        let entry = t0[0].max(t0[1]).max(t0[2]);
        let exit = t1[0].min(t1[1]).min(t1[2]);
        if entry > exit || exit < ray.tmin || entry > ray.tmax {
            return ControlFlow::Continue(());
        }

        // One frame per interior level: the depth bound at build sizes this exactly.
        let mut stack = [EMPTY_FRAME; MAX_DEPTH as usize];
        let mut depth = 0;
        let mut pending = Some((top, self.root, t0, t1));
        loop {
            if let Some((node, cell, t0, t1)) = pending.take() {
                stats.node_visited();
                if node.is_interior() {
                    // One child step, counted as one box test (see the k-d tree).
                    stats.box_tested();
                    let tm = midplanes(&cell, pr, inv, parallel);
                    stack[depth] = Frame {
                        group: node.first,
                        next: first_child(t0, tm),
                        cell,
                        t0,
                        t1,
                        tm,
                    };
                    depth += 1;
                } else if node.count > 0 || EMPTY {
                    let (enter, exit) = (t0[0].max(t0[1]).max(t0[2]), t1[0].min(t1[1]).min(t1[2]));
                    if node.count > 0 {
                        stats.leaf_visited();
                    }
                    visit(self.leaf_ids(node), enter, exit, stats)?;
                }
            }
            if depth == 0 {
                return ControlFlow::Continue(());
            }
            let f = &mut stack[depth - 1];
            if f.next == 8 {
                depth -= 1;
                continue;
            }
            let c = f.next;
            let mut ct0 = [0.0; 3];
            let mut ct1 = [0.0; 3];
            for a in 0..3 {
                (ct0[a], ct1[a]) = if c & BIT[a] == 0 {
                    (f.t0[a], f.tm[a])
                } else {
                    (f.tm[a], f.t1[a])
                };
            }
            f.next = next_child(c, ct1);
            let entry = ct0[0].max(ct0[1]).max(ct0[2]);
            let exit = ct1[0].min(ct1[1]).min(ct1[2]);
            // Outside the ray's interval: skip this child but not its later siblings
            // (rounding may leave a child with exit < entry, so order alone proves nothing).
            if exit < ray.tmin || entry > ray.tmax {
                continue;
            }
            let real = (c ^ mask) as usize;
            let child = self.groups[f.group as usize].0[real];
            pending = Some((child, child_cell(&f.cell, real), ct0, ct1));
        }
    }

    fn cells_near<S: Stats>(
        &self,
        seg: &Segment,
        stats: &mut S,
        mut visit: impl FnMut(&[u32], &mut S) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        match self.top {
            Some(top) => self.near(top, &self.root, seg, stats, &mut visit),
            None => ControlFlow::Continue(()),
        }
    }
}

impl Octree<'_> {
    /// The primitive ids of a leaf.
    #[inline]
    fn leaf_ids(&self, leaf: OctreeNode) -> &[u32] {
        &self.ids[leaf.first as usize..(leaf.first + leaf.count) as usize]
    }

    /// [`CellWalk::cells_near`] below `node`, whose cell is `cell`: depth first through
    /// every child whose cell the segment meets, to the leaves it enters.
    fn near<S: Stats>(
        &self,
        node: OctreeNode,
        cell: &Aabb,
        seg: &Segment,
        stats: &mut S,
        visit: &mut impl FnMut(&[u32], &mut S) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        stats.node_visited();
        stats.box_tested();
        if !seg.meets(cell) {
            return ControlFlow::Continue(());
        }
        if !node.is_interior() {
            if node.count > 0 && seg.enters(cell) {
                stats.leaf_visited();
                visit(self.leaf_ids(node), stats)?;
            }
            return ControlFlow::Continue(());
        }
        for (i, &child) in self.groups[node.first as usize].0.iter().enumerate() {
            if child.is_interior() || child.count > 0 {
                self.near(child, &child_cell(cell, i), seg, stats, visit)?;
            }
        }
        ControlFlow::Continue(())
    }
}
