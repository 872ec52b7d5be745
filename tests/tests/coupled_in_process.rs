//! The two sides of the IB coupling driven in one process by direct calls (no transport):
//! a red blood cell (Nv = 500, no cytosol) on the axis of Channel-1's periodic
//! cross-section in developed flow at 2 mm/s. The chain — membrane forces (N) → spreading
//! → Navier–Stokes step → interpolation → markers moved — conserves force to round-off,
//! carries the cell downstream between the mean and the centreline velocity, keeps it on
//! the axis, and keeps its area and volume.

use cell_proc::coupled::CoupledMembrane;
use cell_proc::model::CellModel;
use fluid_proc::ib::Kernel;
use fluid_proc::mac::{AxisKind, BoundaryValues, MacLayout};
use fluid_proc::markers::MarkerGrid;
use fluid_proc::ns::{developed_profile, NavierStokes, TimeScheme};
use fluid_proc::Grid;

const MU: f64 = 1.2e-3;
const RHO: f64 = 1000.0;

#[test]
fn a_cell_on_the_axis_of_a_periodic_channel_is_carried_downstream_on_the_axis() {
    let scene_path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/stretch/nv500.toml");
    let mut s = scene::load_scene(&scene_path, &["cell.cytosol.enabled=false".to_string()]).unwrap();
    s.stretch = None;
    let (lx, ly, lz) = (24e-6, 12e-6, 10e-6);
    let centre = [0.5 * lx, 0.5 * ly, 0.5 * lz];
    let mut cell = CoupledMembrane::new(CellModel::from_scene(&s).unwrap(), centre, 0.05).unwrap();
    let x0 = cell.positions_m();
    let ext: Vec<f64> = (0..3).map(|a| x0.iter().map(|p| p[a]).fold(f64::MIN, f64::max) - x0.iter().map(|p| p[a]).fold(f64::MAX, f64::min)).collect();
    println!("cell extent {:.2} x {:.2} x {:.2} um", ext[0] * 1e6, ext[1] * 1e6, ext[2] * 1e6);

    let h = 0.5e-6;
    let grid = Grid::new([48, 24, 20], [h, h, h]).unwrap();
    let layout = MacLayout::new(grid, [AxisKind::Periodic, AxisKind::Walls, AxisKind::Walls]).unwrap();
    let dt = cell.stable_step_s(MU, 1.0, 0.5).step_s;
    println!("dt = {dt:.3e} s");
    let mut ns = NavierStokes::new(layout.clone(), MU / RHO, dt, TimeScheme::Bdf2).unwrap();
    let u_mean = 2e-3;
    let profile = developed_profile(&grid).unwrap();
    let g = layout.component[0];
    for (m, u) in ns.vel[0].iter_mut().enumerate() {
        let [_, j, k] = g.ijk(m);
        *u = u_mean * profile[j + 24 * k];
    }
    let u_centre = profile.iter().cloned().fold(0.0, f64::max) * u_mean;
    let markers = MarkerGrid::new(layout.clone(), Kernel::Peskin4);
    assert_eq!(markers.first_unsupported(&x0), None, "the cell must clear the walls by the kernel support");
    let bv = BoundaryValues::at_rest(&layout);
    let mut accel = layout.zero_velocity();
    let mut velocities = vec![[0.0; 3]; cell.marker_count()];
    let mut worst_residual = 0.0f64;
    let steps = (1e-3 / dt).round() as u64;
    for _ in 0..steps {
        let (forces, _) = cell.forces_n();
        let x = cell.positions_m();
        let report = markers.spread_forces(&x, &forces, RHO, &mut accel);
        worst_residual = worst_residual.max(report.relative_residual);
        ns.step(&bv, Some(u_mean * ly * lz), Some(&accel)).unwrap();
        markers.interpolate_velocity(&ns.vel, &bv, &x, &mut velocities);
        cell.advance(&velocities, dt).unwrap();
    }
    let t = steps as f64 * dt;
    let sm = cell.summary();
    let speed = (sm.centroid_m[0] - centre[0]) / t;
    println!(
        "after {steps} steps ({t:.3e} s): cell speed {:.4} mm/s (mean {:.1}, centreline {:.3} mm/s), off-axis ({:.1e}, {:.1e}) m, area error {:.2e}, volume error {:.2e}, worst force residual {worst_residual:.1e}",
        speed * 1e3,
        u_mean * 1e3,
        u_centre * 1e3,
        sm.centroid_m[1] - centre[1],
        sm.centroid_m[2] - centre[2],
        sm.area_rel_err,
        sm.volume_rel_err
    );
    assert!(worst_residual < 1e-12, "action = reaction: {worst_residual:e}");
    assert!(speed > u_mean && speed < u_centre, "cell speed {speed:e} m/s");
    assert!((sm.centroid_m[1] - centre[1]).abs() < 2e-8 && (sm.centroid_m[2] - centre[2]).abs() < 2e-8, "the cell left the axis");
    assert!(sm.area_rel_err.abs() < 0.01 && sm.volume_rel_err.abs() < 0.01);
}
