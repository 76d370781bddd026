//! Experiment specs: TOML files listing experiments, and the default suite built in.

use anyhow::{Context, Result, bail};
use raylab_accel::AccelConfig;
use raylab_scene::RayKind;
use serde::{Deserialize, Serialize};

/// The suite `raylab run` runs when given no spec (the README's main command).
pub const DEFAULT_SPEC: &str = include_str!("../specs/default.toml");

use crate::args::{MAX_RAYS, MAX_REPEATS};

/// Timing processes per cell of a `--quick` run: with 3, the interval over them uses
/// Student's t of 2 degrees of freedom (4.30), where 5 give 2.78.
pub const QUICK_BLOCKS: usize = 3;

/// The most timing processes an experiment may ask for.
const MAX_BLOCKS: usize = 100;
/// Frames an animation may have.
const MAX_FRAMES: usize = 10_000;
use crate::provenance::SpecIdentity;

/// A suite of experiments.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Name; results go to `results/<suite>/`.
    pub suite: String,
    /// Seed of every scene parameter `{seed}` and ray set.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// The experiments, in run order.
    #[serde(rename = "experiment")]
    pub experiments: Vec<Experiment>,
}

/// What an experiment measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// Build time, trace time, work and memory against scene size.
    Scaling,
    /// Every scene × structure × ray kind.
    Scenes,
    /// Sweeps of structure parameters.
    Params,
    /// Predicted SAH cost against measured cost.
    SahVsMeasured,
    /// Time per ray/triangle test against the errors of each triangle kernel, on rays
    /// aimed where kernels fail, near and far from the origin.
    KernelPrecision,
    /// Secondary-ray time against the errors of each origin offset: self-hits, missed
    /// contacts and tunnelling.
    OffsetEpsilon,
    /// Render time against image error over the termination criteria (depth limit and
    /// strength cut-off).
    RenderTermination,
    /// Render time with and without the renderer's skip rules.
    Ablation,
    /// Build and trace time against the number of threads: speed-up and efficiency.
    Threads,
    /// Instances moving over frames: rebuilding or refitting the top level over them, or
    /// flattening the scene, and the trace time after each.
    Animation,
    /// The binary BVH with each kind of node bound (boxes, oriented boxes, 14-DOPs) over
    /// the same tree: work, memory, build and trace time against the boxes'.
    Bounds,
}

impl Kind {
    /// The name in specs, CSV files and the report.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Scaling => "scaling",
            Kind::Scenes => "scenes",
            Kind::Params => "params",
            Kind::SahVsMeasured => "sah-vs-measured",
            Kind::KernelPrecision => "kernel-precision",
            Kind::OffsetEpsilon => "offset-epsilon",
            Kind::RenderTermination => "render-termination",
            Kind::Ablation => "ablation",
            Kind::Threads => "threads",
            Kind::Animation => "animation",
            Kind::Bounds => "bounds",
        }
    }
}

