//! The iceoryx2 transport with real processes (`rbc-transport-probe`) and inside one process.
//! Every test uses its own run id (with this process id, so concurrent test runs on one
//! machine do not meet) and checks that nothing of the run is left on disk afterwards.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use ipc::probe::{self, ProbePlan};
use ipc::protocol::{Hello, Participant, PROTOCOL_VERSION};
use ipc::transport::{local, shm, Endpoint, Options, RunNames, Service, TransportError, DEFAULT_ROOT_BASE};

const PROBE: &str = env!("CARGO_BIN_EXE_rbc-transport-probe");

fn run_id(tag: &str) -> String {
    format!("{tag}-{}", std::process::id())
}

fn leftovers(run_id: &str) -> Vec<std::path::PathBuf> {
    RunNames::new(run_id, Path::new(DEFAULT_ROOT_BASE)).unwrap().leftovers()
}

fn spawn(run_id: &str, role: &str, markers: u64, steps: u64, extra: &[&str]) -> Child {
    Command::new(PROBE)
        .args(["--run-id", run_id, "--role", role, "--markers", &markers.to_string(), "--steps", &steps.to_string()])
        .args(["--connect-timeout-s", "20"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start rbc-transport-probe")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

fn pair(run_id: &str, markers: u64, steps: u64, cell_extra: &[&str], fluid_extra: &[&str]) -> (Output, Output) {
    let fluid = spawn(run_id, "fluid", markers, steps, fluid_extra);
    let cell = spawn(run_id, "cell", markers, steps, cell_extra);
    (cell.wait_with_output().unwrap(), fluid.wait_with_output().unwrap())
}

fn assert_ok(o: &Output, what: &str) {
    assert!(o.status.success(), "{what} failed ({}):\n{}", o.status, text(o));
}

#[test]
fn lockstep_2000_steps_of_1000_markers() {
    let id = run_id("lock");
    let t0 = Instant::now();
    let (cell, fluid) = pair(&id, 1000, 2000, &[], &[]);
    let wall = t0.elapsed();
    assert_ok(&cell, "cell");
    assert_ok(&fluid, "fluid");
    for o in [&cell, &fluid] {
        assert!(text(o).contains("ok: 2000 steps of 1000 markers verified; dt = 1e-6 s (the same on both sides)"), "{}", text(o));
    }
    eprintln!("2000 lockstep steps, N = 1000, two processes: {:.3} s wall (incl. start-up)", wall.as_secs_f64());
    assert!(leftovers(&id).is_empty(), "left behind: {:?}", leftovers(&id));
}

#[test]
fn two_runs_side_by_side() {
    let (a, b) = (run_id("sideA"), run_id("sideB"));
    let fa = spawn(&a, "fluid", 500, 1500, &[]);
    let fb = spawn(&b, "fluid", 700, 1500, &[]);
    let ca = spawn(&a, "cell", 500, 1500, &[]);
    let cb = spawn(&b, "cell", 700, 1500, &[]);
    for (c, what) in [(ca, "cell A"), (cb, "cell B"), (fa, "fluid A"), (fb, "fluid B")] {
        let o = c.wait_with_output().unwrap();
        assert_ok(&o, what);
        assert!(text(&o).contains("ok: 1500 steps"), "{}", text(&o));
    }
    assert!(leftovers(&a).is_empty() && leftovers(&b).is_empty());
}

#[test]
fn protocol_version_mismatch_names_both_versions() {
    let id = run_id("vers");
    let other = (PROTOCOL_VERSION + 6).to_string();
    let (cell, fluid) = pair(&id, 10, 5, &[], &["--version", &other]);
    for (o, what) in [(&cell, "cell"), (&fluid, "fluid")] {
        assert_eq!(o.status.code(), Some(1), "{what}: {}", text(o));
        let t = text(o);
        assert!(t.contains("protocol version mismatch"), "{what}: {t}");
        assert!(t.contains(&format!("version {PROTOCOL_VERSION}")) && t.contains(&format!("version {other}")), "{what}: {t}");
    }
    assert!(text(&cell).contains(&format!("this cell side speaks version {PROTOCOL_VERSION}, the fluid side version {other}")));
    assert!(leftovers(&id).is_empty(), "left behind: {:?}", leftovers(&id));
}

#[test]
fn marker_count_mismatch_names_both_counts() {
    let id = run_id("mark");
    let fluid = spawn(&id, "fluid", 999, 5, &[]);
    let cell = spawn(&id, "cell", 1000, 5, &[]);
    let (cell, fluid) = (cell.wait_with_output().unwrap(), fluid.wait_with_output().unwrap());
    for (o, what) in [(&cell, "cell"), (&fluid, "fluid")] {
        assert_eq!(o.status.code(), Some(1), "{what}: {}", text(o));
    }
    assert!(text(&cell).contains("marker count mismatch: this cell side has 1000 markers, the fluid side 999"), "{}", text(&cell));
    assert!(text(&fluid).contains("marker count mismatch: this fluid side has 999 markers, the cell side 1000"), "{}", text(&fluid));
    assert!(leftovers(&id).is_empty());
}

/// The handshake decides nothing: two sides whose plans differ in Δt (one bit is enough)
/// stop with the plan mismatch named, both values on both sides.
#[test]
fn plan_mismatch_names_both_steps() {
    let id = run_id("plan");
    let fluid = spawn(&id, "fluid", 10, 5, &["--dt-s", "1.0000000000000002e-6"]);
    let cell = spawn(&id, "cell", 10, 5, &["--dt-s", "1e-6"]);
    let (cell, fluid) = (cell.wait_with_output().unwrap(), fluid.wait_with_output().unwrap());
    for (o, what) in [(&cell, "cell"), (&fluid, "fluid")] {
        assert_eq!(o.status.code(), Some(1), "{what}: {}", text(o));
        assert!(text(o).contains("the two sides derived different coupling plans: dt_s is"), "{what}: {}", text(o));
    }
    assert!(text(&cell).contains("1e-6 s on this cell side and 1.0000000000000002e-6 s on the fluid side"), "{}", text(&cell));
    assert!(leftovers(&id).is_empty());
}

/// Two plans with the same marker count but another topology are refused by both sides.
#[test]
fn plan_mismatch_names_the_topology() {
    let id = run_id("topo");
    let fid = id.clone();
    let fluid = std::thread::spawn(move || {
        let mut ep = Endpoint::<local::Service>::open(&fid, Participant::Fluid, quick_options()).unwrap();
        ep.handshake(&Hello::new(Participant::Fluid, 4, 2, 1e-6), &[0, 1, 2, 0, 2, 3]).err().unwrap().to_string()
    });
    let mut ep = Endpoint::<local::Service>::open(&id, Participant::Cell, quick_options()).unwrap();
    let e = ep.handshake(&Hello::new(Participant::Cell, 4, 2, 1e-6), &[0, 1, 2, 0, 3, 2]).err().unwrap().to_string();
    assert!(e.contains("different coupling plans: topology is 2 triangles (first difference at index 4)"), "{e}");
    let f = fluid.join().unwrap();
    assert!(f.contains("different coupling plans: topology"), "{f}");
}

/// One side kills itself (SIGKILL) at step K; the other must stop within 2 s naming the
/// dead side and step K−1, and clean up everything of the run.
fn crash_at(dead: &str, k: u64) {
    let id = run_id(&format!("die{dead}"));
    let die = ["--die-at".to_string(), k.to_string()];
    let die: Vec<&str> = die.iter().map(|s| s.as_str()).collect();
    let (dead_extra, live_extra): (&[&str], &[&str]) = (&die, &[]);
    let (mut dead_child, live_child) = if dead == "fluid" {
        let f = spawn(&id, "fluid", 1000, 100_000, dead_extra);
        let c = spawn(&id, "cell", 1000, 100_000, live_extra);
        (f, c)
    } else {
        let f = spawn(&id, "fluid", 1000, 100_000, live_extra);
        let c = spawn(&id, "cell", 1000, 100_000, dead_extra);
        (c, f)
    };
    let status = dead_child.wait().unwrap();
    let died = Instant::now();
    assert_eq!(std::os::unix::process::ExitStatusExt::signal(&status), Some(9), "the {dead} side should be SIGKILLed");
    let live = live_child.wait_with_output().unwrap();
    let detected = died.elapsed();
    assert_eq!(live.status.code(), Some(1), "{}", text(&live));
    let t = text(&live);
    assert!(t.contains(&format!("the {dead} side (pid {}) died; last completed step {}", dead_child.id(), k - 1)), "{t}");
    assert!(detected < Duration::from_secs(2), "survivor took {detected:?}");
    eprintln!("{dead} SIGKILLed at step {k}: survivor stopped {:.0} ms later: {}", detected.as_secs_f64() * 1e3, t.lines().last().unwrap_or(""));
    assert!(leftovers(&id).is_empty(), "left behind: {:?}", leftovers(&id));
}

#[test]
fn fluid_killed_mid_run() {
    crash_at("fluid", 700);
}

#[test]
fn cell_killed_mid_run() {
    crash_at("cell", 450);
}

/// `kill -9` from outside while the run is in full swing.
#[test]
fn external_kill_9_of_the_fluid() {
    let id = run_id("kill");
    let mut fluid = spawn(&id, "fluid", 1000, 100_000_000, &[]);
    let mut cell = spawn(&id, "cell", 1000, 100_000_000, &[]);
    let (tx, rx) = mpsc::channel();
    let err = cell.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            if line.contains("step 100 done") {
                let _ = tx.send(());
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    rx.recv_timeout(Duration::from_secs(20)).expect("the cell side reaches step 100");
    std::thread::sleep(Duration::from_millis(100));
    fluid.kill().unwrap(); // SIGKILL
    fluid.wait().unwrap();
    let killed = Instant::now();
    let status = cell.wait().unwrap();
    let detected = killed.elapsed();
    let t = reader.join().unwrap();
    assert_eq!(status.code(), Some(1), "{t}");
    assert!(t.contains(&format!("the fluid side (pid {}) died; last completed step ", fluid.id())), "{t}");
    assert!(detected < Duration::from_secs(2), "survivor took {detected:?}");
    assert!(leftovers(&id).is_empty(), "left behind: {:?}", leftovers(&id));
}

/// Both sides SIGKILLed: the run's resources stay behind; the next run with the same id
/// removes them and leaves nothing.
#[test]
fn crashed_run_is_cleaned_by_the_next_with_the_same_id() {
    let id = run_id("stale");
    let mut fluid = spawn(&id, "fluid", 100, 100_000_000, &[]);
    let mut cell = spawn(&id, "cell", 100, 100_000_000, &[]);
    let err = cell.stderr.take().unwrap();
    let mut lines = BufReader::new(err).lines();
    while let Some(Ok(l)) = lines.next() {
        if l.contains("step 100 done") {
            break;
        }
    }
    fluid.kill().unwrap();
    cell.kill().unwrap();
    fluid.wait().unwrap();
    cell.wait().unwrap();
    assert!(!leftovers(&id).is_empty(), "a double crash leaves resources (else this test tests nothing)");
    let (cell, fluid) = pair(&id, 100, 50, &[], &[]);
    assert_ok(&cell, "cell");
    assert_ok(&fluid, "fluid");
    let t = format!("{}{}", text(&cell), text(&fluid));
    assert!(t.contains("removed the resources of"), "{t}");
    assert!(leftovers(&id).is_empty(), "left behind: {:?}", leftovers(&id));
}

#[test]
fn peer_that_never_joins_is_reported() {
    let id = run_id("alone");
    let t0 = Instant::now();
    let o = Command::new(PROBE).args(["--run-id", &id, "--role", "cell", "--markers", "5", "--steps", "1", "--connect-timeout-s", "0.3"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("the fluid side did not join within 0.3 s"), "{}", text(&o));
    assert!(t0.elapsed() < Duration::from_secs(5));
    assert!(leftovers(&id).is_empty(), "left behind: {:?}", leftovers(&id));
}

#[test]
fn second_participant_with_the_same_role_is_refused() {
    let id = run_id("twice");
    let mut first = spawn(&id, "cell", 5, 1, &[]);
    // let the first one create its ports
    std::thread::sleep(Duration::from_millis(300));
    let second = Command::new(PROBE).args(["--run-id", &id, "--role", "cell", "--markers", "5", "--steps", "1"]).output().unwrap();
    assert_eq!(second.status.code(), Some(1));
    assert!(text(&second).contains("is another cell participant already in this run?"), "{}", text(&second));
    // the refused one removed nothing of the first: it still completes with a fluid
    let fluid = spawn(&id, "fluid", 5, 1, &[]).wait_with_output().unwrap();
    assert_ok(&fluid, "fluid");
    assert!(first.wait().unwrap().success());
    assert!(leftovers(&id).is_empty());
}

#[test]
fn full_run_refuses_a_third_participant() {
    let id = run_id("third");
    let mut fluid = spawn(&id, "fluid", 50, 100_000_000, &[]);
    let mut cell = spawn(&id, "cell", 50, 100_000_000, &[]);
    let err = cell.stderr.take().unwrap();
    let mut lines = BufReader::new(err).lines();
    while let Some(Ok(l)) = lines.next() {
        if l.contains("step 100 done") {
            break;
        }
    }
    let third = Command::new(PROBE).args(["--run-id", &id, "--role", "fluid", "--markers", "50", "--steps", "1"]).output().unwrap();
    assert_eq!(third.status.code(), Some(1));
    assert!(text(&third).contains("the run already has its two participants"), "{}", text(&third));
    fluid.kill().unwrap();
    fluid.wait().unwrap();
    let status = cell.wait().unwrap(); // the cell notices the dead fluid and cleans up
    assert_eq!(status.code(), Some(1));
    assert!(leftovers(&id).is_empty(), "left behind: {:?}", leftovers(&id));
}

#[test]
fn bad_arguments_exit_2() {
    let o = Command::new(PROBE).args(["--run-id", "x", "--role", "air", "--markers", "5", "--steps", "1"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = Command::new(PROBE).args(["--run-id", "a/b", "--role", "cell", "--markers", "5", "--steps", "1"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("run id `a/b` is invalid"), "{}", text(&o));
}

// ---- inside one process -------------------------------------------------------------

fn quick_options() -> Options {
    Options { connect_timeout: Duration::from_secs(10), liveness_interval: Duration::from_millis(20), ..Options::default() }
}

/// Runs both probe sides on two threads of this process with service variant `S`.
fn in_process<S: Service>(id: &str, markers: u64, steps: u64) -> Vec<Duration> {
    let plan = ProbePlan { markers, steps, dt_s: 1e-6, step_timeout: Duration::from_secs(10), die_at: None, verify: true };
    let fluid_plan = plan.clone();
    let fid = id.to_string();
    let fluid = std::thread::spawn(move || {
        let mut ep = Endpoint::<S>::open(&fid, Participant::Fluid, quick_options()).unwrap();
        probe::run(&mut ep, &fluid_plan, |_, _| {}).map(|a| a.dt_s).map_err(|e| e.to_string())
    });
    let mut ep = Endpoint::<S>::open(id, Participant::Cell, quick_options()).unwrap();
    let mut trips = Vec::new();
    let agreement = probe::run(&mut ep, &plan, |_, d| trips.push(d)).unwrap();
    assert_eq!(agreement.dt_s, 1e-6);
    assert_eq!(agreement.topology, probe::fan_topology(markers));
    assert_eq!(fluid.join().unwrap(), Ok(1e-6));
    drop(ep);
    trips
}

fn median_us(mut v: Vec<Duration>) -> f64 {
    v.sort();
    v[v.len() / 2].as_secs_f64() * 1e6
}

#[test]
fn in_process_local_service_2000_steps() {
    let id = run_id("local");
    let trips = in_process::<local::Service>(&id, 1000, 2000);
    assert_eq!(trips.len(), 2000);
    eprintln!("in-process (local service), N = 1000: median round trip {:.1} us", median_us(trips));
    assert!(leftovers(&id).is_empty(), "left behind: {:?}", leftovers(&id));
}

#[test]
fn in_process_ipc_service_two_threads() {
    let id = run_id("thr");
    let trips = in_process::<shm::Service>(&id, 1000, 2000);
    eprintln!("in-process (ipc service, two threads), N = 1000: median round trip {:.1} us", median_us(trips));
    assert!(leftovers(&id).is_empty(), "left behind: {:?}", leftovers(&id));
}

/// A live peer that stops answering: `Timeout` at the deadline, naming the step; a peer
/// that closes its endpoint: `PeerLeft` within a liveness interval.
#[test]
fn silent_and_departed_peers() {
    let id = run_id("quiet");
    let (tx, rx) = mpsc::channel::<()>();
    let fid = id.clone();
    let fluid = std::thread::spawn(move || {
        let mut ep = Endpoint::<local::Service>::open(&fid, Participant::Fluid, quick_options()).unwrap();
        ep.handshake(&Hello::new(Participant::Fluid, 4, 2, 1e-6), &probe::fan_topology(4)).unwrap();
        let got = ep.receive(0, 0.0, Duration::from_secs(5)).unwrap();
        assert_eq!(got.payload().len(), 24);
        drop(got);
        rx.recv().unwrap(); // stay silent until the cell has timed out, then leave
    });
    let mut ep = Endpoint::<local::Service>::open(&id, Participant::Cell, quick_options()).unwrap();
    let topo = probe::fan_topology(4);
    ep.handshake(&Hello::new(Participant::Cell, 4, 2, 1e-6), &topo).unwrap();
    ep.send(0, 0.0, &[0.0; 24]).unwrap();
    let t0 = Instant::now();
    let e = ep.receive(0, 0.0, Duration::from_millis(200)).err().unwrap();
    assert!(t0.elapsed() >= Duration::from_millis(200));
    assert!(matches!(e, TransportError::Timeout { step: 0, .. }), "{e}");
    assert!(e.to_string().contains("the fluid side is alive but sent nothing for step 0"), "{e}");
    tx.send(()).unwrap();
    fluid.join().unwrap();
    let t0 = Instant::now();
    let e = ep.receive(0, 0.0, Duration::from_secs(5)).err().unwrap();
    assert!(matches!(e, TransportError::PeerLeft { role: Participant::Fluid, .. }), "{e}");
    assert!(t0.elapsed() < Duration::from_secs(1));
    // usage errors name the values
    let e = ep.send(2, 0.0, &[0.0; 24]).err().unwrap();
    assert!(e.to_string().contains("step 2 attempt 0 sent after step 0 attempt 0"), "{e}");
    // a step's attempts follow each other too: after attempt 0 of step 0, attempt 1 of
    // step 0 or attempt 0 of step 1 (both reach no one here), nothing else
    for (step, attempt) in [(0, 2), (1, 1), (0, 0)] {
        let e = ep.send_attempt(step, attempt, 0.0, &[0.0; 24]).err().unwrap();
        assert!(e.to_string().contains(&format!("step {step} attempt {attempt} sent after step 0 attempt 0")), "{e}");
    }
    let e = ep.send_attempt(0, 1, 0.0, &[0.0; 24]).err().unwrap();
    assert!(matches!(e, TransportError::PeerLeft { .. }), "the next attempt is in order: {e}");
    let e = ep.send(1, 0.0, &[0.0; 5]).err().unwrap();
    assert!(e.to_string().contains("has 5 values, expected 24"), "{e}");
}

/// The receiver checks the header's step and time and names both values.
#[test]
fn step_and_time_mismatches_are_named() {
    let id = run_id("hdr");
    let fid = id.clone();
    let fluid = std::thread::spawn(move || {
        let mut ep = Endpoint::<local::Service>::open(&fid, Participant::Fluid, quick_options()).unwrap();
        ep.handshake(&Hello::new(Participant::Fluid, 2, 0, 1e-6), &[]).unwrap();
        let e1 = ep.receive(0, 0.0, Duration::from_secs(5)).err().unwrap().to_string();
        let e2 = ep.receive(1, 1e-6, Duration::from_secs(5)).err().unwrap().to_string();
        (e1, e2)
    });
    let mut ep = Endpoint::<local::Service>::open(&id, Participant::Cell, quick_options()).unwrap();
    ep.handshake(&Hello::new(Participant::Cell, 2, 0, 1e-6), &[]).unwrap();
    ep.send(7, 7e-6, &[0.0; 12]).unwrap(); // fluid expects step 0
    ep.send(8, 3e-6, &[0.0; 12]).unwrap(); // fluid expects step 1... gets step 8 (step checked first)
    let (e1, e2) = fluid.join().unwrap();
    assert!(e1.contains("step mismatch from the cell side: expected step 0, received step 7"), "{e1}");
    assert!(e2.contains("expected step 1, received step 8"), "{e2}");

    // time: a fresh pair
    let id = run_id("time");
    let fid = id.clone();
    let fluid = std::thread::spawn(move || {
        let mut ep = Endpoint::<local::Service>::open(&fid, Participant::Fluid, quick_options()).unwrap();
        ep.handshake(&Hello::new(Participant::Fluid, 2, 0, 1e-6), &[]).unwrap();
        ep.receive(0, 0.0, Duration::from_secs(5)).err().unwrap().to_string()
    });
    let mut ep = Endpoint::<local::Service>::open(&id, Participant::Cell, quick_options()).unwrap();
    ep.handshake(&Hello::new(Participant::Cell, 2, 0, 1e-6), &[]).unwrap();
    ep.send(0, 5e-7, &[0.0; 12]).unwrap();
    let e = fluid.join().unwrap();
    assert!(e.contains("time mismatch from the cell side at step 0: expected t = 0e0 s, received t = 5e-7 s"), "{e}");
}

/// `receive_one_of` (the fluid side of iterated steps) takes a sample of any expected
/// (step, time) pair and says in its header which came: a further attempt of the step or the
/// next step; a sample of another step is a mismatch naming the first expected step; a
/// silent peer's timeout names both steps waited for.
#[test]
fn receive_one_of_takes_any_expected_step_and_names_the_first_on_a_mismatch() {
    let id = run_id("oneof");
    let fid = id.clone();
    let (tx, rx) = mpsc::channel::<()>();
    let fluid = std::thread::spawn(move || {
        let mut ep = Endpoint::<local::Service>::open(&fid, Participant::Fluid, quick_options()).unwrap();
        ep.handshake(&Hello::new(Participant::Fluid, 2, 0, 1e-6), &[]).unwrap();
        let wait = Duration::from_secs(5);
        let mut came = Vec::new();
        let first = ep.receive(0, 0.0, wait).unwrap();
        came.push((first.header().step, first.header().attempt));
        drop(first);
        tx.send(()).unwrap();
        for _ in 0..2 {
            let got = ep.receive_one_of(&[(1, 1e-6), (0, 0.0)], wait).unwrap();
            came.push((got.header().step, got.header().attempt));
            drop(got);
            tx.send(()).unwrap();
        }
        let e = ep.receive_one_of(&[(4, 4e-6), (3, 3e-6)], wait).err().unwrap().to_string();
        let silent = ep.receive_one_of(&[(5, 5e-6), (4, 4e-6)], Duration::from_millis(200)).err().unwrap();
        assert!(matches!(silent, TransportError::Timeout { step: 5, also: Some(4), .. }), "{silent}");
        (came, e, silent.to_string())
    });
    let mut ep = Endpoint::<local::Service>::open(&id, Participant::Cell, quick_options()).unwrap();
    ep.handshake(&Hello::new(Participant::Cell, 2, 0, 1e-6), &[]).unwrap();
    for (step, attempt) in [(0, 0), (0, 1), (1, 0)] {
        ep.send_attempt(step, attempt, step as f64 * 1e-6, &[0.0; 12]).unwrap();
        rx.recv().unwrap();
    }
    ep.send_attempt(2, 0, 2e-6, &[0.0; 12]).unwrap();
    let (came, e, silent) = fluid.join().unwrap();
    assert_eq!(came, vec![(0, 0), (0, 1), (1, 0)], "each sample's header names its step and attempt");
    assert!(e.contains("expected step 4, received step 2"), "{e}");
    assert!(silent.contains("sent nothing for step 5 (nor again for step 4) within"), "{silent}");
}
