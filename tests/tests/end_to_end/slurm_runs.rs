//! End-to-end on a real one-node Slurm (Debian's slurm-wlm and munge, which `.ci/run`
//! installs), started and stopped by the test (`tests/slurm/local-cluster.sh`): a study
//! submitted as a job array gives the same table as the same study run locally; a task
//! requeued while it runs resumes its case from its checkpoint; a cancelled task leaves its
//! case not ok, `--collect` (also while tasks run) shows it, and submitting again finishes
//! it.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use workspace_tests::{bin, out_dir, repo_root, scene};

/// A cluster under a folder, stopped when dropped.
struct Cluster {
    dir: PathBuf,
    conf: String,
}

impl Cluster {
    fn start(dir: &Path) -> Cluster {
        assert!(
            Command::new("sh").args(["-c", "command -v sbatch && command -v munged"]).output().unwrap().status.success(),
            "Slurm is not installed: apt-get install -y --no-install-recommends slurm-wlm munge (.ci/run does)"
        );
        let script = repo_root().join("tests/slurm/local-cluster.sh");
        let r = Command::new(&script).arg("start").arg(dir).output().unwrap();
        assert!(r.status.success(), "the cluster did not start: {}", String::from_utf8_lossy(&r.stderr));
        Cluster { dir: dir.to_path_buf(), conf: dir.join("slurm.conf").to_string_lossy().into_owned() }
    }

    fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf).env("RBC_FLUID_PROC", bin("fluid-proc")).env("RBC_CELL_PROC", bin("cell-proc"));
        c
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new(repo_root().join("tests/slurm/local-cluster.sh")).arg("stop").arg(&self.dir).status();
    }
}

