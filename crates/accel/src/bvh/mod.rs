//! Our bounding volume hierarchy (`bvh`): a binary tree built top-down by one of four
//! split rules, then written out in one of two traversal forms for an ordered,
//! explicit-stack traversal: pbrt-v4's 32-byte binary nodes (`width=2`), or 4-wide or
//! 8-wide nodes with lane-parallel box tests (`width=4`, the default, and `width=8`).
//! The binary form's nodes may instead bound their primitives by oriented boxes or
//! 14-DOPs (`bounds=obb`, `bounds=dop14`; [`bounded`]), over the same tree.
//! Every query runs under the instruction set of `isa=` (by default AVX2 where the CPU
//! has it, chosen when the tree is built; [`crate::simd`]).
//!
//! One file per operation: [`build`] (the shared top-down recursion, parallel on the
//! caller's rayon pool for every rule but the sweep, leaf creation, the median and
//! midpoint rules), `build_binned` and `build_sweep` (the two SAH split
//! searches), [`flatten`] and [`wide`] (build form to the two traversal forms), [`node`]
//! (the build form and binary nodes), [`bounded`], [`obb`] and [`dop`] (the binary form
//! with other bounds: their nodes, fits and tests), `traverse` (the three queries and the
//! binary walk) and `traverse_wide` (the wide walks).

pub mod blocks;
pub mod bounded;
pub mod build;
mod build_binned;
mod build_sweep;
pub mod dop;
pub mod flatten;
pub mod node;
pub mod obb;
pub mod quantized;
mod traverse;
mod traverse_wide;
pub mod wide;

use crate::accelerator::{Accelerator, BuildInfo};
use crate::prims::PrimitiveSet;
use crate::sah::{SahConstants, SahNode, tree_cost};
use crate::simd::{Isa, Job, Simd};
use crate::stats::Stats;
use blocks::Blocks;
pub use bounded::BoundKind;
use bounded::{Bound, BoundedForm};
use dop::Dop14;
use node::{LinearNode, NodePair};
use obb::Obb;
use quantized::QuantNode;
use raylab_geom::{Hit, Ray};
use rayon::prelude::*;
use std::marker::PhantomData;
use std::ops::ControlFlow;
use std::time::Duration;
use traverse::BinaryWalk;
use traverse_wide::WideWalk;
use wide::{LaneNode, WideNode};

/// How each node's primitives are divided between its two children.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BvhBuilder {
    /// SAH over `bins` equal-width centroid bins on each axis (Wald 2007; pbrt-v4 uses 12
    /// buckets, tinybvh 8, Embree 32).
    Binned,
    /// SAH evaluated at every primitive boundary on each axis, from per-axis orders sorted
    /// once (the exact top-down sweep; MacDonald & Booth 1990).
    Sweep,
    /// Half the primitives each side, by centroid on the longest centroid axis (pbrt's
    /// `EqualCounts`).
    Median,
    /// The middle of the centroid bounds on their longest axis (pbrt's `Middle`).
    Midpoint,
}

impl BvhBuilder {
    /// The name used in `bvh:builder=...`.
    pub const fn name(self) -> &'static str {
        match self {
            BvhBuilder::Binned => "binned",
            BvhBuilder::Sweep => "sweep",
            BvhBuilder::Median => "median",
            BvhBuilder::Midpoint => "midpoint",
        }
    }

    /// Every rule, in the order the CLI lists them.
    pub const ALL: [BvhBuilder; 4] = [
        BvhBuilder::Binned,
        BvhBuilder::Sweep,
        BvhBuilder::Median,
        BvhBuilder::Midpoint,
    ];

    /// The names of [`BvhBuilder::ALL`], in order.
    pub const NAMES: [&'static str; 4] = {
        let mut names = [""; 4];
        let mut i = 0;
        while i < names.len() {
            names[i] = Self::ALL[i].name();
            i += 1;
        }
        names
    };
}

