use super::*;
use crate::geometry::Vec3;

fn std_params(k: f64) -> DpdParams {
    DpdParams { k, ..DpdParams::groot_warren() }
}

#[test]
fn dpd_kernel_is_antisymmetric_cut_off_and_conservative() {
    let p = std_params(1.0);
    let kern = PairKernel::new(&p, 0.01);
    let mut checked = 0;
    for s in 0..200u64 {
        let kk = crate::noise::key(3, s, 1, 2, 9);
        let u = |m| crate::noise::uniform(kk, m) * 2.0 - 1.0;
        let dx = Vec3::new(u(0), u(1), u(2)) * 0.7;
        let dv = Vec3::new(u(3), u(4), u(5)) * 2.0;
        let th = crate::noise::unit_uniform(kk, 6);
        match (kern.force(&dx, &dv, th), kern.force(&(-dx), &(-dv), th)) {
            (Some((fij, eij)), Some((fji, eji))) => {
                assert_eq!(fij, -fji, "not exactly antisymmetric");
                assert_eq!(eij, eji);
                assert!(fij.norm() > 0.0);
                checked += 1;
            }
            (None, None) => assert!(dx.norm() >= p.rc),
            _ => panic!("asymmetric cut-off"),
        }
    }
    assert!(checked > 50, "only {checked} pairs inside r_c");
    // Zero at and beyond r_c.
    let dv = Vec3::new(1.0, -2.0, 0.5);
    assert!(kern.force(&Vec3::new(1.0, 0.0, 0.0), &dv, 1.0).is_none());
    assert!(kern.force(&Vec3::new(0.8, 0.8, 0.0), &dv, 1.0).is_none());
    // r = 0 guard.
    let (f0, e0) = kern.force(&Vec3::zeros(), &dv, 1.3).unwrap();
    assert_eq!(f0, Vec3::zeros());
    assert!((e0 - 0.5 * p.a * p.rc).abs() < 1e-12);
    // Conservative part = −dU/dr (no velocity, no noise).
    for &r in &[0.05, 0.3, 0.5, 0.77, 0.95] {
        let dir = Vec3::new(1.0, 2.0, -2.0) / 3.0;
        let (f, _) = kern.force(&(dir * r), &Vec3::zeros(), 0.0).unwrap();
        let h = 1e-6;
        let u = |r: f64| kern.force(&(dir * r), &Vec3::zeros(), 0.0).unwrap().1;
        let dudr = (u(r + h) - u(r - h)) / (2.0 * h);
        assert!((f.dot(&dir) + dudr).abs() < 1e-7, "r={r}: F={} −dU/dr={}", f.dot(&dir), -dudr);
        assert!((f - dir * f.dot(&dir)).norm() < 1e-14, "force not central");
        assert!((f.dot(&dir) - p.a * (1.0 - r)).abs() < 1e-12);
    }
    // Dissipative part opposes approach, random part scales with σ/√dt.
    let dir = Vec3::x();
    let (fd, _) = kern.force(&(dir * 0.5), &(-dir), 0.0).unwrap();
    assert!((fd.x - (25.0 * 0.5 + 4.5 * 0.25)).abs() < 1e-12);
    let (fr, _) = kern.force(&(dir * 0.5), &Vec3::zeros(), 1.0).unwrap();
    assert!((fr.x - (25.0 * 0.5 + 3.0 * 0.5 / 0.1)).abs() < 1e-12);
}

