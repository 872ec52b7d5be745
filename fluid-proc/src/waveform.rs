//! Inflow waveforms: the bulk (mean) inlet velocity `U(t)` of the paper's flow cases.
//!
//! All quantities are SI: time in seconds, velocity in m/s, displacement in metres.
//! `U(t)` is the bulk velocity imposed at the channel inlet; the paper's average shear rate
//! is `γ̄(t) = U(t) / L_z` (paper eq. `eqn:shear_rate`, line 353) and its Reynolds number
//! `Re = U L_s / ν` (line 361). The four families ([`Waveform`]):
//!
//! - [`Waveform::Constant`] — the `I0` cases (paper §"Constant shear rate condition",
//!   lines 357–363): no flow during the relaxation time `t_relax`, then a linear ramp over
//!   `t_ramp` up to `ψ0`, then `ψ0`. Paper values: `I0U3r1χ1` ψ0 = 2 mm/s, t_relax = 10 ms,
//!   t_ramp = 30 ms; `I0U4r3χ1` ψ0 = 6 mm/s, t_relax = 7 ms, t_ramp = 20 ms (line 363).
//! - [`Waveform::Stepwise`] — the `Is` cases (eq. `eqn:stepwise_waveform`, lines 368–375):
//!   `ψ_f` on `[0, T/5]`, `ψ_b = −ψ_f/4` on `[T/5, T]`, so `T_f = T/5`, `T_b = 4T/5`,
//!   `T = T_f + T_b` and the net flow per period is exactly zero. The period `T` is not
//!   given in the paper (PHYSICS §1.11: a scene parameter); the "gradual increase"
//!   (line 385) is modelled by linear ramps of a chosen duration at each reversal.
//! - [`Waveform::Sinusoidal`] — the pulsatile `I1`–`I4` cases (lines 393–405, table
//!   `tab:physical_time` lines 626–631), in the corrected form of PHYSICS §1.10.
//! - [`Waveform::Table`] — a measured or scripted waveform, piecewise linear, read from a
//!   `time_s,velocity_m_s` CSV by [`Waveform::from_csv`].
//!
//! Before `t = 0` the three analytic waveforms are zero (the fluid starts at rest at
//! `t = 0`); the table extrapolates its end values.

use std::f64::consts::PI;

/// The header line [`Waveform::from_csv`] requires: two columns, time in seconds and bulk
/// velocity in m/s.
pub const CSV_HEADER: &str = "time_s,velocity_m_s";

/// `T_f / T` of the stepwise waveform (computed as `T / 5`): the forward phase is `0 ≤ t ≤ T/5` (paper eq.
/// `eqn:stepwise_waveform`, line 372), i.e. `T_b / T_f = 4` with `T = T_f + T_b` (line 368).
pub const STEPWISE_FORWARD_FRACTION: f64 = 0.2;

/// `ψ_b / ψ_f` of the stepwise waveform: `−ψ_f/ψ_b = 4` (paper line 368), consistent with
/// the ψ_b column of `tab:validation_summary` (lines 608–613, e.g. 1.05 → −0.27 mm/s,
/// rounded up in magnitude).
pub const STEPWISE_BACKWARD_RATIO: f64 = -0.25;

/// The period of the paper's sinusoidal waveforms, `T = T_f + T_r + T_b = 50 ms`
/// (f = 20 Hz, paper line 395).
pub const PAPER_SINUSOIDAL_PERIOD: f64 = 0.050;

/// The paper's plasma kinematic viscosity `ν = μ_plasma/ρ = 1.2 × 10⁻⁶ m²/s` (line 361),
/// used for its Reynolds numbers.
pub const PAPER_PLASMA_KINEMATIC_VISCOSITY: f64 = 1.2e-6;

/// The paper's length scale `L_s = 8 µm` (caption of the propulsion figure, line 764), used
/// in `Re = U L_s / ν` (line 361).
pub const PAPER_LENGTH_SCALE: f64 = 8.0e-6;

/// The forward velocities `ψ1 … ψ6` of the stepwise cases (m/s): 1.05, 1.56, 2.1, 2.17,
/// 3.25, 4.34 mm/s (line 385 and `tab:validation_summary` lines 608–613). ψ6 is 4.35 in
/// the text and 4.34 in the table (PHYSICS §1.13); the table value is taken, as in the
/// results text (line 429).
pub const PAPER_STEPWISE_FORWARD_VELOCITIES: [f64; 6] = [1.05e-3, 1.56e-3, 2.1e-3, 2.17e-3, 3.25e-3, 4.34e-3];

