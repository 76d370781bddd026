//! Naming a structure and its parameters: `naive`, `grid:lambda=4`, `kd-sah:ct=1,ci=1.5`.

use crate::bvh::{BvhConfig, SplitRule};
use crate::kdtree::{KdLimits, KdSahParams};
use crate::obvhs::{ObvhsConfig, Preset};
use crate::params::{ParamError, Params};
use crate::{grid, octree};
use serde::{Deserialize, Serialize};

/// A structure and its build parameters. Parsed from CLI strings with
/// [`AccelConfig::parse_list`] and from experiment specs with serde.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "structure", rename_all = "kebab-case", deny_unknown_fields)]
pub enum AccelConfig {
    /// Every primitive against every ray: the reference all others must match.
    Naive,
    /// The uniform grid with the 3D-DDA ([`crate::grid`]).
    Grid {
        /// Cells per primitive λ of the density rule (> 0).
        #[serde(default = "grid::default_lambda")]
        lambda: f32,
        /// Skip primitives already tested for the ray in an earlier cell.
        #[serde(default = "grid::default_mailbox")]
        mailbox: bool,
    },
    /// The octree with the parametric traversal ([`crate::octree`]).
    Octree {
        /// Depth limit (at most [`octree::MAX_DEPTH`]).
        #[serde(default = "octree::default_max_depth")]
        max_depth: u32,
        /// A node with more primitives than this is subdivided (>= 1).
        #[serde(default = "octree::default_leaf")]
        leaf: usize,
    },
    /// k-d tree split at the spatial middle of the longest axis.
    KdMidpoint(KdLimits),
    /// k-d tree split at the object median of the longest axis.
    KdMedian(KdLimits),
    /// k-d tree split by the SAH over perfect splits, built in O(N log N).
    KdSah(KdSahParams),
    /// Our binary BVH.
    Bvh(BvhConfig),
    /// obvhs's compressed 8-wide BVH (the external baseline).
    ObvhsCwbvh(ObvhsConfig),
    /// obvhs's binary BVH.
    ObvhsBvh2(ObvhsConfig),
    /// Embree 3, with its own kernels (cargo feature `embree`; not in [`AccelConfig::all`]).
    #[cfg(feature = "embree")]
    Embree(crate::embree::EmbreeConfig),
}

/// The registered structures: name and one-line description, in `all` order.
pub const STRUCTURES: &[(&str, &str)] = &[
    (
        "naive",
        "every primitive tested against every ray (the reference)",
    ),
    (
        "grid",
        "uniform grid, density rule, 3D-DDA (Amanatides & Woo 1987)",
    ),
    (
        "octree",
        "octree, parametric traversal (Revelles, Ureña & Lastra 2000)",
    ),
    (
        "kd-midpoint",
        "k-d tree, spatial middle of the longest axis (max_depth, leaf)",
    ),
    (
        "kd-median",
        "k-d tree, object median of the longest axis (max_depth, leaf)",
    ),
    (
        "kd-sah",
        "k-d tree, SAH over perfect splits, O(N log N) (ct, ci, empty_bonus, max_depth, leaf)",
    ),
    (
        "bvh",
        "our BVH, binary build, 4-wide traversal: builder=binned|sweep|median|midpoint, bins=2..256 (binned), leaf=1..255, width=4|2 (2: pbrt-v4's binary nodes)",
    ),
    (
        "obvhs-cwbvh",
        "obvhs 0.4 compressed 8-wide BVH, PLOC-built: preset=fastest|very_fast|fast|medium|slow|very_slow",
    ),
    (
        "obvhs-bvh2",
        "obvhs 0.4 binary BVH, PLOC-built: preset=fastest|very_fast|fast|medium|slow|very_slow",
    ),
];

/// Structures compiled in by a cargo feature: they parse by name but are not in
/// [`AccelConfig::all`], because they answer with other kernels than ours.
pub const OPTIONAL: &[(&str, &str)] = &[
    #[cfg(feature = "embree")]
    (
        "embree",
        "Embree 3.13 with its own kernels, compared by primitive ids: quality=low|medium|high, threads=0..256 (build threads; 0 all)",
    ),
];