/// One experiment of a suite.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    /// What it measures.
    pub kind: Kind,
    /// File stem of its CSV (default: the kind's name).
    pub name: Option<String>,
    /// Scene names; for `scaling` each contains `{n}`, replaced by every size.
    pub scenes: Vec<String>,
    /// Sizes substituted for `{n}` (scaling only).
    #[serde(default)]
    pub sizes: Vec<u64>,
    /// Structures, each a list as `--accel` takes (`all`, `kd-sah:ct=1,ci=2`).
    #[serde(default = "all_structures")]
    pub structures: Vec<String>,
    /// Ray kinds.
    #[serde(default = "all_kinds")]
    pub ray_kinds: Vec<RayKind>,
    /// Rays per set.
    #[serde(default = "default_rays")]
    pub rays: usize,
    /// Width and height of renders (render experiments only).
    #[serde(default = "default_image_size")]
    pub image_size: [u32; 2],
    /// The fewest timed repeats (after one warm-up); at least
    /// [`crate::timing::MIN_REPEATS`] are made for trace timings, so that the median's
    /// interval reaches 95%, and more until it is within ±3% or `cell_seconds` is spent.
    #[serde(default = "default_repeats")]
    pub repeats: usize,
    /// Once the fewest repeats are done, no new round of repeats starts after this many
    /// seconds in one cell (scene × ray kind × threads).
    #[serde(default = "default_cell_seconds")]
    pub cell_seconds: f64,
    /// The structure every row's paired ratio (`rel_median`) is taken against.
    #[serde(default = "default_rel_to")]
    pub rel_to: String,
    /// Ray/primitive tests the naive structure may make per timed pass: beyond it, naive
    /// is timed on a prefix of the rays (the `sample` column).
    #[serde(default = "default_naive_tests")]
    pub naive_tests: u64,
    /// Thread counts, for the builds as well as the tracing. When omitted (or empty): 1;
    /// for a `threads` experiment every count from 1 to the cores this process may use,
    /// so that the same spec scales further on a bigger machine; for
    /// `render-termination` those cores, since its renders trace in parallel tiles and
    /// the study is of termination, not of scaling.
    #[serde(default)]
    pub threads: Vec<usize>,
    /// Processes each cell is timed in, one after another (structure experiments): the
    /// intervals are taken over them, as wide as processes disagree (`crate::timing`).
    #[serde(default = "default_blocks")]
    pub blocks: usize,
    /// Rays a timed pass traces at least: a smaller set is traced in laps up to it, so
    /// that a pass outlasts what the previous structure left in caches and predictors.
    #[serde(default = "default_pass_rays")]
    pub pass_rays: usize,
    /// Rounds each block times at least (structure experiments): 3 by default, so that
    /// every block has a median and a range of its own; 1 or 2 leave the spread to the
    /// blocks and the pooled passes, for specs too large to repeat more.
    #[serde(default = "default_block_rounds")]
    pub block_rounds: usize,
    /// Frames of an `animation` (at least 1).
    #[serde(default = "default_frames", skip_serializing_if = "is_default_frames")]
    pub frames: usize,
    /// How far an `animation`'s instances move by its last frame, in spacings of the
    /// instances (the scene's extent over the square root of their count).
    #[serde(default = "default_motion", skip_serializing_if = "is_default_motion")]
    pub motion: f32,
}

fn default_frames() -> usize {
    8
}
fn is_default_frames(n: &usize) -> bool {
    *n == default_frames()
}
fn default_motion() -> f32 {
    1.0
}
fn is_default_motion(m: &f32) -> bool {
    *m == default_motion()
}
fn default_seed() -> u64 {
    1
}
fn all_structures() -> Vec<String> {
    vec!["all".into()]
}
fn all_kinds() -> Vec<RayKind> {
    RayKind::ALL.to_vec()
}
fn default_rays() -> usize {
    10_000
}
fn default_image_size() -> [u32; 2] {
    [320, 240]
}
fn default_repeats() -> usize {
    5
}
fn default_cell_seconds() -> f64 {
    3.0
}
fn default_rel_to() -> String {
    "bvh".into()
}
fn default_blocks() -> usize {
    crate::timing::BLOCKS
}
fn default_pass_rays() -> usize {
    crate::timing::MIN_PASS_RAYS
}
/// Rounds each timing block makes at least, unless an experiment says otherwise
/// (`block_rounds`): three give every block a median and a range of its own.
pub const BLOCK_ROUNDS: usize = 3;

fn default_block_rounds() -> usize {
    BLOCK_ROUNDS
}
fn default_naive_tests() -> u64 {
    crate::measure::NAIVE_TIMED_TESTS
}
/// The thread counts of an experiment that gives none.
fn default_threads(kind: Kind) -> Vec<usize> {
    let cores = || std::thread::available_parallelism().map_or(1, |n| n.get());
    match kind {
        Kind::Threads => (1..=cores()).collect(),
        Kind::RenderTermination => vec![cores().min(raylab_render::RenderOptions::MAX_THREADS)],
        _ => vec![1],
    }
}

impl Experiment {
    /// File stem of the experiment's CSV and plots.
    pub fn stem(&self) -> String {
        self.name
            .clone()
            .unwrap_or_else(|| self.kind.name().to_owned())
    }

    /// The structures, parsed.
    pub fn configs(&self) -> Result<Vec<AccelConfig>> {
        let mut out = Vec::new();
        for s in &self.structures {
            out.extend(AccelConfig::parse_list(s)?);
        }
        Ok(out)
    }

    /// The scene names to run, with `{n}` and `{seed}` substituted: every scene but the
    /// real meshes not fetched on this machine ([`Experiment::skipped_scenes`]).
    pub fn scene_names(&self, seed: u64) -> Vec<String> {
        let mut names = self.all_scene_names(seed);
        names.retain(|n| raylab_datasets::not_fetched(n).is_none());
        names
    }

