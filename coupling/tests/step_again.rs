//! A step that iterates the membrane viscosity through the plasma
//! (`coupling.viscous_exchanges`) answers each further exchange by correcting the plasma's
//! step for the change of the spread force (`FluidSide::step_again`,
//! `NavierStokes::correct_last_step`) instead of taking the step back and making it again
//! (`FluidSide::make_again`: `retake`, then `step`; `set_step_corrections(false)`). The step is affine in its force, so the
//! two give the same run to rounding: with both noises and with the λ = 5 contrast, the
//! end membranes agree to 1e-12 of the cell's size, the exchanges of every step are the
//! same, and so are the fluid's driving acceleration (1e-10) and steps. In one process, by
//! direct calls. A solver whose step was taken back behind the fluid side's back makes the
//! step again.

use coupling::step::{run_cell_side, InProcess};
use coupling::{derive, Derived};

struct End {
    positions_m: Vec<[f64; 3]>,
    /// The exchanges made up to each step.
    exchanges: Vec<u64>,
    corrections: u64,
    stats: coupling::step::FluidStats,
}

/// The end of the harness scene with `overrides`, each further exchange corrected
/// (`correct`) or made again.
fn end(overrides: &[&str], correct: bool) -> End {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs/coupled/rbc-periodic-channel1-U3.toml");
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let scene = scene::load_scene(&path, &overrides).unwrap();
    let Derived { plan, mut membrane } = derive(&scene, &path).unwrap();
    let mut fluid = plan.plasma(&scene, &path).unwrap();
    fluid.set_step_corrections(correct);
    let (n, dt) = (plan.steps, plan.dt_s);
    let mut exchanges = Vec::new();
    let count = |_: u64, m: &cell_proc::coupled::CoupledMembrane, _: std::time::Duration| exchanges.push(m.exchange_stats().exchanges);
    run_cell_side(&mut InProcess { fluid: &mut fluid }, &mut membrane, dt, 0..n, count).unwrap();
    End { positions_m: membrane.positions_m(), exchanges, corrections: fluid.corrections(), stats: fluid.stats }
}

#[test]
fn an_exchange_answered_by_correcting_the_step_is_the_step_made_again() {
    for overrides in [
        &["fluid.duration=0.05 ms", "coupling.viscous_exchanges=4", "coupling.thermal_noise=both"][..],
        &["fluid.duration=0.05 ms", "coupling.viscous_exchanges=4", "coupling.interior_viscosity=6 mPa s"][..],
    ] {
        let (corrected, again) = (end(overrides, true), end(overrides, false));
        let off = corrected.positions_m.iter().zip(&again.positions_m).flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs())).fold(0.0, f64::max);
        let (c, a) = (&corrected.stats, &again.stats);
        let total = *corrected.exchanges.last().unwrap();
        println!(
            "{overrides:?}: {} steps, {total} exchanges ({} corrected), the end membranes {off:.3e} m apart; max |div u| {:.3e} and {:.3e} 1/s, max |c| {:.6e} and {:.6e} m/s^2",
            corrected.exchanges.len(),
            corrected.corrections,
            c.max_divergence,
            a.max_divergence,
            c.max_forcing,
            a.max_forcing
        );
        assert_eq!(again.corrections, 0);
        assert_eq!(corrected.corrections, total - corrected.exchanges.len() as u64, "{overrides:?}: every further exchange is a correction");
        assert!(corrected.corrections > corrected.exchanges.len() as u64, "{overrides:?}: most exchanges are further ones");
        assert_eq!(corrected.exchanges, again.exchanges, "{overrides:?}: the same exchanges in every step");
        assert!(off <= 1e-12 * 8e-6, "{overrides:?}: the end membranes are {off:e} m apart");
        // The fluid's figures: the same steps and driving acceleration; the divergence at
        // round-off on both paths (its value is rounding, not comparable).
        assert_eq!(c.steps, a.steps);
        for (x, y) in [(c.max_forcing, a.max_forcing), (c.max_forcing_change, a.max_forcing_change)] {
            assert!((x - y).abs() <= 1e-10 * y.abs(), "{overrides:?}: the driving acceleration {x:e} against {y:e}");
        }
        assert!(c.max_divergence <= 1e-9 && a.max_divergence <= 1e-9, "{overrides:?}: divergence {c:?} {a:?}");
    }
}

/// `step_again` after the solver's own step was taken back (the public `ns` undone directly)
/// makes the step, the same bits as a first step with those forces.
#[test]
fn a_step_taken_back_behind_the_fluid_sides_back_is_made_again() {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs/coupled/rbc-periodic-channel1-U3.toml");
    let scene = scene::load_scene(&path, &["fluid.duration=0.05 ms".to_string()]).unwrap();
    let Derived { plan, membrane } = derive(&scene, &path).unwrap();
    let positions = membrane.exchange_positions_m();
    let forces: Vec<[f64; 3]> = (0..positions.len()).map(|m| [1e-12 * (m % 7) as f64, -1e-12 * (m % 5) as f64, 2e-13]).collect();
    let (mut fluid, mut fresh) = (plan.plasma(&scene, &path).unwrap(), plan.plasma(&scene, &path).unwrap());
    let (mut v, mut v_fresh) = (vec![[0.0; 3]; positions.len()], vec![[0.0; 3]; positions.len()]);
    fluid.step(0, &positions, &vec![[0.0; 3]; positions.len()], &mut v).unwrap();
    assert!(fluid.ns.undo_last_step());
    fluid.step_again(0, &positions, &forces, &mut v).unwrap();
    fresh.step(0, &positions, &forces, &mut v_fresh).unwrap();
    assert_eq!(v, v_fresh);
    assert_eq!((fluid.corrections(), fluid.stats), (0, fresh.stats));
}