/// Build parameters of [`Bvh`]:
/// `bvh:builder=binned,bins=16,leaf=auto,min_leaf=auto,width=4,isa=auto,quantized=off`
/// (and `bounds=aabb` with `width=2`), where `auto` is [`BvhConfig::auto_leaf`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BvhConfig {
    pub builder: BvhBuilder,
    /// Bins per axis of the binned SAH; only [`BvhBuilder::Binned`] reads it.
    pub bins: u32,
    /// Most primitives a leaf may hold. SAH builders make a leaf earlier when its cost
    /// is no more than the best split's; median and midpoint split down to this size.
    pub leaf: u32,
    /// A node of at most this many primitives is a leaf without a split being searched
    /// (Embree's `minLeafSize`), capped at [`BvhConfig::leaf`] so that `leaf=1` alone
    /// still asks for one primitive a leaf. Between the two the SAH builders decide; the
    /// median and midpoint builders split down to `leaf`, so it changes nothing for them.
    pub min_leaf: u32,
    /// Children per node of the traversal form: 2 (pbrt-v4's binary nodes), 4 or 8.
    pub width: u32,
    /// Instruction set the queries run with; `None` for [`Isa::auto`].
    pub isa: Option<Isa>,
    /// Wide nodes with 8-bit child planes ([`quantized`]); only for widths 4 and 8.
    pub quantized: bool,
    /// The binary form's node bounds; other than boxes only for width 2.
    pub bounds: BoundKind,
}