/// The amplitudes `A = U1, U2, U3` of the sinusoidal cases (m/s): 1, 1.5, 2 mm/s
/// (`tab:summary_factors`, lines 644–646; `U4 = 6 mm/s`, line 647, is used only by `I0`).
pub const PAPER_SINUSOIDAL_AMPLITUDES: [f64; 3] = [1.0e-3, 1.5e-3, 2.0e-3];

/// What can go wrong when a [`Waveform`] is built or read from CSV. Line numbers are
/// 1-based lines of the CSV text (blank and `#` comment lines count).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WaveformError {
    /// A waveform parameter is out of its accepted range.
    #[error("invalid waveform parameter {name} = {value}: accepted {accepted}")]
    InvalidParameter {
        /// The parameter's name (e.g. `ramp_time`).
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The accepted range, in words.
        accepted: &'static str,
    },
    /// A table's `times` and `velocities` have different lengths.
    #[error("waveform table: {times} times but {velocities} velocities (accepted: equal lengths)")]
    LengthMismatch {
        /// Number of times.
        times: usize,
        /// Number of velocities.
        velocities: usize,
    },
    /// The CSV text has no non-blank, non-comment line (so no header).
    #[error("waveform CSV is empty: accepted a header line `time_s,velocity_m_s` followed by at least 2 data rows")]
    MissingHeader,
    /// The first non-blank, non-comment line is not the header.
    #[error("waveform CSV line {line}: header `{found}` (accepted exactly `time_s,velocity_m_s`)")]
    BadHeader {
        /// 1-based line number.
        line: usize,
        /// The line as found (trimmed).
        found: String,
    },
    /// A data row does not have exactly two comma-separated fields.
    #[error("waveform CSV line {line}: {found} field(s) (accepted exactly 2: time_s,velocity_m_s)")]
    FieldCount {
        /// 1-based line number.
        line: usize,
        /// Number of fields found.
        found: usize,
    },
    /// A field is not a decimal floating-point number.
    #[error("waveform CSV line {line}, column {column}: `{text}` is not a number (accepted a decimal float such as 0.012 or 2e-3)")]
    BadNumber {
        /// 1-based line number.
        line: usize,
        /// Column name (`time_s` or `velocity_m_s`).
        column: &'static str,
        /// The offending field (trimmed).
        text: String,
    },
    /// A field parses but is NaN or infinite (`nan`, `inf`, `1e400`).
    #[error("waveform CSV line {line}, column {column}: {value} is not finite (accepted finite numbers only)")]
    NonFinite {
        /// 1-based line number.
        line: usize,
        /// Column name (`time_s` or `velocity_m_s`).
        column: &'static str,
        /// The parsed non-finite value.
        value: f64,
    },
    /// A time is not strictly greater than the previous row's time.
    #[error("waveform time {time} s at row {line} is not greater than the previous time {previous} s (accepted strictly increasing times)")]
    NonIncreasingTime {
        /// 1-based CSV line number, or the 1-based row index for [`Waveform::table`].
        line: usize,
        /// The offending time (s).
        time: f64,
        /// The previous time (s).
        previous: f64,
    },
    /// Fewer than two data rows (a table needs at least one segment).
    #[error("waveform table has {found} data row(s) (accepted at least 2)")]
    TooFewRows {
        /// Number of data rows found.
        found: usize,
    },
}

/// The four pulsatile waveforms of the paper, `tab:physical_time` (lines 626–631).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SinusoidalKind {
    /// Reversible, symmetric: T_f = 20, T_r = 10, T_b = 20 ms (line 628).
    I1,
    /// Irreversible: T_f = 25, T_r = 12.5, T_b = 12.5 ms (line 629).
    I2,
    /// Irreversible: T_f = 27.3, T_r = 9, T_b = 13.7 ms (line 630).
    I3,
    /// Irreversible: T_f = 28.6, T_r = 7.1, T_b = 14.3 ms (line 631).
    I4,
}

impl SinusoidalKind {
    /// All four kinds, in order.
    pub const ALL: [SinusoidalKind; 4] = [Self::I1, Self::I2, Self::I3, Self::I4];