/// An accelerator name or parameter that could not be understood.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ConfigError {
    /// The structure is not registered.
    #[error("unknown structure '{name}' (valid: {valid}, or all)")]
    UnknownStructure {
        /// The name given.
        name: String,
        /// Comma-separated registered names.
        valid: String,
    },
    /// A parameter problem.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// An empty list.
    #[error("no structure given")]
    Empty,
}

impl AccelConfig {
    /// Every registered structure with its defaults.
    pub fn all() -> Vec<AccelConfig> {
        STRUCTURES
            .iter()
            .map(|(name, _)| Self::parse(name).expect("registered names parse"))
            .collect()
    }

    /// [`AccelConfig::all`] and, after it, the alternative traversal forms of a
    /// registered structure (the binary `bvh:width=2`): what the conformance suite
    /// checks, so that every form a user can pick is proven to give naive's answers.
    pub fn all_forms() -> Vec<AccelConfig> {
        let mut out = Self::all();
        out.extend(
            BvhConfig::WIDTHS
                .into_iter()
                .filter(|&w| w != BvhConfig::DEFAULT_WIDTH)
                .map(|width| {
                    AccelConfig::Bvh(BvhConfig {
                        width,
                        ..BvhConfig::default()
                    })
                }),
        );
        out
    }

    /// Parses one `name[:k=v,k=v]`.
    pub fn parse(text: &str) -> Result<AccelConfig, ConfigError> {
        let (name, params) = text.trim().split_once(':').unwrap_or((text.trim(), ""));
        let mut params = Params::parse(name, params, ',')?;
        let config = match name {
            "naive" => AccelConfig::Naive,
            "grid" => grid::config(&mut params)?,
            "octree" => octree::config(&mut params)?,
            "kd-midpoint" => AccelConfig::KdMidpoint(KdLimits::from_params(&mut params)?),
            "kd-median" => AccelConfig::KdMedian(KdLimits::from_params(&mut params)?),
            "kd-sah" => AccelConfig::KdSah(KdSahParams::from_params(&mut params)?),
            "bvh" => AccelConfig::Bvh(parse_bvh(&mut params)?),
            "obvhs-cwbvh" => AccelConfig::ObvhsCwbvh(parse_obvhs(&mut params)?),
            "obvhs-bvh2" => AccelConfig::ObvhsBvh2(parse_obvhs(&mut params)?),
            #[cfg(feature = "embree")]
            "embree" => AccelConfig::Embree(parse_embree(&mut params)?),
            _ => {
                return Err(ConfigError::UnknownStructure {
                    name: name.into(),
                    valid: STRUCTURES
                        .iter()
                        .chain(OPTIONAL)
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
        };
        params.finish()?;
        Ok(config)
    }

    /// Parses a comma-separated list such as `naive,kd-sah:ct=1,ci=1.5,grid`, or `all`.
    /// A piece with `=` and no `:` continues the previous structure's parameters.
    pub fn parse_list(text: &str) -> Result<Vec<AccelConfig>, ConfigError> {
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
                out.extend(Self::all());
            } else {
                out.push(Self::parse(&spec)?);
            }
        }
        Ok(out)
    }

    /// False for a structure that answers with its own kernels (Embree), whose answers
    /// are compared by primitive ids; see [`crate::Accelerator::own_kernels`].
    pub fn own_kernels(&self) -> bool {
        match self {
            #[cfg(feature = "embree")]
            AccelConfig::Embree(_) => false,
            _ => true,
        }
    }

    /// The structure's registered name.
    pub fn name(&self) -> &'static str {
        match self {
            AccelConfig::Naive => "naive",
            AccelConfig::Grid { .. } => "grid",
            AccelConfig::Octree { .. } => "octree",
            AccelConfig::KdMidpoint(_) => "kd-midpoint",
            AccelConfig::KdMedian(_) => "kd-median",
            AccelConfig::KdSah(_) => "kd-sah",
            AccelConfig::Bvh(_) => "bvh",
            AccelConfig::ObvhsCwbvh(_) => "obvhs-cwbvh",
            AccelConfig::ObvhsBvh2(_) => "obvhs-bvh2",
            #[cfg(feature = "embree")]
            AccelConfig::Embree(_) => "embree",
        }
    }