impl BvhConfig {
    /// Default bins: chosen with `raylab bench --scene 'builtin:soup?n=100000' --kind random
    /// --accel bvh:bins=8,bvh:bins=16,bvh:bins=32`, where more bins bought no trace time
    /// beyond the noise and cost build time; 16 lies between pbrt-v4's 12 buckets and
    /// Embree's 32 bins. The default suite's `params` experiment repeats the comparison
    /// (`results/default/params.csv`).
    pub const DEFAULT_BINS: u32 = 16;
    /// What `leaf=auto` and `min_leaf=auto` stand for in a form `width` wide: every node
    /// of at most this many primitives is a leaf, and no larger one is.
    ///
    /// Left to the SAH, whose constants count each primitive as one test, the binned build
    /// split the scanned bunny down to 1.45 primitives a leaf, while a leaf block of the
    /// wide forms tests four triangles in the time of one (Embree stops at four, its
    /// `minLeafSize`, for its four-triangle leaves). Measured with `raylab bench` on
    /// real:bunny, real:dragon-res2 and soup?n=100000 in alternating processes against
    /// the old trees, stopping at four made the 4-wide form faster on random and shadow
    /// rays and as fast on primary ones, and cut its build time by a third. In one run per
    /// scene (those three and the teapot) and ray kind of fifteen round-robin rounds,
    /// stopping at eight, two blocks, was 1.02 to 1.18 times as fast again on every scene
    /// and ray kind, in 58 instead of 68 bytes a primitive (`results/bench/`'s
    /// `leaf=4,min_leaf=1` column compares the old trees with it). The binary form tests
    /// its leaves one primitive at a time, and stopping at four (pbrt-v4's
    /// `maxPrimsInNode` default) was its fastest of 1, 2, 4 and 8 on the bunny's random
    /// and primary rays and on the teapot's primary rays, and within 2% of the fastest
    /// (2) on the teapot's random rays, one round-robin run each.
    pub const fn auto_leaf(width: u32) -> u32 {
        if width == 2 { 4 } else { 8 }
    }
    /// Allowed bin counts: at least two (one boundary to split at), and at most 256, a
    /// cap on build time rather than a limit of any type (bin indices are `usize`).
    pub const BINS: std::ops::RangeInclusive<u32> = 2..=256;
    /// Allowed leaf sizes: the 4-wide node stores a leaf lane's count in a `u8`
    /// ([`WideNode::count`]; the binary node's `u16` would allow more), and larger leaves
    /// would only measure the kernel.
    pub const LEAF: std::ops::RangeInclusive<u32> = 1..=255;
    /// Default width: the 4-wide form. In `raylab bench --accel bvh,bvh:width=8,bvh:width=2`
    /// (the commands and figures are in `results/bench/`, each `.run.json` holding its
    /// command line) the binary form was the slowest on every scene and ray kind but the
    /// teapot's primary rays, and the 8-wide form within a few per cent of the 4-wide
    /// either way, slower on primary rays, the kind a renderer traces most.
    pub const DEFAULT_WIDTH: u32 = 4;
    /// The traversal forms there are.
    pub const WIDTHS: [u32; 3] = [2, 4, 8];
    /// [`BvhConfig::DEFAULT_WIDTH`] as `bvh:width=` spells it.
    pub const DEFAULT_WIDTH_NAME: &'static str = "4";
    /// [`BvhConfig::WIDTHS`] as `bvh:width=` spells them.
    pub const WIDTH_NAMES: [&'static str; 3] = ["2", "4", "8"];
    /// `bvh:isa=` values: `auto` ([`Isa::auto`]) and every [`Isa`].
    pub const ISA_NAMES: [&'static str; 4] = [
        "auto",
        Isa::Avx512.name(),
        Isa::Avx2.name(),
        Isa::Baseline.name(),
    ];

    /// The instruction set `bvh:isa=` names: `None` for `auto`.
    pub fn isa_named(name: &str) -> Option<Isa> {
        Isa::ALL.into_iter().find(|isa| isa.name() == name)
    }
}

impl Default for BvhConfig {
    fn default() -> Self {
        Self {
            builder: BvhBuilder::Binned,
            bins: Self::DEFAULT_BINS,
            leaf: Self::auto_leaf(Self::DEFAULT_WIDTH),
            min_leaf: Self::auto_leaf(Self::DEFAULT_WIDTH),
            width: Self::DEFAULT_WIDTH,
            isa: None,
            quantized: false,
            bounds: BoundKind::Aabb,
        }
    }
}

/// The traversal form of a [`Bvh`].
#[derive(Clone, Debug)]
enum Form {
    /// [`LinearNode`]s in sibling pairs written depth first (an interior node's children
    /// at `offset` and `offset + 1`); `depth` is that of the deepest leaf, the root at 0.
    Binary { pairs: Vec<NodePair>, depth: u32 },
    /// 4-wide nodes.
    Wide4(WideForm<WideNode<4>, 4>),
    /// 8-wide nodes.
    Wide8(WideForm<WideNode<8>, 8>),
    /// Quantized 4-wide nodes.
    Quant4(WideForm<QuantNode<4>, 4>),
    /// Quantized 8-wide nodes.
    Quant8(WideForm<QuantNode<8>, 8>),
    /// The binary form's tree with oriented boxes.
    Obb(BoundedForm<Obb>),
    /// The binary form's tree with 14-DOPs.
    Dop14(BoundedForm<Dop14>),
}

/// A [`Form`] as the code outside a query reads it.
enum View<'a> {
    Binary { pairs: &'a [NodePair], depth: u32 },
    Wide(&'a dyn WideTree),
    Bounded(&'a dyn BoundedTree),
}

/// A wide traversal form of nodes `N`.
#[derive(Clone, Debug)]
struct WideForm<N, const W: usize> {
    /// Nodes, the root first.
    nodes: Vec<N>,
    /// Wide nodes on the longest path.
    depth: u32,
    /// The leaves' triangles in blocks, in id-list order.
    blocks: Blocks,
}

impl<const W: usize> WideForm<WideNode<W>, W> {
    fn new(tree: &build::BuildTree, prims: &PrimitiveSet) -> Self {
        // The collapse is one walk down the tree; the blocks are made on the pool
        // meanwhile, so a second thread is not idle while the first collapses.
        let (wide, blocks) = rayon::join(
            || wide::collapse::<W>(tree),
            || Blocks::new(&tree.prim_ids, prims),
        );
        Self {
            nodes: wide.nodes,
            depth: wide.depth,
            blocks,
        }
    }

    /// The same tree with every node quantized.
    fn quantized(self) -> WideForm<QuantNode<W>, W> {
        WideForm {
            nodes: self.nodes.par_iter().map(QuantNode::new).collect(),
            depth: self.depth,
            blocks: self.blocks,
        }
    }
}

/// What a [`Bvh`] asks of its wide form outside a query, the same for every node type and
/// width, so it is asked through one [`View::Wide`] rather than once per form.
trait WideTree {
    /// Wide nodes on the longest path.
    fn depth(&self) -> u32;
    /// The leaves' triangles in blocks.
    fn blocks(&self) -> &Blocks;
    /// Interior nodes and leaf lanes.
    fn node_counts(&self) -> (u64, u64);
    /// Bytes of the nodes and the blocks.
    fn bytes(&self) -> usize;
    /// Cost under the shared scoring function, each node costing one box test per lane.
    fn sah_cost(&self) -> Option<f64>;
}

impl<N: LaneNode<W>, const W: usize> WideTree for WideForm<N, W> {
    fn depth(&self) -> u32 {
        self.depth
    }

    fn blocks(&self) -> &Blocks {
        &self.blocks
    }

    fn node_counts(&self) -> (u64, u64) {
        let leaves = self
            .nodes
            .iter()
            .map(|n| {
                n.children().count[..n.children().len as usize]
                    .iter()
                    .filter(|&&c| c > 0)
                    .count()
            })
            .sum::<usize>();
        (self.nodes.len() as u64, leaves as u64)
    }

    fn bytes(&self) -> usize {
        std::mem::size_of_val(self.nodes.as_slice()) + self.blocks.bytes()
    }

    fn sah_cost(&self) -> Option<f64> {
        let root = self.nodes.first()?.bounds();
        let interior = self.nodes.iter().map(|n| SahNode::Interior {
            area: n.bounds().surface_area() as f64,
            boxes: u32::from(n.children().len),
        });
        let leaves = self.nodes.iter().flat_map(|n| {
            (0..n.children().len as usize)
                .filter(|&i| n.children().count[i] > 0)
                .map(|i| SahNode::Leaf {
                    area: n.lane_bounds(i).surface_area() as f64,
                    prims: n.children().count[i] as usize,
                })
        });
        Some(tree_cost(
            root.surface_area() as f64,
            interior.chain(leaves),
            SahConstants::SCORING,
        ))
    }
}

/// What a [`Bvh`] asks of a binary form with other bounds outside a query, the same for
/// every kind of bound.
trait BoundedTree {
    /// Depth of the deepest leaf.
    fn depth(&self) -> u32;
    /// Interior nodes and leaves.
    fn node_counts(&self) -> (u64, u64);
    /// Bytes of the nodes.
    fn bytes(&self) -> usize;
    /// Cost under the shared scoring function with each node's own bound's area, where
    /// the kind has one.
    fn sah_cost(&self) -> Option<f64>;
}

impl<B: Bound> BoundedTree for BoundedForm<B> {
    fn depth(&self) -> u32 {
        self.depth
    }

    fn node_counts(&self) -> (u64, u64) {
        let leaves = self.nodes().filter(|n| n.is_leaf()).count() as u64;
        (self.nodes().count() as u64 - leaves, leaves)
    }

    fn bytes(&self) -> usize {
        std::mem::size_of_val(self.pairs.as_slice())
    }

    fn sah_cost(&self) -> Option<f64> {
        let root = self.pairs.first()?.0[0].bound.area()?;
        let mut nodes = Vec::new();
        for n in self.nodes() {
            let area = n.bound.area()? as f64;
            nodes.push(if n.is_leaf() {
                SahNode::Leaf {
                    area,
                    prims: n.count as usize,
                }
            } else {
                SahNode::Interior { area, boxes: 2 }
            });
        }
        Some(tree_cost(root as f64, nodes, SahConstants::SCORING))
    }
}

impl<N: LaneNode<W>, const W: usize> WideForm<N, W> {
    #[inline(always)]
    fn walk<'a>(&'a self, prim_ids: &'a [u32]) -> WideWalk<'a, N, W> {
        WideWalk {
            nodes: &self.nodes,
            prim_ids,
            blocks: &self.blocks,
        }
    }
}

/// A BVH over a [`PrimitiveSet`] in traversal form, and the primitive ids of the
/// leaves, each primitive exactly once.
#[derive(Clone, Debug)]
pub struct Bvh<'p> {
    prims: &'p PrimitiveSet,
    form: Form,
    prim_ids: Vec<u32>,
    config: BvhConfig,
    /// The instruction set every query runs with.
    simd: Simd,
}

impl<'p> Bvh<'p> {
    /// Builds over `prims` with `config`, or says why not: an instruction set this CPU
    /// lacks.
    pub fn try_build(prims: &'p PrimitiveSet, config: BvhConfig) -> Result<Self, String> {
        let simd = match config.isa {
            None => Simd::auto(),
            Some(isa) => Simd::new(isa).ok_or_else(|| {
                let available: Vec<_> = Isa::available().iter().map(|i| i.name()).collect();
                format!(
                    "isa={}: this CPU lacks it (it has: {})",
                    isa.name(),
                    available.join(", ")
                )
            })?,
        };
        if config.builder == BvhBuilder::Binned && !BvhConfig::BINS.contains(&config.bins) {
            return Err(format!(
                "bins={}: not in {}..={}",
                config.bins,
                BvhConfig::BINS.start(),
                BvhConfig::BINS.end()
            ));
        }
        if config.width != 2 && config.bounds != BoundKind::Aabb {
            return Err(format!(
                "bounds={}: oriented boxes and 14-DOPs are binary nodes (width=2), not width={}",
                config.bounds.name(),
                config.width
            ));
        }
        let tree = build::build(prims, &config);
        let form = match config.width {
            2 if !config.quantized => {
                let flat = flatten::flatten(&tree);
                match config.bounds {
                    BoundKind::Aabb => Form::Binary {
                        pairs: flat.pairs,
                        depth: flat.depth,
                    },
                    BoundKind::Obb => Form::Obb(BoundedForm::new(&flat, &tree.prim_ids, prims)),
                    BoundKind::Dop14 => Form::Dop14(BoundedForm::new(&flat, &tree.prim_ids, prims)),
                }
            }
            2 => return Err("quantized=on: quantized nodes are wide (width=4 or 8)".into()),
            4 if config.quantized => Form::Quant4(WideForm::new(&tree, prims).quantized()),
            8 if config.quantized => Form::Quant8(WideForm::new(&tree, prims).quantized()),
            4 => Form::Wide4(WideForm::new(&tree, prims)),
            8 => Form::Wide8(WideForm::new(&tree, prims)),
            w => return Err(format!("width={w}: not one of 2, 4, 8")),
        };
        Ok(Self {
            prims,
            form,
            prim_ids: tree.prim_ids,
            config,
            simd,
        })
    }

    /// This tree over `prims`, a set with the same ids whose primitives have moved (an
    /// animation's instances placed anew): the topology kept and every box recomputed
    /// from the leaves up (a refit; Wald, Boulos & Shirley 2007, "Ray tracing deformable
    /// scenes using dynamic bounding volume hierarchies"), one pass over the nodes
    /// instead of a build, tracing worse the further the motion strays from the tree it
    /// was built for. The binary form with boxes refits; the others say they do not.
    pub fn refitted<'q>(&self, prims: &'q PrimitiveSet) -> Result<Bvh<'q>, String> {
        if prims.len() != self.prims.len() {
            return Err(format!(
                "refit over {} primitives of a tree built over {}",
                prims.len(),
                self.prims.len()
            ));
        }
        let Form::Binary { pairs, depth } = &self.form else {
            return Err("only the binary form with boxes (width=2, bounds=aabb) refits".into());
        };
        let mut pairs = pairs.clone();
        // Children always follow their parent (`flatten`), so a reverse walk meets them
        // first. Slot 1 is the root's padding sibling.
        for index in (0..2 * pairs.len()).rev().filter(|&i| i != 1) {
            let node = pairs[index / 2].0[index % 2];
            let bounds = if node.is_leaf() {
                let ids = &self.prim_ids[node.offset as usize..][..node.count as usize];
                ids.iter()
                    .map(|&id| prims.prim_bounds(id))
                    .fold(raylab_geom::Aabb::EMPTY, raylab_geom::Aabb::union)
            } else {
                let first = node.offset as usize;
                let [a, b] = &pairs[first / 2].0;
                a.bounds.union(b.bounds)
            };
            pairs[index / 2].0[index % 2].bounds = bounds;
        }
        Ok(Bvh {
            prims,
            form: Form::Binary {
                pairs,
                depth: *depth,
            },
            prim_ids: self.prim_ids.clone(),
            config: self.config,
            simd: self.simd,
        })
    }

