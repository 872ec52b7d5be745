//! The inflow waveforms against hand-computed values: the paper's I0 ramps, the stepwise
//! Is waveform (T_f = T/5, ψ_b = −ψ_f/4, ramps), the corrected half-sine I1–I4 (PHYSICS
//! §1.10) with the paper's phase table, piecewise-linear tables and every CSV error;
//! continuity, periodicity, net displacement (analytic vs quadrature), shear rates and
//! Reynolds numbers of the paper's cases.

use fluid_proc::waveform::{
    CSV_HEADER, PAPER_LENGTH_SCALE, PAPER_PLASMA_KINEMATIC_VISCOSITY, PAPER_SINUSOIDAL_AMPLITUDES, PAPER_SINUSOIDAL_PERIOD, PAPER_STEPWISE_FORWARD_VELOCITIES,
};
use fluid_proc::{SinusoidalKind, Waveform, WaveformError};
use std::f64::consts::PI;

/// |a − b| ≤ tol, with a readable failure.
fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a:e} vs {b:e} (|diff| {:e} > {tol:e})", (a - b).abs());
}

/// Composite Simpson quadrature of U over [a, b] with n (even) intervals.
fn simpson(w: &Waveform, a: f64, b: f64, n: usize) -> f64 {
    assert!(n % 2 == 0);
    let h = (b - a) / n as f64;
    let mut s = w.velocity(a) + w.velocity(b);
    for i in 1..n {
        let c = if i % 2 == 1 { 4.0 } else { 2.0 };
        s += c * w.velocity(a + i as f64 * h);
    }
    s * h / 3.0
}

const MM: f64 = 1e-3; // mm/s → m/s, and ms → s
const CHANNEL1_LZ: f64 = 10e-6;

// ---------------------------------------------------------------- I0 constant

#[test]
fn waveform_constant_paper_cases_values_and_displacement() {
    let u3 = Waveform::paper_i0_u3_r1();
    assert_eq!(u3, Waveform::constant(2.0 * MM, 10.0 * MM, 30.0 * MM).unwrap());
    // (t, U) by hand: 0 until 10 ms, linear to 2 mm/s at 40 ms, then 2 mm/s.
    for (t, u) in
        [(-1.0, 0.0), (0.0, 0.0), (5.0 * MM, 0.0), (10.0 * MM, 0.0), (25.0 * MM, 1.0 * MM), (31.0 * MM, 1.4 * MM), (40.0 * MM, 2.0 * MM), (1.0, 2.0 * MM)]
    {
        close(u3.velocity(t), u, 1e-15, &format!("I0U3 U({t})"));
    }
    let u4 = Waveform::paper_i0_u4_r3();
    for (t, u) in [(7.0 * MM, 0.0), (12.0 * MM, 1.5 * MM), (22.0 * MM, 4.5 * MM), (27.0 * MM, 6.0 * MM)] {
        close(u4.velocity(t), u, 1e-15, &format!("I0U4 U({t})"));
    }
    // Continuity at both corners.
    for w in [&u3, &u4] {
        let Waveform::Constant { relax_time, ramp_time, .. } = *w else { unreachable!() };
        for tc in [relax_time, relax_time + ramp_time] {
            close(w.velocity(tc - 1e-12), w.velocity(tc + 1e-12), 1e-12, "I0 continuity");
        }
    }
    // ∫₀^100ms U3 = 2 mm/s · (30 ms / 2 + 60 ms) = 1.5e-4 m; inside the ramp at 25 ms:
    // 2 mm/s · (15 ms)² / (2 · 30 ms) = 7.5e-6 m.
    close(u3.displacement(0.1), 1.5e-4, 1e-18, "I0U3 displacement(100 ms)");
    close(u3.displacement(25.0 * MM), 7.5e-6, 1e-19, "I0U3 displacement(25 ms)");
    close(u3.displacement(5.0 * MM), 0.0, 0.0, "no displacement while relaxing");
    close(u3.displacement(0.1), simpson(&u3, 0.0, 0.1, 20_000), 1e-16, "I0U3 vs Simpson");
    assert_eq!(u3.period(), None);
    assert_eq!(u3.net_displacement_per_period(), None);
    assert_eq!(u3.phase_durations(), None);
    // Zero ramp: a step at t_relax.
    let step = Waveform::constant(3.0 * MM, 1.0 * MM, 0.0).unwrap();
    assert_eq!(step.velocity(1.0 * MM), 0.0);
    assert_eq!(step.velocity(1.0 * MM + 1e-12), 3.0 * MM);
    close(step.displacement(2.0 * MM), 3.0e-6, 1e-20, "step displacement");
}

