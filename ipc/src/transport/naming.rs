//! The names of a run: run-id validation, the per-run iceoryx2 root path and file prefix,
//! the per-run configuration, service and node names, and what of a run is on disk.

use std::path::{Path as StdPath, PathBuf};

use iceoryx2::config::Config;
use iceoryx2::prelude::*;

use super::TransportError;
use crate::protocol::{Participant, WireRole, PROTOCOL_VERSION, RUN_ID_MAX_LEN};

/// Default base directory of the per-run iceoryx2 root paths.
pub const DEFAULT_ROOT_BASE: &str = "/tmp/iceoryx2/rbc";

/// Longest unix-socket path (`sun_path` holds 108 bytes with the terminating zero).
const MAX_SOCKET_PATH: usize = 107;

/// 64-bit FNV-1a: a hash that is the same in every build and on every machine.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Iceoryx names and paths of one run, derived from its id.
#[derive(Debug, Clone)]
pub struct RunNames {
    /// The run id.
    pub run_id: String,
    /// Prefix of every file iceoryx2 creates for the run (`rbc<12 hex digits>.`).
    pub prefix: String,
    /// iceoryx2 root path of the run (`<root_base>/<run-id>/`).
    pub root: PathBuf,
}

impl RunNames {
    /// Validates the run id (1 to [`RUN_ID_MAX_LEN`] characters of `A–Z a–z 0–9 _ -`) and
    /// derives the names: root path `<root_base>/<run-id>/` and prefix `rbc<h>.`, where `<h>`
    /// is 12 hex digits of the run id's FNV-1a hash. The prefix is short and of fixed length
    /// because iceoryx2 puts it, after the root path, into unix-socket paths (at most 107
    /// bytes); it is what tells the run's `/dev/shm` objects apart from other runs'.
    pub fn new(run_id: &str, root_base: &StdPath) -> Result<RunNames, TransportError> {
        let bad = |reason: String| TransportError::InvalidRunId { run_id: run_id.to_string(), reason };
        if run_id.is_empty() {
            return Err(bad("it is empty".into()));
        }
        if run_id.len() > RUN_ID_MAX_LEN {
            return Err(bad(format!("it has {} characters, at most {RUN_ID_MAX_LEN} are accepted", run_id.len())));
        }
        if let Some(c) = run_id.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-')) {
            return Err(bad(format!("character `{c}` is not accepted (only A-Z a-z 0-9 _ -)")));
        }
        let prefix = format!("rbc{:012x}.", fnv1a(run_id.as_bytes()) >> 16);
        let root = root_base.join(run_id);
        // Longest socket path iceoryx2 builds: <root>/<prefix><u128 in decimal>.event
        let longest = root.as_os_str().len() + 1 + prefix.len() + 39 + ".event".len();
        if longest > MAX_SOCKET_PATH {
            let room = MAX_SOCKET_PATH - (longest - run_id.len());
            return Err(bad(format!(
                "it is too long for the unix-socket paths under `{}` ({longest} > {MAX_SOCKET_PATH} bytes); at most {room} characters fit",
                root_base.display()
            )));
        }
        Ok(RunNames { run_id: run_id.to_string(), prefix, root })
    }

    /// The service name `rbc/<run-id>/<what>`.
    pub fn service(&self, what: &str) -> String {
        format!("rbc/{}/{}", self.run_id, what)
    }

    /// The per-run iceoryx2 configuration, built in code (no config file is read, so
    /// iceoryx2's "No config file was loaded" warning never appears).
    pub fn config(&self) -> Result<Config, TransportError> {
        let bad = |detail: String| TransportError::RunConfig { run_id: self.run_id.clone(), detail };
        let mut config = Config::default();
        config.global.prefix = FileName::new(self.prefix.as_bytes()).map_err(|e| bad(format!("prefix `{}`: {e:?}", self.prefix)))?;
        let mut root = self.root.to_string_lossy().into_owned();
        if !root.ends_with('/') {
            root.push('/');
        }
        let root = Path::new(root.as_bytes()).map_err(|e| bad(format!("root path `{root}`: {e:?}")))?;
        config.global.set_root_path(&root);
        // Never fall back to blocking retries inside iceoryx2; lockstep never fills a buffer.
        config.defaults.publish_subscribe.enable_safe_overflow = false;
        config.defaults.publish_subscribe.backpressure_strategy = BackpressureStrategy::DiscardData;
        Ok(config)
    }

    /// Files under `/dev/shm` that belong to this run (by prefix).
    pub fn shm_entries(&self) -> Vec<PathBuf> {
        let mut out = Vec::new();
        if let Ok(rd) = std::fs::read_dir("/dev/shm") {
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().starts_with(&self.prefix) {
                    out.push(e.path());
                }
            }
        }
        out.sort();
        out
    }

    /// Everything of the run that exists on disk: its `/dev/shm` entries and, if present,
    /// its root directory. Empty after a clean end of the run.
    pub fn leftovers(&self) -> Vec<PathBuf> {
        let mut out = self.shm_entries();
        if self.root.exists() {
            out.push(self.root.clone());
        }
        out
    }

    /// Removes every [`leftovers`](Self::leftovers) entry: only for a run none of whose
    /// processes is alive (the supervisor, after it had to kill its participants).
    /// Returns how many entries were removed.
    pub fn remove_leftovers(&self) -> usize {
        self.leftovers().into_iter().filter(|p| if p.is_dir() { std::fs::remove_dir_all(p).is_ok() } else { std::fs::remove_file(p).is_ok() }).count()
    }
}