#[test]
fn dpd_transport_formulas_and_gamma_inverse() {
    let p = std_params(1.0);
    // Groot & Warren (1997) eqs: D = 45 kT/(2π γ n rc³), μ = 45 m kT/(4π γ rc³) + 2π γ n² rc⁵/1575.
    let pi = std::f64::consts::PI;
    assert!((p.diffusivity(3.0) - 45.0 / (2.0 * pi * 4.5 * 3.0)).abs() < 1e-12);
    let mu = 45.0 / (4.0 * pi * 4.5) + 2.0 * pi * 4.5 * 9.0 / 1575.0;
    assert!((p.viscosity(3.0) - mu).abs() < 1e-12);
    for &(k, gamma) in &[(1.0, 4.5), (1.0, 40.0), (0.25, 20.0), (0.5, 80.0)] {
        let q = DpdParams { k, gamma, ..p.clone() };
        let mu = q.viscosity(3.0);
        let g = DpdParams::gamma_for_viscosity(mu, 3.0, 1.0, 1.0, k, 1.0).unwrap();
        let back = DpdParams { gamma: g, ..q.clone() }.viscosity(3.0);
        assert!((back - mu).abs() < 1e-10 * mu, "k={k}: {back} vs {mu}");
        // The returned root is the dissipation-dominated one.
        let qg = DpdParams { gamma: g, ..q.clone() };
        let kinetic = 3.0 * qg.diffusivity(3.0) / 2.0;
        assert!(back - kinetic >= kinetic, "dissipative part must dominate");
    }
    assert!(DpdParams::gamma_for_viscosity(0.01, 3.0, 1.0, 1.0, 1.0, 1.0).is_none());
    assert!((p.sigma() - 3.0).abs() < 1e-12);
}

/// Brute-force O(N²) reference of the pair forces.
fn brute_force(p: &DpdParams, x: &[Vec3], v: &[Vec3], space: &Space, seed: u64, step: u64, dt: f64) -> (Vec<Vec3>, PairStats) {
    let kern = PairKernel::new(p, dt);
    let mut f = vec![Vec3::zeros(); x.len()];
    let mut st = PairStats::default();
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            let dx = space.min_image(x[i] - x[j]);
            let th = crate::noise::unit_uniform(crate::noise::key(seed, step, i, j, PAIR_STREAM), 0);
            if let Some((fij, e)) = kern.force(&dx, &(v[i] - v[j]), th) {
                f[i] += fij;
                f[j] -= fij;
                st.pairs += 1;
                st.energy += e;
            }
        }
    }
    (f, st)
}

#[test]
fn dpd_cell_list_forces_match_brute_force_periodic_and_open() {
    let p = std_params(1.0);
    for (periodic, size) in [([true; 3], Vec3::new(4.0, 5.0, 3.3)), ([true, false, true], Vec3::new(2.5, 4.0, 6.0))] {
        let b = DpdBox::new(p.clone(), size, 3.0, 11);
        let space = Space::new(Vec3::zeros(), size, periodic);
        let (fr, sr) = brute_force(&p, &b.x, &b.v, &space, 5, 7, 0.01);
        let mut f = vec![Vec3::zeros(); b.len()];
        let st = add_pair_forces(&p, &b.x, &b.v, &mut f, &space, 5, 7, 0.01);
        assert_eq!(st.pairs, sr.pairs);
        assert!(st.pairs > 5 * b.len());
        assert!((st.energy - sr.energy).abs() < 1e-9 * sr.energy);
        for (a, r) in f.iter().zip(&fr) {
            assert!((a - r).norm() < 1e-9, "{a} vs {r}");
        }
    }
}

#[test]
fn dpd_cross_forces_are_equal_and_opposite_and_match_brute_force() {
    let p = std_params(1.0);
    let size = Vec3::new(4.0, 4.0, 4.0);
    let space = Space::periodic_box(size);
    let a = DpdBox::new(p.clone(), size, 2.0, 1);
    let b = DpdBox::new(p.clone(), size, 1.0, 2);
    let (na, nb) = (a.len(), b.len());
    let mut fa = vec![Vec3::zeros(); na];
    let mut fb = vec![Vec3::zeros(); nb];
    let st = add_cross_forces(&p, &a.x, &a.v, &mut fa, &b.x, &b.v, &mut fb, &space, 3, 4, 0.01, na);
    let kern = PairKernel::new(&p, 0.01);
    let mut ra = vec![Vec3::zeros(); na];
    let mut rb = vec![Vec3::zeros(); nb];
    let mut pairs = 0;
    #[allow(clippy::needless_range_loop)]
    for i in 0..na {
        for j in 0..nb {
            let dx = space.min_image(a.x[i] - b.x[j]);
            let th = crate::noise::unit_uniform(crate::noise::key(3, 4, i, na + j, CROSS_STREAM), 0);
            if let Some((f, _)) = kern.force(&dx, &(a.v[i] - b.v[j]), th) {
                ra[i] += f;
                rb[j] -= f;
                pairs += 1;
            }
        }
    }
    assert_eq!(st.pairs, pairs);
    assert!(pairs > na);
    for i in 0..na {
        assert!((fa[i] - ra[i]).norm() < 1e-9);
    }
    for j in 0..nb {
        assert!((fb[j] - rb[j]).norm() < 1e-9);
    }
    let total: Vec3 = fa.iter().chain(fb.iter()).fold(Vec3::zeros(), |s, f| s + f);
    assert!(total.norm() < 1e-9, "net cross force {total}");
}