    /// `[T_f, T_r, T_b]` in milliseconds exactly as printed in `tab:physical_time`
    /// (lines 628–631); each row sums to 50 ms. The I3/I4 rows look like rounded 6:2:3 and
    /// 4:1:2 splits (27.27/9.09/13.64 and 28.57/7.14/14.29 ms) and the figure caption's
    /// "T_r is half the forward period" (line 773) holds only for I1/I2; the printed values
    /// are used as they are.
    pub fn phase_durations_ms(self) -> [f64; 3] {
        match self {
            Self::I1 => [20.0, 10.0, 20.0],
            Self::I2 => [25.0, 12.5, 12.5],
            Self::I3 => [27.3, 9.0, 13.7],
            Self::I4 => [28.6, 7.1, 14.3],
        }
    }

    /// `[T_f, T_r, T_b]` in seconds for a period `period`: the table's values scaled by
    /// `period / 50 ms`, so the paper's period gives the table itself.
    pub fn phase_durations(self, period: f64) -> [f64; 3] {
        let scale = period / (PAPER_SINUSOIDAL_PERIOD * 1e3);
        self.phase_durations_ms().map(|ms| ms * scale)
    }

    /// The paper's name, `"I1"` … `"I4"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::I1 => "I1",
            Self::I2 => "I2",
            Self::I3 => "I3",
            Self::I4 => "I4",
        }
    }
}

/// A bulk inflow velocity `U(t)` (SI units: s, m/s).
///
/// The variants' fields are public; build through the validating constructors
/// ([`Waveform::constant`], [`Waveform::stepwise`], [`Waveform::sinusoidal`],
/// [`Waveform::table`], [`Waveform::from_csv`]) or call [`Waveform::validate`] on a
/// hand-built value. The evaluation methods assume a valid waveform and finite `t`.
#[derive(Debug, Clone, PartialEq)]
pub enum Waveform {
    /// The `I0` constant flow after a relaxation and a linear ramp (paper lines 351, 363):
    ///
    /// ```text
    /// U(t) = 0                                  t ≤ t_relax
    ///      = ψ0 (t − t_relax) / t_ramp          t_relax ≤ t ≤ t_relax + t_ramp
    ///      = ψ0                                 t ≥ t_relax + t_ramp
    /// ```
    ///
    /// Reading of the paper: "a short period of relaxation t_relax is allowed for the RBC
    /// under no external load (no flows)", then "U(t) is linearly increased" during
    /// t_ramp and "reaches ψ0 at the end of the ramping period". So the ramp starts at
    /// t_relax from zero (U is continuous) and ends at t_relax + t_ramp, not at t_ramp.
    /// `ramp_time = 0` gives a step at `t_relax`.
    Constant {
        /// ψ0 (m/s), the plateau velocity.
        velocity: f64,
        /// t_relax (s) ≥ 0: duration of the no-flow relaxation from t = 0.
        relax_time: f64,
        /// t_ramp (s) ≥ 0: duration of the linear ramp from 0 to ψ0 after t_relax.
        ramp_time: f64,
    },
    /// The `Is` stepwise asymmetric oscillation (paper eq. `eqn:stepwise_waveform`,
    /// lines 368–375, PHYSICS §1.11), periodic with period T for t ≥ 0:
    ///
    /// ```text
    /// T_f = T/5, T_b = 4T/5 (T_b/T_f = 4, T = T_f + T_b),   ψ_b = −ψ_f/4
    /// τ = t mod T, k = ⌊t/T⌋, r = ramp_time
    /// U = U_start + (ψ_f − U_start) τ/r      0 ≤ τ < r          (forward ramp)
    ///   = ψ_f                                r ≤ τ < T_f
    ///   = ψ_f + (ψ_b − ψ_f)(τ − T_f)/r       T_f ≤ τ < T_f + r  (reversal ramp)
    ///   = ψ_b                                T_f + r ≤ τ < T
    /// U_start = 0 in the first period (k = 0: the fluid starts at rest), ψ_b after.
    /// ```
    ///
    /// Choices: the paper gives no T (PHYSICS §1.11) — it is a parameter; the paper's
    /// "stepwise nature, with a gradual increase" (line 385) is read as linear ramps of
    /// duration `ramp_time` starting at each reversal (`ramp_time = 0` is the paper's sharp
    /// step, `ramp_time ≤ T/5` so ψ_f is reached inside the forward phase). Starting each
    /// ramp at the reversal keeps `U(T_f) = ψ_f` at the end of the forward phase where
    /// Δx_c is measured (eq. `eqn:propulsion_step`), and the two ramps' deficits cancel:
    /// the net flow per period stays exactly ψ_f T_f + ψ_b T_b = 0. Only the first
    /// period differs (its ramp starts from rest), carrying a net −ψ_b r/2 = ψ_f r/8.
    /// No relaxation time (t_relax = 0, line 385).
    Stepwise {
        /// ψ_f (m/s), the forward-phase velocity; ψ_b = −ψ_f/4.
        forward_velocity: f64,
        /// T (s) > 0, the full period T_f + T_b.
        period: f64,
        /// Duration (s) of each linear ramp, 0 ≤ ramp_time ≤ T/5.
        ramp_time: f64,
    },
    /// The pulsatile `I1`–`I4` waveforms (paper lines 395–405) in the corrected form of
    /// PHYSICS §1.10, periodic with T = T_f + T_r + T_b for t ≥ 0:
    ///
    /// ```text
    /// U = A sin(π τ / T_f)                    0 ≤ τ ≤ T_f             (forward)
    ///   = 0                                   T_f ≤ τ ≤ T_f + T_r     (rest)
    ///   = −A sin(π (τ − T_f − T_r) / T_b)     T_f + T_r ≤ τ ≤ T       (backward)
    /// ```
    ///
    /// The paper prints `A sin(2π t/T_f)` and `A sin(2π (t − T_f − T_r)/T_b)` (lines
    /// 400–402), which would reverse inside the forward phase and flow forward in the
    /// backward phase; the half-sine form above (PHYSICS §1.10) is the intended one, with
    /// the same amplitude A in both phases (the paper has a single A and calls A the
    /// "peak forward flow"). U is continuous (zero at every phase boundary) and its net
    /// displacement per period is 2A(T_f − T_b)/π: zero for I1, forward for I2–I4.
    /// No relaxation time (t_relax = 0, line 405).
    Sinusoidal {
        /// Which of I1–I4 (fixes T_f : T_r : T_b from `tab:physical_time`).
        kind: SinusoidalKind,
        /// A (m/s), the peak velocity of both the forward and the backward half-sine.
        amplitude: f64,
        /// T (s) > 0; the paper's value is [`PAPER_SINUSOIDAL_PERIOD`] = 50 ms, and other
        /// values scale the three phases proportionally.
        period: f64,
    },
    /// A piecewise-linear table: linear interpolation between rows, constant extrapolation
    /// (the first velocity before the first time, the last velocity after the last time).
    /// Not periodic.
    Table {
        /// Strictly increasing times (s), at least two.
        times: Vec<f64>,
        /// Velocities (m/s) at `times`, same length.
        velocities: Vec<f64>,
    },
}

