//! The registry: one [`Entry`] per structure, the only place a structure is named.
//!
//! An entry gives the structure's name, a one-line summary, its parameters (each with a
//! default and a range or set of choices), the alternative forms the conformance suite
//! must also check, and the function that builds it. From the entries follow the
//! `--accel` parser and its errors ([`Registry::parse_list`]), `all`
//! ([`Registry::all`]), the conformance suite and the property tests (which iterate
//! [`Registry::all_forms`]), the stress suite, and `raylab check`, `bench` and `run`.
//! Adding a structure is writing its module and adding its entry to [`BUILTIN`]; a
//! structure from outside the crate is added with [`Registry::register`] and built as
//! [`AnyAccel::Dyn`].

use crate::any::AnyAccel;
use crate::bvh::{BoundKind, Bvh, BvhBuilder, BvhConfig};
use crate::config::{AccelConfig, ConfigError, ParamValue};
use crate::grid::{self, Grid};
use crate::kdtree::{self, KdLimits, KdSplit, KdTree, SahCosts};
use crate::naive::Naive;
use crate::obvhs::{ObvhsBvh2, ObvhsConfig, ObvhsCwbvh, Preset};
use crate::octree::{self, Octree};
use crate::prims::PrimitiveSet;

/// Builds a structure over a primitive set from its parsed config, or says in one line
/// why it cannot.
pub type BuildFn = for<'p> fn(&AccelConfig, &'p PrimitiveSet) -> Result<AnyAccel<'p>, String>;

/// One registered structure.
#[derive(Clone, Copy, Debug)]
pub struct Entry {
    /// What `--accel` calls it.
    pub name: &'static str,
    /// One line for listings: what it is and whose method it follows.
    pub summary: &'static str,
    /// Its parameters, in the order of its canonical `params` string.
    pub params: &'static [ParamSpec],
    /// Parameter strings of the alternative forms (besides the defaults) that the
    /// conformance suite must check too, because a user can pick them: `["width=2"]`.
    pub forms: &'static [&'static str],
    /// Whether `all` includes it; false for structures that answer with other kernels
    /// than ours (Embree), whose answers cannot be required to equal naive's bits.
    pub in_all: bool,
    /// Whether it answers with raylab's kernels (see [`crate::Accelerator::own_kernels`]).
    pub own_kernels: bool,
    /// Builds it.
    pub build: BuildFn,
}

/// One parameter of an [`Entry`].
#[derive(Clone, Debug)]
pub struct ParamSpec {
    /// The key in `name:key=value`.
    pub key: &'static str,
    /// The value when the key is not given.
    pub default: ParamValue,
    /// Its type and the values it allows.
    pub kind: ParamKind,
    /// `Some((key, value))` when the parameter applies only while another parameter has
    /// that value (`bins` only with `builder=binned`): giving it otherwise is an error,
    /// and it is left out of the canonical form.
    pub only_when: Option<(&'static str, &'static str)>,
}

/// The type of a parameter and the values it allows.
#[derive(Clone, Copy, Debug)]
pub enum ParamKind {
    /// An integer in `min..=max` (`max == i64::MAX` for no upper bound).
    Int {
        /// Least value.
        min: i64,
        /// Greatest value.
        max: i64,
    },
    /// An integer in `min..=max`, or `auto` for a rule that depends on the scene.
    IntOrAuto {
        /// Least value.
        min: i64,
        /// Greatest value.
        max: i64,
    },
    /// A finite float above `min` (or at it, unless `min_open`) and at most `max`
    /// (`f32::MAX` for no upper bound).
    Float {
        /// Lower bound.
        min: f32,
        /// Upper bound.
        max: f32,
        /// Whether `min` itself is excluded.
        min_open: bool,
    },
    /// `on` or `off` (`true` and `false` are accepted too).
    Switch,
    /// One of these names.
    Choice(&'static [&'static str]),
    /// A registered structure with its parameters, written `name/k=v/k=v` (the levels of
    /// `two-level`).
    Structure,
}

/// A set of registered structures: the built-in ones ([`Registry::builtin`]), plus any
/// registered from outside.
#[derive(Clone, Debug)]
pub struct Registry {
    entries: Vec<Entry>,
}