#[test]
fn dpd_box_conserves_momentum_with_noise() {
    let mut b = DpdBox::new(std_params(1.0), Vec3::new(6.0, 6.0, 6.0), 3.0, 42);
    let p0 = b.momentum();
    assert!(p0.norm() < 1e-12);
    let mut max_dev: f64 = 0.0;
    for _ in 0..100 {
        b.step(0.02, 0.65);
        max_dev = max_dev.max((b.momentum() - p0).norm());
    }
    let vmax = b.v.iter().map(|v| v.norm()).fold(0.0, f64::max);
    assert!(vmax > 1.0, "particles must move");
    assert!(b.last_stats.pairs > 5 * b.len());
    eprintln!("momentum drift over 100 steps: {max_dev:e} (N = {})", b.len());
    assert!(max_dev < 1e-10, "momentum drift {max_dev:e}");
}

#[test]
fn dpd_trajectory_is_bitwise_independent_of_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut b = DpdBox::new(std_params(1.0), Vec3::new(7.0, 6.0, 5.0), 3.0, 9);
            for _ in 0..50 {
                b.step(0.02, 0.65);
            }
            (b.x, b.v, b.last_stats)
        })
    };
    let (x1, v1, s1) = run(1);
    let (x2, v2, s2) = run(2);
    let (x3, v3, _) = run(3);
    assert_eq!(s1, s2);
    assert!(x1 == x2 && v1 == v2, "1 vs 2 threads differ");
    assert!(x1 == x3 && v1 == v3, "1 vs 3 threads differ");
    let moved = DpdBox::new(std_params(1.0), Vec3::new(7.0, 6.0, 5.0), 3.0, 9);
    assert!(moved.x != x1);
}

/// Mean kinetic temperature over a production window after equilibration.
fn mean_temperature(k: f64, dt: f64, lambda: f64, size: f64, eq: usize, prod: usize) -> f64 {
    let mut b = DpdBox::new(std_params(k), Vec3::new(size, size, size), 3.0, 2024);
    for _ in 0..eq {
        b.step(dt, lambda);
    }
    let mut t = 0.0;
    for _ in 0..prod {
        b.step(dt, lambda);
        t += b.kinetic_temperature();
    }
    t / prod as f64
}

#[test]
fn dpd_box_temperature_within_two_percent() {
    // Measured (8³ box, 40 time units): k = 1: 1.0015 (dt 0.04), 1.0013 (0.02); λ = 0.5 at
    // dt 0.04 gives 1.027. k = 0.5, dt 0.02: 0.995. k = 0.25: 0.9805 at dt 0.02 and 0.970 at
    // dt 0.04, so the softer weight needs dt = 0.01.
    for &(k, dt) in &[(1.0, 0.04), (0.5, 0.02), (0.25, 0.01)] {
        let t = mean_temperature(k, dt, 0.65, 8.0, (5.0 / dt) as usize, (20.0 / dt) as usize);
        eprintln!("k = {k}, dt = {dt}, λ = 0.65: <kT> = {t:.4}");
        assert!((t - 1.0).abs() < 0.02, "k={k} dt={dt}: T = {t}");
    }
}