/// Checks a scalar parameter with `ok`, or names it in the error.
fn check(name: &'static str, value: f64, ok: bool, accepted: &'static str) -> Result<(), WaveformError> {
    if ok {
        Ok(())
    } else {
        Err(WaveformError::InvalidParameter { name, value, accepted })
    }
}

/// Splits t ≥ 0 into (period index k, phase τ ∈ [0, T)).
fn split_period(t: f64, period: f64) -> (f64, f64) {
    let mut k = (t / period).floor();
    let mut tau = t - k * period;
    if tau < 0.0 {
        tau += period;
        k -= 1.0;
    } else if tau >= period {
        tau -= period;
        k += 1.0;
    }
    (k, tau.max(0.0))
}

/// ∫₀ᵃ of a linear ramp from `start` to `end` over `[0, ramp]` followed by `end`.
fn ramp_hold_integral(start: f64, end: f64, ramp: f64, a: f64) -> f64 {
    if a < ramp {
        start * a + (end - start) * a * a / (2.0 * ramp)
    } else {
        0.5 * (start + end) * ramp + end * (a - ramp)
    }
}

impl Waveform {
    /// The validated `I0` waveform (see [`Waveform::Constant`]).
    pub fn constant(velocity: f64, relax_time: f64, ramp_time: f64) -> Result<Self, WaveformError> {
        let w = Self::Constant { velocity, relax_time, ramp_time };
        w.validate()?;
        Ok(w)
    }

    /// The paper's croissant case `I0U3r1χ1`: ψ0 = U3 = 2 mm/s, t_relax = 10 ms,
    /// t_ramp = 30 ms (lines 361–363).
    pub fn paper_i0_u3_r1() -> Self {
        Self::Constant { velocity: 2.0e-3, relax_time: 10.0e-3, ramp_time: 30.0e-3 }
    }

