//! Shared by the cell-proc integration tests: the shipped scenes with overrides.

use std::path::{Path, PathBuf};

/// Path of a scene under `configs/`.
pub fn config(rel: &str) -> PathBuf {
    Path::new(&std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR when it runs tests and benches")).join("../configs").join(rel)
}

/// The shipped scene `rel` with `--set`-style overrides.
pub fn scene(rel: &str, overrides: &[&str]) -> scene::Scene {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    scene::load_scene(&config(rel), &o).expect("shipped scene loads")
}

/// A fresh empty directory under the temporary area (not every test binary uses it).
#[allow(dead_code)]
pub fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cell-proc-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