#[test]
fn waveform_constant_shear_rate_and_reynolds_of_paper_cases() {
    // tab:validation_summary: γ̄ = 200 and 600 s⁻¹ (Channel-1, L_z = 10 µm), Re_f =
    // 1.34e-2 (= 1.333e-2 unrounded) and 4e-2 with L_s = 8 µm, ν = 1.2e-6 m²/s.
    let u3 = Waveform::paper_i0_u3_r1();
    let u4 = Waveform::paper_i0_u4_r3();
    close(u3.peak_shear_rate(CHANNEL1_LZ), 200.0, 1e-9, "γ̄ I0U3");
    close(u4.peak_shear_rate(CHANNEL1_LZ), 600.0, 1e-9, "γ̄ I0U4");
    let re3 = u3.reynolds(PAPER_LENGTH_SCALE, PAPER_PLASMA_KINEMATIC_VISCOSITY);
    let re4 = u4.reynolds(PAPER_LENGTH_SCALE, PAPER_PLASMA_KINEMATIC_VISCOSITY);
    close(re3, 2.0e-3 * 8e-6 / 1.2e-6, 1e-15, "Re I0U3");
    close(re3, 1.34e-2, 0.01e-2, "Re I0U3 vs table");
    close(re4, 4.0e-2, 1e-15, "Re I0U4");
    // Negative plateau: peak is |ψ0|.
    let neg = Waveform::constant(-6.0 * MM, 0.0, 0.0).unwrap();
    close(neg.peak_shear_rate(CHANNEL1_LZ), 600.0, 1e-9, "γ̄ of a reversed flow");
}

// ---------------------------------------------------------------- Is stepwise

#[test]
fn waveform_stepwise_values_with_ramps() {
    // ψ_f = 2.1 mm/s (ψ3), T = 100 ms → T_f = 20 ms, T_b = 80 ms, ψ_b = −0.525 mm/s;
    // ramps of 2 ms.
    let w = Waveform::stepwise(2.1 * MM, 0.1, 2.0 * MM).unwrap();
    assert_eq!(w.period(), Some(0.1));
    let [t_f, t_r, t_b] = w.phase_durations().unwrap();
    close(t_f, 20.0 * MM, 1e-17, "T_f = T/5");
    assert_eq!(t_r, 0.0);
    close(t_b, 80.0 * MM, 1e-16, "T_b = 4 T_f");
    close(t_f + t_b, 0.1, 1e-17, "T = T_f + T_b");
    for (t, u) in [
        (-MM, 0.0),
        (0.0, 0.0),            // first period starts from rest
        (1.0 * MM, 1.05 * MM), // half-way up the first ramp
        (2.0 * MM, 2.1 * MM),
        (10.0 * MM, 2.1 * MM),
        (19.999 * MM, 2.1 * MM),
        (20.0 * MM, 2.1 * MM),    // end of the forward phase: still ψ_f
        (21.0 * MM, 0.7875 * MM), // half-way down: (2.1 − 0.525)/2
        (22.0 * MM, -0.525 * MM),
        (60.0 * MM, -0.525 * MM),
        (100.0 * MM, -0.525 * MM), // later periods ramp from ψ_b
        (100.5 * MM, (-0.525 + 2.625 / 4.0) * MM),
        (101.0 * MM, 0.7875 * MM),
        (102.0 * MM, 2.1 * MM),
        (121.0 * MM, 0.7875 * MM),
    ] {
        close(w.velocity(t), u, 1e-15, &format!("Is U({t})"));
    }
    close(w.peak_velocity(), 2.1 * MM, 0.0, "peak = ψ_f");
    // Continuous everywhere with ramps: check the corners.
    for tc in [0.0, 2.0 * MM, 20.0 * MM, 22.0 * MM, 100.0 * MM, 102.0 * MM, 120.0 * MM, 122.0 * MM] {
        close(w.velocity(tc - 1e-12), w.velocity(tc + 1e-12), 1e-11, "Is continuity");
    }
    // Periodic from the second period on (the first ramp starts from rest).
    for i in 0..1000 {
        let t = 0.1 + i as f64 * 1.0e-4 + 3.3e-6;
        close(w.velocity(t + 0.1), w.velocity(t), 1e-15, "Is periodicity");
        close(w.velocity(t + 0.3), w.velocity(t), 1e-15, "Is periodicity (3T)");
    }
    // ... and in the first period only the first ramp differs.
    for i in 0..1000 {
        let t = 2.0 * MM + i as f64 * 9.8e-5;
        close(w.velocity(t + 0.1), w.velocity(t), 1e-15, "Is first period after its ramp");
    }
}

