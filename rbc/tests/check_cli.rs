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
