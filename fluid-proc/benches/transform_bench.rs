//! Timing of one transform solve on 150×100×100: the pressure Poisson solve (`NeumannFace`
//! on every axis, α = 0) and the u-velocity Helmholtz solve (`DirichletNeumannNode` in x,
//! `DirichletFace` in y and z, α = ρ/Δt, β = μ), on 1 and 2 threads; the FFTW peer of the
//! pressure solve is `benches/peer/fftw_peer.sh` (run it in the same session and compare).
//! Then the 1-D transforms alone, per [`Bc`] at the production lengths: the single-line
//! rustdct path (`Transform1d::forward`) against the paired path (`forward_pair`, two lines
//! per complex FFT). Median of repeats, plain `std::time`. Run with
//! `cargo bench -p fluid-proc --bench transform_bench` (not part of the tests).

use std::time::Instant;

use fluid_proc::{Bc, Grid, HelmholtzSolver, Transform1d};

fn median_ms(mut samples: Vec<f64>) -> f64 {
    samples.sort_by(|a, b| a.partial_cmp(b).unwrap());
    samples[samples.len() / 2]
}

fn main() {
    let grid = Grid::new([150, 100, 100], [0.2e-6; 3]).expect("grid");
    let n = grid.len();
    // A smooth, mean-zero right-hand side (compatible with the pure-Neumann problem).
    let f: Vec<f64> = (0..n)
        .map(|p| {
            let [i, j, k] = grid.ijk(p);
            ((i as f64) * 0.37).sin() * ((j as f64) * 0.21).cos() + ((k as f64) * 0.13).sin() * 1e-3
        })
        .collect();
    let mean = f.iter().sum::<f64>() / n as f64;
    let f: Vec<f64> = f.iter().map(|v| v - mean).collect();
    let cases = [
        ("pressure Poisson (NeumannFace ×3, α = 0)", [Bc::NeumannFace; 3], 0.0, 1.0),
        ("u Helmholtz (DirichletNeumannNode, DirichletFace ×2)", [Bc::DirichletNeumannNode, Bc::DirichletFace, Bc::DirichletFace], 1000.0 / 1e-6, 1.2e-3),
    ];
    let repeats = 7;
    println!("transform_bench: {}×{}×{} = {n} unknowns, median of {repeats}", 150, 100, 100);
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        for (name, bc, alpha, beta) in cases {
            let mut solver = HelmholtzSolver::new(grid, bc, alpha, beta).expect("solver");
            let mut out = vec![0.0; n];
            pool.install(|| solver.solve(&f, &mut out)); // warm-up: page faults, twiddles
            let samples: Vec<f64> = (0..repeats)
                .map(|_| {
                    let t = Instant::now();
                    pool.install(|| solver.solve(&f, &mut out));
                    t.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            let ms = median_ms(samples);
            // Residual against the stencil, so a timing is never reported for a wrong solve.
            let mut r = vec![0.0; n];
            solver.apply(&out, &mut r);
            let fmax = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let res = r.iter().zip(&f).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / fmax;
            println!("  {threads} thread(s)  {name:<54} {ms:8.1} ms/solve  {:6.1} ns/unknown  residual {res:.1e}", ms * 1e6 / n as f64);
        }
    }

    // 1-D transforms alone: 10 000 lines of each length (the lines of a 150×100×100 solve
    // per axis are 10 000 or 15 000), forward then inverse, on 1 thread.
    let lines = 10_000usize;
    println!("  1-D, {lines} lines forward + inverse, 1 thread: single-line rustdct vs paired");
    for bc in Bc::ALL {
        for len in [99usize, 100, 150] {
            let t = Transform1d::new(bc, len).expect("plan");
            let mut s = t.scratch();
            let mut buf: Vec<f64> = (0..lines * len).map(|p| ((p % 97) as f64 * 0.1).sin()).collect();
            let mut time = |paired: bool| {
                median_ms(
                    (0..5)
                        .map(|_| {
                            let t0 = Instant::now();
                            if paired {
                                for two in buf.chunks_exact_mut(2 * len) {
                                    let (a, b) = two.split_at_mut(len);
                                    t.forward_pair(a, b, &mut s);
                                    t.inverse_pair(a, b, &mut s);
                                }
                            } else {
                                for line in buf.chunks_exact_mut(len) {
                                    t.forward(line, &mut s);
                                    t.inverse(line, &mut s);
                                }
                            }
                            let c = 1.0 / t.norm();
                            buf.iter_mut().for_each(|v| *v *= c);
                            t0.elapsed().as_secs_f64() * 1e3
                        })
                        .collect(),
                )
            };
            let (single, paired) = (time(false), time(true));
            println!("    {:<22} n = {len:3}: single {single:6.2} ms  paired {paired:6.2} ms  ({:.2}×)", format!("{bc:?}"), single / paired);
        }
    }
}