#[test]
fn waveform_stepwise_net_displacement() {
    let (psi_f, period, ramp) = (2.1 * MM, 0.1, 2.0 * MM);
    let w = Waveform::stepwise(psi_f, period, ramp).unwrap();
    // ψ_f T_f + ψ_b T_b = ψ_f T/5 − (ψ_f/4)(4T/5) = 0, exactly.
    assert_eq!(w.net_displacement_per_period(), Some(0.0));
    // Steady period by the analytic antiderivative and by Simpson.
    let steady = w.displacement(2.0 * period) - w.displacement(period);
    close(steady, 0.0, 1e-20, "Is steady period, analytic");
    close(simpson(&w, period, 2.0 * period, 100_000), 0.0, 5e-12, "Is steady period, Simpson");
    close(w.displacement(5.0 * period) - w.displacement(2.0 * period), 0.0, 1e-19, "three steady periods");
    // First period (from rest): −ψ_b r/2 = ψ_f r/8 = 5.25e-7 m.
    close(w.displacement(period), psi_f * ramp / 8.0, 1e-20, "Is first period");
    close(w.displacement(period), 5.25e-7, 1e-20, "Is first period (number)");
    close(simpson(&w, 0.0, period, 100_000), 5.25e-7, 5e-12, "Is first period, Simpson");
    // Forward phase (the propulsion step's window, t ∈ [0, T/5]): first period
    // ψ_f T_f − ψ_f r/2 = 4.2e-5 − 2.1e-6 = 3.99e-5 m; a steady period
    // ψ_f T_f − (ψ_f − ψ_b) r/2 = 4.2e-5 − 2.625e-6 = 3.9375e-5 m.
    close(w.displacement(20.0 * MM), 3.99e-5, 1e-19, "first forward phase");
    close(w.displacement(0.12) - w.displacement(0.1), 3.9375e-5, 1e-18, "steady forward phase");
    close(simpson(&w, 0.1, 0.12, 40_000), 3.9375e-5, 1e-12, "steady forward phase, Simpson");
    // Sharp step (the paper's formula as printed): periodic from t = 0, net 0.
    let sharp = Waveform::stepwise(psi_f, period, 0.0).unwrap();
    close(sharp.velocity(0.0), psi_f, 0.0, "sharp U(0) = ψ_f");
    close(sharp.velocity(19.999 * MM), psi_f, 0.0, "sharp forward");
    close(sharp.velocity(20.001 * MM), -psi_f / 4.0, 0.0, "sharp backward");
    close(sharp.velocity(99.999 * MM), -psi_f / 4.0, 0.0, "sharp backward end");
    close(sharp.displacement(period), 0.0, 1e-20, "sharp: zero net per period");
    close(sharp.displacement(20.0 * MM), 4.2e-5, 1e-19, "sharp forward step ψ_f T/5");
    for i in 0..500 {
        let t = i as f64 * 2.0e-4 + 1.1e-6;
        close(sharp.velocity(t + period), sharp.velocity(t), 0.0, "sharp periodicity from 0");
    }
}