pub(super) fn node_name(role: Participant) -> String {
    format!("rbc-{}", role.name())
}

/// Service names of the run (see `docs/coupling.md`).
pub(super) struct ServiceNames {
    pub(super) hello_out: String,
    pub(super) hello_in: String,
    pub(super) data_out: String,
    pub(super) data_in: String,
    pub(super) event_out: String,
    pub(super) event_in: String,
}

impl ServiceNames {
    pub(super) fn new(names: &RunNames, role: Participant) -> ServiceNames {
        let dir = |from: Participant| format!("{}-to-{}", from.name(), from.peer().name());
        let (out, inn) = (dir(role), dir(role.peer()));
        ServiceNames {
            // frozen across protocol versions: a version mismatch must reach the hello check
            hello_out: names.service(&format!("hello/{out}")),
            hello_in: names.service(&format!("hello/{inn}")),
            data_out: names.service(&format!("v{PROTOCOL_VERSION}/{out}")),
            data_in: names.service(&format!("v{PROTOCOL_VERSION}/{inn}")),
            event_out: names.service(&format!("event/{out}")),
            event_in: names.service(&format!("event/{inn}")),
        }
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_names() {
        let n = RunNames::new("abc-1_2", StdPath::new("/tmp/x")).unwrap();
        assert_eq!(n.prefix.len(), 16);
        assert!(n.prefix.starts_with("rbc") && n.prefix.ends_with('.'));
        assert_ne!(n.prefix, RunNames::new("abc-1_3", StdPath::new("/tmp/x")).unwrap().prefix);
        // a supervisor run id (millis-pid) fits under the default base
        assert!(RunNames::new("1765632000000-4194304", StdPath::new(DEFAULT_ROOT_BASE)).is_ok());
        let e = RunNames::new("x", StdPath::new(&"/d".repeat(40))).unwrap_err();
        assert!(e.to_string().contains("too long for the unix-socket paths"), "{e}");
        assert_eq!(n.root, PathBuf::from("/tmp/x/abc-1_2"));
        assert_eq!(n.service("v1/cell-to-fluid"), "rbc/abc-1_2/v1/cell-to-fluid");
        assert!(n.config().is_ok());
        for bad in ["", "a/b", "a.b", "a b", &"x".repeat(RUN_ID_MAX_LEN + 1)] {
            let e = RunNames::new(bad, StdPath::new("/tmp/x")).unwrap_err();
            assert!(e.to_string().contains("is invalid"), "{e}");
        }
    }
}
