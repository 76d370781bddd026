//! What the grid and the octree share: the margin that keeps cell assignment
//! conservative under rounding, the walk of rays whose origin is too far away for that
//! margin, per-ray mailboxes, and the three queries written once over a front-to-back
//! walk of cells.
//!
//! # Why the answers are the naive structure's, bit for bit
//! Both structures call [`PrimitiveSet::intersect`] with the original ray, so a
//! primitive's hit is the same number whichever cell tests it. What remains is to test
//! every primitive that matters:
//! - A primitive is assigned to every cell within [`Tolerance::margin`] of it (cells and
//!   root padded by the margin). The kernels can report a hit up to a few units of
//!   roundoff of the coordinates away from the primitive (the translation to the ray
//!   origin and the shear of the watertight test), and the traversal's crossing
//!   parameters are off by as much again; the margin is far larger than both, so every
//!   reported hit lies in every walked cell whose closed parameter interval contains its
//!   `t`.
//! - Closest hit stops after a cell once the best hit's `t` is at most the cell's exit
//!   (inclusive): every primitive that could be closer, or tie at that `t` with a smaller
//!   id, lies in a cell already walked.
//! - Those error bounds grow with the distance of the ray origin, so a ray whose origin
//!   lies beyond [`Tolerance::origin_limit`] is walked another way ([`far_walk`]): the
//!   kernel may then report a hit up to a tube radius `r` ([`Tolerance::tube`], the same
//!   error bound at the ray's own origin) away from a primitive, so every cell within `r`
//!   of the ray is visited. The ray is first moved, in f64, to where it enters the root
//!   box grown by `r`, so that walking it carries only the rounding of a ray near the
//!   scene; the primitives are still tested with the original ray.
//!
//! The one thing the margin cannot cover is a hit whose `t` the kernel itself gets badly
//! wrong: a ray grazing a triangle at an angle below about `1/500` rad moves the reported
//! hit along the ray by up to `ε·R/sin θ`. Such a hit can only be missed when a second
//! hit lies between it and where it belongs, in a cell the first primitive is not in.

use crate::prims::{PreparedRay, PrimitiveSet};
use crate::stats::Stats;
use raylab_geom::float::{round_down, round_up};
use raylab_geom::{Aabb, Hit, Ray};
use std::collections::HashSet;
use std::ops::ControlFlow;

/// The margin as a fraction of the largest coordinate magnitude: 2^-15, that is 512 units
/// of roundoff (2^-24) of that coordinate.
const MARGIN_SCALE: f32 = 1.0 / 32768.0;

/// Origins up to this many times the largest coordinate magnitude are walked. The
/// combined error of kernel and traversal is taken as 32 units of roundoff of
/// `|origin| + scale` (the watertight test rounds the translation, the shear and its
/// product, about 4 roundings; a crossing parameter rounds 3 times and the order of two
/// crossings depends on two of them): `32·(15 + 1) = 512` is the margin.
const ORIGIN_LIMIT: f32 = 15.0;

/// Units of roundoff of `|origin| + scale` that the kernel alone may move a primitive
/// by, as its rounding sees it: the watertight test (Woop et al. 2013) rounds each
/// vertex's translation to the origin once and its shear about four times (the shear
/// factors are at most 1, so sheared and world errors agree), and the sign of each edge
/// function is that of the exact one for inputs off by about two more; 16 is twice those
/// seven. A far ray is walked near the scene, so the traversal's own error, which the
/// margin also covers, does not grow with its origin.
const KERNEL_ERROR: f64 = 16.0;

/// The margin and the origin limit of one structure, derived from its primitives' bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Tolerance {
    /// How far outside a cell a primitive may be and still be assigned to it.
    pub margin: f32,
    /// Rays whose origin has a coordinate larger than this are walked by [`far_walk`].
    pub origin_limit: f32,
    /// The largest coordinate magnitude of the primitives.
    scale: f32,
}

impl Tolerance {
    /// The tolerance for primitives with these bounds.
    pub fn of(bounds: &Aabb) -> Self {
        let scale = if bounds.is_empty() {
            0.0
        } else {
            bounds.min.abs().max(bounds.max.abs()).max_element()
        };
        Self {
            // A scene that is one point at the origin still gets cells of non-zero size.
            margin: (scale * MARGIN_SCALE).max(f32::MIN_POSITIVE),
            origin_limit: scale * ORIGIN_LIMIT,
            scale,
        }
    }