#[test]
fn waveform_stepwise_paper_table_consistency() {
    // tab:validation_summary (lines 608–613): ψ_b printed −0.27, −0.39, −0.53, −0.55,
    // −0.82, −1.09 mm/s = −ψ_f/4 rounded up in magnitude to 0.01 mm/s; γ̄_f = ψ_f/L_z
    // printed 66, 98, 132 (L_z = 16 µm) and 104, 155, 207 (L_z = 21 µm); Re_f printed
    // 7e-3, 1.04e-2, 1.4e-2, 1.45e-2, 2.17e-2, 2.9e-2.
    let psi_b_table = [0.27, 0.39, 0.53, 0.55, 0.82, 1.09];
    let gamma_table = [66.0, 98.0, 132.0, 104.0, 155.0, 207.0];
    let re_table = [7e-3, 1.04e-2, 1.4e-2, 1.45e-2, 2.17e-2, 2.9e-2];
    let lz = [16e-6, 16e-6, 16e-6, 21e-6, 21e-6, 21e-6];
    for i in 0..6 {
        let psi_f = PAPER_STEPWISE_FORWARD_VELOCITIES[i];
        let w = Waveform::stepwise(psi_f, 0.1, 0.0).unwrap();
        let psi_b = w.velocity(0.05); // backward plateau
        close(psi_b, -psi_f / 4.0, 1e-18, "ψ_b = −ψ_f/4");
        let mm = -psi_b / MM;
        close((mm * 100.0 - 1e-9).ceil() / 100.0, psi_b_table[i], 1e-12, "ψ_b column");
        // γ̄_f within 1 s⁻¹ of the printed, rounded values (2.17/21 µm = 103.3 printed 104).
        close(w.peak_shear_rate(lz[i]), gamma_table[i], 1.0, "γ̄_f column");
        let re = w.reynolds(PAPER_LENGTH_SCALE, PAPER_PLASMA_KINEMATIC_VISCOSITY);
        close(re, re_table[i], 0.005 * re_table[i] + 1e-12, "Re_f column");
    }
    close(
        Waveform::stepwise(PAPER_STEPWISE_FORWARD_VELOCITIES[0], 1.0, 0.0).unwrap().reynolds(PAPER_LENGTH_SCALE, PAPER_PLASMA_KINEMATIC_VISCOSITY),
        7.0e-3,
        1e-15,
        "Re ψ1 exact",
    );
}

// ---------------------------------------------------------------- I1–I4 sinusoidal

#[test]
fn waveform_sinusoidal_phase_table() {
    let expect = [
        (SinusoidalKind::I1, [20.0, 10.0, 20.0]),
        (SinusoidalKind::I2, [25.0, 12.5, 12.5]),
        (SinusoidalKind::I3, [27.3, 9.0, 13.7]),
        (SinusoidalKind::I4, [28.6, 7.1, 14.3]),
    ];
    for (kind, ms) in expect {
        assert_eq!(kind.phase_durations_ms(), ms, "{}", kind.name());
        let s = kind.phase_durations(PAPER_SINUSOIDAL_PERIOD);
        close(s.iter().sum::<f64>(), 0.050, 1e-15, "T_f + T_r + T_b = 50 ms");
        for j in 0..3 {
            close(s[j], ms[j] * MM, 1e-16, "phase (s)");
        }
        // Doubling the period doubles each phase.
        let d = kind.phase_durations(0.1);
        for j in 0..3 {
            close(d[j], 2.0 * ms[j] * MM, 1e-16, "scaled phase");
        }
    }
    assert_eq!(SinusoidalKind::ALL.map(|k| k.name()), ["I1", "I2", "I3", "I4"]);
}

