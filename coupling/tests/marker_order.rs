//! The temporal order of the coupled step (`coupling.marker_scheme`), observed: the harness
//! cell (Nv = 500, h = 0.5 µm, in one process, without membrane viscosity) starting in the
//! Channel-1 flow of 2 mm/s (ramped over 0.5 ms), 1 ms at Δt = 20, 10, 5 and 2.5 µs. The
//! differences between successive halvings, d(Δt) = max over the markers of
//! |X_Δt − X_Δt/2| at 1 ms, fall as Δt^p: p = log2(d(Δt)/d(Δt/2)).
//!
//! Theory: p = 1 for the Euler markers; 2 for the BDF2 markers matched to the plasma's
//! BDF2. Measured (docs/notes/2026-12-24-bdf2-markers.md): Euler d = 19.7, 9.7, 4.8 nm,
//! p = 1.01, 1.02; BDF2 d = 2.34, 0.90, 0.35 nm, p = 1.38, 1.36 — 8–14 × smaller and not yet
//! in the asymptotic range: the lab test from 5 µs and 1.25 µs (`MARKER_DT_US`) gives
//! p = 1.46, 1.62 and 1.78, 1.89 (docs/notes/2026-12-24-step-order.md).

use std::path::PathBuf;

use coupling::step::{run_cell_side, InProcess};
use coupling::{derive, Derived};

/// The marker positions (m) after 1 ms at step `dt_s` with `overrides`.
fn positions_after_1_ms(dt_s: f64, overrides: &[&str]) -> Vec<[f64; 3]> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs/coupled/rbc-periodic-channel1-U3.toml");
    // The step set by fluid.time_step alone: the cell's and the flow's limits lifted.
    let mut sets = vec![
        format!("fluid.time_step={} us", dt_s * 1e6),
        "fluid.duration=1 ms".to_string(),
        "coupling.safety=64".to_string(),
        "coupling.strain_per_step=1".to_string(),
    ];
    sets.extend(overrides.iter().map(|s| s.to_string()));
    let scene = scene::load_scene(&path, &sets).unwrap();
    let Derived { plan, mut membrane } = derive(&scene, &path).unwrap();
    assert!((plan.dt_s - dt_s).abs() < 1e-9 * dt_s, "the step is {} s, not {dt_s} s", plan.dt_s);
    let mut fluid = plan.plasma(&scene, &path).unwrap();
    run_cell_side(&mut InProcess { fluid: &mut fluid }, &mut membrane, plan.dt_s, 0..plan.steps, |_, _, _| {}).unwrap();
    membrane.positions_m()
}

fn max_difference(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter().zip(b).map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()).fold(0.0, f64::max)
}

/// The observed orders p of the successive halvings from `first_dt_s` (four steps), and the
/// differences (m).
fn observed_orders(overrides: &[&str], first_dt_s: f64) -> (Vec<f64>, Vec<f64>) {
    let runs: Vec<Vec<[f64; 3]>> = [1.0, 0.5, 0.25, 0.125].iter().map(|&f| positions_after_1_ms(f * first_dt_s, overrides)).collect();
    let d: Vec<f64> = runs.windows(2).map(|w| max_difference(&w[0], &w[1])).collect();
    let p: Vec<f64> = d.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    println!("{overrides:?}: differences {:?} nm, orders {p:.3?}", d.iter().map(|d| d * 1e9).collect::<Vec<_>>());
    (p, d)
}

#[test]
fn the_bdf2_markers_cut_the_euler_markers_first_order_error() {
    let (euler, de) = observed_orders(&["coupling.membrane_viscosity=false"], 20e-6);
    let (bdf2, db) = observed_orders(&["coupling.membrane_viscosity=false", "coupling.marker_scheme=bdf2"], 20e-6);
    // Theory, with the tolerance of a pre-asymptotic ladder: the Euler step is first order.
    for p in &euler {
        assert!((0.9..1.2).contains(p), "the Euler markers' observed order is {p:.3}, not 1");
    }
    // Regression guards (labelled: thresholds from the measured 8–14 × and p ≈ 1.37).
    for (e, b) in de.iter().zip(&db) {
        assert!(*b < e / 4.0, "the BDF2 markers' difference {b:e} m is not below a quarter of the Euler markers' {e:e} m");
    }
    for p in &bdf2 {
        assert!(*p > 1.2, "the BDF2 markers' observed order fell to {p:.3}");
    }
}

/// The lab test: both schemes on the harness with `MARKER_SET` (overrides separated by `;`),
/// from the step `MARKER_DT_US` (µs, default 20), e.g. `MARKER_SET='coupling.interior_viscosity=6 mPa s'
/// cargo test --release -p coupling --test marker_order -- --ignored --nocapture`.
#[test]
#[ignore = "a lab tool (≈ 12 s a variant): MARKER_SET chooses the variant"]
fn both_schemes_with_the_overrides_of_marker_set() {
    let set = std::env::var("MARKER_SET").unwrap_or_default();
    let base: Vec<&str> = set.split(';').filter(|s| !s.is_empty()).collect();
    let first = std::env::var("MARKER_DT_US").ok().and_then(|s| s.parse::<f64>().ok()).unwrap_or(20.0) * 1e-6;
    observed_orders(&base, first);
    observed_orders(&base.iter().copied().chain(["coupling.marker_scheme=bdf2"]).collect::<Vec<_>>(), first);
}