    /// How far from a primitive the kernel may report a hit of `ray`, never less than the
    /// margin.
    pub fn tube(&self, ray: &Ray) -> f32 {
        let reach = ray.origin.abs().max_element() as f64 + self.scale as f64;
        let r = KERNEL_ERROR * (f32::EPSILON as f64 / 2.0) * reach;
        // Rounded up, so that the f32 radius is no smaller than the bound.
        ((r as f32).next_up()).max(self.margin)
    }

    /// `bounds` grown by the margin on every side.
    pub fn pad(&self, bounds: &Aabb) -> Aabb {
        grown(bounds, self.margin)
    }

    /// Whether the margin covers this ray's rounding, so that walking cells is exact.
    #[inline]
    pub fn covers(&self, ray: &Ray) -> bool {
        ray.origin.abs().max_element() <= self.origin_limit
    }
}

/// Slots of the per-ray mailbox: a power of two.
const MAILBOX_SLOTS: usize = 32;

/// A per-ray, direct-mapped cache of the primitive ids already tested. Amanatides & Woo
/// 1987 stamp each primitive with the last ray id; a stamp in shared memory would make
/// queries racy, so the stamps live with the ray instead, hashed into a few slots. A
/// collision only costs a repeated test, never an answer. The k-d tree's `KdMailbox` is
/// smaller, by id modulo its size.
pub(crate) struct CellMailbox {
    slots: [u32; MAILBOX_SLOTS],
}

impl CellMailbox {
    /// An empty mailbox (`u32::MAX` is never an id: ids stay below it).
    #[inline]
    pub fn new() -> Self {
        Self {
            slots: [u32::MAX; MAILBOX_SLOTS],
        }
    }

    /// True when `id` was tested before for this ray; otherwise remembers it.
    #[inline]
    pub fn seen(&mut self, id: u32) -> bool {
        // Fibonacci hashing (Knuth, TAOCP vol. 3, 6.4): ids of one cell are often
        // consecutive, and the golden-ratio multiplier spreads them over the slots.
        let slot = (id.wrapping_mul(0x9E37_79B9) >> (32 - MAILBOX_SLOTS.trailing_zeros())) as usize;
        let s = &mut self.slots[slot];
        if *s == id {
            true
        } else {
            *s = id;
            false
        }
    }
}

/// Inline capacity of [`Reported`] before it spills to a hash set.
const REPORTED_INLINE: usize = 16;

/// The exact set of primitives already reported to a `for_each_hit` callback, so that a
/// primitive in several cells is reported once. Rays rarely hit more than a few
/// primitives, so the set lives on the stack until it spills.
pub(crate) struct Reported {
    inline: [u32; REPORTED_INLINE],
    len: usize,
    spill: HashSet<u32>,
}

impl Reported {
    #[inline]
    pub fn new() -> Self {
        Self {
            inline: [0; REPORTED_INLINE],
            len: 0,
            spill: HashSet::new(),
        }
    }

    /// Adds `id`; true when it was not in the set.
    #[inline]
    pub fn insert(&mut self, id: u32) -> bool {
        if self.inline[..self.len].contains(&id) {
            return false;
        }
        if self.len < REPORTED_INLINE {
            self.inline[self.len] = id;
            self.len += 1;
            true
        } else {
            self.spill.insert(id)
        }
    }

    #[inline]
    fn contains(&self, id: u32) -> bool {
        self.inline[..self.len].contains(&id)
            || (self.len == REPORTED_INLINE && self.spill.contains(&id))
    }

    /// Calls `f` with every hit of primitive `id` (an instance has many) unless `id` was
    /// reported before, and remembers it when it was hit.
    #[inline]
    pub fn each_once<S: Stats>(
        &mut self,
        prims: &PrimitiveSet,
        id: u32,
        pr: &PreparedRay,
        stats: &mut S,
        f: &mut impl FnMut(Hit) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        if self.contains(id) {
            return ControlFlow::Continue(());
        }
        let mut hit = false;
        let flow = prims.each_hit(id, pr, stats, |h| {
            hit = true;
            f(h)
        });
        if hit {
            self.insert(id);
        }
        flow
    }
}

/// A structure that can walk the cells a ray crosses.
pub(crate) trait CellWalk {
    /// The primitives the cells refer to.
    fn prims(&self) -> &PrimitiveSet;

