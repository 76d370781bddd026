//! Naming a structure and its parameters: `naive`, `grid:lambda=4`, `kd-sah:ct=1,ci=1.5`.
//!
//! A config is a registry [`Entry`] with a value for each of its parameters, read from
//! `name[:k=v,k=v]` against the entry's [`ParamSpec`]s: every key must be one the entry
//! declares (pbrt's rule that unused parameters are an error), every value within its
//! declared range, and every parameter left out takes its declared default. So the
//! parser, the error messages and the canonical form in the CSV's `params` column all
//! follow from the entry alone.

use crate::params::{ParamError, Params};
use crate::registry::{Entry, ParamKind, ParamSpec, Registry};
use std::fmt;

/// The value of one parameter, of its spec's [`ParamKind`].
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    /// [`ParamKind::Int`], or a number given to [`ParamKind::IntOrAuto`].
    Int(i64),
    /// `auto` given to [`ParamKind::IntOrAuto`].
    Auto,
    /// [`ParamKind::Float`].
    Float(f32),
    /// [`ParamKind::Switch`].
    Switch(bool),
    /// [`ParamKind::Choice`]: one of its names; a [`ParamKind::Structure`]'s default
    /// (a structure with its own defaults).
    Choice(&'static str),
    /// [`ParamKind::Structure`]: a structure with its parameters.
    Structure(Box<AccelConfig>),
    /// A parameter that does not apply to this config (see [`ParamSpec::only_when`]).
    Unused,
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Int(v) => write!(f, "{v}"),
            ParamValue::Auto => f.write_str("auto"),
            ParamValue::Float(v) => write!(f, "{v}"),
            ParamValue::Switch(on) => f.write_str(if *on { "on" } else { "off" }),
            ParamValue::Choice(name) => f.write_str(name),
            ParamValue::Structure(c) => f.write_str(&c.level_label()),
            ParamValue::Unused => Ok(()),
        }
    }
}

/// A structure and its build parameters: what `--accel` and a spec's `structures` name.
#[derive(Clone, Debug)]
pub struct AccelConfig {
    entry: Entry,
    /// One value per parameter of `entry`, in its order.
    values: Vec<ParamValue>,
}

impl PartialEq for AccelConfig {
    /// Entries are compared by name: two registrations of one name cannot coexist.
    fn eq(&self, other: &Self) -> bool {
        self.entry.name == other.entry.name && self.values == other.values
    }
}

/// An accelerator name or parameter that could not be understood.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ConfigError {
    /// The structure is not registered.
    #[error("unknown structure '{name}' (valid: {valid}, or all){hint}")]
    UnknownStructure {
        name: String,
        /// Comma-separated registered names.
        valid: String,
        /// How to get a structure that is registered only behind a cargo feature, or
        /// empty.
        hint: String,
    },
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error("no structure given")]
    Empty,
}

impl AccelConfig {
    /// Every structure of the built-in registry with its defaults (see [`Registry::all`]).
    pub fn all() -> Vec<AccelConfig> {
        Registry::builtin().all()
    }

    /// [`AccelConfig::all`] and the alternative traversal forms of the built-in
    /// structures (see [`Registry::all_forms`]).
    pub fn all_forms() -> Vec<AccelConfig> {
        Registry::builtin().all_forms()
    }

    /// The naive structure: the reference every other is compared with.
    pub fn naive() -> AccelConfig {
        Self::parse("naive").expect("naive is registered")
    }

    /// Parses one `name[:k=v,k=v]` against the built-in registry.
    pub fn parse(text: &str) -> Result<AccelConfig, ConfigError> {
        Registry::builtin().parse(text)
    }

    /// Parses a comma-separated list against the built-in registry (see
    /// [`Registry::parse_list`]).
    pub fn parse_list(text: &str) -> Result<Vec<AccelConfig>, ConfigError> {
        Registry::builtin().parse_list(text)
    }

