//! The coupled cell at rest under thermal noise (the harness scene, Nv = 500, h = 0.5 µm, in
//! one process): its membrane energy above the rest shape, in units of (3N − 7)k_BT/2, the
//! thermometer of docs/notes/2026-12-24-implicit-membrane-viscosity.md.
//!
//! The reference is the immersed boundary's own equilibrium: the cell without membrane
//! viscosity under the plasma's noise alone, whose noise pairs with its only dissipation
//! (0.659 over 2–10 ms and 0.719 over 2–20 ms, still warming; not 1: the modes the kernel
//! cannot see are frozen). With the
//! paper's membrane viscosity and both noises each paired with its own dissipation, a
//! consistent step must give the same energy; the split heats the cell (30 × by 9 ms, then
//! a fold).
//!
//! `NOISE_MS` (default 10) and `NOISE_SET` (overrides separated by `;`) run the ignored lab
//! test on any variant and print W and the energy, e.g.
//! `NOISE_SET='coupling.thermal_noise=both;coupling.viscous_exchanges=8' cargo test --release
//! -p coupling --test coupled_noise -- --ignored --nocapture`.

use std::path::PathBuf;

use coupling::observe::Observer;
use coupling::step::{run_cell_side, InProcess};
use coupling::{derive, Derived};

/// What a run at rest measured.
struct AtRest {
    /// The mean energy above rest over [from, end], in units of (3N − 7)k_BT/2.
    energy: f64,
    /// W's mean and SD over the same window (m).
    width: (f64, f64),
    /// How the run ended.
    outcome: Result<(), String>,
}

/// The harness scene at rest for `duration_s` with `overrides`, averaged from `from_s`.
fn at_rest(overrides: &[&str], duration_s: f64, from_s: f64) -> AtRest {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs/coupled/rbc-periodic-channel1-U3.toml");
    let mut sets = vec!["fluid.inflow.velocity=0 m/s".to_string()];
    sets.extend(overrides.iter().map(|s| s.to_string()));
    let scene = scene::load_scene(&path, &sets).unwrap();
    let Derived { plan, mut membrane } = derive(&scene, &path).unwrap();
    let mut fluid = plan.plasma(&scene, &path).unwrap();
    let dt = plan.dt_s;
    let steps = (duration_s / dt).round() as u64;
    let kt = scene::units::BOLTZMANN * scene.cell.as_ref().unwrap().temperature.si();
    let equipartition = (3.0 * membrane.marker_count() as f64 - 7.0) / 2.0 * kt;
    let mut observer = Observer::new(&scene, &membrane);
    let (mut rest, mut energy, mut width) = (None, (0.0, 0usize), (0.0, 0.0, 0usize));
    let every_ms = (1e-3 / dt).round() as u64;
    let start = std::time::Instant::now();
    let outcome = run_cell_side(&mut InProcess { fluid: &mut fluid }, &mut membrane, dt, 0..steps, |k, m, _| {
        let t = (k + 1) as f64 * dt;
        if k % 10 == 0 {
            // The energy of the step's force evaluation, at the step's start.
            let e = m.solver().energies.membrane.iter().map(|(_, e)| e).sum::<f64>() * m.solver().model.units.energy_j;
            let r = *rest.get_or_insert(e);
            if t >= from_s {
                energy = (energy.0 + e - r, energy.1 + 1);
            }
            let w = observer.sample(t, m).lengths_m[2];
            if t >= from_s {
                width = (width.0 + w, width.1 + w * w, width.2 + 1);
            }
            if (k + 1) % every_ms < 10 {
                println!(
                    "  t {:.2} ms: energy above rest {:.3}, W {:.4} um ({:.0} s)",
                    t * 1e3,
                    (e - r) / equipartition,
                    w * 1e6,
                    start.elapsed().as_secs_f64()
                );
            }
        }
    });
    let n = width.2.max(1) as f64;
    let mean = width.0 / n;
    AtRest {
        energy: energy.0 / energy.1.max(1) as f64 / equipartition,
        width: (mean, (width.1 / n - mean * mean).max(0.0).sqrt()),
        outcome: outcome.map_err(|e| e.to_string()),
    }
}

fn report(name: &str, r: &AtRest) {
    println!("{name}: energy above rest {:.3} x (3N-7)k_BT/2, W {:.4} +- {:.4} um, {:?}", r.energy, r.width.0 * 1e6, r.width.1 * 1e6, r.outcome);
}

/// 4 ms at rest, averaged over 1–4 ms. The implicit membrane viscosity (4 Anderson-
/// accelerated exchanges at a quarter of the local mobility: 0.658 against 0.659 over
/// 2–10 ms, 4 % warm over 2–20 ms, where 8 exchanges are within 1 %,
/// docs/notes/2026-12-24-noisy-r1-cases.md) is within 20 % of the reference's energy; the
/// split, with the same noises, more than 50 % above it. A guard of the early transient:
/// the bounds are wide because a 3 ms average of a handful of slow shape modes scatters by
/// about 10 %, and the cell is still warming.
#[test]
fn the_implicit_membrane_viscosity_keeps_a_noisy_cell_at_the_immersed_boundarys_equilibrium() {
    let (duration, from) = (4e-3, 1e-3);
    let reference = at_rest(&["coupling.membrane_viscosity=false", "coupling.thermal_noise=fluid"], duration, from);
    report("reference (no membrane viscosity, plasma noise)", &reference);
    let implicit = at_rest(&["coupling.thermal_noise=both", "coupling.viscous_exchanges=4", "coupling.viscous_mobility_factor=0.25"], duration, from);
    report("implicit (both noises, 4 exchanges, m/4)", &implicit);
    let split = at_rest(&["coupling.thermal_noise=both"], duration, from);
    report("split (both noises)", &split);
    assert!(reference.outcome.is_ok() && implicit.outcome.is_ok(), "the reference and the implicit step must complete");
    assert!(reference.energy > 0.3 && reference.energy < 1.0, "the reference must be thermal and below equipartition: {}", reference.energy);
    let ratio = implicit.energy / reference.energy;
    assert!((ratio - 1.0).abs() < 0.2, "the implicit step's energy is {ratio:.3} x the reference's");
    assert!(split.energy > 1.5 * reference.energy, "the split must heat the cell: {:.3} against {:.3}", split.energy, reference.energy);
}

/// The lab test: `NOISE_SET` for `NOISE_MS` (module docs), averaged from 2 ms.
#[test]
#[ignore = "a lab tool (minutes): NOISE_SET and NOISE_MS choose the variant"]
fn a_cell_at_rest_with_the_noise_of_noise_set() {
    let ms: f64 = std::env::var("NOISE_MS").ok().and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let set = std::env::var("NOISE_SET").unwrap_or_else(|_| "coupling.thermal_noise=both".into());
    let overrides: Vec<&str> = set.split(';').filter(|s| !s.is_empty()).collect();
    let r = at_rest(&overrides, ms * 1e-3, 2e-3);
    report(&set, &r);
}
