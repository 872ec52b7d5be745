//! Markers on the three MAC layouts: action = reaction when spreading, exact interpolation
//! of linear fields (the inflow face included), and spreading adjoint to interpolation on
//! the solver's unknowns.

use crate::common;

use common::Rng;
use fluid_proc::ib::Kernel;
use fluid_proc::mac::{AxisKind, BoundaryValues, MacLayout};
use fluid_proc::markers::MarkerGrid;
use fluid_proc::ns::{NavierStokes, TimeScheme};
use fluid_proc::Grid;

const LAYOUTS: [[AxisKind; 3]; 3] = [
    [AxisKind::Periodic, AxisKind::Walls, AxisKind::Walls],
    [AxisKind::InflowOutflow, AxisKind::Walls, AxisKind::Walls],
    [AxisKind::Periodic, AxisKind::Periodic, AxisKind::Walls],
];

fn layout(kinds: [AxisKind; 3]) -> MacLayout {
    MacLayout::new(Grid::new([16, 12, 10], [0.5e-6, 0.5e-6, 0.5e-6]).unwrap(), kinds).unwrap()
}

/// Markers at least `margin` (m) from every face of the box.
fn markers(rng: &mut Rng, lay: &MacLayout, n: usize, margin: f64) -> Vec<[f64; 3]> {
    let ext = lay.cells.extent();
    (0..n).map(|_| [0, 1, 2].map(|a| margin + (ext[a] - 2.0 * margin) * 0.5 * (rng.next_f64() + 1.0))).collect()
}

#[test]
fn spreading_conserves_force_and_interpolation_is_exact_for_linear_fields_on_every_layout() {
    for kinds in LAYOUTS {
        for kernel in [Kernel::Peskin4, Kernel::Roma3] {
            let lay = layout(kinds);
            let grid = MarkerGrid::new(lay.clone(), kernel);
            let mut rng = Rng(21);
            let xs = markers(&mut rng, &lay, 50, 1.6e-6);
            assert_eq!(grid.first_unsupported(&xs), None);
            let fs: Vec<[f64; 3]> = (0..xs.len()).map(|_| [rng.next_f64() * 1e-12, rng.next_f64() * 1e-12, rng.next_f64() * 1e-12]).collect();
            let mut accel = lay.zero_velocity();
            let report = grid.spread_forces(&xs, &fs, 1000.0, &mut accel);
            assert!(report.relative_residual < 1e-13, "{kinds:?} {kernel:?}: residual {:e}", report.relative_residual);

            // A linear velocity field (periodic axes: constant along them) is interpolated
            // exactly; on the channel, face 0 comes from the inflow values.
            let slope = |a: usize| if kinds[a] == AxisKind::Periodic { 0.0 } else { 1e3 };
            let field = |c: usize, x: [f64; 3]| 1e-3 * (c as f64 + 1.0) + (0..3).map(|a| slope(a) * (a as f64 + 1.0) * 1e-3 * x[a]).sum::<f64>();
            let ns = NavierStokes::new(lay.clone(), 1.2e-6, 1e-5, TimeScheme::Bdf2).unwrap();
            let vel = [0, 1, 2].map(|c| (0..lay.component[c].len()).map(|m| field(c, ns.position(c, m))).collect::<Vec<_>>());
            let mut bv = BoundaryValues::at_rest(&lay);
            let [_, ny, _] = lay.cells.n;
            for (r, u) in bv.inflow.iter_mut().enumerate() {
                let (j, k) = (r % ny, r / ny);
                *u = field(0, [0.0, (j as f64 + 0.5) * 0.5e-6, (k as f64 + 0.5) * 0.5e-6]);
            }
            let mut out = vec![[0.0; 3]; xs.len()];
            grid.interpolate_velocity(&vel, &bv, &xs, &mut out);
            let err = xs.iter().zip(&out).map(|(x, o)| (0..3).map(|c| (o[c] - field(c, *x)).abs()).fold(0.0, f64::max)).fold(0.0, f64::max);
            assert!(err < 1e-15, "{kinds:?} {kernel:?}: linear interpolation error {err:e} m/s");

            // Adjoint: Σ F·U(X) = Σ ρ a · u dV over the solver's unknowns.
            let lhs: f64 = fs.iter().zip(&out).map(|(f, u)| f[0] * u[0] + f[1] * u[1] + f[2] * u[2]).sum();
            let dv = lay.cells.h.iter().product::<f64>();
            let rhs: f64 = (0..3).map(|c| accel[c].iter().zip(&vel[c]).map(|(a, u)| 1000.0 * a * u * dv).sum::<f64>()).sum();
            assert!((lhs - rhs).abs() < 1e-12 * lhs.abs(), "{kinds:?} {kernel:?}: adjoint {lhs:e} vs {rhs:e}");
        }
    }
}

