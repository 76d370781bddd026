//! Quantized wide nodes (`bvh:quantized=on`): each child box stored as 8-bit planes on a
//! grid laid over the node's own box, as in the compressed wide BVH of Ylitie, Karras &
//! Laine (2017, §3.1), which halves a node: 64 bytes for four lanes, 128 for eight.
//!
//! On axis `a` the grid starts at the node's lower corner `origin[a]` and has spacing
//! `2^exp[a]`, the least power of two with which 255 steps span the node. A lane's lower
//! plane is `origin + q_lo · 2^exp`, rounded down to the grid, and its upper plane rounded
//! up; `q · 2^exp` is exact in `f32` (`q` has 8 bits), so the traversal's one rounding
//! is the addition, and the build checks each plane with that very expression, moving
//! `q` outwards until the plane contains the child's box. A quantized box therefore
//! always holds its child's exact box, and since the walk only ever gains boxes that are
//! larger, every query returns the same hits as the unquantized form (tested); it tests
//! more boxes and reaches more leaves, which the counts show.

use super::wide::{Children, LaneNode, WideNode};

/// One quantized `W`-wide node.
///
/// Lane `i` is child `i` of [`Children`]. Unused lanes have `q_lo = 255 > q_hi = 0` and
/// are masked off by `len` as well.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct QuantNode<const W: usize> {
    /// The grid's start on each axis: the node's lower corner.
    pub origin: [f32; 3],
    /// The grid's spacing on each axis is `2^exp`.
    pub exp: [i8; 3],
    /// Lower planes, in grid steps from `origin`, per axis and lane.
    pub q_lo: [[u8; W]; 3],
    /// Upper planes, likewise.
    pub q_hi: [[u8; W]; 3],
    pub children: Children<W>,
}

/// `2^e` for an `e` that [`spacing_exp`] chose (a normal `f32`).
#[inline(always)]
fn pow2(e: i8) -> f32 {
    f32::from_bits(((i32::from(e) + 127) as u32) << 23)
}

/// The least exponent, within the normal range, whose spacing spans `extent` in 255 steps.
fn spacing_exp(extent: f32) -> i8 {
    (-126..=127)
        .find(|&e| 255.0 * pow2(e) >= extent)
        .unwrap_or(127)
}

impl<const W: usize> QuantNode<W> {
    /// `node` quantized: each lane's box rounded outwards onto the node's grid.
    pub fn new(node: &WideNode<W>) -> Self {
        let bounds = node.bounds();
        let mut q = Self {
            origin: bounds.min.to_array(),
            exp: [0; 3],
            q_lo: [[255; W]; 3],
            q_hi: [[0; W]; 3],
            children: node.children,
        };
        for a in 0..3 {
            let (p, extent) = (bounds.min[a], bounds.max[a] - bounds.min[a]);
            // The extent is rounded, so the grid may fall short of the node by an ulp:
            // widen the spacing until the top plane, as the walk computes it, is outside.
            let mut e = spacing_exp(extent);
            while e < 127 && p + 255.0 * pow2(e) < bounds.max[a] {
                e += 1;
            }
            q.exp[a] = e;
            let s = pow2(e);
            for i in 0..node.children.len as usize {
                let b = node.lane_bounds(i);
                let mut lo = ((b.min[a] - p) / s).floor().clamp(0.0, 255.0) as u8;
                while lo > 0 && p + f32::from(lo) * s > b.min[a] {
                    lo -= 1;
                }
                let mut hi = ((b.max[a] - p) / s).ceil().clamp(0.0, 255.0) as u8;
                while hi < 255 && p + f32::from(hi) * s < b.max[a] {
                    hi += 1;
                }
                q.q_lo[a][i] = lo;
                q.q_hi[a][i] = hi;
            }
        }
        q
    }
}

impl<const W: usize> LaneNode<W> for QuantNode<W> {
    #[inline(always)]
    fn planes(&self, corner: usize, axis: usize) -> [f32; W] {
        let (p, s) = (self.origin[axis], pow2(self.exp[axis]));
        let q = if corner == 0 {
            &self.q_lo[axis]
        } else {
            &self.q_hi[axis]
        };
        std::array::from_fn(|i| p + f32::from(q[i]) * s)
    }
    #[inline(always)]
    fn children(&self) -> &Children<W> {
        &self.children
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use raylab_geom::{Aabb, Vec3};

    #[test]
    fn quantized_nodes_are_half_the_size() {
        assert_eq!(std::mem::size_of::<QuantNode<4>>(), 64);
        assert_eq!(std::mem::size_of::<QuantNode<8>>(), 128);
    }

    #[test]
    fn spacing_is_the_least_power_of_two_that_spans() {
        assert_eq!(spacing_exp(255.0), 0);
        assert_eq!(spacing_exp(255.5), 1);
        assert_eq!(spacing_exp(0.0), -126);
        assert_eq!(pow2(-3), 0.125);
    }

    fn node_of(boxes: &[Aabb]) -> WideNode<4> {
        let mut n = WideNode::<4>::EMPTY;
        for (i, b) in boxes.iter().enumerate() {
            n.set_lane(i, *b, i as u32, 1);
        }
        n.children.len = boxes.len() as u8;
        n
    }

    proptest! {
        /// Whatever the boxes, far from the origin or tiny or flat, each quantized lane
        /// holds its exact box, and stays within a grid step or two of it.
        #[test]
        fn a_quantized_lane_holds_its_box(
            corners in prop::collection::vec(
                (prop::array::uniform3(-1e3f32..1e3), prop::array::uniform3(0f32..10.0)),
                1..=4,
            ),
            scale in prop::sample::select(vec![1e-6f32, 1e-2, 1.0, 1e4, 1e7]),
            shift in prop::sample::select(vec![0.0f32, 1e5, -3e6]),
        ) {
            let boxes: Vec<Aabb> = corners
                .iter()
                .map(|(c, e)| {
                    let min = (Vec3::from_array(*c) * scale) + shift;
                    Aabb { min, max: min + Vec3::from_array(*e) * scale }
                })
                .collect();
            let node = node_of(&boxes);
            let q = QuantNode::new(&node);
            for (i, b) in boxes.iter().enumerate() {
                let got = q.lane_bounds(i);
                prop_assert!(
                    got.contains(b.min) && got.contains(b.max),
                    "lane {i}: {got:?} does not hold {b:?}"
                );
                for a in 0..3 {
                    let step = pow2(q.exp[a]);
                    let slack = 2.0 * step + (b.max[a].abs() + b.min[a].abs()) * 1e-6;
                    prop_assert!(b.min[a] - got.min[a] <= slack);
                    prop_assert!(got.max[a] - b.max[a] <= slack);
                }
            }
        }
    }
}