impl Registry {
    /// The structures that ship with raylab, in `all` order.
    pub fn builtin() -> Registry {
        Registry {
            entries: BUILTIN.to_vec(),
        }
    }

    /// Adds `entry` after the others; an entry whose name is taken is refused.
    pub fn register(&mut self, entry: Entry) -> Result<(), String> {
        if self.get(entry.name).is_some() {
            return Err(format!("a structure named '{}' is registered", entry.name));
        }
        self.entries.push(entry);
        Ok(())
    }

    /// Every entry, in registration order.
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    /// The entry called `name`.
    pub fn get(&self, name: &str) -> Option<&Entry> {
        self.entries.iter().find(|e| e.name == name)
    }

    /// Parses one `name[:k=v,k=v]`.
    pub fn parse(&self, text: &str) -> Result<AccelConfig, ConfigError> {
        let (name, params) = text.trim().split_once(':').unwrap_or((text.trim(), ""));
        match self.get(name) {
            Some(entry) => AccelConfig::from_params(*entry, params),
            None => Err(ConfigError::UnknownStructure {
                name: name.into(),
                valid: self
                    .entries
                    .iter()
                    .map(|e| e.name)
                    .collect::<Vec<_>>()
                    .join(", "),
                hint: feature_hint(name),
            }),
        }
    }

    /// Parses a comma-separated list such as `naive,kd-sah:ct=1,ci=1.5,grid`; `all` stands
    /// for [`Registry::all`] and `every` for [`Registry::every`].
    /// A piece with `=` and no `:` continues the previous structure's parameters.
    pub fn parse_list(&self, text: &str) -> Result<Vec<AccelConfig>, ConfigError> {
        let mut specs: Vec<String> = Vec::new();
        for piece in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            match specs.last_mut() {
                Some(last) if piece.contains('=') && !piece.contains(':') => {
                    last.push(',');
                    last.push_str(piece);
                }
                _ => specs.push(piece.to_owned()),
            }
        }
        if specs.is_empty() {
            return Err(ConfigError::Empty);
        }
        let mut out = Vec::new();
        for spec in specs {
            if spec == "all" {
                out.extend(self.all());
            } else if spec == "every" {
                out.extend(self.every());
            } else {
                out.push(self.parse(&spec)?);
            }
        }
        Ok(out)
    }

    /// Every entry that `all` includes, with its defaults.
    pub fn all(&self) -> Vec<AccelConfig> {
        self.entries
            .iter()
            .filter(|e| e.in_all)
            .map(|e| AccelConfig::from_params(*e, "").expect("registered defaults parse"))
            .collect()
    }

    /// Every entry with its defaults: [`Registry::all`], then the structures that answer
    /// with kernels of their own (Embree, when built with its feature), which a
    /// comparison of speed includes and the conformance suite cannot.
    pub fn every(&self) -> Vec<AccelConfig> {
        let mut out = self.all();
        // Two-level is left out: over a scene with instances every structure is built
        // as one, and over one without it would repeat its top level.
        out.extend(
            self.entries
                .iter()
                .filter(|e| !e.in_all && e.name != TWO_LEVEL)
                .map(|e| AccelConfig::from_params(*e, "").expect("registered defaults parse")),
        );
        out
    }

    /// [`Registry::all`] and, after it, every entry's alternative [`Entry::forms`]: what
    /// the conformance suite checks, so that every form a user can pick is proven to
    /// give naive's answers.
    pub fn all_forms(&self) -> Vec<AccelConfig> {
        let mut out = self.all();
        for e in self.entries.iter().filter(|e| e.in_all) {
            out.extend(
                e.forms.iter().map(|form| {
                    AccelConfig::from_params(*e, form).expect("registered forms parse")
                }),
            );
        }
        out
    }
}

/// What to say about a name that is registered only when a cargo feature is on.
fn feature_hint(name: &str) -> String {
    if name == "embree" && !cfg!(feature = "embree") {
        "; embree needs a binary built with the feature: apt-get install libembree-dev, then \
         cargo build --release -p raylab-experiments --features embree"
            .into()
    } else {
        String::new()
    }
}

