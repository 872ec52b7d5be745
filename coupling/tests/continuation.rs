//! A coupled run continued from its state after half its steps — the state serialised as a
//! checkpoint payload, read back into a membrane and a plasma built afresh from the scene —
//! ends bit-identical to the run that was not interrupted: the membrane (positions, Vⁿ⁻¹,
//! cytosol), the plasma (velocity, pressure, the BDF2 history, the flow-rate forcing, the
//! splitting viscosity of λ = 5) and the fluid side's figures. In one process, by direct
//! calls; the participants' checkpoints and `rbc run --resume` are tested end to end.

use std::path::PathBuf;

use coupling::checkpoint::FluidCheckpoint;
use coupling::step::{run_cell_side, InProcess};
use coupling::{derive, Derived};

fn scene_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs/coupled/rbc-periodic-channel1-U3.toml")
}

/// The bytes of each side's state after the run: (membrane, fluid).
type States = (Vec<u8>, Vec<u8>);

fn states(membrane: &cell_proc::coupled::CoupledMembrane, fluid: &coupling::FluidSide) -> States {
    (bincode::serialize(&membrane.snapshot()).unwrap(), bincode::serialize(&fluid.checkpoint(0)).unwrap())
}

/// Runs the scene with `overrides` straight through, and again stopped after half its
/// steps and continued from its serialised state in new solvers; returns both end states
/// and the state at the split.
fn straight_and_continued(overrides: &[&str]) -> (States, States, States) {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let path = scene_path();
    let scene = scene::load_scene(&path, &overrides).unwrap();
    let Derived { plan, mut membrane } = derive(&scene, &scene_path()).unwrap();
    let mut fluid = plan.plasma(&scene, &path).unwrap();
    let (n, dt) = (plan.steps, plan.dt_s);
    run_cell_side(&mut InProcess { fluid: &mut fluid }, &mut membrane, dt, 0..n, |_, _, _| {}).unwrap();
    let straight = states(&membrane, &fluid);

    let Derived { plan, mut membrane } = derive(&scene, &scene_path()).unwrap();
    let mut fluid = plan.plasma(&scene, &path).unwrap();
    let split = n / 2;
    run_cell_side(&mut InProcess { fluid: &mut fluid }, &mut membrane, dt, 0..split, |_, _, _| {}).unwrap();
    let at_split = states(&membrane, &fluid);
    drop((membrane, fluid));

    let Derived { plan, mut membrane } = derive(&scene, &scene_path()).unwrap();
    let mut fluid = plan.plasma(&scene, &path).unwrap();
    membrane.restore(bincode::deserialize(&at_split.0).unwrap()).unwrap();
    fluid.restore(bincode::deserialize::<FluidCheckpoint>(&at_split.1).unwrap()).unwrap();
    run_cell_side(&mut InProcess { fluid: &mut fluid }, &mut membrane, dt, split..n, |_, _, _| {}).unwrap();
    (straight, states(&membrane, &fluid), at_split)
}

/// Asserts that the run with `overrides` continued from its state at half its steps ends
/// bit-identical to the run not stopped, and that its second half changes the state;
/// returns the straight run's end state.
fn continued_bit_identical(overrides: &[&str]) -> States {
    let (straight, continued, at_split) = straight_and_continued(overrides);
    assert_ne!(straight, at_split, "the second half must change the state");
    assert!(straight.0 == continued.0, "membrane state differs");
    assert!(straight.1 == continued.1, "fluid state differs");
    straight
}

#[test]
fn a_coupled_run_continued_from_its_state_is_bit_identical() {
    continued_bit_identical(&["fluid.duration=0.1 ms"]);
}

#[test]
fn a_coupled_run_with_contrast_cytosol_and_both_noises_continued_from_its_state_is_bit_identical() {
    let overrides = [
        "fluid.duration=0.06 ms",
        "cell.cytosol.enabled=true",
        "cell.cytosol.viscosity=4.8 mPa s",
        "coupling.interior_viscosity=6 mPa s",
        "coupling.thermal_noise=both",
    ];
    let scene = scene::load_scene(&scene_path(), &overrides.map(String::from)).unwrap();
    let Derived { plan, membrane } = derive(&scene, &scene_path()).unwrap();
    assert!(membrane.has_thermal_noise() && membrane.cytosol().is_some(), "the case must have noise and a cytosol");
    let fluid = plan.plasma(&scene, &scene_path()).unwrap();
    assert!(fluid.contrast.is_some(), "the case must have the grid's contrast");
    assert!(fluid.ns.thermal_fluctuations().is_some(), "\"both\" must put the random stress into the plasma");
    continued_bit_identical(&overrides);
}

/// The two-level membrane viscosity (`coupling.viscous_patches`) keeps no state beyond the
/// positions (its coarse mobility is rebuilt from them every step), so a continued run ends
/// bit-identical too; and the patches change the run (the step is taken).
#[test]
fn a_coupled_run_with_the_two_level_viscosity_and_noise_continued_from_its_state_is_bit_identical() {
    let overrides = ["fluid.duration=0.06 ms", "coupling.viscous_patches=32", "coupling.thermal_noise=both"];
    let scene = scene::load_scene(&scene_path(), &overrides.map(String::from)).unwrap();
    assert!(derive(&scene, &scene_path()).unwrap().membrane.coarse_mobility().is_some_and(|c| c.patches() == 32), "the case must have the two-level step");
    let straight = continued_bit_identical(&overrides);
    let (local, _, _) = straight_and_continued(&overrides[..1].iter().chain(&overrides[2..]).copied().collect::<Vec<_>>());
    assert_ne!(local.0, straight.0, "the patches must change the membrane's course");
}

/// The implicit membrane viscosity through the plasma (`coupling.viscous_exchanges`):
/// each step is made again for each further exchange, and its iteration ends with the step,
/// so a continued run ends bit-identical too; the exchanges change the run.
#[test]
fn a_coupled_run_with_iterated_exchanges_and_both_noises_continued_from_its_state_is_bit_identical() {
    let overrides = ["fluid.duration=0.06 ms", "coupling.viscous_exchanges=3", "coupling.thermal_noise=both"];
    let straight = continued_bit_identical(&overrides);
    let (split, _, _) = straight_and_continued(&[overrides[0], overrides[2]]);
    assert_ne!(split.0, straight.0, "the exchanges must change the membrane's course");
}

/// The BDF2 markers (`coupling.marker_scheme = "bdf2"`) carry Xⁿ⁻¹ in the membrane's state,
/// so a continued run ends bit-identical too (a state without Xⁿ⁻¹ would restart with an
/// Euler step and differ); the scheme changes the run.
#[test]
fn a_coupled_run_with_the_bdf2_markers_continued_from_its_state_is_bit_identical() {
    let overrides = ["fluid.duration=0.06 ms", "coupling.marker_scheme=bdf2", "coupling.thermal_noise=both"];
    let straight = continued_bit_identical(&overrides);
    let (euler, _, _) = straight_and_continued(&[overrides[0], overrides[2]]);
    assert_ne!(euler.0, straight.0, "the BDF2 markers must change the membrane's course");
}

#[test]
fn a_state_of_another_scene_is_refused_naming_what_differs() {
    let path = scene_path();
    let small = scene::load_scene(&path, &[]).unwrap();
    let with_cytosol = scene::load_scene(&path, &["cell.cytosol.enabled=true".to_string()]).unwrap();
    let a = derive(&small, &path).unwrap();
    let mut b = derive(&with_cytosol, &path).unwrap();
    let err = b.membrane.restore(a.membrane.snapshot()).unwrap_err();
    assert!(err.contains("cytosol"), "{err}");
}
