//! Round-trip latency of the coupling transport: cell → fluid (6N f64) and back (3N f64),
//! one lockstep step per trip, for N = 1, 1 000, 10 000 markers.
//!
//! Variants: two processes over `shm::Service` (this process is the cell side, the fluid
//! side is a spawned `rbc-transport-probe --no-verify`), and the in-process baselines (two
//! threads over `shm::Service` and over `local::Service`). A trip is timed on the cell side
//! from just before `send_parts` to the answer received; it includes the fluid side's
//! `v = 2x + f` over 3N values and one copy into shared memory each way. The last row is
//! the floor: the same copies and arithmetic in one thread, without any transport.
//!
//! The plain baseline (the coupling issue's "Unix socket + bincode"): the same lockstep
//! payload over a `std::os::unix::net::UnixStream`, each message a bincode 1 encoding of
//! a header (step, time, marker count) and the payload (cell: 6N f64, fluid: 3N f64
//! computed as v = 2x + f from the received message), framed by a u64 length. Trip, cell
//! side values, checks (bitwise, outside the timing window) and statistics are the same as
//! for iceoryx2. Two processes (this bench re-invokes itself as the fluid side, selected by
//! the `RBC_BENCH_SOCKET_FLUID` environment variable) and two threads (a socket pair).
//!
//! `cargo bench -p ipc --bench transport_bench` (release profile). Environment:
//! `RBC_BENCH_TRIPS` (default 10 000 per case, plus 500 warm-up trips).

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use ipc::probe::{self, ProbePlan};
use ipc::protocol::Participant;
use ipc::transport::{local, shm, Endpoint, Options, Service};

const WARMUP: u64 = 500;

fn probe_exe() -> PathBuf {
    // target/release/deps/transport_bench-xxxx -> target/release/rbc-transport-probe
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().unwrap().parent().unwrap();
    dir.join("rbc-transport-probe")
}

fn plan(markers: u64, steps: u64, verify: bool) -> ProbePlan {
    ProbePlan { markers, steps, dt_s: 1e-6, step_timeout: Duration::from_secs(20), die_at: None, verify }
}

fn options() -> Options {
    Options { connect_timeout: Duration::from_secs(20), ..Options::default() }
}

/// Runs the cell side here and collects the trip times after the warm-up.
fn cell_side<S: Service>(run_id: &str, markers: u64, steps: u64) -> Vec<Duration> {
    let mut ep = Endpoint::<S>::open(run_id, Participant::Cell, options()).expect("open");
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
        .args(["--no-verify", "--dt-s", "1e-6"])
        .stdout(Stdio::null())
        .spawn()
        .expect("spawn rbc-transport-probe (build it first: cargo build --release -p ipc)");
    let trips = cell_side::<shm::Service>(run_id, markers, steps);
    assert!(child.wait().unwrap().success());
    trips
}

fn two_threads<S: Service>(run_id: &str, markers: u64, steps: u64) -> Vec<Duration> {
    let id = run_id.to_string();
    let fluid = std::thread::spawn(move || {
        let mut ep = Endpoint::<S>::open(&id, Participant::Fluid, options()).expect("open");
        probe::run(&mut ep, &plan(markers, steps, false), |_, _| {}).expect("fluid side");
    });
    let trips = cell_side::<S>(run_id, markers, steps);
    fluid.join().unwrap();
    trips
}