#[test]
fn waveform_sinusoidal_values_and_continuity() {
    let a = 1.0 * MM;
    let s45 = (PI / 4.0).sin();
    let i1 = Waveform::sinusoidal(SinusoidalKind::I1, a).unwrap();
    for (t, u) in [
        (-MM, 0.0),
        (0.0, 0.0),
        (5.0 * MM, a * s45),
        (10.0 * MM, a),   // forward peak at T_f/2
        (20.0 * MM, 0.0), // end of forward
        (25.0 * MM, 0.0), // rest
        (30.0 * MM, 0.0), // end of rest
        (35.0 * MM, -a * s45),
        (40.0 * MM, -a), // backward peak
        (50.0 * MM, 0.0),
        (60.0 * MM, a), // next period
        (90.0 * MM, -a),
    ] {
        close(i1.velocity(t), u, 1e-15, &format!("I1 U({t})"));
    }
    // I2: T_f = 25, T_r = 12.5, T_b = 12.5 ms.
    let i2 = Waveform::sinusoidal(SinusoidalKind::I2, 1.5 * MM).unwrap();
    close(i2.velocity(12.5 * MM), 1.5 * MM, 1e-15, "I2 forward peak");
    close(i2.velocity(30.0 * MM), 0.0, 0.0, "I2 rest");
    close(i2.velocity(43.75 * MM), -1.5 * MM, 1e-15, "I2 backward peak");
    close(i2.velocity(40.625 * MM), -1.5 * MM * s45, 1e-15, "I2 backward quarter");
    // I3: backward peak at 27.3 + 9 + 6.85 = 43.15 ms; I4 at 28.6 + 7.1 + 7.15 = 42.85 ms.
    let i3 = Waveform::sinusoidal(SinusoidalKind::I3, 2.0 * MM).unwrap();
    close(i3.velocity(13.65 * MM), 2.0 * MM, 1e-15, "I3 forward peak");
    close(i3.velocity(43.15 * MM), -2.0 * MM, 1e-15, "I3 backward peak");
    let i4 = Waveform::sinusoidal(SinusoidalKind::I4, 2.0 * MM).unwrap();
    close(i4.velocity(14.3 * MM), 2.0 * MM, 1e-15, "I4 forward peak");
    close(i4.velocity(42.85 * MM), -2.0 * MM, 1e-15, "I4 backward peak");
    close(i4.velocity(32.0 * MM), 0.0, 0.0, "I4 rest");
    // Continuous at every phase boundary: U → 0 from both sides.
    for kind in SinusoidalKind::ALL {
        let w = Waveform::sinusoidal(kind, a).unwrap();
        assert_eq!(w.peak_velocity(), a);
        let [t_f, t_r, t_b] = w.phase_durations().unwrap();
        for tb in [0.0, t_f, t_f + t_r, t_f + t_r + t_b, 0.05 + t_f] {
            for dt in [-1e-9, 1e-9] {
                // |U| ≤ A π |dt| / min(T_f, T_b) near a zero of the half-sine.
                close(w.velocity(tb + dt), 0.0, 3e-7 * a, "continuity");
            }
        }
        // The forward phase is forward, the backward phase backward.
        assert!(w.velocity(0.3 * t_f) > 0.0 && w.velocity(t_f + t_r + 0.7 * t_b) < 0.0);
    }
}

#[test]
fn waveform_sinusoidal_periodicity() {
    for kind in SinusoidalKind::ALL {
        for period in [PAPER_SINUSOIDAL_PERIOD, 0.2] {
            let w = Waveform::sinusoidal_with_period(kind, 2.0 * MM, period).unwrap();
            assert_eq!(w.period(), Some(period));
            for i in 0..2000 {
                let t = i as f64 * period / 2000.0 + 1.7e-7;
                close(w.velocity(t + period), w.velocity(t), 1e-15, "U(t + T) = U(t)");
                close(w.velocity(t + 7.0 * period), w.velocity(t), 1e-14, "U(t + 7T) = U(t)");
            }
        }
    }
}

#[test]
fn waveform_sinusoidal_net_displacement() {
    let a = 1.0 * MM;
    // 2A(T_f − T_b)/π with T = 50 ms: I1 0, I2 2A·12.5 ms/π = 7.9577e-6 m,
    // I3 2A·13.6 ms/π = 8.6580e-6 m, I4 2A·14.3 ms/π = 9.1037e-6 m.
    let expect = [0.0, 7.957747154594767e-6, 8.658028904199108e-6, 9.103662744856413e-6];
    for (kind, &net) in SinusoidalKind::ALL.iter().zip(&expect) {
        let w = Waveform::sinusoidal(*kind, a).unwrap();
        let [t_f, _, t_b] = kind.phase_durations(PAPER_SINUSOIDAL_PERIOD);
        close(2.0 * a * (t_f - t_b) / PI, net, 1e-17, "hand value");
        let analytic = w.net_displacement_per_period().unwrap();
        close(analytic, net, 1e-17, kind.name());
        // Against the antiderivative, over the first and a later period.
        close(w.displacement(0.05), net, 1e-18, "displacement(T)");
        close(w.displacement(0.15) - w.displacement(0.10), net, 1e-17, "displacement over a later period");
        // Against Simpson quadrature of velocity().
        close(simpson(&w, 0.0, 0.05, 100_000), net, 1e-13, "Simpson");
        // Forward phase alone: 2A T_f/π.
        close(w.displacement(t_f), 2.0 * a * t_f / PI, 1e-18, "forward phase displacement");
        // Mid-rest: still the forward displacement.
        close(w.displacement(t_f + 1e-3), 2.0 * a * t_f / PI, 1e-18, "rest adds nothing");
    }
    // I1 is exactly reversible; I2–I4 carry net forward flow, increasing with asymmetry.
    assert_eq!(Waveform::sinusoidal(SinusoidalKind::I1, a).unwrap().net_displacement_per_period(), Some(0.0));
    assert!(expect[1] > 0.0 && expect[2] > expect[1] && expect[3] > expect[2]);
    // I1 forward displacement 2·1 mm/s·20 ms/π = 1.2732e-5 m.
    let i1 = Waveform::sinusoidal(SinusoidalKind::I1, a).unwrap();
    close(i1.displacement(0.02), 1.2732395447351628e-5, 1e-18, "I1 forward");
    // Displacement at an interior time vs Simpson.
    let i3 = Waveform::sinusoidal(SinusoidalKind::I3, a).unwrap();
    close(i3.displacement(0.0873), simpson(&i3, 0.0, 0.0873, 100_000), 1e-12, "I3 displacement(87.3 ms)");
}

