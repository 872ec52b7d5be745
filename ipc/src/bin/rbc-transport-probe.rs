//! `rbc-transport-probe` — a participant-like process for the transport's tests and
//! benchmark: joins a run as `cell` or `fluid`, exchanges deterministic marker data in
//! lockstep (see `ipc::probe`) and verifies everything it receives.
//!
//! Exit codes: 0 all steps verified, 1 transport or verification failure (the message on
//! stderr names the run, the sides and the values), 2 bad arguments.

use std::time::Duration;

use clap::Parser;
use ipc::probe::{self, ProbePlan};
use ipc::protocol::{Participant, PROTOCOL_VERSION};
use ipc::transport::{shm, Endpoint, Options};

#[derive(Parser, Debug)]
#[command(name = "rbc-transport-probe", about = "Lockstep transport probe: one side of a coupled run without physics")]
struct Args {
    /// Run id shared by both sides (A-Z a-z 0-9 _ -).
    #[arg(long)]
    run_id: String,
    /// `cell` or `fluid`.
    #[arg(long)]
    role: Participant,
    /// Number of markers N.
    #[arg(long)]
    markers: u64,
    /// Number of lockstep steps.
    #[arg(long)]
    steps: u64,
    /// Protocol version to announce (tests of the mismatch check).
    #[arg(long, default_value_t = PROTOCOL_VERSION)]
    version: u32,
    /// Kill this process (SIGKILL) at the start of step K.
    #[arg(long)]
    die_at: Option<u64>,
    /// The coupled step this side announces, seconds (both sides must announce the same;
    /// tests of the plan check give them different ones).
    #[arg(long, default_value_t = 1e-6)]
    dt_s: f64,
    /// Deadline of each receive, seconds.
    #[arg(long, default_value_t = 10.0)]
    step_timeout_s: f64,
    /// Do not check received values (benchmarks).
    #[arg(long)]
    no_verify: bool,
    /// How long to wait for the peer to join, seconds.
    #[arg(long, default_value_t = 30.0)]
    connect_timeout_s: f64,
}

fn main() {
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            std::process::exit(code);
        }
    };
    let role = args.role;
    let tag = format!("rbc-transport-probe: {role}");
    let options = Options { connect_timeout: Duration::from_secs_f64(args.connect_timeout_s), protocol_version: args.version, ..Options::default() };
    let plan = ProbePlan {
        markers: args.markers,
        steps: args.steps,
        dt_s: args.dt_s,
        step_timeout: Duration::from_secs_f64(args.step_timeout_s),
        die_at: args.die_at,
        verify: !args.no_verify,
    };
    let mut ep = match Endpoint::<shm::Service>::open(&args.run_id, role, options) {
        Ok(ep) => ep,
        Err(e) => {
            eprintln!("{tag}: error: {e}");
            std::process::exit(1);
        }
    };
    let stale = ep.stale_nodes_cleaned();
    if stale > 0 {
        eprintln!("{tag}: removed the resources of {stale} dead participant(s) of an earlier run `{}`", args.run_id);
    }
    eprintln!("{tag}: joined run `{}` (pid {})", args.run_id, std::process::id());
    let result = probe::run(&mut ep, &plan, |k, _| {
        if k == 100 {
            eprintln!("{tag}: step 100 done");
        }
    });
    let leftovers = ep.close();
    match result {
        Ok(a) => {
            println!("{tag}: ok: {} steps of {} markers verified; dt = {:e} s (the same on both sides)", plan.steps, plan.markers, a.dt_s);
            if !leftovers.is_empty() {
                eprintln!("{tag}: note: {} entries of the run remain until the peer leaves", leftovers.len());
            }
        }
        Err(e) => {
            eprintln!("{tag}: error: {e}");
            std::process::exit(1);
        }
    }
}