/// The Unix-socket + bincode baseline.
mod socket {
    use std::io::{self, Read, Write};
    use std::os::unix::net::{UnixListener, UnixStream};
    use std::path::Path;
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};

    use ipc::probe;
    use serde::{Deserialize, Serialize};

    use super::WARMUP;

    /// The time step of both sides (t_k = k DT, the same arithmetic on both, so exact).
    const DT: f64 = 1e-6;

    /// Selects the fluid-side helper mode of this bench binary; the value is the socket path.
    pub const FLUID_ENV: &str = "RBC_BENCH_SOCKET_FLUID";
    const MARKERS_ENV: &str = "RBC_BENCH_SOCKET_MARKERS";
    const STEPS_ENV: &str = "RBC_BENCH_SOCKET_STEPS";

    /// What is sent: the iceoryx2 step header's step, time and marker count, then the payload.
    #[derive(Serialize)]
    struct StepOut<'a> {
        step: u64,
        time_s: f64,
        marker_count: u64,
        payload: &'a [f64],
    }

    /// What is received (bincode encodes `&[f64]` and `Vec<f64>` alike).
    #[derive(Deserialize)]
    struct StepIn {
        step: u64,
        time_s: f64,
        marker_count: u64,
        payload: Vec<f64>,
    }

    fn bad(detail: String) -> io::Error {
        io::Error::new(io::ErrorKind::InvalidData, detail)
    }

    /// One side of the channel: the stream and a frame buffer reused for every message.
    struct Channel {
        stream: UnixStream,
        buf: Vec<u8>,
    }

    impl Channel {
        fn new(stream: UnixStream) -> Self {
            Channel { stream, buf: Vec::new() }
        }

        /// One frame: u64 little-endian length, then the bincode message; one `write_all`.
        fn send(&mut self, step: u64, time_s: f64, n: usize, payload: &[f64]) -> io::Result<()> {
            self.buf.clear();
            self.buf.extend_from_slice(&[0u8; 8]);
            let msg = StepOut { step, time_s, marker_count: n as u64, payload };
            bincode::serialize_into(&mut self.buf, &msg).map_err(|e| bad(e.to_string()))?;
            let len = (self.buf.len() - 8) as u64;
            self.buf[..8].copy_from_slice(&len.to_le_bytes());
            self.stream.write_all(&self.buf)
        }

        /// Reads one frame and checks step, time, marker count and payload length.
        fn receive(&mut self, step: u64, time_s: f64, n: usize, values_per_marker: usize) -> io::Result<Vec<f64>> {
            let mut len = [0u8; 8];
            self.stream.read_exact(&mut len)?;
            self.buf.resize(u64::from_le_bytes(len) as usize, 0);
            self.stream.read_exact(&mut self.buf)?;
            let m: StepIn = bincode::deserialize(&self.buf).map_err(|e| bad(e.to_string()))?;
            if m.step != step || m.time_s != time_s || m.marker_count != n as u64 || m.payload.len() != values_per_marker * n {
                return Err(bad(format!(
                    "expected step {step}, t = {time_s:e} s, {n} markers, {} values; received step {}, t = {:e} s, {} markers, {} values",
                    values_per_marker * n,
                    m.step,
                    m.time_s,
                    m.marker_count,
                    m.payload.len()
                )));
            }
            Ok(m.payload)
        }
    }

    /// The cell side: sends the probe's 6N values of each step, receives 3N, checks them
    /// bitwise outside the timing window; returns the trip times after the warm-up.
    fn cell(stream: UnixStream, markers: u64, steps: u64) -> Vec<Duration> {
        let n = markers as usize;
        let mut ch = Channel::new(stream);
        let (mut sent, mut answer) = (Vec::with_capacity(6 * n), Vec::with_capacity(3 * n));
        let mut trips = Vec::with_capacity(steps as usize);
        for k in 0..steps {
            let t = k as f64 * DT;
            probe::cell_payload(k, n, &mut sent);
            let t0 = Instant::now();
            ch.send(k, t, n, &sent).expect("socket cell side: send");
            let got = ch.receive(k, t, n, 3).expect("socket cell side: receive");
            let trip = t0.elapsed();
            probe::fluid_answer(&sent[..3 * n], &sent[3 * n..], &mut answer);
            if let Some(i) = answer.iter().zip(&got).position(|(a, b)| a.to_bits() != b.to_bits()) {
                panic!("socket cell side: wrong velocity at step {k}, index {i}: expected {:e}, received {:e}", answer[i], got[i]);
            }
            if k >= WARMUP {
                trips.push(trip);
            }
        }
        trips
    }

    /// The fluid side: receives 6N values, answers v = 2x + f (3N values).
    fn fluid(stream: UnixStream, markers: u64, steps: u64) -> io::Result<()> {
        let n = markers as usize;
        let mut ch = Channel::new(stream);
        let mut out = Vec::with_capacity(3 * n);
        for k in 0..steps {
            let t = k as f64 * DT;
            let got = ch.receive(k, t, n, 6)?;
            let (x, f) = got.split_at(3 * n);
            out.clear();
            out.extend(x.iter().zip(f).map(|(x, f)| 2.0 * x + f));
            ch.send(k, t, n, &out)?;
        }
        Ok(())
    }

    /// The helper mode: if this process was started as the fluid side of the two-process
    /// case, connects, runs it and exits (0, or 1 with the error).
    pub fn fluid_helper_if_asked() {
        let Ok(path) = std::env::var(FLUID_ENV) else { return };
        let num = |k: &str| -> u64 { std::env::var(k).ok().and_then(|s| s.parse().ok()).unwrap_or_else(|| panic!("{k} not set")) };
        let (markers, steps) = (num(MARKERS_ENV), num(STEPS_ENV));
        let result = UnixStream::connect(&path).and_then(|s| fluid(s, markers, steps));
        match result {
            Ok(()) => std::process::exit(0),
            Err(e) => {
                eprintln!("socket fluid side: {e}");
                std::process::exit(1)
            }
        }
    }

    /// Two processes: this one is the cell side, a re-invoked copy of this bench the fluid.
    pub fn two_processes(socket: &Path, markers: u64, steps: u64) -> Vec<Duration> {
        let _ = std::fs::remove_file(socket);
        let listener = UnixListener::bind(socket).expect("bind the bench socket");
        let mut child = Command::new(std::env::current_exe().unwrap())
            .env(FLUID_ENV, socket)
            .env(MARKERS_ENV, markers.to_string())
            .env(STEPS_ENV, steps.to_string())
            .stdout(Stdio::null())
            .spawn()
            .expect("spawn the socket fluid side");
        // accept without blocking forever if the helper fails before connecting
        listener.set_nonblocking(true).unwrap();
        let start = Instant::now();
        let stream = loop {
            match listener.accept() {
                Ok((s, _)) => break s,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    if let Some(status) = child.try_wait().unwrap() {
                        panic!("socket fluid side exited before connecting: {status}");
                    }
                    assert!(start.elapsed() < Duration::from_secs(20), "socket fluid side never connected");
                    std::thread::sleep(Duration::from_millis(1));
                }
                Err(e) => panic!("accept: {e}"),
            }
        };
        stream.set_nonblocking(false).unwrap();
        drop(listener);
        let _ = std::fs::remove_file(socket);
        let trips = cell(stream, markers, steps);
        assert!(child.wait().unwrap().success(), "socket fluid side failed");
        trips
    }

    /// Two threads of this process over a socket pair.
    pub fn two_threads(markers: u64, steps: u64) -> Vec<Duration> {
        let (a, b) = UnixStream::pair().expect("socket pair");
        let fluid = std::thread::spawn(move || fluid(b, markers, steps).expect("socket fluid thread"));
        let trips = cell(a, markers, steps);
        fluid.join().unwrap();
        trips
    }
}