#[test]
fn waveform_sinusoidal_paper_shear_rates() {
    // U1, U2, U3 = 1, 1.5, 2 mm/s in Channel-1 (L_z = 10 µm): γ̄_f = 100, 150, 200 s⁻¹
    // (paper line 481).
    for (a, g) in PAPER_SINUSOIDAL_AMPLITUDES.iter().zip([100.0, 150.0, 200.0]) {
        let w = Waveform::sinusoidal(SinusoidalKind::I4, *a).unwrap();
        close(w.peak_shear_rate(CHANNEL1_LZ), g, 1e-9, "γ̄_f");
    }
}

// ---------------------------------------------------------------- tables and CSV

#[test]
fn waveform_table_interpolation_and_extrapolation() {
    let w = Waveform::table(vec![0.0, 1.0, 3.0], vec![0.0, 2.0, -2.0]).unwrap();
    for (t, u) in [(-1.0, 0.0), (0.0, 0.0), (0.5, 1.0), (1.0, 2.0), (2.0, 0.0), (2.5, -1.0), (3.0, -2.0), (5.0, -2.0)] {
        close(w.velocity(t), u, 1e-15, &format!("table U({t})"));
    }
    assert_eq!(w.period(), None);
    assert_eq!(w.net_displacement_per_period(), None);
    assert_eq!(w.peak_velocity(), 2.0);
    // ∫₀¹ = 1, ∫₁³ = 0, then −2 per second.
    close(w.displacement(1.0), 1.0, 1e-15, "∫₀¹");
    close(w.displacement(3.0), 1.0, 1e-15, "∫₀³");
    close(w.displacement(4.0), -1.0, 1e-15, "∫₀⁴");
    close(w.displacement(2.5), 1.75, 1e-15, "∫₀^2.5"); // 1 + (2+0)/2·1 + (0−1)/2·0.5
    close(w.displacement(2.5), simpson(&w, 0.0, 2.5, 10_000), 1e-12, "table vs Simpson");
    // A table starting after t = 0: constant extrapolation back to 0.
    let late = Waveform::table(vec![1.0, 2.0], vec![3.0, 5.0]).unwrap();
    close(late.velocity(0.0), 3.0, 0.0, "extrapolated");
    close(late.displacement(2.0), 3.0 + 4.0, 1e-15, "∫₀² with extrapolation");
    close(late.displacement(-1.0), -3.0, 1e-15, "negative t");
}

#[test]
fn waveform_csv_parses_header_comments_crlf() {
    let text = "# inflow for a test\r\ntime_s, velocity_m_s\r\n\r\n0.0,0\r\n# mid\r\n0.01, 2e-3\r\n0.03,-1.0e-3\r\n";
    let w = Waveform::from_csv(text).unwrap();
    assert_eq!(w, Waveform::Table { times: vec![0.0, 0.01, 0.03], velocities: vec![0.0, 2e-3, -1e-3] });
    close(w.velocity(0.005), 1e-3, 1e-18, "csv interpolation");
    close(w.velocity(0.02), 0.5e-3, 1e-18, "csv interpolation 2");
    assert_eq!(CSV_HEADER, "time_s,velocity_m_s");
    // A waveform sampled to CSV reproduces itself at the samples.
    let i2 = Waveform::sinusoidal(SinusoidalKind::I2, 1.0 * MM).unwrap();
    let mut csv = format!("{CSV_HEADER}\n");
    for i in 0..=200 {
        let t = i as f64 * 0.05 / 200.0;
        csv.push_str(&format!("{t:e},{:e}\n", i2.velocity(t)));
    }
    let tab = Waveform::from_csv(&csv).unwrap();
    close(tab.velocity(0.0125), 1.0 * MM, 1e-15, "sampled peak");
    // Trapezoid of the samples vs the exact net 2A·12.5 ms/π (second-order error).
    close(tab.displacement(0.05), 7.957747154594767e-6, 5e-9, "sampled net displacement");
}

