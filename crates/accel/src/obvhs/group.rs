//! Coincident boxes handed to obvhs once, and what both adapters share.

use super::frame::Frame;
use crate::prims::{PreparedRay, PrimitiveSet};
use crate::stats::Stats;
use ::obvhs::aabb::Aabb as OAabb;
use raylab_geom::{Aabb, Hit};
use std::collections::HashMap;
use std::ops::ControlFlow;

/// Primitives whose bounds are bit-identical, one set per box handed to obvhs (see the
/// module doc): set `g` holds `ids[offsets[g]..offsets[g + 1]]`, ascending. obvhs's
/// primitive indices are set indices wherever this exists. Sets are formed on our exact
/// bounds, not on the padded boxes, which also coincide for distinct primitives much
/// smaller than the padding.
#[derive(Clone, Debug)]
struct Groups {
    offsets: Vec<u32>,
    ids: Vec<u32>,
}

impl Groups {
    /// The sets of `prims` by bounds and obvhs's box for each (from `boxes`, one per
    /// primitive), or `None` when no two primitives have identical bounds.
    fn of(prims: &PrimitiveSet, boxes: &[OAabb]) -> Option<(Self, Vec<OAabb>)> {
        let key = |id: u32| {
            let b = prims.prim_bounds(id);
            [b.min, b.max].map(|v| v.to_array().map(|x| (x + 0.0).to_bits()))
        };
        let mut first: HashMap<[[u32; 3]; 2], u32> = HashMap::with_capacity(boxes.len());
        let set_of: Vec<u32> = (0..boxes.len() as u32)
            .map(|id| {
                let next = first.len() as u32;
                *first.entry(key(id)).or_insert(next)
            })
            .collect();
        if first.len() == boxes.len() {
            return None;
        }
        let sets = first.len();
        let mut offsets = vec![0u32; sets + 1];
        for &g in &set_of {
            offsets[g as usize + 1] += 1;
        }
        for g in 0..sets {
            offsets[g + 1] += offsets[g];
        }
        let mut fill = offsets.clone();
        let mut ids = vec![0u32; boxes.len()];
        let mut unique = vec![OAabb::empty(); sets];
        // Ids in ascending order, so each set's members stay ascending.
        for (id, &g) in set_of.iter().enumerate() {
            let slot = &mut fill[g as usize];
            ids[*slot as usize] = id as u32;
            *slot += 1;
            unique[g as usize] = boxes[id];
        }
        Some((Self { offsets, ids }, unique))
    }

    fn members(&self, g: u32) -> &[u32] {
        &self.ids[self.offsets[g as usize] as usize..self.offsets[g as usize + 1] as usize]
    }

    fn bytes(&self) -> usize {
        (self.offsets.len() + self.ids.len()) * 4
    }
}

/// What both variants share: the primitives, the frame, the sets of coincident boxes,
/// and the answer for rays that obvhs cannot be trusted with.
#[derive(Clone, Debug)]
pub(super) struct Common<'p> {
    pub(super) prims: &'p PrimitiveSet,
    pub(super) frame: Frame,
    groups: Option<Groups>,
}

impl<'p> Common<'p> {
    /// The shared part and the boxes obvhs builds over.
    pub(super) fn new(prims: &'p PrimitiveSet) -> (Self, Vec<OAabb>) {
        let frame = Frame::new(prims.bounds());
        let boxes: Vec<OAabb> = (0..prims.len() as u32)
            .map(|id| frame.box_of(prims.prim_bounds(id)))
            .collect();
        let (groups, boxes) = match Groups::of(prims, &boxes) {
            Some((groups, unique)) => (Some(groups), unique),
            None => (None, boxes),
        };
        (
            Self {
                prims,
                frame,
                groups,
            },
            boxes,
        )
    }

    /// Calls `f` with every primitive behind obvhs's primitive index `index`, until `f`
    /// breaks.
    #[inline(always)]
    pub(super) fn each_prim(
        &self,
        index: u32,
        mut f: impl FnMut(u32) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        match &self.groups {
            None => f(index),
            Some(groups) => groups.members(index).iter().try_for_each(|&id| f(id)),
        }
    }

    /// Primitives behind obvhs's primitive indices `indices`.
    pub(super) fn prim_count(&self, indices: impl Iterator<Item = u32>) -> usize {
        match &self.groups {
            None => indices.count(),
            Some(groups) => indices.map(|g| groups.members(g).len()).sum(),
        }
    }

    /// Memory of the sets, in bytes.
    pub(super) fn groups_bytes(&self) -> usize {
        self.groups.as_ref().map_or(0, Groups::bytes)
    }

    /// Every primitive, for the rays beyond [`FAR_LIMIT`](super::FAR_LIMIT).
    pub(super) fn closest_exhaustive<S: Stats>(
        &self,
        pr: &PreparedRay,
        stats: &mut S,
    ) -> Option<Hit> {
        self.prims.closest_exhaustive(pr, stats)
    }

    /// Every primitive, for the rays beyond [`FAR_LIMIT`](super::FAR_LIMIT).
    pub(super) fn each_exhaustive<S: Stats, F: FnMut(Hit) -> ControlFlow<()>>(
        &self,
        pr: &PreparedRay,
        stats: &mut S,
        f: &mut F,
    ) -> ControlFlow<()> {
        self.prims.each_exhaustive(pr, stats, f)
    }

    /// The exact bounds of the primitives behind obvhs's primitive indices `indices`.
    pub(super) fn bounds_of(&self, indices: impl Iterator<Item = u32>) -> Aabb {
        let mut b = Aabb::EMPTY;
        for index in indices {
            let _ = self.each_prim(index, |id| {
                b = b.union(self.prims.prim_bounds(id));
                ControlFlow::Continue(())
            });
        }
        b
    }
}

/// Builds an obvhs tree with `build` over the boxes of `prims` (none when there are no
/// primitives), and checks the one-reference-per-primitive property the queries rely on
/// (`indices` reads the tree's primitive indices).
pub(super) fn build_over<'p, T>(
    prims: &'p PrimitiveSet,
    build: impl FnOnce(&[OAabb]) -> T,
    indices: impl Fn(&T) -> &[u32],
) -> Result<(Common<'p>, Option<T>), String> {
    let (common, boxes) = Common::new(prims);
    if boxes.is_empty() {
        return Ok((common, None));
    }
    let tree = build(&boxes);
    let made = indices(&tree).len();
    if made != boxes.len() {
        return Err(format!(
            "obvhs made {made} primitive references for {} boxes; the adapter relies on one each",
            boxes.len()
        ));
    }
    Ok((common, Some(tree)))
}
