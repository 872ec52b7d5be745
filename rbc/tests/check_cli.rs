//! `rbc check` prints everything the scene derives (issue contract), and `rbc` rejects bad
//! scenes with exit code 2 and a message naming the file and the key.

use std::path::Path;
use std::process::Command;

fn rbc(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rbc")).args(args).output().expect("rbc runs")
}

fn scene(rel: &str) -> String {
    Path::new(&std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR when it runs tests and benches"))
        .join("../configs")
        .join(rel)
        .to_string_lossy()
        .into_owned()
}

#[test]
fn check_prints_model_parameters_mesh_quality_stable_step_and_processes() {
    for nv in ["nv500", "nv1000", "nv3000"] {
        let out = rbc(&["check", &scene(&format!("stretch/{nv}.toml"))]);
        assert!(out.status.success());
        let text = String::from_utf8(out.stdout).unwrap();
        for needle in [
            "processes: cell-proc\n",
            "length L*",
            "energy E*",
            "time tau",
            "mu0 =",
            "K =",
            "Y =",
            "k_c =",
            "theta0 =",
            "l0 ",
            "l_max",
            "p   ",
            "k_p",
            "valence",
            "std",
            "stable-step estimate",
            "k_BT",
        ] {
            assert!(text.contains(needle), "{nv}: `rbc check` output lacks `{needle}`:\n{text}");
        }
        assert!(!text.contains("fluid-proc"), "a stretching scene must not start a fluid process");
    }
}

#[test]
fn check_derives_the_sphere_theta0_for_the_chosen_nv() {
    let out = rbc(&["check", &scene("stretch/nv1000.toml"), "--set", "cell.spontaneous_angle=sphere"]);
    let text = String::from_utf8(out.stdout).unwrap();
    // θ0 = arccos[(√3(Nv−2) − 5π)/(√3(Nv−2) − 3π)] = 4.90° at Nv = 1000 (PHYSICS.md §1.5).
    assert!(text.contains("theta0 = 4.9"), "{text}");
}

#[test]
fn bad_scenes_exit_with_code_2_and_name_file_key_and_value() {
    let s = scene("stretch/nv500.toml");
    for (set, key, value) in [
        ("cell.diameter=7.82", "cell.diameter", "7.82"),
        ("cell.shear_modulus=3 parsecs", "cell.shear_modulus", "parsecs"),
        ("cell.shear_modulus=-3 uN/m", "cell.shear_modulus", "-0.000003"),
        ("cell.vertices=50", "cell.vertices", "50"),
        ("cell.unknown_key=1", "unknown_key", "unknown field"),
    ] {
        let out = rbc(&["check", &s, "--set", set]);
        assert_eq!(out.status.code(), Some(2), "{set}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert!(err.contains("nv500.toml") && err.contains(key) && err.contains(value), "{set}: {err}");
    }
    let out = rbc(&["check", "/nonexistent/scene.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8(out.stderr).unwrap().contains("/nonexistent/scene.toml"));
}

/// The paper's numbers that `rbc report` compares with are the paper's: every value of
/// `rbc/data/paper-oscillatory.toml` is printed on the source line it cites in
/// `../shared/paper/akerkouch-le-oscillatory-rbc.tex` (a "positive" entry's line says
/// "positive"), every case it names is one of the 36, and every row of a shape table is
/// the table's row in the source, value by value ("-" for not observed).
#[test]
fn the_report_data_are_the_papers_numbers_on_their_source_lines() {
    let tex_path = Path::new(&std::env::var("CARGO_MANIFEST_DIR").unwrap()).join("../../shared/paper/akerkouch-le-oscillatory-rbc.tex");
    let tex = std::fs::read_to_string(&tex_path).unwrap_or_else(|e| panic!("{}: {e}", tex_path.display()));
    let lines: Vec<&str> = tex.lines().collect();
    let data = rbc::report::PaperData::load().unwrap();
    let names: Vec<String> = (1..=4).flat_map(|i| (1..=3).flat_map(move |u| (1..=3).map(move |r| format!("I{i} U{u} r{r}")))).collect();
    for d in &data.displacement {
        let line = lines[d.line as usize - 1];
        match d.value_ls {
            Some(v) => {
                let text = format!("{v}");
                let alt = format!("{v:.1}");
                assert!(
                    line.contains(&format!("{text}L_s"))
                        || line.contains(&format!("{text} L_s"))
                        || line.contains(&format!("{alt} L_s"))
                        || line.contains(&format!("{alt}L_s")),
                    "L{}: no `{text} L_s`",
                    d.line
                );
            }
            None => assert!(line.contains("positive"), "L{}: no `positive`", d.line),
        }
        for c in &d.cases {
            assert!(names.contains(c), "L{}: `{c}` is not one of the 36 cases", d.line);
        }
    }
    assert_eq!(data.first_appearance.len(), 4);
    for t in &data.first_appearance {
        assert!(lines[t.line as usize - 1].contains("begin{table}"), "L{}: not the start of a table", t.line);
        for (u, row) in [("U_1", &t.u1), ("U_2", &t.u2), ("U_3", &t.u3)] {
            assert_eq!(row.len(), t.columns.len(), "{} {u}: {} values for {} columns", t.waveform, row.len(), t.columns.len());
            let source = lines[t.line as usize..t.line as usize + 25]
                .iter()
                .find(|l| l.trim_start().starts_with(&format!("${u}$")))
                .unwrap_or_else(|| panic!("{} {u}: no row", t.waveform));
            let cells: Vec<&str> = source.split('&').skip(1).map(|c| c.trim().trim_end_matches("\\\\").trim()).collect();
            assert_eq!(cells.len(), row.len(), "{} {u}: the source row {source}", t.waveform);
            for (cell, v) in cells.iter().zip(row.iter()) {
                if v.is_nan() {
                    assert_eq!(*cell, "-", "{} {u}: `{cell}` is not the table's `-`", t.waveform);
                } else {
                    assert_eq!(cell.parse::<f64>().ok(), Some(*v), "{} {u}: `{cell}` against {v}", t.waveform);
                }
            }
        }
        assert!(
            lines[t.line as usize..t.line as usize + 25].iter().any(|l| l.contains(&format!("Waveform $({}_{})$", &t.waveform[..1], &t.waveform[1..]))),
            "{}: not its table",
            t.waveform
        );
    }
}
