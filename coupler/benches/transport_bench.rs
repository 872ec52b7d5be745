//! Round-trip latency of the coupling transport: cell → fluid (6N f64) and back (3N f64),
//! one lockstep step per trip, for N = 1, 1 000, 10 000 markers.
//!
//! Variants: two processes over `ipc::Service` (this process is the cell side, the fluid
//! side is a spawned `rbc-transport-probe --no-verify`), and the in-process baselines (two
//! threads over `ipc::Service` and over `local::Service`). A trip is timed on the cell side
//! from just before `send_parts` to the answer received; it includes the fluid side's
//! `v = 2x + f` over 3N values and one copy into shared memory each way. The last row is
//! the floor: the same copies and arithmetic in one thread, without any transport.
//!
//! `cargo bench -p coupler --bench transport_bench` (release profile). Environment:
//! `RBC_BENCH_TRIPS` (default 10 000 per case, plus 500 warm-up trips).

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Duration;

use coupler::probe::{self, ProbePlan};
use coupler::protocol::Role;
use coupler::transport::{ipc, local, Endpoint, Options, Service};

const WARMUP: u64 = 500;

fn probe_exe() -> PathBuf {
    // target/release/deps/transport_bench-xxxx -> target/release/rbc-transport-probe
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().unwrap().parent().unwrap();
    dir.join("rbc-transport-probe")
}

fn plan(markers: u64, steps: u64, verify: bool) -> ProbePlan {
    ProbePlan { markers, steps, max_stable_dt_s: 1e-6, step_timeout: Duration::from_secs(20), die_at: None, verify }
}

fn options() -> Options {
    Options { connect_timeout: Duration::from_secs(20), ..Options::default() }
}

/// Runs the cell side here and collects the trip times after the warm-up.
fn cell_side<S: Service>(run_id: &str, markers: u64, steps: u64) -> Vec<Duration> {
    let mut ep = Endpoint::<S>::open(run_id, Role::Cell, options()).expect("open");
    let mut trips = Vec::with_capacity(steps as usize);
    probe::run(&mut ep, &plan(markers, steps, true), |k, d| {
        if k >= WARMUP {
            trips.push(d)
        }
    })
    .expect("cell side");
    trips
}

fn two_processes(run_id: &str, markers: u64, steps: u64) -> Vec<Duration> {
    let mut child = Command::new(probe_exe())
        .args(["--run-id", run_id, "--role", "fluid", "--markers", &markers.to_string(), "--steps", &steps.to_string()])
        .args(["--no-verify", "--max-dt-s", "1e-6"])
        .stdout(Stdio::null())
        .spawn()
        .expect("spawn rbc-transport-probe (build it first: cargo build --release -p coupler)");
    let trips = cell_side::<ipc::Service>(run_id, markers, steps);
    assert!(child.wait().unwrap().success());
    trips
}

fn two_threads<S: Service>(run_id: &str, markers: u64, steps: u64) -> Vec<Duration> {
    let id = run_id.to_string();
    let fluid = std::thread::spawn(move || {
        let mut ep = Endpoint::<S>::open(&id, Role::Fluid, options()).expect("open");
        probe::run(&mut ep, &plan(markers, steps, false), |_, _| {}).expect("fluid side");
    });
    let trips = cell_side::<S>(run_id, markers, steps);
    fluid.join().unwrap();
    trips
}

/// The data-movement floor without any transport: the same copies and arithmetic as a trip
/// (6N copied into a buffer, v = 2x + f into another, 3N copied back), one thread.
fn no_transport(markers: u64, steps: u64) -> Vec<Duration> {
    let n = markers as usize;
    let (mut src, mut shm_out, mut shm_back, mut result) = (Vec::new(), vec![0.0; 6 * n], vec![0.0; 3 * n], vec![0.0; 3 * n]);
    let mut trips = Vec::new();
    for k in 0..steps {
        probe::cell_payload(k, n, &mut src);
        let t0 = std::time::Instant::now();
        shm_out.copy_from_slice(&src);
        let (x, f) = shm_out.split_at(3 * n);
        for i in 0..3 * n {
            shm_back[i] = 2.0 * x[i] + f[i];
        }
        result.copy_from_slice(&shm_back);
        std::hint::black_box(&result);
        if k >= WARMUP {
            trips.push(t0.elapsed());
        }
    }
    trips
}

struct Stats {
    median_us: f64,
    p99_us: f64,
    mean_us: f64,
}

fn stats(mut v: Vec<Duration>) -> Stats {
    v.sort();
    let us = |d: Duration| d.as_secs_f64() * 1e6;
    let q = |p: f64| us(v[((v.len() - 1) as f64 * p).round() as usize]);
    Stats { median_us: q(0.5), p99_us: q(0.99), mean_us: v.iter().map(|d| us(*d)).sum::<f64>() / v.len() as f64 }
}

fn main() {
    let trips: u64 = std::env::var("RBC_BENCH_TRIPS").ok().and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let steps = trips + WARMUP;
    let pid = std::process::id();
    println!("transport round trip, {trips} trips per case (after {WARMUP} warm-up), cell 6N f64 -> fluid, fluid 3N f64 -> cell");
    println!("{:>7} | {:<28} | {:>10} | {:>10} | {:>10}", "N", "variant", "median us", "p99 us", "mean us");
    println!("{:-<7}-+-{:-<28}-+-{:-<10}-+-{:-<10}-+-{:-<10}", "", "", "", "", "");
    for n in [1u64, 1000, 10_000] {
        let cases: [(&str, Vec<Duration>); 4] = [
            ("ipc, two processes", two_processes(&format!("bp{n}-{pid}"), n, steps)),
            ("ipc, two threads", two_threads::<ipc::Service>(&format!("bt{n}-{pid}"), n, steps)),
            ("local, two threads", two_threads::<local::Service>(&format!("bl{n}-{pid}"), n, steps)),
            ("no transport (copies only)", no_transport(n, steps)),
        ];
        for (name, v) in cases {
            let s = stats(v);
            println!("{n:>7} | {name:<28} | {:>10.1} | {:>10.1} | {:>10.1}", s.median_us, s.p99_us, s.mean_us);
        }
    }
}