    /// The margin the cells were built with.
    fn tolerance(&self) -> &Tolerance;

    /// The box every cell lies in: the primitives' bounds padded by the margin (the
    /// octree's cube around them); empty when there are no primitives.
    fn root(&self) -> Aabb;

    /// Calls `visit` with the primitive ids of every cell the ray crosses in
    /// `(tmin, tmax)`, front to back, with the parameters where the ray enters and
    /// leaves the cell, until `visit` breaks. Exits never decrease from one cell to the
    /// next. Empty cells are skipped unless `EMPTY`, which [`far_walk`] needs to cover
    /// the whole ray.
    fn walk<S: Stats, const EMPTY: bool>(
        &self,
        pr: &PreparedRay,
        stats: &mut S,
        visit: impl FnMut(&[u32], f32, f32, &mut S) -> ControlFlow<()>,
    ) -> ControlFlow<()>;

    /// Calls `visit` with the primitive ids of every non-empty cell that `seg`
    /// [enters](Segment::enters), in any order, until `visit` breaks.
    fn cells_near<S: Stats>(
        &self,
        seg: &Segment,
        stats: &mut S,
        visit: impl FnMut(&[u32], &mut S) -> ControlFlow<()>,
    ) -> ControlFlow<()>;
}

/// The part `[t0, t1]` of a ray walked by [`far_walk`], and the tube radius around it.
pub(crate) struct Segment<'a> {
    pub pr: &'a PreparedRay,
    pub t0: f32,
    pub t1: f32,
    pub r: f32,
}

impl Segment<'_> {
    /// Whether the segment meets `cell` grown by the tube radius on every side.
    #[inline]
    pub fn meets(&self, cell: &Aabb) -> bool {
        grown(cell, self.r)
            .intersect(&self.pr.boxes, self.t0, self.t1)
            .is_some()
    }

    /// Whether the ray first meets `cell` grown by the tube radius within the segment.
    /// The segments of one walk follow each other from parameter 0, and this entry is
    /// computed the same way in each, so every cell the ray meets is entered in one
    /// segment (two, when its entry is a shared end) and visited once, not again by
    /// every later segment it is near.
    #[inline]
    pub fn enters(&self, cell: &Aabb) -> bool {
        grown(cell, self.r)
            .intersect(&self.pr.boxes, 0.0, f32::INFINITY)
            .is_some_and(|(t, _)| self.t0 <= t && t <= self.t1)
    }

    /// The segment's bounding box grown by the tube radius. Its end points are rounded
    /// near the scene, by far less than the radius.
    pub fn reach(&self) -> Aabb {
        let ray = &self.pr.ray;
        grown(
            &Aabb::from_points([ray.at(self.t0), ray.at(self.t1)]),
            self.r,
        )
    }
}

/// `b` grown by `r` on every side.
#[inline]
fn grown(b: &Aabb, r: f32) -> Aabb {
    Aabb::new(b.min - glam::Vec3::splat(r), b.max + glam::Vec3::splat(r))
}

