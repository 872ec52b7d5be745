//! The cell side's progress on stderr.

use std::time::{Duration, Instant};

/// Progress of the cell side: on a terminal, a bar (simulated time, steps/s, ETA) redrawn
/// in place; otherwise (a log, CI) a plain line on stderr every [`PROGRESS_EVERY`] of wall
/// time with the same figures.
pub struct Progress {
    steps: u64,
    dt: f64,
    start: Instant,
    last: Instant,
    bar: Option<indicatif::ProgressBar>,
}

/// Wall time between two plain progress lines.
const PROGRESS_EVERY: Duration = Duration::from_secs(5);

impl Progress {
    /// The progress of a run of `steps` steps of `dt` (s).
    pub fn new(steps: u64, dt: f64) -> Self {
        let now = Instant::now();
        let bar = std::io::IsTerminal::is_terminal(&std::io::stderr()).then(|| {
            let bar = indicatif::ProgressBar::new(steps);
            let style =
                indicatif::ProgressStyle::with_template("cell-proc [{bar:30}] {percent:>3}% {msg}, ETA {eta}").expect("a valid template").progress_chars("=> ");
            bar.set_style(style);
            bar
        });
        Progress { steps, dt, start: now, last: now, bar }
    }

    fn sim_time(&self, done: u64) -> String {
        format!("t = {:.3} of {:.3} ms", done as f64 * self.dt * 1e3, self.steps as f64 * self.dt * 1e3)
    }

    /// After `done` steps.
    pub fn tick(&mut self, done: u64) {
        if let Some(bar) = &self.bar {
            if done.is_multiple_of(16) || done == self.steps {
                bar.set_position(done);
                let rate = done as f64 / self.start.elapsed().as_secs_f64().max(1e-9);
                bar.set_message(format!("{}, {rate:.0} steps/s", self.sim_time(done)));
            }
            return;
        }
        if self.last.elapsed() < PROGRESS_EVERY || done == 0 {
            return;
        }
        self.last = Instant::now();
        let rate = done as f64 / self.start.elapsed().as_secs_f64();
        eprintln!(
            "cell-proc: {} ({:.0} %), {:.0} steps/s, about {:.0} s left",
            self.sim_time(done),
            100.0 * done as f64 / self.steps.max(1) as f64,
            rate,
            (self.steps - done) as f64 / rate
        );
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(bar) = &self.bar {
            bar.abandon();
        }
    }
}
