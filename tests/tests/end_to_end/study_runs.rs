//! End-to-end: `rbc study` runs a sweep of a fluid-only scene case by case, writes the
//! table, skips on a second run what is done, leaves a stopped case alone unless asked,
//! gives the same numbers with two cases at a time, and refuses bad study files (exit 2)
//! naming the key.

use std::path::{Path, PathBuf};
use std::process::Command;

use workspace_tests::{bin, out_dir, scene};

fn rbc() -> Command {
    let mut c = Command::new(bin("rbc"));
    c.env("RBC_FLUID_PROC", bin("fluid-proc")).env("RBC_CELL_PROC", bin("cell-proc"));
    c
}

/// A study file in `dir` over the shipped periodic channel: `axes` and `extra` TOML after the
/// `[study]` table's own keys.
fn study_file(dir: &Path, study_keys: &str, axes: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join("study.toml");
    let text = format!("[study]\nscene = \"{}\"\n{study_keys}\n{axes}", scene("channel/periodic-channel1-I1U1.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

const KEYS: &str = "case_name = \"U{amp}-n{grid}\"\noverrides = [\"fluid.duration=5 ms\"]\nmetrics = [\"results.fluid-proc.final_pressure_drop_pa\", \"results.fluid-proc.max_divergence_1_s\", \"scene.fluid.cells.1\"]";
const AXES: &str = "[[axis]]\nkey = \"fluid.inflow.amplitude\"\nlabel = \"amp\"\nvalues = [\"1 mm/s\", \"2 mm/s\"]\nnames = [\"1\", \"2\"]\n\n[[axis]]\nkey = \"fluid.cells\"\nlabel = \"grid\"\nvalues = [[8, 24, 20], [8, 48, 40]]\nnames = [\"24\", \"48\"]\n";

fn study(file: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    rbc().args(["study", &file.to_string_lossy(), "--out", &out.to_string_lossy()]).args(extra).output().unwrap()
}

/// `study.csv` as rows of fields (quoted fields, with their commas, unquoted).
fn table(out: &Path) -> Vec<Vec<String>> {
    let split = |line: &str| {
        let (mut fields, mut field, mut quoted) = (Vec::new(), String::new(), false);
        for ch in line.chars() {
            match ch {
                '"' => quoted = !quoted,
                ',' if !quoted => fields.push(std::mem::take(&mut field)),
                c => field.push(c),
            }
        }
        fields.push(field);
        fields
    };
    std::fs::read_to_string(out.join("study.csv")).unwrap().lines().map(split).collect()
}

#[test]
fn a_study_runs_every_case_writes_its_table_and_a_second_run_skips_what_is_done() {
    let dir = out_dir("study-basic");
    let file = study_file(&dir, KEYS, AXES);
    let out = dir.join("out");
    let r = study(&file, &out, &["--jobs", "1"]);
    assert_eq!(r.status.code(), Some(0), "{}{}", String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    let t = table(&out);
    assert_eq!(
        t[0],
        [
            "case",
            "fluid.inflow.amplitude",
            "fluid.cells",
            "status",
            "stop_time_s",
            "wall_time_s",
            "steps",
            "results.fluid-proc.final_pressure_drop_pa",
            "results.fluid-proc.max_divergence_1_s",
            "scene.fluid.cells.1"
        ]
    );
    let names: Vec<&str> = t[1..].iter().map(|r| r[0].as_str()).collect();
    assert_eq!(names, ["U1-n24", "U1-n48", "U2-n24", "U2-n48"], "product order: the first axis slowest");
    for r in &t[1..] {
        assert_eq!(r[3], "ok", "{r:?}");
        assert_eq!(r[6], "10", "{r:?}");
        assert!((r[4].parse::<f64>().unwrap() - 5e-3).abs() < 1e-12, "{r:?}");
        assert!(r[7].parse::<f64>().is_ok() && r[8].parse::<f64>().is_ok(), "{r:?}");
        // A number in a metric's path indexes an array.
        assert_eq!(r[9], &r[0][4..], "{r:?}");
    }
    // The case's own scene has the axis values, in its folder (written before it runs) and
    // in its summary.
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("U2-n48/summary.json")).unwrap()).unwrap();
    assert_eq!(s["scene"]["fluid"]["cells"], serde_json::json!([8, 48, 40]));
    let resolved: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("U2-n48/scene.json")).unwrap()).unwrap();
    assert_eq!(resolved, s["scene"]);
    assert!(std::fs::read_to_string(out.join("study.md")).unwrap().contains("| U2-n48 | 2 mm/s |"));
    // Again: nothing runs, the summaries stay as they were.
    let before = std::fs::metadata(out.join("U1-n24/summary.json")).unwrap().modified().unwrap();
    let r = study(&file, &out, &[]);
    assert_eq!(r.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&r.stdout).contains("0 run now (0 resumed), 4 done before"), "{}", String::from_utf8_lossy(&r.stdout));
    assert_eq!(std::fs::metadata(out.join("U1-n24/summary.json")).unwrap().modified().unwrap(), before);
    // A case that ended failed is reported and left alone, unless asked.
    let path = out.join("U2-n24/summary.json");
    let mut s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    s["status"] = "failed".into();
    std::fs::write(&path, s.to_string()).unwrap();
    let r = study(&file, &out, &[]);
    assert_eq!(r.status.code(), Some(1), "a study with a case not ok exits 1");
    assert!(String::from_utf8_lossy(&r.stdout).contains("1 stopped before and left alone"), "{}", String::from_utf8_lossy(&r.stdout));
    assert_eq!(table(&out)[3][3], "failed");
    let r = study(&file, &out, &["--retry-failed"]);
    assert_eq!(r.status.code(), Some(0));
    assert_eq!(table(&out)[3][3], "ok");
    // Two cases at a time: the same numbers.
    let out2 = dir.join("out2");
    assert_eq!(study(&file, &out2, &["--jobs", "2"]).status.code(), Some(0));
    let (a, b) = (table(&out), table(&out2));
    for (ra, rb) in a.iter().zip(&b) {
        let drop_wall = |r: &Vec<String>| r.iter().enumerate().filter(|(i, _)| *i != 5).map(|(_, v)| v.clone()).collect::<Vec<_>>();
        assert_eq!(drop_wall(ra), drop_wall(rb));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `rbc study --set` overrides every case after the study file's overrides and before the
/// axes' (the same sweep with, say, VTK frames): each case runs with it and records it; the
/// cases done with other overrides run again; a Slurm array task gets the same `--set`; a
/// bad value exits 2 naming `--set`, the key and the value, and runs nothing.
#[test]
fn a_study_with_set_runs_every_case_with_it() {
    let dir = out_dir("study-set");
    let axes = AXES.replace("values = [[8, 24, 20], [8, 48, 40]]", "values = [[8, 24, 20]]").replace("names = [\"24\", \"48\"]", "names = [\"24\"]");
    let file = study_file(&dir, KEYS, &axes);
    let out = dir.join("out");
    assert_eq!(study(&file, &out, &["--jobs", "1"]).status.code(), Some(0));
    let r = study(&file, &out, &["--jobs", "1", "--set", "fluid.duration=2.5 ms"]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert_eq!(r.status.code(), Some(0), "{stdout}{}", String::from_utf8_lossy(&r.stderr));
    assert!(stdout.contains("2 run now (0 resumed), 0 done before"), "the cases done without --set run again: {stdout}");
    for row in &table(&out)[1..] {
        assert_eq!((row[3].as_str(), row[6].as_str()), ("ok", "5"), "{row:?}");
        assert!((row[4].parse::<f64>().unwrap() - 2.5e-3).abs() < 1e-12, "{row:?}");
    }
    let run: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("U2-n24/run.json")).unwrap()).unwrap();
    assert_eq!(
        run["overrides"],
        serde_json::json!(["fluid.duration=5 ms", "fluid.duration=2.5 ms", "fluid.inflow.amplitude=2 mm/s", "fluid.cells=[8, 24, 20]"])
    );
    let dry = study(&file, &dir.join("slurm"), &["--slurm", "--dry-run", "--set", "fluid.duration=2.5 ms"]);
    let script = String::from_utf8_lossy(&dry.stdout);
    assert!(script.contains("--set 'fluid.duration=2.5 ms' --case \"$SLURM_ARRAY_TASK_ID\""), "{script}");
    let bad = study(&file, &dir.join("bad"), &["--set", "fluid.duration=2.5 mm"]);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(2), "{err}");
    assert!(err.contains("--set") && err.contains("fluid.duration") && err.contains("2.5 mm"), "{err}");
    assert!(!dir.join("bad").exists(), "nothing may run");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_study_files_exit_2_naming_the_key() {
    let dir = out_dir("study-bad");
    let cases: [(&str, &str, &str); 6] = [
        ("case_name = \"U{amp}-n{grid}\"\ncolour = 1", AXES, "colour"),
        (KEYS, "[[axis]]\nkey = \"fluid.inflow.amplitude\"\nlabel = \"amp\"\nvalues = []\n", "axis[0].values"),
        (
            "case_name = \"U{amp}-n{grid}\"\ncombine = \"zip\"",
            &AXES.replace("[8, 48, 40]]", "[8, 48, 40], [8, 12, 10]]").replace("names = [\"24\", \"48\"]", ""),
            "study.combine",
        ),
        ("case_name = \"U{amp}\"", AXES, "study.case_name"),
        ("case_name = \"U{amp}-n{grid}\"", &AXES.replace("names = [\"24\", \"48\"]", "names = [\"x\", \"x\"]"), "study.case_name"),
        (KEYS, &AXES.replace("\"2 mm/s\"", "\"2 mm\""), "fluid.inflow.amplitude"),
    ];
    for (n, (keys, axes, named)) in cases.iter().enumerate() {
        let file = study_file(&dir.join(n.to_string()), keys, axes);
        let r = study(&file, &dir.join(format!("out{n}")), &[]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "case {n}: {err}");
        assert!(err.contains(named) && err.contains("study.toml"), "case {n}: {err}");
        assert!(!dir.join(format!("out{n}")).exists(), "case {n}: nothing may run");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Ctrl-C stops the running case cleanly (its `rbc run` writes an "interrupted" summary),
/// writes the table and exits 130; the same command then resumes that case from its
/// checkpoint and runs the rest.
#[test]
fn an_interrupted_study_goes_on_from_the_interrupted_cases_checkpoint() {
    let dir = out_dir("study-interrupt");
    let keys = "case_name = \"U{amp}\"\noverrides = [\"fluid.duration=0.5 s\", \"fluid.cells=[8, 48, 40]\", \"output.checkpoint_every=200\"]";
    let axes = "[[axis]]\nkey = \"fluid.inflow.amplitude\"\nlabel = \"amp\"\nvalues = [\"1 mm/s\", \"2 mm/s\"]\nnames = [\"1\", \"2\"]\n";
    let file = study_file(&dir, keys, axes);
    let out = dir.join("out");
    let mut child = rbc().args(["study", &file.to_string_lossy(), "--out", &out.to_string_lossy(), "--jobs", "1"]).spawn().unwrap();
    let ckpt = out.join("U1/checkpoints/step-0000000400/fluid.ckpt");
    let t0 = std::time::Instant::now();
    while !ckpt.exists() {
        assert!(t0.elapsed() < std::time::Duration::from_secs(120), "no checkpoint");
        assert!(child.try_wait().unwrap().is_none(), "the study ended before the interrupt");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    assert_eq!(child.wait().unwrap().code(), Some(130));
    let t = table(&out);
    assert_eq!((t[1][2].as_str(), t[2][2].as_str()), ("failed", "not run"), "{t:?}");
    let r = study(&file, &out, &[]);
    assert_eq!(r.status.code(), Some(0), "{}{}", String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stdout).contains("2 run now (1 resumed)"), "{}", String::from_utf8_lossy(&r.stdout));
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("U1/summary.json")).unwrap()).unwrap();
    assert_eq!((s["status"].as_str(), s["continued"]["how"].as_str()), (Some("ok"), Some("resume")));
    let from = s["continued"]["from_step"].as_u64().unwrap();
    assert!(from >= 400);
    assert_eq!(s["results"]["fluid-proc"]["checkpoints"]["continued_from_step"].as_u64(), Some(from), "the state was read back");
    assert!(table(&out)[1..].iter().all(|r| r[2] == "ok"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The summary of rung `n` of a ladder in `out`.
fn rung_summary(out: &Path, n: usize) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join(format!("rung-{n}/summary.json"))).unwrap()).unwrap()
}

