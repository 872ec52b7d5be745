//! A step that iterates the membrane viscosity through the plasma
//! (`coupling.viscous_exchanges`) answers each further exchange by correcting the plasma's
//! step for the change of the spread force (`FluidSide::step_again`,
//! `NavierStokes::correct_last_step`) instead of taking the step back and making it again
//! (`FluidSide::make_again`: `retake`, then `step`). The step is affine in its force, so the
//! two give the same run to rounding: with both noises and with the λ = 5 contrast, the
//! end membranes agree to 1e-12 of the cell's size, the exchanges per step and the fluid's
//! figures alike. In one process, by direct calls.

use coupling::step::{run_cell_side, CoupledError, InProcess, PlasmaLink};
use coupling::{derive, Derived, FluidSide};

/// The plasma in this process, making each further exchange's step again from the state
/// before it (the path before the correction).
struct MadeAgain<'a> {
    fluid: &'a mut FluidSide,
}

impl PlasmaLink for MadeAgain<'_> {
    fn exchange(
        &mut self,
        step: u64,
        _time_s: f64,
        attempt: u32,
        positions: &[[f64; 3]],
        forces: &[[f64; 3]],
        velocities: &mut [[f64; 3]],
    ) -> Result<(), CoupledError> {
        if attempt > 0 {
            self.fluid.make_again(step, positions, forces, velocities)
        } else {
            self.fluid.step(step, positions, forces, velocities)
        }
    }
}

struct End {
    positions_m: Vec<[f64; 3]>,
    exchanges: u64,
    corrections: u64,
    max_divergence: f64,
}

/// The end of the harness scene with `overrides`, each further exchange corrected
/// (`correct`) or made again.
fn end(overrides: &[&str], correct: bool) -> End {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs/coupled/rbc-periodic-channel1-U3.toml");
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let scene = scene::load_scene(&path, &overrides).unwrap();
    let Derived { plan, mut membrane } = derive(&scene, &path).unwrap();
    let mut fluid = plan.plasma(&scene, &path).unwrap();
    let (n, dt) = (plan.steps, plan.dt_s);
    if correct {
        run_cell_side(&mut InProcess { fluid: &mut fluid }, &mut membrane, dt, 0..n, |_, _, _| {}).unwrap();
    } else {
        run_cell_side(&mut MadeAgain { fluid: &mut fluid }, &mut membrane, dt, 0..n, |_, _, _| {}).unwrap();
    }
    let exchanges = membrane.exchange_stats().exchanges;
    End { positions_m: membrane.positions_m(), exchanges, corrections: fluid.corrections(), max_divergence: fluid.stats.max_divergence }
}

#[test]
fn an_exchange_answered_by_correcting_the_step_is_the_step_made_again() {
    for overrides in [
        &["fluid.duration=0.05 ms", "coupling.viscous_exchanges=4", "coupling.thermal_noise=both"][..],
        &["fluid.duration=0.05 ms", "coupling.viscous_exchanges=4", "coupling.interior_viscosity=6 mPa s"][..],
    ] {
        let (corrected, again) = (end(overrides, true), end(overrides, false));
        let off = corrected.positions_m.iter().zip(&again.positions_m).flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs())).fold(0.0, f64::max);
        println!(
            "{overrides:?}: {} exchanges ({} corrected), the end membranes {off:.3e} m apart; max |div u| {:.3e} and {:.3e} 1/s",
            corrected.exchanges, corrected.corrections, corrected.max_divergence, again.max_divergence
        );
        assert_eq!(again.corrections, 0);
        let steps = corrected.exchanges - corrected.corrections;
        assert!(corrected.corrections > steps, "{overrides:?}: most exchanges are further ones ({} of {})", corrected.corrections, corrected.exchanges);
        assert_eq!(corrected.exchanges, again.exchanges, "{overrides:?}: the same exchanges per step");
        assert!(off <= 1e-12 * 8e-6, "{overrides:?}: the end membranes are {off:e} m apart");
        assert!(corrected.max_divergence <= 1e-6 + 2.0 * again.max_divergence, "{overrides:?}: divergence");
    }
}
