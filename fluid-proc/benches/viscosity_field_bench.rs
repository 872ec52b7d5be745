//! Timing of building the variable-viscosity field from an indicator (the cell-centred μ
//! and its three edge arrays), which the periodic channel does every coupled step of a
//! viscosity-contrast scene: on the oscillatory pilots' grid (72 × 36 × 30 cells, h = 1/3 µm)
//! with a sphere of radius 3.5 µm at λ = 5, on 1 and 2 threads. Median of repeats, plain
//! `std::time`; run with `cargo bench -p fluid-proc --bench viscosity_field_bench`.

use std::time::Instant;

use fluid_proc::variable_viscosity::{EdgeAverage, ViscosityField};
use fluid_proc::Grid;

fn median(mut s: Vec<f64>) -> f64 {
    s.sort_by(|a, b| a.partial_cmp(b).unwrap());
    s[s.len() / 2]
}

fn main() {
    let n = [72usize, 36, 30];
    let h = 1e-6 / 3.0;
    let cells = Grid::new(n, [h; 3]).expect("grid");
    let centre = [12e-6, 6e-6, 5e-6];
    let indicator: Vec<f64> = (0..cells.len())
        .map(|m| {
            let (i, j, k) = (m % n[0], (m / n[0]) % n[1], m / (n[0] * n[1]));
            let x = [(i as f64 + 0.5) * h - centre[0], (j as f64 + 0.5) * h - centre[1], (k as f64 + 0.5) * h - centre[2]];
            let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
            (0.5 - (r - 3.5e-6) / (2.0 * h)).clamp(0.0, 1.0)
        })
        .collect();
    let repeats = 21;
    println!("viscosity_field_bench: {}x{}x{} cells, lambda = 5, median of {repeats}", n[0], n[1], n[2]);
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        pool.install(|| {
            for average in [EdgeAverage::Arithmetic, EdgeAverage::Harmonic] {
                let ms = median(
                    (0..repeats)
                        .map(|_| {
                            let t = Instant::now();
                            let f = ViscosityField::from_indicator(cells, &indicator, 1.2e-3, 6e-3, average).expect("field");
                            std::hint::black_box(&f);
                            t.elapsed().as_secs_f64() * 1e3
                        })
                        .collect(),
                );
                println!("  {threads} thread(s), {average:?}: {ms:.3} ms");
            }
        });
    }
}