const LEAF_AT_LEAST_1: ParamKind = ParamKind::Int {
    min: 1,
    max: i64::MAX,
};

/// A leaf size of the BVH, `leaf` or `min_leaf`; `auto` is `BvhConfig::auto_leaf` of the
/// width, `min_leaf`'s capped at `leaf`.
const fn bvh_leaf_size(key: &'static str) -> ParamSpec {
    ParamSpec {
        key,
        default: ParamValue::Auto,
        kind: ParamKind::IntOrAuto {
            min: *BvhConfig::LEAF.start() as i64,
            max: *BvhConfig::LEAF.end() as i64,
        },
        only_when: None,
    }
}

/// The depth limit of the k-d trees.
const KD_MAX_DEPTH: ParamSpec = ParamSpec {
    key: "max_depth",
    default: ParamValue::Auto,
    // The traversal stack holds one entry per level.
    kind: ParamKind::IntOrAuto {
        min: 0,
        max: kdtree::MAX_DEPTH_LIMIT as i64,
    },
    only_when: None,
};

/// The leaf size of the k-d trees.
const KD_LEAF: ParamSpec = ParamSpec {
    key: "leaf",
    default: ParamValue::Int(KdLimits::DEFAULT.leaf as i64),
    kind: LEAF_AT_LEAST_1,
    only_when: None,
};

/// The depth limit and leaf size of the k-d trees.
const KD_LIMITS: [ParamSpec; 2] = [KD_MAX_DEPTH, KD_LEAF];

const KD_COST: ParamKind = ParamKind::Float {
    min: 0.0,
    max: f32::MAX,
    min_open: true,
};

const OBVHS_PRESET: [ParamSpec; 1] = [ParamSpec {
    key: "preset",
    default: ParamValue::Choice(Preset::DEFAULT.name()),
    kind: ParamKind::Choice(&Preset::NAMES),
    only_when: None,
}];

/// The name of the two-level structure.
pub const TWO_LEVEL: &str = "two-level";