#[test]
#[ignore]
fn dpd_report_temperatures() {
    for &(k, dt, lam) in &[(1.0, 0.04, 0.65), (1.0, 0.04, 0.5), (1.0, 0.02, 0.65), (1.0, 0.01, 0.65), (0.25, 0.02, 0.65), (0.25, 0.04, 0.65), (0.5, 0.02, 0.65)]
    {
        let t0 = std::time::Instant::now();
        let t = mean_temperature(k, dt, lam, 8.0, (5.0 / dt) as usize, (40.0 / dt) as usize);
        eprintln!("k = {k}, dt = {dt}, λ = {lam}: <kT> = {t:.4}  ({:.1}s)", t0.elapsed().as_secs_f64());
    }
}

#[test]
#[ignore]
fn dpd_report_speed() {
    let mut b = DpdBox::new(std_params(1.0), Vec3::new(10.0, 10.0, 10.0), 3.0, 1);
    for _ in 0..50 {
        b.step(0.02, 0.65);
    }
    let mut f = vec![Vec3::zeros(); b.len()];
    let t0 = std::time::Instant::now();
    let reps = 200;
    let mut pairs = 0;
    for s in 0..reps {
        pairs += add_pair_forces(&b.params, &b.x, &b.v, &mut f, &b.space, 1, s, 0.02).pairs;
    }
    let el = t0.elapsed().as_secs_f64();
    eprintln!(
        "N = {}: {:.3} ms per force evaluation, {:.3e} pair updates/s ({} pairs)",
        b.len(),
        1e3 * el / reps as f64,
        pairs as f64 / el,
        pairs / reps as usize
    );
}

fn poiseuille(params: &DpdParams, size: Vec3, g: f64, dt: f64, eq: usize, prod: usize) -> ViscosityMeasurement {
    let setup = ReversePoiseuille {
        box_size: size,
        density: 3.0,
        g,
        dt,
        lambda: 0.65,
        equilibration_steps: eq,
        production_steps: prod,
        bins: 20,
        blocks: 10,
        seed: 77,
    };
    let t0 = std::time::Instant::now();
    let m = measure_viscosity_reverse_poiseuille(params, &setup);
    eprintln!(
        "a={} γ={} k={}: μ = {:.4} ± {:.4}, theory {:.4} ({:+.1} %), T = {:.3}, u_max = {:.3}, N = {} ({:.1}s)",
        params.a,
        params.gamma,
        params.k,
        m.viscosity,
        m.std_error,
        m.theory,
        100.0 * (m.viscosity / m.theory - 1.0),
        m.temperature,
        m.peak_velocity,
        m.particles,
        t0.elapsed().as_secs_f64()
    );
    m
}

#[test]
#[ignore]
fn dpd_report_viscosities() {
    let size = Vec3::new(6.0, 6.0, 12.0);
    for &(a, gamma, k) in &[(25.0, 4.5, 1.0), (0.0, 4.5, 1.0), (0.0, 20.0, 1.0), (25.0, 20.0, 1.0), (0.0, 40.0, 1.0), (25.0, 4.5, 0.25), (0.0, 20.0, 0.25)] {
        let p = DpdParams { a, gamma, k, ..DpdParams::groot_warren() };
        let dt = if gamma > 10.0 { 0.01 } else { 0.02 };
        let t_run = 300.0;
        poiseuille(&p, size, 0.05, dt, (30.0 / dt) as usize, (t_run / dt) as usize);
    }
}

#[test]
#[ignore]
fn dpd_report_viscosity_time_step() {
    let size = Vec3::new(6.0, 6.0, 12.0);
    for &(a, gamma, dt, g) in &[(0.0, 40.0, 0.005, 0.05), (25.0, 4.5, 0.02, 0.025), (0.0, 20.0, 0.005, 0.05)] {
        let p = DpdParams { a, gamma, ..DpdParams::groot_warren() };
        poiseuille(&p, size, g, dt, (20.0 / dt) as usize, (200.0 / dt) as usize);
    }
}