/// Walks a ray whose origin is beyond the origin limit: `visit` gets the ids of every
/// cell within the tube radius of the ray, each with a cutoff in the original ray's
/// parameter that plays the part of a near walk's cell exit — once the best hit is at or
/// before the cutoff, no untested primitive can report a nearer or tying one.
///
/// The ray is moved, in f64, to where it enters the root grown by the tube radius `r`
/// (no primitive lies within `r` of the ray before that) and walked there, empty cells
/// included, so that its segments cover every parameter until it leaves. Each segment
/// then visits the cells that come within `r` of it ([`CellWalk::cells_near`]).
///
/// The kernel tests the original ray against what its rounding makes of a primitive: a
/// copy moved by at most `r` on each axis, so a hit at parameter `t` has its primitive
/// within `r` of the ray's point at `t`. The `t` itself is rounded, by a few units of
/// roundoff of the distance travelled, which `slack = r/|d|∞` covers many times over. A
/// segment's cutoff is its start less the slack: once the best hit is at or before it,
/// every segment a nearer or tying hit could come from has been visited whole.
fn far_walk<W: CellWalk, S: Stats>(
    w: &W,
    ray: &Ray,
    stats: &mut S,
    mut visit: impl FnMut(&[u32], f32, &mut S) -> ControlFlow<()>,
) -> ControlFlow<()> {
    let root = w.root();
    if root.is_empty() {
        return ControlFlow::Continue(());
    }
    let r = w.tolerance().tube(ray);
    let reach = grown(&root, r);
    let o = ray.origin.as_dvec3();
    let d = ray.dir.as_dvec3();
    let slack = r as f64 / d.abs().max_element();
    let (mut t0, mut t1) = (ray.tmin as f64 - slack, ray.tmax as f64 + slack);
    stats.box_tested();
    for a in 0..3 {
        let (lo, hi) = (reach.min[a] as f64, reach.max[a] as f64);
        if d[a] == 0.0 {
            if !(lo <= o[a] && o[a] <= hi) {
                return ControlFlow::Continue(());
            }
            continue;
        }
        let (ta, tb) = ((lo - o[a]) / d[a], (hi - o[a]) / d[a]);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
    }
    if !(t0 <= t1) {
        return ControlFlow::Continue(());
    }
    let moved = PreparedRay::new(&Ray {
        origin: (o + d * t0).as_vec3(),
        dir: ray.dir,
        tmin: 0.0,
        tmax: round_up(t1 - t0),
    });
    // The moved origin is rounded to f32 near the scene: off the exact line by an ulp
    // of the root's coordinates, far inside `r`.
    let mut covered = 0.0f32;
    let mut segment = |from: f32, to: f32, stats: &mut S| {
        let cutoff = round_down(t0 + from as f64 - slack);
        let seg = Segment {
            pr: &moved,
            t0: from,
            t1: to,
            r,
        };
        w.cells_near(&seg, stats, |ids, stats| visit(ids, cutoff, stats))
    };
    w.walk::<S, true>(&moved, stats, |_, _, exit, stats| {
        let to = exit.max(covered);
        segment(covered, to, stats)?;
        covered = to;
        ControlFlow::Continue(())
    })?;
    if covered < moved.ray.tmax {
        segment(covered, moved.ray.tmax, stats)?;
    }
    ControlFlow::Continue(())
}

/// Closest hit over a walk; `MAILBOX` skips primitives tested in an earlier cell.
pub(crate) fn closest_hit<W: CellWalk, S: Stats, const MAILBOX: bool>(
    w: &W,
    ray: &Ray,
    stats: &mut S,
) -> Option<Hit> {
    let prims = w.prims();
    let pr = PreparedRay::new(ray);
    let mut best = None;
    let mut mailbox = CellMailbox::new();
    let mut visit = |ids: &[u32], t_exit: f32, stats: &mut S| {
        for &id in ids {
            if MAILBOX && mailbox.seen(id) {
                continue;
            }
            stats.prim_tested();
            if let Some(h) = prims.intersect(id, &pr, stats) {
                Hit::keep_closest(&mut best, h);
            }
        }
        // A hit beyond this cell may still lose to one in a later cell; a hit inside it
        // cannot, because anything nearer is in a cell already walked.
        match best {
            Some(b) if b.t <= t_exit => ControlFlow::Break(()),
            _ => ControlFlow::Continue(()),
        }
    };
    let _ = if w.tolerance().covers(ray) {
        w.walk::<S, false>(&pr, stats, |ids, _, t_exit, stats| {
            visit(ids, t_exit, stats)
        })
    } else {
        far_walk(w, ray, stats, visit)
    };
    best
}

/// Every hit once over a walk; `MAILBOX` skips primitives tested in an earlier cell.
pub(crate) fn for_each_hit<W: CellWalk, S: Stats, const MAILBOX: bool>(
    w: &W,
    ray: &Ray,
    stats: &mut S,
    mut f: impl FnMut(Hit) -> ControlFlow<()>,
) -> ControlFlow<()> {
    let prims = w.prims();
    let pr = PreparedRay::new(ray);
    let mut mailbox = CellMailbox::new();
    // The mailbox forgets on collisions, so it cannot be what keeps reports unique.
    let mut reported = Reported::new();
    let mut visit = |ids: &[u32], _: f32, stats: &mut S| {
        for &id in ids {
            if MAILBOX && mailbox.seen(id) {
                continue;
            }
            stats.prim_tested();
            reported.each_once(prims, id, &pr, stats, &mut f)?;
        }
        ControlFlow::Continue(())
    };
    if w.tolerance().covers(ray) {
        w.walk::<S, false>(&pr, stats, |ids, _, t_exit, stats| {
            visit(ids, t_exit, stats)
        })
    } else {
        far_walk(w, ray, stats, visit)
    }
}