/// The structures that ship with raylab, in `all` order.
pub const BUILTIN: &[Entry] = &[
    Entry {
        name: "naive",
        summary: "every primitive tested against every ray (the reference)",
        params: &[],
        forms: &[],
        in_all: true,
        own_kernels: true,
        build: |_, prims| Ok(AnyAccel::Naive(Naive::build(prims))),
    },
    Entry {
        name: "grid",
        summary: "uniform grid, density rule, 3D-DDA (Amanatides & Woo 1987); levels=2 refines dense cells",
        params: &[
            ParamSpec {
                key: "lambda",
                default: ParamValue::Float(grid::DEFAULT_LAMBDA),
                kind: ParamKind::Float {
                    min: 0.0,
                    max: f32::MAX,
                    min_open: true,
                },
                only_when: None,
            },
            ParamSpec {
                key: "mailbox",
                default: ParamValue::Switch(grid::DEFAULT_MAILBOX),
                kind: ParamKind::Switch,
                only_when: None,
            },
            ParamSpec {
                key: "levels",
                default: ParamValue::Int(grid::DEFAULT_LEVELS as i64),
                kind: ParamKind::Int {
                    min: 1,
                    max: grid::MAX_LEVELS as i64,
                },
                only_when: None,
            },
        ],
        forms: &["levels=2"],
        in_all: true,
        own_kernels: true,
        build: |c, prims| {
            Ok(AnyAccel::Grid(Grid::build(
                prims,
                c.float("lambda"),
                c.switch("mailbox"),
                c.int("levels") as u32,
            )))
        },
    },
    Entry {
        name: "octree",
        summary: "octree, parametric traversal (Revelles, Ureña & Lastra 2000)",
        params: &[
            ParamSpec {
                key: "max_depth",
                default: ParamValue::Int(octree::DEFAULT_MAX_DEPTH as i64),
                kind: ParamKind::Int {
                    min: 0,
                    max: octree::MAX_DEPTH as i64,
                },
                only_when: None,
            },
            ParamSpec {
                key: "leaf",
                default: ParamValue::Int(octree::DEFAULT_LEAF as i64),
                kind: LEAF_AT_LEAST_1,
                only_when: None,
            },
        ],
        forms: &[],
        in_all: true,
        own_kernels: true,
        build: |c, prims| {
            Ok(AnyAccel::Octree(Octree::build(
                prims,
                c.int("max_depth") as u32,
                c.int("leaf") as usize,
            )))
        },
    },
    Entry {
        name: "kd-midpoint",
        summary: "k-d tree, spatial middle of the longest axis",
        params: &KD_LIMITS,
        forms: &[],
        in_all: true,
        own_kernels: true,
        build: |c, prims| {
            Ok(AnyAccel::KdTree(KdTree::build(
                prims,
                KdSplit::Midpoint,
                kd_limits(c),
            )))
        },
    },
    Entry {
        name: "kd-median",
        summary: "k-d tree, object median of the longest axis",
        params: &KD_LIMITS,
        forms: &[],
        in_all: true,
        own_kernels: true,
        build: |c, prims| {
            Ok(AnyAccel::KdTree(KdTree::build(
                prims,
                KdSplit::Median,
                kd_limits(c),
            )))
        },
    },
    Entry {
        name: "kd-sah",
        summary: "k-d tree, SAH over perfect splits, O(N log N) (Wald & Havran 2006)",
        params: &[
            ParamSpec {
                key: "ct",
                default: ParamValue::Float(SahCosts::DEFAULT.ct),
                kind: KD_COST,
                only_when: None,
            },
            ParamSpec {
                key: "ci",
                default: ParamValue::Float(SahCosts::DEFAULT.ci),
                kind: KD_COST,
                only_when: None,
            },
            ParamSpec {
                key: "empty_bonus",
                default: ParamValue::Float(SahCosts::DEFAULT.empty_bonus),
                kind: ParamKind::Float {
                    min: 0.0,
                    max: 1.0,
                    min_open: false,
                },
                only_when: None,
            },
            KD_MAX_DEPTH,
            KD_LEAF,
        ],
        forms: &[],
        in_all: true,
        own_kernels: true,
        build: |c, prims| {
            let costs = SahCosts {
                ct: c.float("ct"),
                ci: c.float("ci"),
                empty_bonus: c.float("empty_bonus"),
            };
            if let Some(refusal) = kd_sah_refusal(prims.len()) {
                return Err(refusal);
            }
            Ok(AnyAccel::KdTree(KdTree::build(
                prims,
                KdSplit::Sah(costs),
                kd_limits(c),
            )))
        },
    },
    Entry {
        name: "bvh",
        summary: "our BVH: a binary SAH build traversed as 4-wide nodes, 8-wide (width=8) or pbrt-v4's binary nodes (width=2), exact or quantized to 8 bits (quantized=on), the binary nodes bounded by boxes, PCA-fitted oriented boxes or Kay & Kajiya's 14-DOPs (bounds=aabb|obb|dop14), compiled for AVX2 where the CPU has it or the set isa= names",
        params: &[
            ParamSpec {
                key: "builder",
                default: ParamValue::Choice(BvhBuilder::Binned.name()),
                kind: ParamKind::Choice(&BvhBuilder::NAMES),
                only_when: None,
            },
            ParamSpec {
                key: "bins",
                default: ParamValue::Int(BvhConfig::DEFAULT_BINS as i64),
                kind: ParamKind::Int {
                    min: *BvhConfig::BINS.start() as i64,
                    max: *BvhConfig::BINS.end() as i64,
                },
                only_when: Some(("builder", "binned")),
            },
            bvh_leaf_size("leaf"),
            bvh_leaf_size("min_leaf"),
            ParamSpec {
                key: "width",
                default: ParamValue::Choice(BvhConfig::DEFAULT_WIDTH_NAME),
                kind: ParamKind::Choice(&BvhConfig::WIDTH_NAMES),
                only_when: None,
            },
            ParamSpec {
                key: "isa",
                default: ParamValue::Choice("auto"),
                kind: ParamKind::Choice(&BvhConfig::ISA_NAMES),
                only_when: None,
            },
            ParamSpec {
                key: "quantized",
                default: ParamValue::Switch(false),
                kind: ParamKind::Switch,
                only_when: None,
            },
            // The wide nodes test their lanes' boxes as one vector operation, which other
            // bounds would not keep: only the binary nodes take them.
            ParamSpec {
                key: "bounds",
                default: ParamValue::Choice(BoundKind::Aabb.name()),
                kind: ParamKind::Choice(&BoundKind::NAMES),
                only_when: Some(("width", "2")),
            },
        ],
        forms: &[
            "width=2",
            "width=8",
            "quantized=on",
            "width=8,quantized=on",
            "width=2,bounds=obb",
            "width=2,bounds=dop14",
        ],
        in_all: true,
        own_kernels: true,
        build: |c, prims| Bvh::try_build(prims, bvh_config(c)).map(AnyAccel::Bvh),
    },
    Entry {
        name: "obvhs-cwbvh",
        summary: "obvhs 0.4's compressed 8-wide BVH (Ylitie, Karras & Laine 2017), PLOC-built, traced with our kernels",
        params: &OBVHS_PRESET,
        forms: &[],
        in_all: true,
        own_kernels: true,
        build: |c, prims| ObvhsCwbvh::build(prims, obvhs_config(c)).map(AnyAccel::ObvhsCwbvh),
    },
    Entry {
        name: "obvhs-bvh2",
        summary: "obvhs 0.4's binary BVH, PLOC-built (Meister & Bittner 2018), traced with our kernels",
        params: &OBVHS_PRESET,
        forms: &[],
        in_all: true,
        own_kernels: true,
        build: |c, prims| ObvhsBvh2::build(prims, obvhs_config(c)).map(AnyAccel::ObvhsBvh2),
    },
    #[cfg(feature = "embree")]
    Entry {
        name: "embree",
        summary: "Embree 3.13 with its own kernels, compared with naive by primitive ids",
        params: &[
            ParamSpec {
                key: "quality",
                default: ParamValue::Choice("medium"),
                kind: ParamKind::Choice(&crate::embree::EmbreeQuality::NAMES),
                only_when: None,
            },
            ParamSpec {
                key: "threads",
                default: ParamValue::Int(1),
                // Build threads; 0 lets Embree use every core.
                kind: ParamKind::Int { min: 0, max: 256 },
                only_when: None,
            },
            ParamSpec {
                key: "robust",
                default: ParamValue::Switch(false),
                kind: ParamKind::Switch,
                only_when: None,
            },
        ],
        forms: &[],
        in_all: false,
        own_kernels: false,
        build: |c, prims| {
            let quality = crate::embree::EmbreeQuality::ALL
                .into_iter()
                .find(|q| q.name() == c.choice("quality"))
                .expect("a registered choice");
            let config = crate::embree::EmbreeConfig {
                quality,
                threads: c.int("threads") as u32,
                robust: c.switch("robust"),
            };
            crate::embree::Embree::build(prims, config).map(AnyAccel::Embree)
        },
    },
    Entry {
        name: TWO_LEVEL,
        summary: "a structure over instances and one per object, each from this list (the ray carried into each object's frame)",
        params: &[
            ParamSpec {
                key: "top",
                default: ParamValue::Choice("bvh"),
                kind: ParamKind::Structure,
                only_when: None,
            },
            ParamSpec {
                key: "bottom",
                default: ParamValue::Choice("bvh"),
                kind: ParamKind::Structure,
                only_when: None,
            },
        ],
        forms: &[],
        // Over a set without instances it is its top level alone, and over one with
        // instances every structure is built as one (`AnyAccel::build`).
        in_all: false,
        own_kernels: true,
        build: |c, prims| {
            crate::two_level::TwoLevel::build(prims, &c.structure("top"), &c.structure("bottom"))
                .map(|t| AnyAccel::TwoLevel(Box::new(t)))
        },
    },
];