    /// The parameters in canonical `k=v,k=v` form, every parameter spelled out (empty
    /// for structures without any), for the CSV's `params` column.
    pub fn params_string(&self) -> String {
        match self {
            AccelConfig::Naive => String::new(),
            AccelConfig::Grid { lambda, mailbox } => grid::params_string(*lambda, *mailbox),
            AccelConfig::Octree { max_depth, leaf } => octree::params_string(*max_depth, *leaf),
            AccelConfig::KdMidpoint(p) | AccelConfig::KdMedian(p) => p.params_string(),
            AccelConfig::KdSah(p) => p.params_string(),
            AccelConfig::Bvh(c) => match c.builder {
                SplitRule::Binned => format!(
                    "builder=binned,bins={},leaf={},width={}",
                    c.bins, c.leaf, c.width
                ),
                rule => format!("builder={},leaf={},width={}", rule.name(), c.leaf, c.width),
            },
            AccelConfig::ObvhsCwbvh(c) | AccelConfig::ObvhsBvh2(c) => {
                format!("preset={}", c.preset.name())
            }
            #[cfg(feature = "embree")]
            AccelConfig::Embree(c) => {
                format!("quality={},threads={}", c.quality.name(), c.threads)
            }
        }
    }

    /// `name` or `name:params`, which parses back to the same config.
    pub fn label(&self) -> String {
        let p = self.params_string();
        if p.is_empty() {
            self.name().to_owned()
        } else {
            format!("{}:{p}", self.name())
        }
    }
}

/// An integer parameter restricted to `range`.
fn get_in(
    params: &mut Params,
    key: &'static str,
    default: u32,
    range: std::ops::RangeInclusive<u32>,
) -> Result<u32, ParamError> {
    params.get_with(key, default, |s| {
        let v: u32 = s.parse().map_err(|e| format!("{e}"))?;
        if range.contains(&v) {
            Ok(v)
        } else {
            Err(format!("must be in {}..={}", range.start(), range.end()))
        }
    })
}