    /// Builds over `prims` with `config`, whose instruction set (if any) this CPU has.
    pub fn build(prims: &'p PrimitiveSet, config: BvhConfig) -> Self {
        Self::try_build(prims, config).unwrap_or_else(|e| panic!("bvh: {e}"))
    }

    /// The instruction set the queries run with.
    pub fn isa(&self) -> Isa {
        self.simd.isa()
    }

    /// The parameters it was built with.
    pub fn config(&self) -> BvhConfig {
        self.config
    }

    /// The form outside a query: the binary one, or a wide one whichever its node type.
    fn view(&self) -> View<'_> {
        match &self.form {
            Form::Binary { pairs, depth } => View::Binary {
                pairs,
                depth: *depth,
            },
            Form::Wide4(f) => View::Wide(f),
            Form::Wide8(f) => View::Wide(f),
            Form::Quant4(f) => View::Wide(f),
            Form::Quant8(f) => View::Wide(f),
            Form::Obb(f) => View::Bounded(f),
            Form::Dop14(f) => View::Bounded(f),
        }
    }

    /// The binary form's sibling pairs of boxes; empty for the other forms.
    pub fn pairs(&self) -> &[NodePair] {
        match self.view() {
            View::Binary { pairs, .. } => pairs,
            View::Wide(_) | View::Bounded(_) => &[],
        }
    }

    /// A wide form's leaf triangles in blocks; `None` for the binary forms.
    pub fn blocks(&self) -> Option<&Blocks> {
        match self.view() {
            View::Binary { .. } | View::Bounded(_) => None,
            View::Wide(wide) => Some(wide.blocks()),
        }
    }

    /// Node `index` of the binary form (0 is the root).
    #[inline(always)]
    pub fn node(&self, index: usize) -> &LinearNode {
        &self.pairs()[index / 2].0[index % 2]
    }

    /// Every node of the binary form (the root's padding sibling left out).
    pub fn nodes(&self) -> impl Iterator<Item = &LinearNode> {
        self.pairs()
            .iter()
            .flat_map(|p| p.0.iter())
            .enumerate()
            .filter(|(i, _)| *i != 1)
            .map(|(_, n)| n)
    }

    /// Leaf primitive ids, indexed by the leaves' offsets.
    pub fn prim_ids(&self) -> &[u32] {
        &self.prim_ids
    }

    /// Bytes of the traversal form's nodes alone (without a wide form's triangle blocks
    /// or the id list).
    pub fn node_bytes(&self) -> usize {
        match self.view() {
            View::Binary { pairs, .. } => std::mem::size_of_val(pairs),
            View::Wide(wide) => wide.bytes() - wide.blocks().bytes(),
            View::Bounded(form) => form.bytes(),
        }
    }

    /// Depth of the traversal form: of the deepest leaf (root at 0) in the binary form,
    /// wide nodes on the longest path in the wide forms.
    pub fn depth(&self) -> u32 {
        match self.view() {
            View::Binary { depth, .. } => depth,
            View::Wide(wide) => wide.depth(),
            View::Bounded(form) => form.depth(),
        }
    }

    /// Interior nodes and leaves of the traversal form.
    fn node_counts(&self) -> (u64, u64) {
        match self.view() {
            View::Wide(wide) => return wide.node_counts(),
            View::Bounded(form) => return form.node_counts(),
            View::Binary { .. } => {}
        }
        let leaves = self.nodes().filter(|n| n.is_leaf()).count() as u64;
        (self.nodes().count() as u64 - leaves, leaves)
    }

    /// The traversal form's cost under the shared scoring function: a node that a ray
    /// visits costs one box test per child, as the traversal counts it, so the binary
    /// and wide forms of one build compare.
    fn sah_cost(&self) -> Option<f64> {
        match self.view() {
            View::Wide(wide) => return wide.sah_cost(),
            View::Bounded(form) => return form.sah_cost(),
            View::Binary { .. } => {}
        }
        let root = self.pairs().first()?.0[0];
        let nodes = self.nodes().map(|n| {
            let area = n.bounds.surface_area() as f64;
            if n.is_leaf() {
                SahNode::Leaf {
                    area,
                    prims: n.count as usize,
                }
            } else {
                SahNode::Interior { area, boxes: 2 }
            }
        });
        Some(tree_cost(
            root.bounds.surface_area() as f64,
            nodes,
            SahConstants::SCORING,
        ))
    }

    /// The form's walk picked once per query (the walks are monomorphised over the
    /// forms), run under the tree's instruction set.
    #[inline(always)]
    fn with_walk<R, U: WalkUser<R>>(&self, user: U) -> R {
        self.simd.run(Query {
            bvh: self,
            user,
            output: PhantomData,
        })
    }
}