#[test]
fn waveform_csv_errors_name_line_and_accepted() {
    use WaveformError::*;
    let cases: Vec<(&str, WaveformError)> = vec![
        ("", MissingHeader),
        ("# only a comment\n\n", MissingHeader),
        ("t,u\n0,0\n1,1\n", BadHeader { line: 1, found: "t,u".into() }),
        ("0,0\n1,1\n", BadHeader { line: 1, found: "0,0".into() }),
        ("time_s,velocity_m_s,extra\n", BadHeader { line: 1, found: "time_s,velocity_m_s,extra".into() }),
        ("time_s,velocity_m_s\n0,0,0\n", FieldCount { line: 2, found: 3 }),
        ("time_s,velocity_m_s\n0,0\n1\n", FieldCount { line: 3, found: 1 }),
        ("time_s,velocity_m_s\n0,0\n1,abc\n", BadNumber { line: 3, column: "velocity_m_s", text: "abc".into() }),
        ("time_s,velocity_m_s\n\n0,0\n1 s,1\n", BadNumber { line: 4, column: "time_s", text: "1 s".into() }),
        ("time_s,velocity_m_s\n0,\n", BadNumber { line: 2, column: "velocity_m_s", text: "".into() }),
        ("time_s,velocity_m_s\n0,0\n1,1e400\n", NonFinite { line: 3, column: "velocity_m_s", value: f64::INFINITY }),
        ("time_s,velocity_m_s\ninf,0\n", NonFinite { line: 2, column: "time_s", value: f64::INFINITY }),
        ("time_s,velocity_m_s\n0,0\n1,1\n1,2\n", NonIncreasingTime { line: 4, time: 1.0, previous: 1.0 }),
        ("time_s,velocity_m_s\n0,0\n2,1\n# c\n1,2\n", NonIncreasingTime { line: 5, time: 1.0, previous: 2.0 }),
        ("time_s,velocity_m_s\n", TooFewRows { found: 0 }),
        ("time_s,velocity_m_s\n0.5,1e-3\n", TooFewRows { found: 1 }),
    ];
    for (text, want) in cases {
        let got = Waveform::from_csv(text).unwrap_err();
        assert_eq!(got, want, "{text:?}");
        let msg = got.to_string();
        assert!(msg.contains("accepted"), "message says what is accepted: {msg}");
    }
    // NaN compares unequal, so check its variant by pattern.
    match Waveform::from_csv("time_s,velocity_m_s\n0,nan\n1,0\n").unwrap_err() {
        NonFinite { line: 2, column: "velocity_m_s", value } => assert!(value.is_nan()),
        e => panic!("expected NonFinite, got {e:?}"),
    }
    // The messages name the line and the accepted form.
    let e = Waveform::from_csv("t,u\n").unwrap_err().to_string();
    assert!(e.contains("line 1") && e.contains("time_s,velocity_m_s"), "{e}");
    let e = Waveform::from_csv("time_s,velocity_m_s\n0,0\n1,x\n").unwrap_err().to_string();
    assert!(e.contains("line 3") && e.contains("velocity_m_s") && e.contains("`x`"), "{e}");
    let e = Waveform::from_csv("time_s,velocity_m_s\n0,0\n0,1\n").unwrap_err().to_string();
    assert!(e.contains("row 3") && e.contains("strictly increasing"), "{e}");
}