/// `bvh:builder=...,bins=...,leaf=...,width=...`.
fn parse_bvh(params: &mut Params) -> Result<BvhConfig, ParamError> {
    let names = || {
        SplitRule::ALL
            .iter()
            .map(|r| r.name())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let builder = params.get_with("builder", SplitRule::Binned, |s| {
        SplitRule::ALL
            .into_iter()
            .find(|r| r.name() == s)
            .ok_or_else(|| format!("valid: {}", names()))
    })?;
    let bins = params.get_with("bins", None, |s| {
        if builder != SplitRule::Binned {
            return Err(format!(
                "only builder=binned uses bins, not builder={}",
                builder.name()
            ));
        }
        let v: u32 = s.parse().map_err(|e| format!("{e}"))?;
        if BvhConfig::BINS.contains(&v) {
            Ok(Some(v))
        } else {
            Err(format!(
                "must be in {}..={}",
                BvhConfig::BINS.start(),
                BvhConfig::BINS.end()
            ))
        }
    })?;
    let leaf = get_in(params, "leaf", BvhConfig::DEFAULT_LEAF, BvhConfig::LEAF)?;
    let width = params.get_with("width", BvhConfig::DEFAULT_WIDTH, |s| {
        s.parse()
            .ok()
            .filter(|w| BvhConfig::WIDTHS.contains(w))
            .ok_or_else(|| "valid: 2, 4".to_string())
    })?;
    Ok(BvhConfig {
        builder,
        bins: bins.unwrap_or(BvhConfig::DEFAULT_BINS),
        leaf,
        width,
    })
}

/// `embree:quality=...,threads=...`.
#[cfg(feature = "embree")]
fn parse_embree(params: &mut Params) -> Result<crate::embree::EmbreeConfig, ParamError> {
    use crate::embree::{EmbreeConfig, EmbreeQuality};
    let default = EmbreeConfig::default();
    let quality = params.get_with("quality", default.quality, |s| {
        EmbreeQuality::ALL
            .into_iter()
            .find(|q| q.name() == s)
            .ok_or_else(|| "valid: low, medium, high".to_string())
    })?;
    let threads = get_in(params, "threads", default.threads, 0..=256)?;
    Ok(EmbreeConfig { quality, threads })
}

/// `obvhs-*:preset=...`.
fn parse_obvhs(params: &mut Params) -> Result<ObvhsConfig, ParamError> {
    let preset = params.get_with("preset", ObvhsConfig::default().preset, |s| {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Preset::ALL.iter().map(|p| p.name()).collect();
                format!("valid: {}", names.join(", "))
            })
    })?;
    Ok(ObvhsConfig { preset })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_lists_and_all() {
        assert_eq!(AccelConfig::parse("naive").unwrap(), AccelConfig::Naive);
        assert_eq!(AccelConfig::parse_list("all").unwrap(), AccelConfig::all());
        assert_eq!(AccelConfig::parse_list("naive, naive").unwrap().len(), 2);
        for c in AccelConfig::all() {
            assert_eq!(
                AccelConfig::parse(&c.label()).unwrap(),
                c,
                "label round-trips"
            );
        }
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
    }

    #[test]
    fn bvh_and_obvhs_parameters_parse_and_print_canonically() {
        assert_eq!(
            AccelConfig::parse("bvh").unwrap(),
            AccelConfig::Bvh(BvhConfig::default())
        );
        let c = AccelConfig::parse("bvh:bins=32,leaf=2").unwrap();
        assert_eq!(c.label(), "bvh:builder=binned,bins=32,leaf=2,width=4");
        let c = AccelConfig::parse("bvh:builder=sweep,width=2").unwrap();
        assert_eq!(c.params_string(), "builder=sweep,leaf=4,width=2");
        assert_eq!(
            AccelConfig::parse("obvhs-cwbvh").unwrap().label(),
            "obvhs-cwbvh:preset=medium"
        );
        let list =
            AccelConfig::parse_list("bvh:builder=median,leaf=1,obvhs-bvh2:preset=fastest").unwrap();
        assert_eq!(list.len(), 2);
        assert_eq!(list[1].label(), "obvhs-bvh2:preset=fastest");
        for builder in ["binned", "sweep", "median", "midpoint"] {
            for (leaf, width) in [(1, 2), (8, 4)] {
                let c =
                    AccelConfig::parse(&format!("bvh:builder={builder},leaf={leaf},width={width}"))
                        .unwrap();
                assert_eq!(AccelConfig::parse(&c.label()).unwrap(), c);
            }
        }
        for preset in Preset::ALL {
            for name in ["obvhs-cwbvh", "obvhs-bvh2"] {
                let c = AccelConfig::parse(&format!("{name}:preset={}", preset.name())).unwrap();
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
        assert!(bad("bvh:builder=sah").contains("binned, sweep, median, midpoint"));
        assert!(bad("bvh:builder=sweep,bins=8").contains("only builder=binned"));
        assert!(bad("bvh:width=8").contains("valid: 2, 4"));
        let forms: Vec<_> = AccelConfig::all_forms().iter().map(|c| c.label()).collect();
        assert_eq!(forms.len(), AccelConfig::all().len() + 1);
        assert_eq!(
            forms.last().unwrap(),
            "bvh:builder=binned,bins=16,leaf=4,width=2"
        );
        assert!(bad("obvhs-cwbvh:preset=quick").contains("very_slow"));
        let e = AccelConfig::parse("bvh:lef=2").unwrap_err().to_string();
        assert_eq!(
            e,
            "bvh: unknown parameter 'lef' (valid: builder, bins, leaf, width)"
        );
    }

    #[test]
    fn serde_form_is_tagged_by_structure() {
        let c: AccelConfig = serde_json_like("naive");
        assert_eq!(c, AccelConfig::Naive);
    }

    fn serde_json_like(name: &str) -> AccelConfig {
        use serde::de::IntoDeserializer;
        use serde::de::value::{Error, MapDeserializer};
        let map = MapDeserializer::<_, Error>::new([("structure", name)].into_iter());
        AccelConfig::deserialize(map.into_deserializer()).unwrap()
    }
}
