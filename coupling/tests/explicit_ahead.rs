//! The fluid participant computes each next step's explicit part (advection and history)
//! right after answering the cell, while the cell moves (`FluidSide::prepare_next`). A run
//! whose plasma does so ends bit-identical to the run by direct calls, which does not —
//! also when a step is taken back after its next part was prepared (the cell refusing the
//! step: the participant's last good state) and made again, and with the λ = 5 viscosity
//! contrast. In one process, by direct calls.

use coupling::step::{run_cell_side, CoupledError, InProcess, PlasmaLink};
use coupling::{derive, Derived, FluidSide};

/// The plasma in this process, preparing its next step ahead as the participant does;
/// at step `undo_at` it takes the step back after preparing the next and makes it again.
struct Ahead<'a> {
    fluid: &'a mut FluidSide,
    undo_at: Option<u64>,
}

impl PlasmaLink for Ahead<'_> {
    fn exchange(
        &mut self,
        step: u64,
        _time_s: f64,
        _attempt: u32,
        positions: &[[f64; 3]],
        forces: &[[f64; 3]],
        velocities: &mut [[f64; 3]],
    ) -> Result<(), CoupledError> {
        self.fluid.step(step, positions, forces, velocities)?;
        if self.undo_at == Some(step) {
            self.fluid.prepare_next();
            assert!(self.fluid.undo_last_step(), "step {step} can be taken back after its next part was prepared");
            self.fluid.step(step, positions, forces, velocities)?;
        }
        self.fluid.prepare_next();
        Ok(())
    }
}

/// The end state's bytes (membrane, plasma) of the scene with `overrides`: by direct calls,
/// or (`ahead`) with the plasma preparing each next step, taking step `undo_at` back once.
fn end_state(overrides: &[&str], ahead: bool, undo_at: Option<u64>) -> (Vec<u8>, Vec<u8>) {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs/coupled/rbc-periodic-channel1-U3.toml");
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let scene = scene::load_scene(&path, &overrides).unwrap();
    let Derived { plan, mut membrane } = derive(&scene, &path).unwrap();
    let mut fluid = plan.plasma(&scene, &path).unwrap();
    let (n, dt) = (plan.steps, plan.dt_s);
    if ahead {
        run_cell_side(&mut Ahead { fluid: &mut fluid, undo_at }, &mut membrane, dt, 0..n, |_, _, _| {}).unwrap();
    } else {
        run_cell_side(&mut InProcess { fluid: &mut fluid }, &mut membrane, dt, 0..n, |_, _, _| {}).unwrap();
    }
    (bincode::serialize(&membrane.snapshot()).unwrap(), bincode::serialize(&fluid.checkpoint(0)).unwrap())
}

#[test]
fn a_plasma_preparing_its_next_step_ahead_runs_the_same_bits() {
    for overrides in [&["fluid.duration=0.05 ms"][..], &["fluid.duration=0.05 ms", "coupling.interior_viscosity=6 mPa s"][..]] {
        let direct = end_state(overrides, false, None);
        assert_eq!(end_state(overrides, true, None), direct, "{overrides:?}: prepared ahead");
        assert_eq!(end_state(overrides, true, Some(5)), direct, "{overrides:?}: a step taken back after its next part was prepared, made again");
    }
}