#[test]
fn dpd_viscosity_standard_fluid_reverse_poiseuille() {
    // n = 3, a = 25, γ = 4.5: g(r) ≠ 1, so the kinetic theory is approximate; measured
    // μ ≈ 0.83 vs 0.957 (−13 %) at g = 0.05 (Groot–Warren report μ ≈ 0.86 for this fluid).
    let p = std_params(1.0);
    let m = poiseuille(&p, Vec3::new(6.0, 6.0, 12.0), 0.04, 0.02, 1500, 12500);
    assert!(m.std_error < 0.03 * m.viscosity, "noisy: {m:?}");
    assert!((m.viscosity / m.theory - 1.0).abs() < 0.20, "μ = {} vs theory {}", m.viscosity, m.theory);
    assert!(m.viscosity > 0.75 && m.viscosity < 0.95);
    assert!(m.peak_velocity > 0.3, "flow must be resolved");
}

#[test]
fn dpd_viscosity_ideal_fluid_matches_kinetic_theory() {
    // a = 0 (g(r) = 1 exactly), γ = 20: dissipative part dominant. Measured (6×6×12 box,
    // g = 0.05): μ/μ_theory − 1 = +4 % ± 1 % at dt = 0.01, +11 % ± 1.5 % at dt = 0.005.
    // The theory is not uniformly good at a = 0: +35 % at γ = 4.5 (kinetic part) and
    // −27 % at γ = 40 (correlated motion at high friction), so 15 % is asserted here.
    let p = DpdParams { a: 0.0, gamma: 20.0, ..DpdParams::groot_warren() };
    let m = poiseuille(&p, Vec3::new(6.0, 6.0, 12.0), 0.05, 0.01, 1500, 16000);
    assert!(m.std_error < 0.03 * m.viscosity, "noisy: {m:?}");
    assert!((m.viscosity / m.theory - 1.0).abs() < 0.15, "μ = {} vs theory {}", m.viscosity, m.theory);
}

#[test]
fn cross_forces_are_bitwise_independent_of_thread_count_across_chunks() {
    // Set a has more than two chunks of PARALLEL_CHUNK particles, so the chunks' order and
    // the flat pair buffer are exercised; forces, energy and pair count must not change.
    let p = std_params(1.0);
    let size = Vec3::new(7.0, 6.0, 5.0);
    let space = Space::periodic_box(size);
    let a = DpdBox::new(p.clone(), size, 3.0, 21);
    let b = DpdBox::new(p.clone(), size, 1.0, 22);
    assert!(a.len() > 2 * PARALLEL_CHUNK, "{} particles", a.len());
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let (mut fa, mut fb) = (vec![Vec3::zeros(); a.len()], vec![Vec3::zeros(); b.len()]);
            let st = add_cross_forces(&p, &a.x, &a.v, &mut fa, &b.x, &b.v, &mut fb, &space, 3, 4, 0.01, a.len());
            (fa, fb, st)
        })
    };
    let one = run(1);
    assert!(one.2.pairs > a.len());
    assert_eq!(one, run(2), "1 vs 2 threads");
    assert_eq!(one, run(3), "1 vs 3 threads");
}

#[test]
fn cell_index_is_the_floor_of_the_scaled_coordinate_for_every_value() {
    // The cast that replaced libm's floor: the same cell as floor() clamped to the grid, for
    // negative, -0.0, NaN, infinite and huge coordinates.
    let space = Space::new(Vec3::zeros(), Vec3::new(10.0, 10.0, 10.0), [false; 3]);
    let cl = CellList::new(&[Vec3::new(1.0, 1.0, 1.0)], &space, 1.0);
    let reference = |coord: f64| {
        let c = (coord * cl.inv_h[0]).floor();
        if c.is_nan() || c < 0.0 {
            0
        } else {
            (c.min(1e15) as usize).min(cl.n[0] - 1)
        }
    };
    for coord in [-5.0, -1e-300, -0.0, 0.0, 1e-300, 0.999_999_999, 1.0, 3.5, 9.999, 10.0, 11.0, 1e300, f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
        assert_eq!(cl.axis_cell(0, coord), reference(coord), "coordinate {coord}");
    }
}