    /// The paper's slipper case `I0U4r3χ1`: ψ0 = U4 = 6 mm/s, t_relax = 7 ms,
    /// t_ramp = 20 ms (lines 361–363).
    pub fn paper_i0_u4_r3() -> Self {
        Self::Constant { velocity: 6.0e-3, relax_time: 7.0e-3, ramp_time: 20.0e-3 }
    }

    /// The validated `Is` waveform (see [`Waveform::Stepwise`]; PHYSICS §1.11: T is a
    /// scene parameter).
    pub fn stepwise(forward_velocity: f64, period: f64, ramp_time: f64) -> Result<Self, WaveformError> {
        let w = Self::Stepwise { forward_velocity, period, ramp_time };
        w.validate()?;
        Ok(w)
    }

    /// The validated sinusoidal waveform with the paper's period T = 50 ms
    /// (see [`Waveform::Sinusoidal`], PHYSICS §1.10).
    pub fn sinusoidal(kind: SinusoidalKind, amplitude: f64) -> Result<Self, WaveformError> {
        Self::sinusoidal_with_period(kind, amplitude, PAPER_SINUSOIDAL_PERIOD)
    }

    /// The validated sinusoidal waveform with period `period` (s); the phases keep the
    /// table's proportions ([`SinusoidalKind::phase_durations`]).
    pub fn sinusoidal_with_period(kind: SinusoidalKind, amplitude: f64, period: f64) -> Result<Self, WaveformError> {
        let w = Self::Sinusoidal { kind, amplitude, period };
        w.validate()?;
        Ok(w)
    }

    /// The validated piecewise-linear table (see [`Waveform::Table`]).
    pub fn table(times: Vec<f64>, velocities: Vec<f64>) -> Result<Self, WaveformError> {
        let w = Self::Table { times, velocities };
        w.validate()?;
        Ok(w)
    }

