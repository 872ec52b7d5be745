//! End-to-end: `rbc report STUDY_DIR` on a study whose case folders hold known centroid
//! tracks (written here from resolved paper scenes, so that the expected numbers are known
//! without a solver): the displacements at T and 2T against the paper's tabulated plasma
//! displacement, the reading of the paper's numbers, the slip against a steady run, a
//! stopped case reported as such, the figures, and bad input.

use std::path::Path;
use std::process::Command;

use fluid_proc::scene_run::drive;
use workspace_tests::{bin, out_dir, scene};

const LS: f64 = 8e-6;
const PILOT: &str = "paper/pilot-I1U3r1.toml";

/// Writes a case folder `dir` of the scene `base` with `sets`: `summary.json` (status,
/// steps, the resolved scene) and a `cell_series.csv` whose centroid is
/// `centroid(t, X_p(t))`, sampled every 0.1 ms up to `end_s`.
fn case(dir: &Path, base: &str, sets: &[&str], status: &str, end_s: f64, centroid: impl Fn(f64, f64) -> [f64; 3]) {
    let path = scene(base);
    let overrides: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let s = scene::load_scene(Path::new(&path), &overrides).unwrap();
    let w = drive(&s, Path::new(&path)).unwrap();
    let w = w.waveform().unwrap();
    std::fs::create_dir_all(dir).unwrap();
    let summary = serde_json::json!({
        "status": status, "message": if status == "ok" { "completed" } else { "cell-proc: unstable: an edge passed l_max" },
        "wall_time_s": 12.5, "steps": 1000, "processes": ["cell-proc", "fluid-proc"],
        "scene": serde_json::to_value(&s).unwrap(), "results": {}
    });
    std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&summary).unwrap()).unwrap();
    // The elongation L/B = 1 + 0.05 (1 − cos 2π(t − 55 ms)/50 ms): its minimum 0.1 T after
    // the reversal at T = 50 ms.
    let mut text = String::from("t_s,centroid_x_m,centroid_y_m,centroid_z_m,area_rel_err,length_l_m,length_b_m\n");
    let n = (end_s / 1e-4).round() as usize;
    for i in 0..=n {
        let t = i as f64 * 1e-4;
        let c = centroid(t, w.displacement(t));
        let l = 8e-6 * (1.0 + 0.05 * (1.0 - (2.0 * std::f64::consts::PI * (t - 0.055) / 0.05).cos()));
        text.push_str(&format!("{t:.9e},{:.12e},{:.12e},{:.12e},0,{l:.12e},8e-6\n", c[0], c[1], c[2]));
    }
    std::fs::write(dir.join("cell_series.csv"), text).unwrap();
}

fn report(args: &[&str]) -> std::process::Output {
    Command::new(bin("rbc")).arg("report").args(args).output().unwrap()
}

/// The row of the Markdown table in `md` that starts with `| {start}` and contains `with`.
fn row<'a>(md: &'a str, start: &str, with: &str) -> &'a str {
    md.lines().find(|l| l.starts_with(&format!("| {start} |")) && l.contains(with)).unwrap_or_else(|| panic!("no row `{start}` with `{with}` in\n{md}"))
}