/// `work_precision.csv` as (label, wall, error, value_0, error_0, order_0) rows.
fn work_precision(out: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(out.join("work_precision.csv")).unwrap().lines().skip(1).map(|l| l.split(',').map(String::from).collect()).collect()
}

/// The duct: the periodic channel's developed pressure drop on its default ladder (the
/// cross-section halved, as shipped, doubled) against the duct series each run reports
/// (an independent, analytic reference): the reported errors are |Δp − Δp_series| of the
/// rungs' own summaries, the observed orders ln(e_i/e_{i+1})/ln 2 lie in [1.8, 2.2]
/// (measured 1.95, 1.99); every rung is plotted; the cheapest rung within 0.2 Pa is named.
#[test]
fn rbc_converge_on_the_duct_ladder_observes_second_order_against_the_duct_series() {
    let out = out_dir("converge-duct");
    let r = rbc().args(["converge", &scene("channel/periodic-channel1-I0U3.toml"), "--out", &out.to_string_lossy(), "--tolerance", "0.2"]).output().unwrap();
    let said = String::from_utf8_lossy(&r.stdout);
    assert_eq!(r.status.code(), Some(0), "{said}{}", String::from_utf8_lossy(&r.stderr));
    let errors: Vec<f64> = (0..3)
        .map(|n| {
            let f = &rung_summary(&out, n)["results"]["fluid-proc"];
            (f["final_pressure_drop_pa"].as_f64().unwrap() - f["duct_series_pressure_drop_pa"].as_f64().unwrap()).abs()
        })
        .collect();
    let rows = work_precision(&out);
    assert_eq!(rows.len(), 3, "every rung: the errors are against the series, not the finest rung");
    for (n, row) in rows.iter().enumerate() {
        let e: f64 = row[2].parse().unwrap();
        assert!((e - errors[n]).abs() <= 1e-6 * e, "rung {n}: {e} against {}", errors[n]);
    }
    for n in 0..2 {
        let order: f64 = rows[n][5].parse().unwrap();
        assert!((order - (errors[n] / errors[n + 1]).ln() / 2f64.ln()).abs() < 1e-5);
        assert!((1.8..=2.2).contains(&order), "observed order {order} between rungs {n} and {}", n + 1);
    }
    assert!(said.contains("the cheapest rung within 2e-1: rung-1"), "{said}");
    assert!(std::fs::read_to_string(out.join("work_precision.md")).unwrap().contains("duct_series_pressure_drop_pa"));
    assert_eq!(rbc().args(["plot", &out.to_string_lossy()]).output().unwrap().status.code(), Some(0));
    assert!(out.join("plots/work_precision.png").exists());
    let _ = std::fs::remove_dir_all(&out);
}

