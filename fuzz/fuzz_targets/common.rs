//! What every target does: write the input where the loader expects a file of that
//! extension, load it, and accept any `LoadError`: only a panic, a hang (libFuzzer's
//! `-timeout`) or an allocation beyond `-rss_limit_mb` is a finding.

use raylab_scene::{Scene, load_file};
use std::path::{Path, PathBuf};

/// A directory of this process's own, holding the file under test and `m.mtl`.
fn dir() -> &'static Path {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("raylab-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("temp dir");
        // The material library the OBJ seeds name, so `mtllib` is exercised too.
        std::fs::write(d.join("m.mtl"), "newmtl red\nKd 1 0 0\nNi 1.5\nd 0.5\n").expect("m.mtl");
        d
    })
}

/// Scene files may name other scenes; only a tiny OBJ next to them resolves, so a
/// mutated TOML file cannot turn into a generator benchmark.
fn resolve(name: &str, base: &Path) -> Result<Scene, String> {
    if name == "t.obj" {
        std::fs::write(base.join("t.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
            .map_err(|e| e.to_string())?;
        return load_file(&base.join("t.obj"), &|_: &str, _: &Path| {
            Err("nested".to_string())
        })
        .map_err(|e| e.to_string());
    }
    Err(format!("{name}: not resolvable while fuzzing"))
}

/// Loads `data` as a file named `name`.
pub fn load(name: &str, data: &[u8]) {
    let path = dir().join(name);
    std::fs::write(&path, data).expect("write input");
    let _ = load_file(&path, &resolve);
}