#[test]
fn a_report_sets_a_study_beside_the_papers_numbers() {
    let dir = out_dir("report");
    let study = dir.join("study");
    let k = 1.7;
    // I4 U1 r1: carried at k times the plasma, on the axis.
    case(&study.join("a"), PILOT, &["fluid.inflow.waveform=I4", "fluid.inflow.amplitude=1 mm/s", "coupling.radial_shift=0 um"], "ok", 0.1, |_, xp| {
        [12e-6 + k * xp, 6e-6, 5e-6]
    });
    // I1 U1 r2: no net travel; Δy_c falls linearly to −0.16 L_s at 2T.
    let r2 = 0.4e-6 / 2f64.sqrt();
    case(&study.join("b"), PILOT, &["fluid.inflow.waveform=I1", "fluid.inflow.amplitude=1 mm/s", "coupling.radial_shift=0.4 um"], "ok", 0.1, |t, xp| {
        [12e-6 + xp, 6e-6 + r2 - 0.16 * LS * t / 0.1, 5e-6 + r2]
    });
    // I2 U1 r1 stopped at 0.6 T.
    case(&study.join("c"), PILOT, &["fluid.inflow.waveform=I2", "fluid.inflow.amplitude=1 mm/s", "coupling.radial_shift=0 um"], "unstable", 0.03, |_, xp| {
        [12e-6 + k * xp, 6e-6, 5e-6]
    });
    // I3 U1 r1 carried at 1.8 × the plasma: a slip of (1.8 − 1.7) X_p against the steady k.
    case(&study.join("d"), PILOT, &["fluid.inflow.waveform=I3", "fluid.inflow.amplitude=1 mm/s", "coupling.radial_shift=0 um"], "ok", 0.1, |_, xp| {
        [12e-6 + 1.8 * xp, 6e-6, 5e-6]
    });
    // The steady run: constant 1 mm/s, the cell at k times the plasma.
    let steady = dir.join("steady");
    case(&steady, "oscillatory/channel1-steady-U1.toml", &[], "ok", 0.02, |_, xp| [12e-6 + k * xp, 6e-6, 5e-6]);
    // Another at 2 mm/s with another k: the 1 mm/s cases must not take it.
    let steady2 = dir.join("steady2");
    case(&steady2, "oscillatory/channel1-steady-U1.toml", &["fluid.inflow.velocity=2 mm/s"], "ok", 0.02, |_, xp| [12e-6 + 1.9 * xp, 6e-6, 5e-6]);
    let out = dir.join("report");
    let r = report(&[&study.to_string_lossy(), "--out", &out.to_string_lossy(), "--steady", &steady2.to_string_lossy(), "--steady", &steady.to_string_lossy()]);
    assert_eq!(r.status.code(), Some(0), "{}{}", String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    // Δx_c(T) = k X_p(T) with X_p(T) = 9.10 µm for I4 at 1 mm/s (the paper's phases,
    // OSCILLATORY.md §3): 1.934 L_s, which is "≈ 1.9" read as within 10 %.
    let expected = k * 9.10e-6 / LS;
    let line = row(&md, "I4 U1 r1", "Δx_c(T) |");
    let ours: f64 = line.split('|').nth(4).unwrap().trim().parse().unwrap();
    assert!((ours - expected).abs() < 0.002, "{line}: expected {expected:.4}");
    assert!(line.contains("agrees") && line.contains("L444"), "{line}");
    // |Δy_c(2T)| = 0.16 L_s: agrees with L448's ≈ 0.16, differs from L442's ≈ 0.25.
    assert!(row(&md, "I1 U1 r2", "≈ 0.16").contains("| +0.1600 |") && row(&md, "I1 U1 r2", "≈ 0.16").contains("agrees"));
    assert!(row(&md, "I1 U1 r2", "≈ 0.25").contains("differs"));
    // The stopped case: its 2T is not reached, it is listed with its status.
    assert!(row(&md, "I2 U1 r1", "Δx_c(2T)").contains("the run did not reach 2T"), "{md}");
    assert!(md.contains("- `c` (unstable): cell-proc: unstable"), "{md}");
    assert!(row(&md, "c", "I2 U1 r1").contains("| unstable | 0.600 |"), "{}", row(&md, "c", "I2 U1 r1"));
    // The elongation's minimum 0.1 T after the reversal.
    assert!(row(&md, "I1 U1 r2", "| +0.100 | 1.000 |").ends_with("| 1.065 |"), "{md}");
    // k from the steady run, and no slip for a cell carried at k.
    assert!(md.contains("k = 1.7000 at 1.00 mm/s") && md.contains("k = 1.9000 at 2.00 mm/s"), "{md}");
    let slip = row(&md, "I4 U1 r1", "| 1.700 | 1.700 |");
    let fields: Vec<&str> = slip.split('|').map(str::trim).collect();
    for v in &fields[5..7] {
        assert!(v.parse::<f64>().unwrap().abs() < 5e-4, "{slip}");
    }
    // The I3 case slips by 0.1 X_p(T) = 0.1 × 8.66 µm (OSCILLATORY.md §3) = 0.108 L_s at T
    // with the 1 mm/s run's k (the 2 mm/s run's 1.9 would give −0.108), twice that at 2T.
    let slip = row(&md, "I3 U1 r1", "| 1.800 | 1.800 |");
    let fields: Vec<&str> = slip.split('|').map(str::trim).collect();
    let (at_t, at_2t): (f64, f64) = (fields[5].parse().unwrap(), fields[6].parse().unwrap());
    assert!((at_t - 0.1 * 8.66 / 8.0).abs() < 0.002 && (at_2t - 2.0 * at_t).abs() < 0.002, "{slip}");
    // The figures.
    for f in ["centroid-I1-U1", "centroid-I4-U1", "centroid-U1-r1"] {
        for ext in ["png", "svg"] {
            assert!(out.join("figures").join(format!("{f}.{ext}")).exists(), "{f}.{ext}");
        }
    }
    // A run of I1 U1 r2 with η_m × 4.5 beside the study's: its row, the study's, two figures.
    let compared = dir.join("eta45");
    case(
        &compared,
        PILOT,
        &["fluid.inflow.waveform=I1", "fluid.inflow.amplitude=1 mm/s", "coupling.radial_shift=0.4 um", "cell.membrane_viscosity=9.9e-8 Pa s m"],
        "ok",
        0.1,
        |t, xp| [12e-6 + xp, 6e-6 + r2 - 0.08 * LS * t / 0.1, 5e-6 + r2],
    );
    let r = report(&[&study.to_string_lossy(), "--out", &out.to_string_lossy(), "--compare", &compared.to_string_lossy()]);
    assert_eq!(r.status.code(), Some(0), "{}{}", String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(row(&md, "eta45 (compared)", "I1 U1 r2").contains("| 9.90e-8 |"), "{md}");
    assert!(row(&md, "b (study)", "I1 U1 r2").contains("| 2.20e-8 |"), "{md}");
    for f in ["compare-eta45-centroid", "compare-eta45-elongation"] {
        assert!(out.join("figures").join(format!("{f}.svg")).exists(), "{f}.svg");
    }
    // A compared run of a case the study does not have: exit 2, named.
    let other = dir.join("other");
    case(&other, PILOT, &["fluid.inflow.waveform=I3", "fluid.inflow.amplitude=2 mm/s", "coupling.radial_shift=0 um"], "ok", 0.1, |_, xp| {
        [12e-6 + xp, 6e-6, 5e-6]
    });
    let r = report(&[&study.to_string_lossy(), "--out", &out.to_string_lossy(), "--compare", &other.to_string_lossy()]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("the studies have no run of I3 U3 r1"), "{}", String::from_utf8_lossy(&r.stderr));
    // A steady run whose flow is periodic, and a folder with no cases: exit 2, named.
    let r = report(&[&study.to_string_lossy(), "--out", &out.to_string_lossy(), "--steady", &study.join("a").to_string_lossy()]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("periodic"), "{}", String::from_utf8_lossy(&r.stderr));
    let r = report(&[&out.to_string_lossy()]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("no case folders"), "{}", String::from_utf8_lossy(&r.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}