/// A coupled ladder of three rungs (the harness cell, the coupled step halved twice through
/// `coupling.safety`, 0.1 ms): each rung `ok`, the centroid's errors against the finest
/// rung those of the summaries, the finest left out of the plotted table, an observed order
/// from the three; bad ladders exit 2.
#[test]
fn rbc_converge_runs_a_coupled_ladder_and_refuses_bad_ladders() {
    let out = out_dir("converge-coupled");
    let r = rbc()
        .args(["converge", &scene("coupled/rbc-periodic-channel1-U3.toml"), "--out", &out.to_string_lossy()])
        .args(["--ladder", "coupling.safety=0.5,0.25,0.125", "--set", "fluid.duration=0.1 ms"])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(0), "{}{}", String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    let x: Vec<f64> = (0..3).map(|n| rung_summary(&out, n)["results"]["cell-proc"]["final_centroid_m"][0].as_f64().unwrap()).collect();
    let rows = work_precision(&out);
    assert_eq!(rows.len(), 2, "the finest rung (the reference) is left out of the plotted table");
    for (n, row) in rows.iter().enumerate() {
        let e: f64 = row[2].parse().unwrap();
        assert!((e - (x[n] - x[2]).abs()).abs() <= 1e-6 * e.max(1e-30), "rung {n}");
    }
    let order: f64 = rows[0][5].parse().unwrap();
    println!("coupled ladder: centroid x {x:?}, observed order in the step {order:.2}");
    assert!(order.is_finite());
    for bad in [
        vec!["--ladder", "coupling.safety=0.5"],
        vec!["--ladder", "coupling.safety=0.5,0.25", "--ladder", "fluid.duration=1 ms,2 ms,3 ms"],
        vec!["--ladder", "coupling.safety=0.5,100"],
    ] {
        let r =
            rbc().args(["converge", &scene("coupled/rbc-periodic-channel1-U3.toml"), "--out", &out.join("bad").to_string_lossy()]).args(&bad).output().unwrap();
        assert_eq!(r.status.code(), Some(2), "{bad:?}: {}", String::from_utf8_lossy(&r.stderr));
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// The stretch ladder over Nv (500, 1000) with a shortened protocol (3 levels, 0.3 s + 0.1 s
/// a level: the machinery, not the validation, which is `stretch_mills`): each rung's error
/// is its own RMS against Mills et al. (2004), an independent reference, so both rungs are
/// plotted and the order comes from the two.
#[test]
fn rbc_converge_runs_the_stretch_ladder_over_nv_against_mills() {
    let out = out_dir("converge-stretch");
    let r = rbc()
        .args(["converge", &scene("stretch/nv500.toml"), "--out", &out.to_string_lossy(), "--ladder", "cell.vertices=500,1000"])
        .args(["--set", "stretch.levels=3", "--set", "stretch.relax_time=0.3 s", "--set", "stretch.average_time=0.1 s"])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(0), "{}{}", String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    let rms: Vec<f64> = (0..2).map(|n| rung_summary(&out, n)["results"]["cell-proc"]["mills"]["rms_um"].as_f64().unwrap()).collect();
    let rows = work_precision(&out);
    assert_eq!(rows.len(), 2);
    for (n, row) in rows.iter().enumerate() {
        assert!((row[2].parse::<f64>().unwrap() - rms[n]).abs() <= 1e-6 * rms[n], "rung {n}");
    }
    let order: f64 = rows[0][5].parse().unwrap();
    assert!((order - (rms[0] / rms[1]).ln() / 2f64.ln()).abs() < 1e-5, "order {order}");
    let _ = std::fs::remove_dir_all(&out);
}