    /// Reads `text`, the part after the colon, against `entry`'s parameters.
    pub(crate) fn from_params(entry: Entry, text: &str) -> Result<AccelConfig, ConfigError> {
        let mut params = Params::parse(entry.name, text, ',')?;
        let mut values: Vec<ParamValue> = Vec::with_capacity(entry.params.len());
        for spec in entry.params {
            let applies = spec.only_when.is_none_or(|(key, wanted)| {
                entry
                    .params
                    .iter()
                    .position(|s| s.key == key)
                    .is_some_and(|i| i < values.len() && values[i].to_string() == wanted)
            });
            let value = params.get_with(spec.key, None, |s| {
                if applies {
                    spec.kind.parse(s).map(Some)
                } else {
                    let (key, wanted) = spec.only_when.expect("applies unless only_when says");
                    Err(format!("only {key}={wanted} uses {}", spec.key))
                }
            })?;
            values.push(match value {
                Some(v) => v,
                None if applies => spec.default_value(),
                None => ParamValue::Unused,
            });
        }
        params.finish()?;
        Ok(AccelConfig { entry, values })
    }

    /// The registry entry it was parsed against.
    pub fn entry(&self) -> &Entry {
        &self.entry
    }

    /// The structure's registered name.
    pub fn name(&self) -> &'static str {
        self.entry.name
    }

    /// Whether this is the reference structure, which the runners time on a sample.
    pub fn is_naive(&self) -> bool {
        self.entry.name == "naive"
    }

    /// Whether this is a two-level structure, whose levels are parameters.
    pub fn is_two_level(&self) -> bool {
        self.entry.name == crate::registry::TWO_LEVEL
    }

    /// False for a structure that answers with its own kernels (Embree), whose answers
    /// are compared by primitive ids; see [`crate::Accelerator::own_kernels`].
    pub fn own_kernels(&self) -> bool {
        self.entry.own_kernels
    }

    /// The parameters in canonical `k=v,k=v` form, every parameter that applies spelled
    /// out (empty for structures without any), for the CSV's `params` column; it parses
    /// back to the same config.
    pub fn params_string(&self) -> String {
        self.entry
            .params
            .iter()
            .zip(&self.values)
            .filter(|(_, v)| **v != ParamValue::Unused)
            .map(|(s, v)| format!("{}={v}", s.key))
            .collect::<Vec<_>>()
            .join(",")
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

    fn value(&self, key: &str) -> &ParamValue {
        let i = self
            .entry
            .params
            .iter()
            .position(|s| s.key == key)
            .unwrap_or_else(|| panic!("{} declares no parameter '{key}'", self.entry.name));
        &self.values[i]
    }

    /// How a structure parameter prints: the name, then only the parameters that differ
    /// from their defaults, each after a `/` (`kd-sah/ci=1.5`), so that a level inside
    /// another structure's parameter list stays readable and parses back.
    fn level_label(&self) -> String {
        let mut out = self.name().to_owned();
        for (spec, v) in self.entry.params.iter().zip(&self.values) {
            if *v != ParamValue::Unused && *v != spec.default_value() {
                out.push_str(&format!("/{}={v}", spec.key));
            }
        }
        out
    }

    /// A structure parameter (a level of a two-level structure).
    pub fn structure(&self, key: &str) -> AccelConfig {
        match self.value(key) {
            ParamValue::Structure(c) => (**c).clone(),
            v => panic!(
                "{}: parameter '{key}' is {v:?}, not a structure",
                self.name()
            ),
        }
    }

    /// An integer parameter (its declared range was checked when parsing). Panics when
    /// the entry declares no such integer: a programming error in its build function.
    pub fn int(&self, key: &str) -> i64 {
        match *self.value(key) {
            ParamValue::Int(v) => v,
            ref v => panic!(
                "{}: parameter '{key}' is {v:?}, not an integer",
                self.name()
            ),
        }
    }

    /// An integer-or-`auto` parameter: `None` for `auto`.
    pub fn int_or_auto(&self, key: &str) -> Option<i64> {
        match *self.value(key) {
            ParamValue::Int(v) => Some(v),
            ParamValue::Auto => None,
            ref v => panic!("{}: parameter '{key}' is {v:?}, not int|auto", self.name()),
        }
    }

    pub fn float(&self, key: &str) -> f32 {
        match *self.value(key) {
            ParamValue::Float(v) => v,
            ref v => panic!("{}: parameter '{key}' is {v:?}, not a float", self.name()),
        }
    }

    pub fn switch(&self, key: &str) -> bool {
        match *self.value(key) {
            ParamValue::Switch(v) => v,
            ref v => panic!("{}: parameter '{key}' is {v:?}, not on|off", self.name()),
        }
    }

    /// A choice parameter: the chosen name, one of those its spec lists.
    pub fn choice(&self, key: &str) -> &'static str {
        match *self.value(key) {
            ParamValue::Choice(v) => v,
            ref v => panic!("{}: parameter '{key}' is {v:?}, not a choice", self.name()),
        }
    }
}