fn study_file(dir: &Path, keys: &str, values: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join("study.toml");
    let text = format!(
        "[study]\nscene = \"{}\"\ncase_name = \"U{{amp}}\"\n{keys}\n[[axis]]\nkey = \"fluid.inflow.amplitude\"\nlabel = \"amp\"\nvalues = [{values}]\n",
        scene("channel/periodic-channel1-I1U1.toml")
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// `study.csv` without its wall-time column (rows of fields; no field here has a comma).
fn table(out: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let wall = head.iter().position(|h| *h == "wall_time_s").unwrap();
    text.lines().map(|l| l.split(',').enumerate().filter(|(i, _)| *i != wall).map(|(_, f)| f.to_string()).collect()).collect()
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn wait_for(what: &str, secs: u64, ok: impl Fn() -> bool) {
    let t0 = Instant::now();
    while !ok() {
        assert!(t0.elapsed() < Duration::from_secs(secs), "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_study_through_slurm_equals_it_run_locally_and_survives_a_requeue_and_a_cancel() {
    let dir = out_dir("slurm");
    let cluster = Cluster::start(&dir.join("cluster"));
    let rbc = bin("rbc");

    // Four short cases, two at a time, against the same study run here.
    let file = study_file(
        &dir.join("short"),
        "overrides = [\"fluid.duration=5 ms\"]\nmetrics = [\"results.fluid-proc.final_pressure_drop_pa\"]",
        "\"1 mm/s\", \"2 mm/s\", \"3 mm/s\", \"4 mm/s\"",
    );
    let (slurm_out, local_out) = (dir.join("short/slurm"), dir.join("short/local"));
    let args = |out: &Path| vec!["study".to_string(), file.to_string_lossy().into(), "--out".into(), out.to_string_lossy().into()];
    let dry = cluster.cmd(rbc.to_str().unwrap()).args(args(&slurm_out)).args(["--slurm", "--array-limit", "2", "--dry-run"]).output().unwrap();
    let script = String::from_utf8_lossy(&dry.stdout);
    for line in ["#SBATCH --array=0,1,2,3%2", "#SBATCH --requeue", "#SBATCH --cpus-per-task=1", "--case \"$SLURM_ARRAY_TASK_ID\""] {
        assert!(script.contains(line), "{line} not in\n{script}");
    }
    let r = cluster.cmd(rbc.to_str().unwrap()).args(args(&slurm_out)).args(["--slurm", "--array-limit", "2"]).output().unwrap();
    assert_eq!(r.status.code(), Some(0), "{}{}", String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    assert_eq!(cluster.cmd(rbc.to_str().unwrap()).args(args(&local_out)).output().unwrap().status.code(), Some(0));
    assert_eq!(table(&slurm_out), table(&local_out), "a case run by Slurm equals it run here");
    assert!(
        slurm_out.join("slurm/study-0.sbatch").exists() && std::fs::read_dir(slurm_out.join("slurm")).unwrap().count() == 5,
        "the script and one log per task"
    );

    // Two long cases (1 000 steps, a checkpoint every 200): requeue the first while it runs,
    // cancel the second.
    let file = study_file(
        &dir.join("long"),
        "overrides = [\"fluid.duration=0.5 s\", \"fluid.cells=[8, 48, 40]\", \"output.checkpoint_every=200\"]",
        "\"1 mm/s\", \"2 mm/s\"",
    );
    let out = dir.join("long/out");
    let args = vec!["study".to_string(), file.to_string_lossy().into(), "--out".into(), out.to_string_lossy().into()];
    let r = cluster.cmd(rbc.to_str().unwrap()).args(&args).args(["--slurm", "--no-wait", "--array-limit", "1"]).output().unwrap();
    let said = String::from_utf8_lossy(&r.stdout).to_string();
    assert_eq!(r.status.code(), Some(0), "{said}");
    let job = said.split("Slurm job ").nth(1).and_then(|s| s.split(':').next()).unwrap().to_string();
    wait_for("case U1's checkpoint of step 400", 120, || out.join("U1mms/checkpoints/step-0000000400/fluid.ckpt").exists());
    assert!(cluster.cmd("scontrol").args(["requeue", &format!("{job}_0")]).status().unwrap().success());
    // While tasks are pending or running, --collect shows what there is (exit 1: not all ok).
    let r = cluster.cmd(rbc.to_str().unwrap()).args(&args).arg("--collect").output().unwrap();
    assert_eq!(r.status.code(), Some(1));
    wait_for("case U2's checkpoint of step 200", 180, || out.join("U2mms/checkpoints/step-0000000200/fluid.ckpt").exists());
    assert!(cluster.cmd("scancel").arg(format!("{job}_1")).status().unwrap().success());
    wait_for("the job's end", 120, || {
        let q = cluster.cmd("squeue").args(["-h", "-j", &job, "-o", "%i"]).output().unwrap();
        String::from_utf8_lossy(&q.stdout).trim().is_empty()
    });
    let u1 = summary(&out.join("U1mms"));
    assert_eq!(u1["status"], "ok", "{u1}");
    assert_eq!(u1["continued"]["how"], "resume", "the requeued task resumed its case: {}", u1["continued"]);
    let from = u1["continued"]["from_step"].as_u64().unwrap();
    assert!(from >= 400);
    assert_eq!(u1["results"]["fluid-proc"]["checkpoints"]["continued_from_step"].as_u64(), Some(from), "the requeued task read its state back");
    let r = cluster.cmd(rbc.to_str().unwrap()).args(&args).arg("--collect").output().unwrap();
    assert_eq!(r.status.code(), Some(1), "the cancelled case is not ok");
    assert_ne!(table(&out)[2][2], "ok");
    // Submitting again runs what is left (the cancelled case, from its checkpoint) and waits.
    let r = cluster.cmd(rbc.to_str().unwrap()).args(&args).arg("--slurm").output().unwrap();
    assert_eq!(r.status.code(), Some(0), "{}{}", String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    assert!(table(&out)[1..].iter().all(|r| r[2] == "ok"));
    assert_eq!(summary(&out.join("U2mms"))["continued"]["how"], "resume");
    drop(cluster);
    let _ = std::fs::remove_dir_all(&dir);
}