    /// The scenes this machine cannot run without a download, each with the reason,
    /// which says how to fetch it.
    pub fn skipped_scenes(&self, seed: u64) -> Vec<(String, String)> {
        self.all_scene_names(seed)
            .into_iter()
            .filter_map(|n| {
                let why = raylab_datasets::not_fetched(&n)?;
                Some((n, why.to_string()))
            })
            .collect()
    }

    fn all_scene_names(&self, seed: u64) -> Vec<String> {
        let with_seed = |s: &str| s.replace("{seed}", &seed.to_string());
        if self.kind == Kind::Scaling {
            self.sizes
                .iter()
                .flat_map(|n| {
                    self.scenes
                        .iter()
                        .map(move |s| with_seed(&s.replace("{n}", &n.to_string())))
                })
                .collect()
        } else {
            self.scenes.iter().map(|s| with_seed(s)).collect()
        }
    }

    /// The same experiment shrunk for `--quick`: a tenth of the rays (at least 500), at
    /// most 3 repeats and 3 timing processes, sizes up to 100k, renders at half size, the
    /// first thread count only (a `threads` experiment keeps its first and last). Its
    /// intervals are wider for the fewer processes. The rays per pass stay as they are:
    /// with a tenth of them a pass on a fast CPU lasts a fraction of a millisecond, and
    /// two quick runs then disagreed on many more of their paired ratios.
    pub fn quick(&self) -> Self {
        let mut q = self.clone();
        q.image_size = self.image_size.map(|s| (s / 2).max(1));
        q.rays = (self.rays / 10).max(500).min(self.rays);
        q.repeats = self.repeats.min(3);
        q.blocks = self.blocks.min(QUICK_BLOCKS);
        q.cell_seconds = self.cell_seconds.min(1.5);
        q.naive_tests = self.naive_tests / 10;
        q.sizes.retain(|&n| n <= 100_000);
        // A thread-scaling experiment keeps its ends, so that it still scales.
        if self.kind == Kind::Threads && self.threads.len() > 1 {
            q.threads = vec![self.threads[0], self.threads[self.threads.len() - 1]];
        } else {
            q.threads.truncate(1);
        }
        q
    }
}

impl Spec {
    /// Parses and checks a spec; `origin` names it in errors (a path, or "the default suite").
    pub fn parse(text: &str, origin: &str) -> Result<Self> {
        // toml's own Display draws a multi-line caret diagram; errors here are one line.
        let spec: Spec = toml::from_str(text).map_err(|e| {
            let line = e.span().map_or(0, |s| {
                text[..s.start.min(text.len())].matches('\n').count() + 1
            });
            anyhow::anyhow!("{origin}:{line}: invalid spec: {}", e.message())
        })?;
        let mut spec = spec;
        for e in &mut spec.experiments {
            if e.threads.is_empty() {
                e.threads = default_threads(e.kind);
            }
        }
        spec.check()
            .with_context(|| format!("{origin}: invalid spec"))?;
        Ok(spec)
    }

    /// What identifies this spec run as `experiments` (its own, or their `--quick`
    /// forms): the fingerprint of the suite, seed and experiments in canonical JSON.
    pub fn identity(&self, experiments: &[Experiment], quick: bool) -> SpecIdentity {
        let canonical = serde_json::to_vec(&(&self.suite, self.seed, experiments))
            .expect("a spec is plain data and serialises");
        SpecIdentity {
            suite: self.suite.clone(),
            fingerprint: crate::shard::fingerprint(&canonical),
            quick,
        }
    }