impl fmt::Display for AccelConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.label())
    }
}

impl ParamKind {
    /// Parses one value, or says why it is refused.
    fn parse(&self, s: &str) -> Result<ParamValue, String> {
        match *self {
            ParamKind::Int { min, max } => {
                let v: i64 = s.parse().map_err(|e| format!("{e}"))?;
                if (min..=max).contains(&v) {
                    Ok(ParamValue::Int(v))
                } else if max == i64::MAX {
                    Err(format!("must be >= {min}"))
                } else {
                    Err(format!("must be in {min}..={max}"))
                }
            }
            ParamKind::IntOrAuto { min, max } => {
                if s == "auto" {
                    return Ok(ParamValue::Auto);
                }
                let v: i64 = s
                    .parse()
                    .map_err(|e| format!("{e}; expected an integer or 'auto'"))?;
                if (min..=max).contains(&v) {
                    Ok(ParamValue::Int(v))
                } else {
                    Err(format!("must be in {min}..={max}, or auto"))
                }
            }
            ParamKind::Float { min, max, min_open } => {
                let v: f32 = s.parse().map_err(|e| format!("{e}"))?;
                let above = if min_open { v > min } else { v >= min };
                if v.is_finite() && above && v <= max {
                    Ok(ParamValue::Float(v))
                } else if max == f32::MAX {
                    Err(format!(
                        "must be finite and {} {min}",
                        if min_open { ">" } else { ">=" }
                    ))
                } else {
                    Err(format!(
                        "must be in {}{min}, {max}]",
                        if min_open { "(" } else { "[" }
                    ))
                }
            }
            ParamKind::Switch => match s {
                "on" | "true" => Ok(ParamValue::Switch(true)),
                "off" | "false" => Ok(ParamValue::Switch(false)),
                _ => Err("expected on or off".into()),
            },
            ParamKind::Choice(names) => names
                .iter()
                .find(|n| **n == s)
                .map(|n| ParamValue::Choice(n))
                .ok_or_else(|| format!("valid: {}", names.join(", "))),
            ParamKind::Structure => {
                // `kd-sah/ci=1.5/ct=1` is `kd-sah:ci=1.5,ct=1`: the separators of a
                // whole `--accel` list cannot appear inside one of its parameters.
                let text = s.replacen('/', ":", 1).replace('/', ",");
                let config = Registry::builtin()
                    .parse(&text)
                    .map_err(|e| e.to_string())?;
                if config
                    .entry
                    .params
                    .iter()
                    .any(|p| matches!(p.kind, ParamKind::Structure))
                {
                    return Err(format!(
                        "{} cannot be a level: instances inside objects nest by themselves",
                        config.name()
                    ));
                }
                Ok(ParamValue::Structure(Box::new(config)))
            }
        }
    }
}

impl ParamSpec {
    /// The value a config takes when the key is not given: the declared default, with a
    /// structure's name (the only default a `static` can hold) made the structure.
    pub fn default_value(&self) -> ParamValue {
        match (&self.kind, &self.default) {
            (ParamKind::Structure, ParamValue::Choice(name)) => self
                .kind
                .parse(name)
                .expect("a structure default names a registered structure"),
            (_, v) => v.clone(),
        }
    }

    /// The range or choices in words, for `raylab scenes`-style listings and errors.
    pub fn describe(&self) -> String {
        let range = match self.kind {
            ParamKind::Int { min, max } if max == i64::MAX => format!(">= {min}"),
            ParamKind::Int { min, max } => format!("{min}..={max}"),
            ParamKind::IntOrAuto { min, max } => format!("{min}..={max} or auto"),
            ParamKind::Float { min, max, min_open } => {
                let lo = if min_open { "(" } else { "[" };
                if max == f32::MAX {
                    format!("{lo}{min}, inf)")
                } else {
                    format!("{lo}{min}, {max}]")
                }
            }
            ParamKind::Switch => "on|off".into(),
            ParamKind::Choice(names) => names.join("|"),
            ParamKind::Structure => "a structure, parameters after '/'".into(),
        };
        format!("{}={} ({range})", self.key, self.default)
    }
}