/// The data-movement floor without any transport: the same copies and arithmetic as a trip
/// (6N copied into a buffer, v = 2x + f into another, 3N copied back), one thread.
fn no_transport(markers: u64, steps: u64) -> Vec<Duration> {
    let n = markers as usize;
    let (mut src, mut shm_out, mut shm_back, mut result) = (Vec::new(), vec![0.0; 6 * n], vec![0.0; 3 * n], vec![0.0; 3 * n]);
    let mut trips = Vec::new();
    for k in 0..steps {
        probe::cell_payload(k, n, &mut src);
        let t0 = Instant::now();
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
    socket::fluid_helper_if_asked();
    let trips: u64 = std::env::var("RBC_BENCH_TRIPS").ok().and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let steps = trips + WARMUP;
    let pid = std::process::id();
    println!("transport round trip, {trips} trips per case (after {WARMUP} warm-up), cell 6N f64 -> fluid, fluid 3N f64 -> cell");
    println!("{:>7} | {:<32} | {:>10} | {:>10} | {:>10}", "N", "variant", "median us", "p99 us", "mean us");
    println!("{:-<7}-+-{:-<32}-+-{:-<10}-+-{:-<10}-+-{:-<10}", "", "", "", "", "");
    let mut ratios = Vec::new();
    for n in [1u64, 1000, 10_000] {
        let socket_path = std::env::temp_dir().join(format!("rbc-bench-{pid}-{n}.sock"));
        let cases: [(&str, Vec<Duration>); 6] = [
            ("ipc, two processes", two_processes(&format!("bp{n}-{pid}"), n, steps)),
            ("ipc, two threads", two_threads::<shm::Service>(&format!("bt{n}-{pid}"), n, steps)),
            ("local, two threads", two_threads::<local::Service>(&format!("bl{n}-{pid}"), n, steps)),
            ("socket+bincode, two processes", socket::two_processes(&socket_path, n, steps)),
            ("socket+bincode, two threads", socket::two_threads(n, steps)),
            ("no transport (copies only)", no_transport(n, steps)),
        ];
        let mut s = Vec::new();
        for (name, v) in cases {
            let st = stats(v);
            println!("{n:>7} | {name:<32} | {:>10.1} | {:>10.1} | {:>10.1}", st.median_us, st.p99_us, st.mean_us);
            s.push(st);
        }
        // socket / iceoryx2: two processes against two processes, two threads against ipc two threads
        ratios.push((n, s[3].median_us / s[0].median_us, s[3].p99_us / s[0].p99_us, s[4].median_us / s[1].median_us, s[4].p99_us / s[1].p99_us));
    }
    println!();
    println!("ratio socket+bincode / iceoryx2 ipc (> 1: iceoryx2 faster)");
    println!("{:>7} | {:>22} | {:>22}", "N", "two processes med/p99", "two threads med/p99");
    println!("{:-<7}-+-{:-<22}-+-{:-<22}", "", "", "");
    for (n, pm, pp, tm, tp) in ratios {
        println!("{n:>7} | {:>10.2} / {:>9.2} | {:>10.2} / {:>9.2}", pm, pp, tm, tp);
    }
}