#[test]
fn waveform_constructors_reject_bad_parameters() {
    use WaveformError::*;
    let name_of = |e: WaveformError| match e {
        InvalidParameter { name, .. } => name,
        e => panic!("expected InvalidParameter, got {e:?}"),
    };
    assert_eq!(name_of(Waveform::constant(f64::NAN, 0.0, 0.0).unwrap_err()), "velocity");
    assert_eq!(name_of(Waveform::constant(1.0, -1e-3, 0.0).unwrap_err()), "relax_time");
    assert_eq!(name_of(Waveform::constant(1.0, 0.0, f64::INFINITY).unwrap_err()), "ramp_time");
    assert_eq!(name_of(Waveform::stepwise(1.0, 0.0, 0.0).unwrap_err()), "period");
    assert_eq!(name_of(Waveform::stepwise(1.0, -1.0, 0.0).unwrap_err()), "period");
    // ramp_time ≤ T/5: 20 ms accepted for T = 100 ms, 20.1 ms rejected.
    assert!(Waveform::stepwise(1.0, 0.1, 0.02).is_ok());
    let e = Waveform::stepwise(1.0, 0.1, 0.0201).unwrap_err();
    assert!(e.to_string().contains("T/5"), "{e}");
    assert_eq!(name_of(e), "ramp_time");
    assert_eq!(name_of(Waveform::sinusoidal(SinusoidalKind::I1, f64::NAN).unwrap_err()), "amplitude");
    assert_eq!(name_of(Waveform::sinusoidal_with_period(SinusoidalKind::I1, 1.0, 0.0).unwrap_err()), "period");
    assert_eq!(Waveform::table(vec![0.0, 1.0], vec![0.0]).unwrap_err(), LengthMismatch { times: 2, velocities: 1 });
    assert_eq!(Waveform::table(vec![0.0], vec![0.0]).unwrap_err(), TooFewRows { found: 1 });
    assert_eq!(Waveform::table(vec![0.0, 2.0, 1.0], vec![0.0; 3]).unwrap_err(), NonIncreasingTime { line: 3, time: 1.0, previous: 2.0 });
    assert_eq!(name_of(Waveform::table(vec![0.0, 1.0], vec![0.0, f64::NAN]).unwrap_err()), "velocities[i]");
    // A hand-built invalid value is caught by validate().
    let bad = Waveform::Stepwise { forward_velocity: 1.0, period: 1.0, ramp_time: 0.5 };
    assert_eq!(name_of(bad.validate().unwrap_err()), "ramp_time");
    assert!(Waveform::velocity(&Waveform::paper_i0_u3_r1(), f64::NAN).is_nan());
}

/// The phase names follow the velocity's pieces: each phase holds the U the variant's
/// formula gives there (zero in relaxation and rest, ψ_f in forward, ψ_b in backward).
#[test]
fn phases_follow_the_pieces_of_the_waveform() {
    let c = Waveform::constant(1e-3, 2e-3, 3e-3).unwrap();
    assert_eq!(c.phase(1e-3), (0, "relaxation".to_string()));
    assert_eq!(c.phase(3e-3), (0, "ramp".to_string()));
    assert_eq!(c.phase(6e-3), (0, "plateau".to_string()));
    let s = Waveform::stepwise(1e-3, 10e-3, 0.5e-3).unwrap();
    for (t, want, k) in [(0.2e-3, "forward ramp", 0), (1e-3, "forward", 0), (2.2e-3, "reversal ramp", 0), (5e-3, "backward", 0), (11e-3, "forward", 1)] {
        assert_eq!(s.phase(t), (k, want.to_string()), "stepwise at t = {t}");
    }
    assert_eq!(s.velocity(1e-3), 1e-3);
    assert_eq!(s.velocity(5e-3), -0.25e-3);
    let i1 = Waveform::sinusoidal_with_period(SinusoidalKind::I1, 1e-3, 50e-3).unwrap();
    // I1: T_f = 20, T_r = 10, T_b = 20 ms.
    for (t, want, k) in [(10e-3, "forward", 0), (25e-3, "rest", 0), (40e-3, "backward", 0), (60e-3, "forward", 1)] {
        assert_eq!(i1.phase(t), (k, want.to_string()), "I1 at t = {t}");
    }
    assert_eq!(i1.velocity(25e-3), 0.0);
    assert!(i1.velocity(40e-3) < 0.0);
    let table = Waveform::table(vec![0.0, 1.0, 2.0], vec![0.0, 1.0, 0.0]).unwrap();
    assert_eq!(table.phase(1.5).1, "segment 2");
}