/// One query over a [`Bvh`], as a [`Job`] for its instruction set.
struct Query<'b, 'p, U, R> {
    bvh: &'b Bvh<'p>,
    user: U,
    output: PhantomData<R>,
}

impl<U: WalkUser<R>, R> Job for Query<'_, '_, U, R> {
    type Output = R;

    #[inline(always)]
    fn run(self) -> R {
        let (run, prim_ids) = (self.user, self.bvh.prim_ids.as_slice());
        match &self.bvh.form {
            Form::Binary { pairs, .. } => run.run(&BinaryWalk { pairs, prim_ids }),
            Form::Obb(f) => run.run(&BinaryWalk {
                pairs: &f.pairs,
                prim_ids,
            }),
            Form::Dop14(f) => run.run(&BinaryWalk {
                pairs: &f.pairs,
                prim_ids,
            }),
            Form::Wide4(f) => run.run(&f.walk(prim_ids)),
            Form::Wide8(f) => run.run(&f.walk(prim_ids)),
            Form::Quant4(f) => run.run(&f.walk(prim_ids)),
            Form::Quant8(f) => run.run(&f.walk(prim_ids)),
        }
    }
}

/// A query over whichever [`traverse::BvhWalk`] the tree has.
trait WalkUser<R> {
    fn run<W: traverse::BvhWalk>(self, walk: &W) -> R;
}

