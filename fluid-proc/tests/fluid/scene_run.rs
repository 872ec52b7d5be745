//! The fluid scene runner as a library: waveforms from `[fluid.inflow]`, the forcing
//! getter as a pressure drop, and the outputs of a short run.

use std::path::{Path, PathBuf};

use fluid_proc::scene_run::{run_fluid_scene, waveform_from_spec, PROFILE_HEADER, SERIES_HEADER};
use fluid_proc::Waveform;

fn i0() -> PathBuf {
    Path::new(&std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR when it runs tests and benches"))
        .join("../configs/channel/periodic-channel1-I0U3.toml")
}

fn load(over: &[&str]) -> scene::Scene {
    let o: Vec<String> = over.iter().map(|s| s.to_string()).collect();
    scene::load_scene(&i0(), &o).unwrap()
}

#[test]
fn every_inflow_kind_builds_its_waveform() {
    let s = load(&[]);
    let w = waveform_from_spec(s.fluid.unwrap().inflow.as_ref().unwrap(), &i0()).unwrap();
    assert_eq!(w, Waveform::constant(2e-3, 0.0, 0.5e-3).unwrap());
    let s = load(&["fluid.inflow={kind = \"stepwise\", forward_velocity = \"2 mm/s\", period = \"100 ms\", ramp_time = \"1 ms\"}"]);
    let w = waveform_from_spec(s.fluid.unwrap().inflow.as_ref().unwrap(), &i0()).unwrap();
    assert_eq!(w, Waveform::stepwise(2e-3, 0.1, 1e-3).unwrap());
    // A ramp longer than T/5 is refused by the constructor, naming the parameter.
    let s = load(&["fluid.inflow={kind = \"stepwise\", forward_velocity = \"2.1 mm/s\", period = \"100 ms\", ramp_time = \"30 ms\"}"]);
    let e = waveform_from_spec(s.fluid.unwrap().inflow.as_ref().unwrap(), &i0()).unwrap_err().to_string();
    assert!(e.contains("fluid.inflow") && e.contains("ramp"), "{e}");
    // A table file is read relative to the scene file; a missing one names the key.
    let s = load(&["fluid.inflow={kind = \"table\", file = \"no-such-waveform.csv\"}"]);
    let e = waveform_from_spec(s.fluid.unwrap().inflow.as_ref().unwrap(), &i0()).unwrap_err().to_string();
    assert!(e.contains("fluid.inflow.file") && e.contains("configs/channel/no-such-waveform.csv"), "{e}");
}

#[test]
fn a_short_backward_euler_run_writes_series_and_profile_with_the_steady_pressure_drop() {
    let s = load(&["fluid.scheme=backward-euler", "fluid.duration=1 ms", "fluid.time_step=0.05 ms"]);
    let out = std::env::temp_dir().join(format!("fluid-scene-run-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let r = run_fluid_scene(&s, &i0(), &out, None).unwrap();
    assert_eq!(r.status, scene::Status::Ok, "{}", r.message);
    assert_eq!(r.steps, 20);
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    assert_eq!(series.lines().next().unwrap(), SERIES_HEADER);
    assert_eq!(series.lines().count(), 21);
    assert!(out.join("final_state.bin").exists());
    let profile = std::fs::read_to_string(out.join("profile.csv")).unwrap();
    assert_eq!(profile.lines().next().unwrap(), PROFILE_HEADER);
    // Steady Δp = ρ c L_x against the duct series G L_x = 2 × 2.89e5 Pa/m × 24 µm, within
    // the 0.5 µm grid's error (−0.8 %).
    let dp = r.results["final_pressure_drop_pa"].as_f64().unwrap();
    assert!((dp / (2.0 * 2.89e5 * 24e-6) - 1.0).abs() < 0.02, "Δp = {dp}");
    let _ = std::fs::remove_dir_all(&out);
}