#[test]
fn a_marker_next_to_the_inflow_loses_its_face_zero_share_and_the_report_says_so() {
    let lay = layout(LAYOUTS[1]);
    let grid = MarkerGrid::new(lay.clone(), Kernel::Peskin4);
    let x = [[0.3e-6, 3e-6, 2.5e-6]];
    assert_eq!(grid.first_unsupported(&x), Some(0));
    let mut accel = lay.zero_velocity();
    let report = grid.spread_forces(&x, &[[1e-12, 0.0, 0.0]], 1000.0, &mut accel);
    println!("{report:?}");
    assert!(report.relative_residual > 1e-3, "the inflow face's share must be reported missing");
    assert!(report.grid_force_n[0] < report.marker_force_n[0]);
}

/// The kernels a marker grid keeps from its last positions are those positions' only: a
/// spread, an interpolation and the support check at other positions (one marker moved by
/// a rounding step, markers near the walls, fewer markers) equal a fresh grid's, bit for
/// bit, on every layout, and a clone answers as its original.
#[test]
fn the_kernels_kept_from_the_last_positions_serve_only_those_positions() {
    for kinds in LAYOUTS {
        let lay = layout(kinds);
        let kept = MarkerGrid::new(lay.clone(), Kernel::Peskin4);
        let mut rng = Rng(31);
        let a = markers(&mut rng, &lay, 40, 1.6e-6);
        let mut b = a.clone();
        b[17][1] = f64::from_bits(b[17][1].to_bits() + 1);
        let near = markers(&mut rng, &lay, 40, 0.2e-6);
        let fewer = a[..25].to_vec();
        let fs: Vec<[f64; 3]> = (0..a.len()).map(|_| [rng.next_f64() * 1e-12, rng.next_f64() * 1e-12, rng.next_f64() * 1e-12]).collect();
        let vel = lay.zero_velocity().map(|c| c.iter().enumerate().map(|(m, _)| ((m as f64) * 0.37).sin()).collect::<Vec<f64>>());
        let bv = BoundaryValues::at_rest(&lay);
        let transfer = |grid: &MarkerGrid, xs: &[[f64; 3]]| {
            let mut accel = lay.zero_velocity();
            let report = grid.spread_forces(xs, &fs[..xs.len()], 1000.0, &mut accel);
            let mut out = vec![[0.0; 3]; xs.len()];
            grid.interpolate_velocity(&vel, &bv, xs, &mut out);
            (accel, report, out, grid.first_unsupported(xs))
        };
        for xs in [&a, &b, &near, &fewer, &a] {
            let fresh = transfer(&MarkerGrid::new(lay.clone(), Kernel::Peskin4), xs);
            assert_eq!(transfer(&kept, xs), fresh, "{kinds:?}");
            assert_eq!(transfer(&kept.clone(), xs), fresh, "{kinds:?}: a clone");
        }
        // The support check is the layouts' own rule, marker by marker.
        let first = near.iter().position(|x| kept.field_layouts().iter().any(|f| !f.fully_supported(Kernel::Peskin4, *x)));
        assert!(first.is_some(), "{kinds:?}: some markers this close to the walls must be unsupported");
        assert_eq!(kept.first_unsupported(&near), first, "{kinds:?}");
    }
}