/// [`Accelerator::closest_hit`] as a [`WalkUser`].
struct Closest<'a, S> {
    prims: &'a PrimitiveSet,
    ray: &'a Ray,
    stats: &'a mut S,
}

impl<S: Stats> WalkUser<Option<Hit>> for Closest<'_, S> {
    #[inline(always)]
    fn run<W: traverse::BvhWalk>(self, walk: &W) -> Option<Hit> {
        traverse::closest(self.prims, walk, self.ray, self.stats)
    }
}

/// [`Accelerator::for_each_hit`] as a [`WalkUser`].
struct Each<'a, S, F> {
    prims: &'a PrimitiveSet,
    ray: &'a Ray,
    stats: &'a mut S,
    f: F,
}

impl<S: Stats, F: FnMut(Hit) -> ControlFlow<()>> WalkUser<ControlFlow<()>> for Each<'_, S, F> {
    #[inline(always)]
    fn run<W: traverse::BvhWalk>(self, walk: &W) -> ControlFlow<()> {
        traverse::each(self.prims, walk, self.ray, self.stats, self.f)
    }
}

impl Accelerator for Bvh<'_> {
    fn prims(&self) -> &PrimitiveSet {
        self.prims
    }

    #[inline]
    fn closest_hit<S: Stats>(&self, ray: &Ray, stats: &mut S) -> Option<Hit> {
        self.with_walk(Closest {
            prims: self.prims,
            ray,
            stats,
        })
    }

    #[inline]
    fn for_each_hit<S: Stats, F: FnMut(Hit) -> ControlFlow<()>>(
        &self,
        ray: &Ray,
        stats: &mut S,
        f: F,
    ) -> ControlFlow<()> {
        self.with_walk(Each {
            prims: self.prims,
            ray,
            stats,
            f,
        })
    }

    fn info(&self) -> BuildInfo {
        let (nodes, leaves) = self.node_counts();
        BuildInfo {
            nodes,
            leaves,
            prim_refs: self.prim_ids.len() as u64,
            max_depth: self.depth(),
            bytes: (std::mem::size_of::<Self>()
                + self.node_bytes()
                + self.blocks().map_or(0, Blocks::bytes)
                + std::mem::size_of_val(self.prim_ids.as_slice())) as u64,
            build_time: Duration::ZERO,
            sah_cost: self.sah_cost(),
            isa: Some(self.isa()),
            // Every builder but the full sweep recurses with rayon::join (build.rs).
            parallel_build: self.config.builder != BvhBuilder::Sweep,
        }
    }
}

#[cfg(test)]
mod tests;
