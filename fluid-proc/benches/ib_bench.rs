//! Timing of the immersed boundary's two transfers on the oscillatory pilots' grid
//! (72 × 36 × 30 cells, h = 1/3 µm, periodic x, walls in y and z) with Nv = 1000 markers on
//! a sphere of radius 3.5 µm: the spreading of the marker forces into the step's body
//! acceleration and the interpolation of the velocity at the markers, what the coupled
//! fluid side does once each per exchange. Median of repeats, plain `std::time`, on 1 and 2
//! threads; run with `cargo bench -p fluid-proc --bench ib_bench`.

use std::time::Instant;

use fluid_proc::ib::Kernel;
use fluid_proc::mac::{AxisKind, BoundaryValues, MacLayout};
use fluid_proc::markers::MarkerGrid;
use fluid_proc::Grid;

fn median(mut s: Vec<f64>) -> f64 {
    s.sort_by(|a, b| a.partial_cmp(b).unwrap());
    s[s.len() / 2]
}

fn main() {
    let h = 1e-6 / 3.0;
    let cells = Grid::new([72, 36, 30], [h; 3]).expect("grid");
    let layout = MacLayout::new(cells, [AxisKind::Periodic, AxisKind::Walls, AxisKind::Walls]).expect("layout");
    let positions: Vec<[f64; 3]> =
        cell_proc::mesh::fibonacci_sphere(1000).into_iter().map(|p| [12e-6 + 3.5e-6 * p.x, 6e-6 + 3.5e-6 * p.y, 5e-6 + 3.5e-6 * p.z]).collect();
    let forces: Vec<[f64; 3]> = positions.iter().enumerate().map(|(k, x)| [1e-12 * (k as f64).sin(), x[1] * 1e-7, -x[2] * 1e-7]).collect();
    let markers = MarkerGrid::new(layout.clone(), Kernel::Peskin4);
    let boundary = BoundaryValues::at_rest(&layout);
    let mut accel = layout.zero_velocity();
    let vel = layout.zero_velocity();
    let mut out = vec![[0.0; 3]; positions.len()];
    let repeats = 201;
    println!("ib_bench: 72x36x30 cells, Nv = 1000, peskin4, median of {repeats}");
    println!("  (a step: the spread at new positions, then the interpolation there; a further exchange: both again at the same positions)");
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        pool.install(|| {
            let (mut step_spread, mut step_interpolate, mut again_spread, mut again_interpolate) = (vec![], vec![], vec![], vec![]);
            let mut moved = positions.clone();
            for r in 0..repeats {
                // New positions each repeat (a step moves the markers), as a step sees them.
                for x in moved.iter_mut() {
                    x[0] += 1e-9 * if r % 2 == 0 { 1.0 } else { -1.0 };
                }
                let time = |f: &mut dyn FnMut(), into: &mut Vec<f64>| {
                    let t = Instant::now();
                    f();
                    into.push(t.elapsed().as_secs_f64() * 1e3);
                };
                time(
                    &mut || {
                        std::hint::black_box(markers.spread_forces(&moved, &forces, 1000.0, &mut accel));
                    },
                    &mut step_spread,
                );
                time(&mut || markers.interpolate_velocity(&vel, &boundary, &moved, &mut out), &mut step_interpolate);
                time(
                    &mut || {
                        std::hint::black_box(markers.spread_forces(&moved, &forces, 1000.0, &mut accel));
                    },
                    &mut again_spread,
                );
                time(&mut || markers.interpolate_velocity(&vel, &boundary, &moved, &mut out), &mut again_interpolate);
            }
            println!(
                "  {threads} thread(s): a step: spread {:.3} ms, interpolate {:.3} ms; again: spread {:.3} ms, interpolate {:.3} ms",
                median(step_spread),
                median(step_interpolate),
                median(again_spread),
                median(again_interpolate)
            );
        });
    }
}