    /// Parses a table from CSV text: a header line exactly `time_s,velocity_m_s` (fields
    /// trimmed), then one `time,velocity` row per line (seconds, m/s), at least two rows,
    /// finite numbers, strictly increasing times. Blank lines and lines starting with `#`
    /// are skipped anywhere; `\r\n` line ends are accepted. Errors name the 1-based line
    /// and what is accepted ([`WaveformError`]).
    pub fn from_csv(text: &str) -> Result<Self, WaveformError> {
        let mut header_seen = false;
        let mut times = Vec::new();
        let mut velocities = Vec::new();
        for (index, raw) in text.lines().enumerate() {
            let line = index + 1;
            let trimmed = raw.trim();
            if trimmed.is_empty() || trimmed.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = trimmed.split(',').map(str::trim).collect();
            if !header_seen {
                if fields.len() != 2 || fields[0] != "time_s" || fields[1] != "velocity_m_s" {
                    return Err(WaveformError::BadHeader { line, found: trimmed.to_string() });
                }
                header_seen = true;
                continue;
            }
            if fields.len() != 2 {
                return Err(WaveformError::FieldCount { line, found: fields.len() });
            }
            let parse = |column: &'static str, text: &str| -> Result<f64, WaveformError> {
                let value: f64 = text.parse().map_err(|_| WaveformError::BadNumber { line, column, text: text.to_string() })?;
                if value.is_finite() {
                    Ok(value)
                } else {
                    Err(WaveformError::NonFinite { line, column, value })
                }
            };
            let t = parse("time_s", fields[0])?;
            let u = parse("velocity_m_s", fields[1])?;
            if let Some(&previous) = times.last() {
                if t <= previous {
                    return Err(WaveformError::NonIncreasingTime { line, time: t, previous });
                }
            }
            times.push(t);
            velocities.push(u);
        }
        if !header_seen {
            return Err(WaveformError::MissingHeader);
        }
        if times.len() < 2 {
            return Err(WaveformError::TooFewRows { found: times.len() });
        }
        Ok(Self::Table { times, velocities })
    }

    /// Checks every parameter: finite velocities; `relax_time, ramp_time ≥ 0`;
    /// `period > 0`; stepwise `ramp_time ≤ T/5`; tables with equal lengths, ≥ 2 rows,
    /// finite values and strictly increasing times.
    pub fn validate(&self) -> Result<(), WaveformError> {
        const NON_NEG: &str = "a finite value ≥ 0 (s)";
        const POS: &str = "a finite value > 0 (s)";
        const FINITE_V: &str = "a finite velocity (m/s)";
        match *self {
            Self::Constant { velocity, relax_time, ramp_time } => {
                check("velocity", velocity, velocity.is_finite(), FINITE_V)?;
                check("relax_time", relax_time, relax_time.is_finite() && relax_time >= 0.0, NON_NEG)?;
                check("ramp_time", ramp_time, ramp_time.is_finite() && ramp_time >= 0.0, NON_NEG)
            }
            Self::Stepwise { forward_velocity, period, ramp_time } => {
                check("forward_velocity", forward_velocity, forward_velocity.is_finite(), FINITE_V)?;
                check("period", period, period.is_finite() && period > 0.0, POS)?;
                check(
                    "ramp_time",
                    ramp_time,
                    ramp_time.is_finite() && ramp_time >= 0.0 && ramp_time <= period / 5.0,
                    "0 ≤ ramp_time ≤ T/5 (the forward phase T_f) (s)",
                )
            }
            Self::Sinusoidal { amplitude, period, .. } => {
                check("amplitude", amplitude, amplitude.is_finite(), FINITE_V)?;
                check("period", period, period.is_finite() && period > 0.0, POS)
            }
            Self::Table { ref times, ref velocities } => {
                if times.len() != velocities.len() {
                    return Err(WaveformError::LengthMismatch { times: times.len(), velocities: velocities.len() });
                }
                if times.len() < 2 {
                    return Err(WaveformError::TooFewRows { found: times.len() });
                }
                for (i, (&t, &u)) in times.iter().zip(velocities).enumerate() {
                    check("times[i]", t, t.is_finite(), "finite times (s)")?;
                    check("velocities[i]", u, u.is_finite(), FINITE_V)?;
                    if i > 0 && t <= times[i - 1] {
                        return Err(WaveformError::NonIncreasingTime { line: i + 1, time: t, previous: times[i - 1] });
                    }
                }
                Ok(())
            }
        }
    }

    /// `U(t)` (m/s) at time `t` (s), by the formula of the variant (see [`Waveform`]).
    /// The analytic waveforms are 0 for `t < 0`; NaN gives NaN.
    pub fn velocity(&self, t: f64) -> f64 {
        if t.is_nan() {
            return f64::NAN;
        }
        match *self {
            Self::Constant { velocity, relax_time, ramp_time } => {
                if t <= relax_time {
                    0.0
                } else if t >= relax_time + ramp_time {
                    velocity
                } else {
                    velocity * (t - relax_time) / ramp_time
                }
            }
            Self::Stepwise { forward_velocity: psi_f, period, ramp_time } => {
                if t < 0.0 {
                    return 0.0;
                }
                let psi_b = STEPWISE_BACKWARD_RATIO * psi_f;
                let t_f = period / 5.0;
                let (k, tau) = split_period(t, period);
                if tau < t_f {
                    let start = if k == 0.0 { 0.0 } else { psi_b };
                    if tau < ramp_time {
                        start + (psi_f - start) * tau / ramp_time
                    } else {
                        psi_f
                    }
                } else {
                    let s = tau - t_f;
                    if s < ramp_time {
                        psi_f + (psi_b - psi_f) * s / ramp_time
                    } else {
                        psi_b
                    }
                }
            }
            Self::Sinusoidal { kind, amplitude, period } => {
                if t < 0.0 {
                    return 0.0;
                }
                let [t_f, t_r, t_b] = kind.phase_durations(period);
                let (_, tau) = split_period(t, period);
                if tau <= t_f {
                    amplitude * (PI * tau / t_f).sin()
                } else if tau <= t_f + t_r {
                    0.0
                } else {
                    let s = (tau - t_f - t_r).min(t_b);
                    -amplitude * (PI * s / t_b).sin()
                }
            }
            Self::Table { ref times, ref velocities } => {
                let n = times.len();
                if t <= times[0] {
                    return velocities[0];
                }
                if t >= times[n - 1] {
                    return velocities[n - 1];
                }
                // First index with times[i] > t; 1 ≤ i ≤ n − 1 here.
                let i = times.partition_point(|&x| x <= t);
                let (t0, t1) = (times[i - 1], times[i]);
                let (u0, u1) = (velocities[i - 1], velocities[i]);
                u0 + (u1 - u0) * (t - t0) / (t1 - t0)
            }
        }
    }

    /// `∫₀ᵗ U(s) ds` (m): the bulk-fluid displacement since `t = 0`, analytic for every
    /// variant (ramps and plateaus exactly, half-sines by their cosine antiderivative,
    /// table segments by the trapezoid rule, exact for piecewise-linear data; the table's
    /// cost is O(rows)). For `t < 0` it is `−∫ₜ⁰ U`.
    pub fn displacement(&self, t: f64) -> f64 {
        if t.is_nan() {
            return f64::NAN;
        }
        match *self {
            Self::Constant { velocity, relax_time, ramp_time } => {
                if t <= relax_time {
                    0.0
                } else {
                    ramp_hold_integral(0.0, velocity, ramp_time, t - relax_time)
                }
            }
            Self::Stepwise { forward_velocity: psi_f, period, ramp_time } => {
                if t <= 0.0 {
                    return 0.0;
                }
                let psi_b = STEPWISE_BACKWARD_RATIO * psi_f;
                let t_f = period / 5.0;
                // ∫ over [0, τ] of one period whose forward ramp starts at `start`.
                let cycle = |start: f64, tau: f64| -> f64 {
                    let mut sum = ramp_hold_integral(start, psi_f, ramp_time, tau.min(t_f));
                    if tau > t_f {
                        sum += ramp_hold_integral(psi_f, psi_b, ramp_time, tau - t_f);
                    }
                    sum
                };
                let (k, tau) = split_period(t, period);
                if k == 0.0 {
                    cycle(0.0, tau)
                } else {
                    cycle(0.0, period) + (k - 1.0) * cycle(psi_b, period) + cycle(psi_b, tau)
                }
            }
            Self::Sinusoidal { kind, amplitude, period } => {
                if t <= 0.0 {
                    return 0.0;
                }
                let [t_f, t_r, t_b] = kind.phase_durations(period);
                let (k, tau) = split_period(t, period);
                let a = tau.min(t_f);
                let mut sum = amplitude * t_f / PI * (1.0 - (PI * a / t_f).cos());
                if tau > t_f + t_r {
                    let s = (tau - t_f - t_r).min(t_b);
                    sum -= amplitude * t_b / PI * (1.0 - (PI * s / t_b).cos());
                }
                k * self.net_displacement_per_period().unwrap_or(0.0) + sum
            }
            Self::Table { ref times, ref velocities } => {
                // G(t) = ∫_{times[0]}^t U, signed; the answer is G(t) − G(0).
                let g = |t: f64| -> f64 {
                    let n = times.len();
                    if t <= times[0] {
                        return velocities[0] * (t - times[0]);
                    }
                    let mut sum = 0.0;
                    for i in 1..n {
                        let (t0, t1) = (times[i - 1], times[i]);
                        if t >= t1 {
                            sum += 0.5 * (velocities[i - 1] + velocities[i]) * (t1 - t0);
                        } else {
                            return sum + 0.5 * (velocities[i - 1] + self.velocity(t)) * (t - t0);
                        }
                    }
                    sum + velocities[n - 1] * (t - times[n - 1])
                };
                g(t) - g(0.0)
            }
        }
    }

    /// The period T (s) of the periodic waveforms (stepwise, sinusoidal); `None` for the
    /// constant and table waveforms. (The stepwise waveform's first period differs from the
    /// later ones on its first ramp; see [`Waveform::Stepwise`].)
    pub fn period(&self) -> Option<f64> {
        match *self {
            Self::Stepwise { period, .. } | Self::Sinusoidal { period, .. } => Some(period),
            Self::Constant { .. } | Self::Table { .. } => None,
        }
    }

    /// The phase of the waveform at `t` ≥ 0: its period index (0 for the aperiodic
    /// waveforms) and the phase's name, as in the variant docs — constant: `relaxation`,
    /// `ramp`, `plateau`; stepwise: `forward ramp`, `forward`, `reversal ramp`, `backward`;
    /// sinusoidal: `forward`, `rest`, `backward`; table: `segment <i>` (the row interval).
    /// A recording marks each change as an event.
    pub fn phase(&self, t: f64) -> (u64, String) {
        let t = t.max(0.0);
        match *self {
            Self::Constant { relax_time, ramp_time, .. } => {
                let name = if t < relax_time {
                    "relaxation"
                } else if t < relax_time + ramp_time {
                    "ramp"
                } else {
                    "plateau"
                };
                (0, name.to_string())
            }
            Self::Stepwise { period, ramp_time, .. } => {
                let (k, tau) = split_period(t, period);
                let t_f = period / 5.0;
                let name = match (tau < t_f, if tau < t_f { tau } else { tau - t_f } < ramp_time) {
                    (true, true) => "forward ramp",
                    (true, false) => "forward",
                    (false, true) => "reversal ramp",
                    (false, false) => "backward",
                };
                (k as u64, name.to_string())
            }
            Self::Sinusoidal { kind, period, .. } => {
                let [t_f, t_r, _] = kind.phase_durations(period);
                let (k, tau) = split_period(t, period);
                let name = if tau < t_f {
                    "forward"
                } else if tau < t_f + t_r {
                    "rest"
                } else {
                    "backward"
                };
                (k as u64, name.to_string())
            }
            Self::Table { ref times, .. } => (0, format!("segment {}", times.partition_point(|&x| x <= t))),
        }
    }

    /// `[T_f, T_r, T_b]` (s) of the periodic waveforms: stepwise `[T/5, 0, 4T/5]`,
    /// sinusoidal from `tab:physical_time` scaled to the period; `None` otherwise.
    pub fn phase_durations(&self) -> Option<[f64; 3]> {
        match *self {
            Self::Stepwise { period, .. } => {
                let t_f = period / 5.0;
                Some([t_f, 0.0, 4.0 * t_f])
            }
            Self::Sinusoidal { kind, period, .. } => Some(kind.phase_durations(period)),
            Self::Constant { .. } | Self::Table { .. } => None,
        }
    }

    /// The largest |U(t)| (m/s): |ψ0| (constant), |ψ_f| (stepwise, since |ψ_b| = |ψ_f|/4),
    /// |A| (sinusoidal, reached at the middle of the forward and the backward phase), or
    /// the largest |velocity| in the table (its extremes are at rows).
    pub fn peak_velocity(&self) -> f64 {
        match *self {
            Self::Constant { velocity, .. } => velocity.abs(),
            Self::Stepwise { forward_velocity, .. } => forward_velocity.abs(),
            Self::Sinusoidal { amplitude, .. } => amplitude.abs(),
            Self::Table { ref velocities, .. } => velocities.iter().fold(0.0_f64, |m, &u| m.max(u.abs())),
        }
    }

    /// `∫ U dt` (m) over one period of the periodic waveforms, analytic:
    ///
    /// - stepwise: ψ_f T_f + ψ_b T_b = ψ_f T/5 − (ψ_f/4)(4T/5) = 0 exactly, with or
    ///   without ramps (the two ramps' deficits (ψ_f − ψ_b) r/2 cancel), for every period
    ///   after the first (the first, starting from rest, carries ψ_f r/8 more; see
    ///   [`Waveform::Stepwise`]);
    /// - sinusoidal: 2A T_f/π − 2A T_b/π = 2A (T_f − T_b)/π: 0 for I1 (T_f = T_b), and
    ///   with T = 50 ms, 2A·12.5 ms/π, 2A·13.6 ms/π and 2A·14.3 ms/π for I2, I3, I4
    ///   (PHYSICS §1.10: "I2–I4 then carry net forward flow").
    ///
    /// `None` for the constant and table waveforms.
    pub fn net_displacement_per_period(&self) -> Option<f64> {
        match *self {
            Self::Stepwise { forward_velocity: psi_f, period, .. } => {
                let t_f = period / 5.0;
                // Exact in floating point: ψ_b = −ψ_f/4 and T_b = 4 T_f are power-of-two scalings.
                Some(psi_f * t_f + (STEPWISE_BACKWARD_RATIO * psi_f) * (4.0 * t_f))
            }
            Self::Sinusoidal { kind, amplitude, period } => {
                let [t_f, _, t_b] = kind.phase_durations(period);
                Some(2.0 * amplitude * (t_f - t_b) / PI)
            }
            Self::Constant { .. } | Self::Table { .. } => None,
        }
    }

    /// The paper's peak average shear rate `γ̄ = max|U| / L_z` (s⁻¹), eq. `eqn:shear_rate`
    /// (line 353) with `γ̄_f = ψ_f / L_z` (line 377). `channel_height` is L_z (m) > 0;
    /// Channel-1 has L_z = 10 µm (`tab:Channels`, line 588).
    pub fn peak_shear_rate(&self, channel_height: f64) -> f64 {
        self.peak_velocity() / channel_height
    }

    /// The paper's peak Reynolds number `Re_f = max|U| L / ν` (line 361; the paper uses
    /// L = [`PAPER_LENGTH_SCALE`] and ν = [`PAPER_PLASMA_KINEMATIC_VISCOSITY`]).
    /// `length` in m, `kinematic_viscosity` in m²/s > 0.
    pub fn reynolds(&self, length: f64, kinematic_viscosity: f64) -> f64 {
        self.peak_velocity() * length / kinematic_viscosity
    }
}
