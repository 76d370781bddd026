//! Work counters: declared once, incremented by every traversal.
//!
//! They live beside the primitive set because an instanced set runs a structure of its
//! own inside each instance, and that structure's work is counted into the caller's.

/// What a traversal reports as it works. Every method defaults to doing nothing, so the
/// [`NoStats`] implementation compiles away and timed runs pay nothing for counting;
/// counted runs use [`Counters`] through the very same traversal code.
pub trait Stats {
    /// An interior node, cell or leaf was entered.
    #[inline(always)]
    fn node_visited(&mut self) {}
    /// A ray/box test was made.
    #[inline(always)]
    fn box_tested(&mut self) {}
    /// A ray/primitive kernel was run.
    #[inline(always)]
    fn prim_tested(&mut self) {}
    /// A leaf (or non-empty cell) was processed.
    #[inline(always)]
    fn leaf_visited(&mut self) {}
    /// The totals behind this `Stats`, if it counts. A structure held behind a trait
    /// object or the `AnyAccel` enum (raylab-accel) uses it to run its counted or its
    /// uncounted traversal, each compiled once for its own `Stats`, so a `Stats` that
    /// counts must return them; the uncounted path pays no virtual call per counter.
    #[inline(always)]
    fn counters(&mut self) -> Option<&mut Counters> {
        None
    }
}

/// The counter that counts nothing; use it for timing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoStats;

impl Stats for NoStats {}

/// Totals of the work done by one or many queries.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Nodes (or grid cells) entered.
    pub nodes_visited: u64,
    pub boxes_tested: u64,
    /// Ray/primitive kernel calls.
    pub prims_tested: u64,
    /// Leaves (or non-empty cells) processed.
    pub leaves_visited: u64,
}

/// Which of the [`Counters`] a structure's traversal really reports. Where a traversal
/// runs inside a library without hooks (obvhs's BVH2 traversal tests boxes in its own
/// loop) a count stays at zero, and zero would read as "no work": reports show the
/// counts a structure does not make as empty, never as 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Counted {
    /// `nodes_visited` is reported.
    pub nodes: bool,
    /// `boxes_tested` is reported.
    pub boxes: bool,
    /// `prims_tested` is reported.
    pub prims: bool,
    /// `leaves_visited` is reported.
    pub leaves: bool,
}

impl Counted {
    /// Every count is reported.
    pub const ALL: Self = Self {
        nodes: true,
        boxes: true,
        prims: true,
        leaves: true,
    };

    /// `c.nodes_visited`, or `None` when it is not counted.
    pub fn nodes_visited(&self, c: &Counters) -> Option<u64> {
        self.nodes.then_some(c.nodes_visited)
    }

    /// `c.boxes_tested`, or `None` when it is not counted.
    pub fn boxes_tested(&self, c: &Counters) -> Option<u64> {
        self.boxes.then_some(c.boxes_tested)
    }

    /// `c.prims_tested`, or `None` when it is not counted.
    pub fn prims_tested(&self, c: &Counters) -> Option<u64> {
        self.prims.then_some(c.prims_tested)
    }
}

impl Counters {
    /// Adds another set of totals to this one.
    pub fn add(&mut self, other: &Counters) {
        self.nodes_visited += other.nodes_visited;
        self.boxes_tested += other.boxes_tested;
        self.prims_tested += other.prims_tested;
        self.leaves_visited += other.leaves_visited;
    }
}

impl Stats for Counters {
    #[inline(always)]
    fn node_visited(&mut self) {
        self.nodes_visited += 1;
    }
    #[inline(always)]
    fn box_tested(&mut self) {
        self.boxes_tested += 1;
    }
    #[inline(always)]
    fn prim_tested(&mut self) {
        self.prims_tested += 1;
    }
    #[inline(always)]
    fn leaf_visited(&mut self) {
        self.leaves_visited += 1;
    }
    #[inline(always)]
    fn counters(&mut self) -> Option<&mut Counters> {
        Some(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counters_count_and_add() {
        let mut c = Counters::default();
        c.node_visited();
        c.box_tested();
        c.box_tested();
        c.prim_tested();
        c.leaf_visited();
        let mut total = c;
        total.add(&c);
        assert_eq!(
            total,
            Counters {
                nodes_visited: 2,
                boxes_tested: 4,
                prims_tested: 2,
                leaves_visited: 2
            }
        );
    }
}
