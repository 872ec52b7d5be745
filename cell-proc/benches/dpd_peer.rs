//! The DPD pair kernel against LAMMPS's `pair_style dpd` on the same box (issue 14): the
//! Groot–Warren fluid of `../shared/peers/lammps-dpd/in.dpd` (24 000 particles in a periodic
//! 20³ box, ρ = 3, a = 25, γ = 4.5, k_BT = 1, r_c = 1, m = 1, Δt = 0.01, velocity-Verlet:
//! λ = 0.5), 500 warm-up steps and 2 000 timed, on 1 and 2 threads. Prints atom-steps/s, the
//! figure LAMMPS prints in its "Performance" line. A benchmark, not a test: run it in the
//! same session as `../shared/peers/lammps-dpd/run.sh` (OMP_NUM_THREADS=1 and 2).
//!
//! `cargo bench --bench dpd_peer` (release profile).

use std::time::Instant;

use cell_proc::dpd::{DpdBox, DpdParams};
use cell_proc::geometry::Vec3;

const WARM_UP: usize = 500;
const STEPS: usize = 2000;
const DT: f64 = 0.01;

fn main() {
    println!("# DPD box of in.dpd: 24 000 particles, rho = 3, a = 25, gamma = 4.5, rc = 1, dt = 0.01");
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let (seconds, temperature, pairs) = pool.install(|| {
            let mut fluid = DpdBox::new(DpdParams::groot_warren(), Vec3::repeat(20.0), 3.0, 12345);
            assert_eq!(fluid.len(), 24_000);
            for _ in 0..WARM_UP {
                fluid.step(DT, 0.5);
            }
            let (mut seconds, mut kt) = (0.0, 0.0);
            for _ in 0..STEPS {
                let start = Instant::now();
                fluid.step(DT, 0.5);
                seconds += start.elapsed().as_secs_f64();
                kt += fluid.kinetic_temperature() / STEPS as f64;
            }
            (seconds, kt, fluid.last_stats.pairs)
        });
        let atom_steps = 24_000.0 * STEPS as f64 / seconds;
        println!(
            "threads {threads}: {seconds:.2} s for {STEPS} steps, {atom_steps:.4e} atom-steps/s, {:.1} tau/day, mean kT {temperature:.4}, {pairs} pairs at the end",
            86_400.0 * STEPS as f64 * DT / seconds
        );
    }
}
