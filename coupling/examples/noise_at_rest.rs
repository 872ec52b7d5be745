//! A coupled scene in one process (no files), measuring what the thermal-noise checks
//! need: the cell's thickness W (its shortest principal length) and smallest triangle over
//! time, and, after 2 ms, the mean of W and of the membrane energy above its first value,
//! the latter against equipartition (3N − 7)/2 k_BT (N markers less the six rigid motions
//! and the volume mode). The lab tool of docs/notes/2026-12-24-implicit-membrane-viscosity.md.
//!
//! ```sh
//! cargo run --release -p coupling --example noise_at_rest -- SCENE DURATION_MS [KEY=VALUE ...]
//! ```

use std::path::PathBuf;

use coupling::observe::Observer;
use coupling::step::{run_cell_side, InProcess};
use coupling::{derive, Derived};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: noise_at_rest SCENE DURATION_MS [KEY=VALUE ...]");
        std::process::exit(2);
    }
    let path = PathBuf::from(&args[1]);
    let duration_s = match args[2].parse::<f64>() {
        Ok(ms) if ms > 0.0 => ms * 1e-3,
        _ => {
            eprintln!("noise_at_rest: DURATION_MS `{}` is not a positive number of milliseconds", args[2]);
            std::process::exit(2);
        }
    };
    let scene = scene::load_scene(&path, &args[3..]).unwrap_or_else(|e| {
        eprintln!("noise_at_rest: {e}");
        std::process::exit(2);
    });
    let Derived { plan, mut membrane } = derive(&scene, &path).unwrap_or_else(|e| {
        eprintln!("noise_at_rest: {e}");
        std::process::exit(2);
    });
    let mut fluid = plan.plasma(&scene, &path).expect("the plan's plasma");
    let dt = plan.dt_s;
    let steps = (duration_s / dt).round() as u64;
    let every = (steps / 40).max(1);
    let kt = scene::units::BOLTZMANN * scene.cell.as_ref().expect("a coupled scene").temperature.si();
    let equipartition = (3.0 * membrane.marker_count() as f64 - 7.0) / 2.0 * kt;
    let mut observer = Observer::new(&scene, &membrane);
    let start = std::time::Instant::now();
    let (mut rest, mut energy, mut width) = (None, (0.0, 0usize), (0.0, 0.0, 0usize));
    println!("dt = {dt:.3e} s, {steps} steps");
    let outcome = run_cell_side(&mut InProcess { fluid: &mut fluid }, &mut membrane, dt, 0..steps, |k, m, _| {
        let t = (k + 1) as f64 * dt;
        if k % 10 == 0 {
            // The energy of the step's force evaluation (at the step's start).
            let e = m.solver().energies.membrane.iter().map(|(_, e)| e).sum::<f64>() * m.solver().model.units.energy_j;
            let r = *rest.get_or_insert(e);
            if t >= 2e-3 {
                energy = (energy.0 + e - r, energy.1 + 1);
            }
        }
        if k % every == 0 || k + 1 == steps {
            let s = observer.sample(t, m);
            let w = s.lengths_m[2];
            if t >= 2e-3 {
                width = (width.0 + w, width.1 + w * w, width.2 + 1);
            }
            let x = m.exchange_stats();
            println!(
                "t {:.3} ms  W {:.4} um  smallest A/A0 {:.3}  exchanges/step {:.2}  unconverged {}  wall {:.0} s",
                t * 1e3,
                w * 1e6,
                s.element.min_area_ratio,
                x.exchanges as f64 / x.steps.max(1) as f64,
                x.unconverged_steps,
                start.elapsed().as_secs_f64()
            );
        }
    });
    match outcome {
        Ok(()) => println!("ok"),
        Err(e) => println!("stopped: {e}"),
    }
    let n = width.2.max(1) as f64;
    let mean = width.0 / n;
    let sd = (width.1 / n - mean * mean).max(0.0).sqrt();
    let e = energy.0 / energy.1.max(1) as f64;
    println!(
        "after 2 ms: W {:.4} +- {:.4} um; energy above rest {e:.4e} J = {:.3} x equipartition ({} samples); wall {:.0} s",
        mean * 1e6,
        sd * 1e6,
        e / equipartition,
        energy.1,
        start.elapsed().as_secs_f64()
    );
}