/// Why `kd-sah` refuses a scene of `len` primitives, if it does: its build packs an id
/// into 30 bits of each event, and [`KdTree::build`] would panic.
fn kd_sah_refusal(len: usize) -> Option<String> {
    (len >= kdtree::SAH_MAX_PRIMS)
        .then(|| format!("kd-sah indexes fewer than 2^30 primitives; the scene has {len}"))
}

/// The build parameters a `bvh` config names, `auto` resolved for its width.
fn bvh_config(c: &AccelConfig) -> BvhConfig {
    let builder = BvhBuilder::ALL
        .into_iter()
        .find(|b| b.name() == c.choice("builder"))
        .expect("a registered choice");
    let bins = if builder == BvhBuilder::Binned {
        c.int("bins") as u32
    } else {
        BvhConfig::DEFAULT_BINS
    };
    let width = c.choice("width").parse().expect("a registered width");
    let bounds = if width == 2 {
        BoundKind::named(c.choice("bounds")).expect("a registered choice")
    } else {
        BoundKind::Aabb
    };
    let auto = BvhConfig::auto_leaf(width);
    let leaf = c.int_or_auto("leaf").map_or(auto, |l| l as u32);
    BvhConfig {
        builder,
        bins,
        leaf,
        min_leaf: c
            .int_or_auto("min_leaf")
            .map_or(auto.min(leaf), |l| l as u32),
        width,
        isa: BvhConfig::isa_named(c.choice("isa")),
        quantized: c.switch("quantized"),
        bounds,
    }
}

