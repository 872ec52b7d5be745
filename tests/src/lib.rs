//! Helpers shared by the workspace end-to-end tests in `tests/tests/end_to_end/`: where the built
//! binaries are, the shipped scenes, fresh output folders.

use std::path::{Path, PathBuf};

/// The directory cargo put the workspace binaries in (next to the test's `deps/`). The
/// README's test command builds every one of them fresh: cargo builds a package's
/// binaries for that package's integration tests, and each binary's package has one
/// (`rbc/tests`, `participants/tests`, `recorder/tests`, `ipc/tests`). Running this crate
/// alone (`-p workspace-tests`) uses whatever was built last.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe.parent().and_then(Path::parent).expect("target directory");
    let p = dir.join(name);
    assert!(p.exists(), "{} not built: run the README's test command (cargo test --release --workspace)", p.display());
    p
}

/// Path of a shipped scene under `configs/`. Found at run time (cargo sets
/// `CARGO_MANIFEST_DIR` for the test process): a path baked in at compile time would point
/// into another checkout when two share one target directory, as the work tree and CI's
/// clone share `~/.cache/rbc-target`.
pub fn scene(rel: &str) -> String {
    Path::new(&std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR when it runs tests and benches"))
        .join("../configs")
        .join(rel)
        .to_string_lossy()
        .into_owned()
}

/// A fresh (absent) output folder for test `name` of this process.
pub fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rbc-e2e-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The workspace's root folder (found at run time, as [`scene`]).
pub fn repo_root() -> PathBuf {
    Path::new(&std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR when it runs tests and benches")).join("..")
}

/// An environment variable parsed as `T`, or `default` (the benchmarks' knobs).
pub fn env_or<T: std::str::FromStr>(key: &str, default: T) -> T {
    std::env::var(key).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}