    fn check(&self) -> Result<()> {
        if self.suite.is_empty() || self.suite.contains(['/', '\\']) {
            bail!("suite: '{}' must be a plain non-empty name", self.suite);
        }
        if self.experiments.is_empty() {
            bail!("no [[experiment]] given");
        }
        for (i, e) in self.experiments.iter().enumerate() {
            let at = format!("experiment {} ({})", i + 1, e.kind.name());
            e.configs().with_context(|| format!("{at}: structures"))?;
            if e.scenes.is_empty() {
                bail!("{at}: scenes: none given");
            }
            if e.rays == 0 || e.repeats == 0 {
                bail!("{at}: rays and repeats must be at least 1");
            }
            if e.rays as u64 > MAX_RAYS {
                bail!(
                    "{at}: rays: {} is more than the limit of {MAX_RAYS}",
                    e.rays
                );
            }
            if e.repeats as u64 > MAX_REPEATS {
                bail!(
                    "{at}: repeats: {} is more than the limit of {MAX_REPEATS}",
                    e.repeats
                );
            }
            let max_prims = raylab_datasets::MAX_PRIMS;
            if let Some(n) = e.sizes.iter().find(|&&n| n == 0 || n > max_prims) {
                bail!("{at}: sizes: {n} is not in 1..={max_prims}, the generators' limit");
            }
            if e.threads.is_empty() || e.threads.contains(&0) {
                bail!("{at}: threads: give one or more counts of at least 1");
            }
            if e.ray_kinds.is_empty() {
                bail!("{at}: ray_kinds: none given");
            }
            if e.blocks == 0 || e.blocks > MAX_BLOCKS {
                bail!("{at}: blocks: {} is not in 1..={MAX_BLOCKS}", e.blocks);
            }
            if e.block_rounds == 0 || e.block_rounds as u64 > MAX_REPEATS {
                bail!(
                    "{at}: block_rounds: {} is not in 1..={MAX_REPEATS}",
                    e.block_rounds
                );
            }
            if e.pass_rays == 0 || e.pass_rays as u64 > MAX_RAYS {
                bail!("{at}: pass_rays: {} is not in 1..={MAX_RAYS}", e.pass_rays);
            }
            if e.frames == 0 || e.frames > MAX_FRAMES {
                bail!("{at}: frames: {} is not in 1..={MAX_FRAMES}", e.frames);
            }
            if !(e.motion.is_finite() && e.motion >= 0.0) {
                bail!("{at}: motion: must be a finite number of spacings >= 0");
            }
            if !(e.cell_seconds.is_finite() && e.cell_seconds >= 0.0) {
                bail!("{at}: cell_seconds: must be a finite number of seconds >= 0");
            }
            AccelConfig::parse(&e.rel_to).with_context(|| format!("{at}: rel_to"))?;
            if e.kind == Kind::Bounds && e.structures != all_structures() {
                bail!(
                    "{at}: structures: a bounds experiment builds its own (bvh:width=2 with each bound)"
                );
            }
            match e.kind {
                Kind::Scaling => {
                    if e.sizes.is_empty() {
                        bail!("{at}: sizes: a scaling experiment needs sizes");
                    }
                    if let Some(s) = e.scenes.iter().find(|s| !s.contains("{n}")) {
                        bail!("{at}: scene '{s}' has no {{n}} for the sizes to replace");
                    }
                }
                _ if !e.sizes.is_empty() => {
                    bail!("{at}: sizes: only scaling experiments take sizes")
                }
                _ => {}
            }
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// An experiment of `kind` on no scenes with every field at a small test value, for
    /// tests that call a measuring function directly.
    pub(crate) fn experiment(kind: Kind) -> Experiment {
        Experiment {
            kind,
            name: None,
            scenes: vec![],
            sizes: vec![],
            structures: vec!["naive".into()],
            ray_kinds: vec![],
            rays: 1000,
            image_size: [64, 48],
            repeats: 1,
            cell_seconds: 0.0,
            rel_to: "bvh".into(),
            naive_tests: 1_000_000,
            threads: vec![1],
            blocks: 1,
            pass_rays: 1,
            block_rounds: 1,
            frames: default_frames(),
            motion: default_motion(),
        }
    }

    #[test]
    fn the_default_suite_parses() {
        let spec = Spec::parse(DEFAULT_SPEC, "the default suite").unwrap();
        assert_eq!(spec.suite, "default");
        assert!(spec.experiments.iter().any(|e| e.kind == Kind::Scaling));
        // Renders of the termination study trace on every core unless the spec says.
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let renders = spec
            .experiments
            .iter()
            .find(|e| e.kind == Kind::RenderTermination);
        assert_eq!(renders.unwrap().threads, [cores]);
    }

    #[test]
    fn the_committed_specs_parse_and_name_built_in_scenes_that_resolve() {
        for (file, text) in [
            ("study.toml", include_str!("../specs/study.toml")),
            ("errors.toml", include_str!("../specs/errors.toml")),
        ] {
            let spec = Spec::parse(text, file).unwrap();
            for e in &spec.experiments {
                for scene in e.scenes.iter().filter(|s| s.starts_with("builtin:")) {
                    let name = scene.replace("{seed}", "1").replace("{n}", "1000");
                    assert!(raylab_datasets::resolve(&name).is_ok(), "{file}: {name}");
                }
            }
        }
    }

    #[test]
    fn unknown_keys_name_the_key_and_the_file() {
        let text = "suite = \"x\"\n[[experiment]]\nkind = \"scenes\"\nscenes = [\"builtin:spheres\"]\nrepeets = 3\n";
        let e = format!("{:#}", Spec::parse(text, "my.toml").unwrap_err());
        assert!(e.starts_with("my.toml:5: ") && e.contains("repeets"), "{e}");
        let e = format!(
            "{:#}",
            Spec::parse("suite = \"x\"\nexperiment = []\n", "a.toml").unwrap_err()
        );
        assert!(e.contains("no [[experiment]]"), "{e}");
        let bad_kind =
            "suite = \"x\"\n[[experiment]]\nkind = \"astrology\"\nscenes = [\"builtin:spheres\"]\n";
        let e = format!("{:#}", Spec::parse(bad_kind, "b.toml").unwrap_err());
        assert!(e.contains("astrology") && e.contains("b.toml"), "{e}");
        let bad_accel = "suite = \"x\"\n[[experiment]]\nkind = \"scenes\"\nscenes = [\"builtin:spheres\"]\nstructures = [\"octtree\"]\n";
        let e = format!("{:#}", Spec::parse(bad_accel, "c.toml").unwrap_err());
        assert!(e.contains("octtree") && e.contains("experiment 1"), "{e}");
    }

    #[test]
    fn the_identity_ignores_layout_and_follows_what_runs() {
        let a =
            "suite = \"x\"\n[[experiment]]\nkind = \"scenes\"\nscenes = [\"builtin:spheres\"]\n";
        let b = format!("# a comment\n{}", a.replace(" = ", "="));
        let id = |text: &str, quick: bool| {
            let spec = Spec::parse(text, "t.toml").unwrap();
            let experiments: Vec<Experiment> = spec
                .experiments
                .iter()
                .map(|e| if quick { e.quick() } else { e.clone() })
                .collect();
            spec.identity(&experiments, quick)
        };
        assert_eq!(id(a, false), id(&b, false));
        assert_ne!(id(a, false).fingerprint, id(a, true).fingerprint);
        let c = a.replace("spheres", "teapot");
        assert_ne!(id(a, false).fingerprint, id(&c, false).fingerprint);
    }

    #[test]
    fn scaling_needs_sizes_and_placeholders_and_quick_shrinks() {
        let no_n = "suite = \"x\"\n[[experiment]]\nkind = \"scaling\"\nscenes = [\"builtin:soup\"]\nsizes = [10]\n";
        assert!(format!("{:#}", Spec::parse(no_n, "d.toml").unwrap_err()).contains("{n}"));
        let ok = "suite = \"x\"\nseed = 9\n[[experiment]]\nkind = \"scaling\"\nscenes = [\"builtin:soup?n={n}&seed={seed}\"]\nsizes = [10, 1000000]\nrays = 20000\n";
        let spec = Spec::parse(ok, "e.toml").unwrap();
        let e = &spec.experiments[0];
        assert_eq!(
            e.scene_names(9),
            vec!["builtin:soup?n=10&seed=9", "builtin:soup?n=1000000&seed=9"]
        );
        let q = e.quick();
        assert_eq!((q.rays, q.repeats, q.sizes.clone()), (2000, 3, vec![10]));
        assert_eq!((e.blocks, e.pass_rays), (5, 20_000));
        assert_eq!((q.blocks, q.pass_rays), (3, 20_000));
        let no_blocks = ok.replace("rays = 20000", "blocks = 0");
        let err = format!("{:#}", Spec::parse(&no_blocks, "f.toml").unwrap_err());
        assert!(err.contains("f.toml") && err.contains("blocks: 0"), "{err}");
        assert_eq!((e.block_rounds, q.block_rounds), (3, 3));
        let no_rounds = ok.replace("rays = 20000", "block_rounds = 0");
        let err = format!("{:#}", Spec::parse(&no_rounds, "g.toml").unwrap_err());
        assert!(
            err.contains("g.toml") && err.contains("block_rounds: 0"),
            "{err}"
        );
    }
}
