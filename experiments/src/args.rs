//! What the commands' flags share: one limit and one meaning for `--rays`, `--repeats`
//! and `--threads` everywhere, and the ray kind of `--kind`, checked by clap's value
//! parsers, so a bad value is a usage error naming the flag before any work starts.

use raylab_scene::RayKind;

/// The most rays a ray set may have (`--rays`, a spec's `rays`), so a typo cannot ask for
/// days of work: ray generation sizes images in `u32` pixels, and every set is held in
/// memory with its reference answers.
pub const MAX_RAYS: u64 = 100_000_000;

/// The most repeats (`--repeats`, a spec's `repeats`).
pub const MAX_REPEATS: u64 = 1000;

/// The most worker threads (`--threads`).
pub const MAX_THREADS: u64 = 1024;

/// Parses a count in `1..=max`; a negative or zero value says it must be positive.
fn positive(s: &str, max: u64) -> Result<usize, String> {
    let v: i64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a whole number"))?;
    if v < 1 {
        return Err(format!("{v}: must be positive (1..={max})"));
    }
    if v as u64 > max {
        return Err(format!("{v} is more than the limit of {max}"));
    }
    Ok(v as usize)
}

/// `--rays`.
pub fn rays(s: &str) -> Result<usize, String> {
    positive(s, MAX_RAYS)
}

/// `--repeats`.
pub fn repeats(s: &str) -> Result<usize, String> {
    positive(s, MAX_REPEATS)
}

/// `--threads`: 0 means every core, in every command.
pub fn threads(s: &str) -> Result<usize, String> {
    if s.trim() == "0" {
        return Ok(0);
    }
    positive(s, MAX_THREADS).map_err(|e| format!("{e}, or 0 for every core"))
}

/// `--kind`: one ray kind by name; the error lists the valid ones.
pub fn ray_kind(s: &str) -> Result<RayKind, String> {
    s.trim().parse()
}

/// The worker count `--threads` asks for: `0` is every core this process may use.
pub fn resolve_threads(threads: usize) -> usize {
    if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    }
}

/// The scene `name` resolves to, with every triangle tested by `kernel`.
pub fn resolve_scene(
    name: &str,
    kernel: raylab_geom::TriangleKernel,
) -> anyhow::Result<raylab_scene::Scene> {
    use anyhow::Context;
    let mut scene = raylab_datasets::resolve(name).with_context(|| format!("scene '{name}'"))?;
    scene.prims = scene.prims.with_kernel(kernel);
    Ok(scene)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_are_positive_and_bounded() {
        assert_eq!(rays("2000"), Ok(2000));
        assert!(rays("0").unwrap_err().contains("must be positive"));
        assert!(rays("-5").unwrap_err().contains("must be positive"));
        assert!(rays("1e3").unwrap_err().contains("not a whole number"));
        assert!(
            rays("1000000000000")
                .unwrap_err()
                .contains("limit of 100000000")
        );
        assert_eq!(threads("0"), Ok(0));
        assert!(threads("-1").unwrap_err().contains("or 0 for every core"));
        assert!(resolve_threads(0) >= 1);
        assert_eq!(resolve_threads(3), 3);
        assert!(repeats("1001").is_err());
        assert_eq!(ray_kind(" shadow"), Ok(RayKind::Shadow));
        assert!(ray_kind("diffuse").unwrap_err().contains("valid: primary"));
    }
}