/// Any hit over a walk: the first primitive hit ends it, so no set of reports is kept.
pub(crate) fn any_hit<W: CellWalk, S: Stats, const MAILBOX: bool>(
    w: &W,
    ray: &Ray,
    stats: &mut S,
) -> bool {
    let prims = w.prims();
    let pr = PreparedRay::new(ray);
    let mut mailbox = CellMailbox::new();
    let mut visit = |ids: &[u32], _: f32, stats: &mut S| {
        for &id in ids {
            if MAILBOX && mailbox.seen(id) {
                continue;
            }
            stats.prim_tested();
            if prims.hits_any(id, &pr, stats) {
                return ControlFlow::Break(());
            }
        }
        ControlFlow::Continue(())
    };
    if w.tolerance().covers(ray) {
        w.walk::<S, false>(&pr, stats, |ids, _, t_exit, stats| {
            visit(ids, t_exit, stats)
        })
    } else {
        far_walk(w, ray, stats, visit)
    }
    .is_break()
}

/// Checks a walk on rays from 10^4 scene sizes away, far beyond the margin's reach:
/// answers exactly naive's, at most twice the primitive tests of the same lines started
/// near the scene, and the same from fixed origins a million units away.
#[cfg(test)]
pub(crate) fn assert_far_rays_walk_near_cells<W: CellWalk + crate::Accelerator>(what: &str, w: &W) {
    use crate::testing::{assert_matches_naive, near_and_far_rays, prims_tested};
    let prims = CellWalk::prims(w);
    let (near, far) = near_and_far_rays(prims, 400, 1e4, 13);
    assert!(far.iter().all(|r| !w.tolerance().covers(r)));
    assert_matches_naive(what, w, &far);
    let (tested_near, tested_far) = (prims_tested(w, &near), prims_tested(w, &far));
    assert!(
        tested_far <= 2 * tested_near,
        "{what}: {tested_far} primitive tests from afar against {tested_near} near"
    );
    // Even from afar a ray is nowhere near testing everything.
    assert!(tested_far < far.len() as u64 * prims.len() as u64 / 20);
    // And from where the f32 origin is itself coarser than the scene.
    let pinned = [
        glam::Vec3::new(1e6, -3e5, 2e5),
        glam::Vec3::new(-2e5, 1e6, 3e5),
    ];
    let rays: Vec<Ray> = (0..200)
        .map(|i| {
            let far = pinned[i % 2];
            Ray::new(far, prims.prim_bounds(i as u32).center() - far)
        })
        .collect();
    assert_matches_naive(what, w, &rays);
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn mailbox_remembers_and_collisions_only_forget() {
        let mut m = CellMailbox::new();
        assert!(!m.seen(7));
        assert!(m.seen(7));
        // Enough distinct ids must evict something; an evicted id is simply retested.
        let evicted = (100..100 + 4 * MAILBOX_SLOTS as u32).any(|id| {
            m.seen(id);
            !m.seen(7)
        });
        assert!(evicted);
        assert!(!CellMailbox::new().seen(0));
    }

    #[test]
    fn reported_is_an_exact_set_past_its_inline_capacity() {
        let mut r = Reported::new();
        for id in 0..100 {
            assert!(r.insert(id * 3));
        }
        for id in 0..100 {
            assert!(!r.insert(id * 3), "{id}");
        }
        assert!(r.insert(1));
    }

    #[test]
    fn tolerance_scales_with_the_largest_coordinate() {
        let t = Tolerance::of(&Aabb::new(Vec3::new(-2.0, 0.0, 0.0), Vec3::ONE));
        assert_eq!(t.margin, 2.0 / 32768.0);
        assert_eq!(t.origin_limit, 30.0);
        assert!(t.covers(&Ray::new(Vec3::new(0.0, 30.0, -29.0), Vec3::X)));
        assert!(!t.covers(&Ray::new(Vec3::new(0.0, 30.5, 0.0), Vec3::X)));
        let point = Tolerance::of(&Aabb::from_points([Vec3::ZERO]));
        assert!(point.margin > 0.0);
        assert!(point.covers(&Ray::new(Vec3::ZERO, Vec3::X)));
        let p = point.pad(&Aabb::from_points([Vec3::ZERO]));
        assert!(p.extent().min_element() > 0.0);
    }
}