fn kd_limits(c: &AccelConfig) -> KdLimits {
    KdLimits {
        max_depth: c.int_or_auto("max_depth").map(|d| d as u32),
        leaf: c.int("leaf") as usize,
    }
}

fn obvhs_config(c: &AccelConfig) -> ObvhsConfig {
    let preset = Preset::ALL
        .into_iter()
        .find(|p| p.name() == c.choice("preset"))
        .expect("a registered choice");
    ObvhsConfig { preset }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ParamError;
    use crate::simd::Isa;

    #[test]
    fn names_lists_and_all() {
        assert_eq!(AccelConfig::parse("naive").unwrap(), AccelConfig::naive());
        assert_eq!(AccelConfig::parse_list("all").unwrap(), AccelConfig::all());
        assert_eq!(AccelConfig::parse_list("naive, naive").unwrap().len(), 2);
        let every: Vec<_> = AccelConfig::parse_list("every")
            .unwrap()
            .iter()
            .map(|c| c.name())
            .collect();
        let mut want: Vec<_> = AccelConfig::all().iter().map(|c| c.name()).collect();
        if cfg!(feature = "embree") {
            want.push("embree");
        }
        assert_eq!(every, want);
        let names: Vec<_> = AccelConfig::all().iter().map(|c| c.name()).collect();
        assert_eq!(
            names,
            [
                "naive",
                "grid",
                "octree",
                "kd-midpoint",
                "kd-median",
                "kd-sah",
                "bvh",
                "obvhs-cwbvh",
                "obvhs-bvh2"
            ]
        );
        for c in AccelConfig::all_forms() {
            assert_eq!(AccelConfig::parse(&c.label()).unwrap(), c, "{c}");
        }
    }

    #[test]
    fn every_default_and_form_is_valid_for_its_kind() {
        for e in BUILTIN {
            for p in e.params {
                // A parameter that applies only with another's value is given with it.
                let base = p
                    .only_when
                    .map_or(String::new(), |(k, v)| format!("{k}={v}"));
                let text = format!("{base},{}={}", p.key, p.default);
                assert_eq!(
                    AccelConfig::from_params(*e, text.trim_start_matches(','))
                        .unwrap_or_else(|err| panic!("{}: {err}", e.name)),
                    AccelConfig::from_params(*e, &base).unwrap(),
                    "{}: default of {} must be in its own range",
                    e.name,
                    p.key
                );
            }
        }
        let forms = AccelConfig::all_forms();
        assert_eq!(forms.len(), AccelConfig::all().len() + 7);
        assert_eq!(
            forms[forms.len() - 6].label(),
            "bvh:builder=binned,bins=16,leaf=auto,min_leaf=auto,width=2,isa=auto,quantized=off,bounds=aabb"
        );
        assert_eq!(
            forms[forms.len() - 3].label(),
            "bvh:builder=binned,bins=16,leaf=auto,min_leaf=auto,width=8,isa=auto,quantized=on"
        );
        assert_eq!(
            forms[forms.len() - 1].label(),
            "bvh:builder=binned,bins=16,leaf=auto,min_leaf=auto,width=2,isa=auto,quantized=off,bounds=dop14"
        );
    }

    #[test]
    fn defaults_are_the_structures_own() {
        let bvh = |text: &str| bvh_config(&AccelConfig::parse(text).unwrap());
        assert_eq!(bvh("bvh"), BvhConfig::default());
        // `auto` follows the width, `min_leaf` is capped at `leaf`, and a number given is
        // taken as it is.
        for (text, leaf, min_leaf) in [
            ("bvh:width=2", 4, 4),
            ("bvh:width=8", 8, 8),
            ("bvh:leaf=2", 2, 2),
            ("bvh:width=2,leaf=16", 16, 4),
            ("bvh:min_leaf=1", 8, 1),
            ("bvh:width=2,leaf=3,min_leaf=6", 3, 6),
        ] {
            let c = bvh(text);
            assert_eq!((c.leaf, c.min_leaf), (leaf, min_leaf), "{text}");
        }
        assert_eq!(
            AccelConfig::parse("obvhs-cwbvh").unwrap().choice("preset"),
            ObvhsConfig::default().preset.name()
        );
        assert_eq!(BvhBuilder::NAMES.map(|n| n.len()), [6, 5, 6, 8]);
        assert_eq!(Preset::NAMES[3], Preset::Medium.name());
    }

    #[test]
    fn errors_list_what_is_valid() {
        let e = AccelConfig::parse("octtree").unwrap_err().to_string();
        assert!(
            e.contains("'octtree'") && e.contains("naive") && e.contains("all"),
            "{e}"
        );
        let e = AccelConfig::parse("naive:leaf=4").unwrap_err().to_string();
        assert_eq!(e, "naive: unknown parameter 'leaf' (valid: none)");
        assert_eq!(
            AccelConfig::parse_list(" , ").unwrap_err(),
            ConfigError::Empty
        );
        if !cfg!(feature = "embree") {
            let e = AccelConfig::parse("embree").unwrap_err().to_string();
            assert!(e.contains("--features embree"), "{e}");
        }
    }

    #[test]
    fn bvh_and_obvhs_parameters_parse_and_print_canonically() {
        let c = AccelConfig::parse("bvh:bins=32,leaf=2").unwrap();
        assert_eq!(
            c.label(),
            "bvh:builder=binned,bins=32,leaf=2,min_leaf=auto,width=4,isa=auto,quantized=off"
        );
        let c = AccelConfig::parse("bvh:builder=sweep,width=2,isa=avx2").unwrap();
        assert_eq!(
            c.params_string(),
            "builder=sweep,leaf=auto,min_leaf=auto,width=2,isa=avx2,quantized=off,bounds=aabb"
        );
        let c = AccelConfig::parse("bvh:width=2,bounds=obb").unwrap();
        assert_eq!(AccelConfig::parse(&c.label()).unwrap(), c);
        assert_eq!(
            AccelConfig::parse("obvhs-cwbvh").unwrap().label(),
            "obvhs-cwbvh:preset=medium"
        );
        let list =
            AccelConfig::parse_list("bvh:builder=median,leaf=1,obvhs-bvh2:preset=fastest").unwrap();
        assert_eq!(list.len(), 2);
        assert_eq!(list[1].label(), "obvhs-bvh2:preset=fastest");
        for builder in BvhBuilder::NAMES {
            for (leaf, width) in [(1, 2), (8, 4), (2, 8)] {
                let c =
                    AccelConfig::parse(&format!("bvh:builder={builder},leaf={leaf},width={width}"))
                        .unwrap();
                assert_eq!(AccelConfig::parse(&c.label()).unwrap(), c);
            }
        }
        for preset in Preset::NAMES {
            for name in ["obvhs-cwbvh", "obvhs-bvh2"] {
                let c = AccelConfig::parse(&format!("{name}:preset={preset}")).unwrap();
                assert_eq!(AccelConfig::parse(&c.label()).unwrap(), c);
            }
        }
    }

    #[test]
    fn bad_bvh_and_obvhs_values_say_why() {
        let bad = |s: &str| match AccelConfig::parse(s).unwrap_err() {
            ConfigError::Param(ParamError::BadValue { reason, .. }) => reason,
            e => panic!("{s}: {e:?}"),
        };
        assert!(bad("bvh:bins=1").contains("2..=256"));
        assert!(bad("bvh:bins=x").contains("invalid digit"));
        assert!(bad("bvh:leaf=0").contains("1..=255"));
        assert!(bad("bvh:min_leaf=0").contains("1..=255"));
        assert!(bad("bvh:builder=sah").contains("binned, sweep, median, midpoint"));
        assert!(bad("bvh:builder=sweep,bins=8").contains("only builder=binned uses bins"));
        assert!(bad("bvh:width=16").contains("valid: 2, 4, 8"));
        assert!(bad("bvh:isa=avx").contains("valid: auto, avx512, avx2"));
        assert!(bad("bvh:width=2,bounds=kdop").contains("valid: aabb, obb, dop14"));
        for width in [4, 8] {
            let e = bad(&format!("bvh:width={width},bounds=obb"));
            assert!(e.contains("only width=2 uses bounds"), "{e}");
        }
        assert!(bad("obvhs-cwbvh:preset=quick").contains("very_slow"));
        let e = AccelConfig::parse("bvh:lef=2").unwrap_err().to_string();
        assert_eq!(
            e,
            "bvh: unknown parameter 'lef' (valid: builder, bins, leaf, min_leaf, width, isa, quantized, bounds)"
        );
    }

    #[test]
    fn quantized_binary_nodes_are_a_build_error() {
        let prims = PrimitiveSet::new(vec![], vec![]).unwrap();
        let c = AccelConfig::parse("bvh:width=2,quantized=on").unwrap();
        let e = AnyAccel::build(&c, &prims).unwrap_err().to_string();
        assert!(e.contains("quantized") && e.contains("width=4 or 8"), "{e}");
    }

    #[test]
    fn an_instruction_set_the_cpu_lacks_is_a_build_error_that_names_it() {
        let prims = PrimitiveSet::new(vec![], vec![]).unwrap();
        for isa in Isa::ALL {
            let c = AccelConfig::parse(&format!("bvh:width=8,isa={}", isa.name())).unwrap();
            match AnyAccel::build(&c, &prims) {
                Ok(built) => {
                    assert!(Isa::available().contains(&isa));
                    assert_eq!(built.info.isa, Some(isa));
                }
                Err(e) => {
                    assert!(!Isa::available().contains(&isa));
                    let e = e.to_string();
                    assert!(e.contains(isa.name()) && e.contains("lacks"), "{e}");
                }
            }
        }
    }

    #[test]
    fn a_registry_refuses_a_taken_name() {
        let mut r = Registry::builtin();
        let naive = *r.get("naive").unwrap();
        assert!(r.register(naive).unwrap_err().contains("'naive'"));
        let extra = Entry {
            name: "naive-again",
            ..naive
        };
        r.register(extra).unwrap();
        assert_eq!(r.all().len(), AccelConfig::all().len() + 1);
        assert_eq!(r.parse("naive-again").unwrap().name(), "naive-again");
        assert!(AccelConfig::parse("naive-again").is_err());
    }

    /// A scene too large to build is refused with an error, at exactly the size where
    /// the events' 30-bit ids would overflow; one primitive fewer is built.
    #[test]
    fn kd_sah_refuses_a_scene_its_events_cannot_index() {
        assert_eq!(kd_sah_refusal(kdtree::SAH_MAX_PRIMS - 1), None);
        assert_eq!(
            kd_sah_refusal(kdtree::SAH_MAX_PRIMS).as_deref(),
            Some("kd-sah indexes fewer than 2^30 primitives; the scene has 1073741824")
        );
        assert!(kd_sah_refusal(0).is_none());
    }
}
