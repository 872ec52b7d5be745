//! CG against a direct (Cholesky) solve, its eigenvalue estimate against known spectra, and
//! its failure reports.

use super::*;
use nalgebra::{DMatrix, DVector, Vector3};

type Markers = Vec<Vector3<f64>>;

/// A dense operator on `n` 3-vectors (dimension 3n).
struct Dense(DMatrix<f64>);

impl LinearOperator<Markers> for Dense {
    fn apply(&mut self, x: &Markers, out: &mut Markers) {
        let y = &self.0 * flatten(x);
        for (i, o) in out.iter_mut().enumerate() {
            *o = Vector3::new(y[3 * i], y[3 * i + 1], y[3 * i + 2]);
        }
    }
}

/// z = diag(A)⁻¹ r.
struct Jacobi(DVector<f64>);

impl Preconditioner<Markers> for Jacobi {
    fn precondition(&mut self, r: &Markers, z: &mut Markers) {
        for (i, (z, r)) in z.iter_mut().zip(r).enumerate() {
            *z = Vector3::new(r.x / self.0[3 * i], r.y / self.0[3 * i + 1], r.z / self.0[3 * i + 2]);
        }
    }
}

fn flatten(x: &Markers) -> DVector<f64> {
    DVector::from_iterator(3 * x.len(), x.iter().flat_map(|v| [v.x, v.y, v.z]))
}

/// Deterministic numbers in [−1, 1) (a 64-bit LCG), so the test needs no generator crate.
fn numbers(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// SPD A = Bᵀ B + shift I with entries of row i scaled by `scale`ⁱ/ⁿ (a spread diagonal).
fn spd(n: usize, shift: f64, scale: f64) -> DMatrix<f64> {
    let mut next = numbers(7);
    let b = DMatrix::from_fn(n, n, |_, _| next());
    let s = DVector::from_fn(n, |i, _| scale.powf(i as f64 / n as f64));
    let a = b.transpose() * b + DMatrix::identity(n, n) * shift;
    DMatrix::from_fn(n, n, |i, j| s[i] * a[(i, j)] * s[j])
}

fn rhs(markers: usize) -> Markers {
    let mut next = numbers(11);
    (0..markers).map(|_| Vector3::new(next(), next(), next())).collect()
}

fn solve(a: &DMatrix<f64>, b: &Markers, pre: &mut impl Preconditioner<Markers>, options: &CgOptions) -> (Markers, Result<CgStats, CgError>) {
    let mut x = vec![Vector3::zeros(); b.len()];
    let mut op = Dense(a.clone());
    let mut cg = ConjugateGradient::new(x.clone());
    cg.set_residual(&mut op, b, &x);
    let norm = b.dot(b).sqrt();
    let result = cg.solve(&mut op, pre, &mut x, norm, options);
    (x, result)
}

#[test]
fn cg_matches_a_cholesky_solve_with_and_without_a_preconditioner() {
    let a = spd(30, 0.5, 100.0);
    let b = rhs(10);
    let exact = a.clone().cholesky().expect("SPD").solve(&flatten(&b));
    let options = CgOptions { tolerance: 1e-12, max_iterations: 300 };
    let (plain, plain_stats) = solve(&a, &b, &mut Identity, &options);
    let (jacobi, jacobi_stats) = solve(&a, &b, &mut Jacobi(a.diagonal()), &options);
    for (x, stats) in [(&plain, plain_stats.unwrap()), (&jacobi, jacobi_stats.unwrap())] {
        let err = (flatten(x) - &exact).norm() / exact.norm();
        // κ(A) ≈ 1e4 here: the forward error is at most κ × the residual tolerance.
        assert!(err < 1e-8, "relative error {err:e} after {} iterations", stats.iterations);
        assert!(stats.relative_residual <= 1e-12 && stats.initial_relative_residual == 1.0);
    }
}

#[test]
fn an_exact_initial_guess_takes_no_iteration() {
    let a = DMatrix::from_diagonal(&DVector::from_fn(6, |i, _| 1.0 + i as f64));
    let mut op = Dense(a);
    let x_exact: Markers = vec![Vector3::new(1.0, 2.0, 3.0), Vector3::new(-1.0, 0.5, 0.25)];
    let mut b = x_exact.clone();
    op.apply(&x_exact, &mut b);
    let mut x = x_exact.clone();
    let mut cg = ConjugateGradient::new(x.clone());
    cg.set_residual(&mut op, &b, &x);
    let stats = cg.solve(&mut op, &mut Identity, &mut x, b.dot(&b).sqrt(), &CgOptions { tolerance: 1e-12, max_iterations: 5 }).unwrap();
    assert_eq!(stats.iterations, 0);
    assert_eq!(x, x_exact);
    assert_eq!(cg.eigenvalue_estimate(), [1.0, 1.0]);
}

#[test]
fn the_eigenvalue_estimate_finds_the_extremes_of_a_known_spectrum() {
    // A = Q diag(1..=30) Qᵀ: CG runs to convergence; the Lanczos extremes of a full Krylov
    // space are the true extremes.
    let n = 30;
    let q = spd(n, 1.0, 1.0).qr().q();
    let a = &q * DMatrix::from_diagonal(&DVector::from_fn(n, |i, _| 1.0 + i as f64)) * q.transpose();
    let b = rhs(10);
    let mut op = Dense(a);
    let mut x = vec![Vector3::zeros(); 10];
    let mut cg = ConjugateGradient::new(x.clone());
    cg.set_residual(&mut op, &b, &x);
    cg.solve(&mut op, &mut Identity, &mut x, b.dot(&b).sqrt(), &CgOptions { tolerance: 1e-13, max_iterations: 200 }).unwrap();
    let [lo, hi] = cg.eigenvalue_estimate();
    assert!((lo - 1.0).abs() < 1e-6 && (hi - 30.0).abs() < 1e-6, "estimate [{lo}, {hi}], spectrum [1, 30]");
}

#[test]
fn the_iteration_limit_is_reported_with_the_residual_reached() {
    let a = spd(30, 0.5, 100.0);
    let b = rhs(10);
    let (x, result) = solve(&a, &b, &mut Identity, &CgOptions { tolerance: 1e-12, max_iterations: 3 });
    let err = result.unwrap_err();
    let CgError::NotConverged { iterations, relative_residual, .. } = err else { panic!("expected NotConverged, got {err:?}") };
    assert_eq!(iterations, 3);
    // x is the last iterate: its true residual is the reported (recursive) one (the CG
    // residual norm is not monotone: after 3 iterations it may exceed the initial one).
    let true_rel = (flatten(&b) - &a * flatten(&x)).norm() / flatten(&b).norm();
    assert!((true_rel - relative_residual).abs() < 1e-10 * true_rel, "true {true_rel:e}, reported {relative_residual:e}");
    assert!(err.to_string().contains("did not converge"));
}

#[test]
fn an_indefinite_operator_and_a_non_finite_right_hand_side_break_down() {
    let a = DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, -1.0, 2.0]));
    let b = vec![Vector3::new(0.0, 1.0, 0.0)];
    let (_, result) = solve(&a, &b, &mut Identity, &CgOptions { tolerance: 1e-12, max_iterations: 10 });
    match result {
        Err(CgError::Breakdown { iteration: 1, curvature, .. }) => assert!(curvature < 0.0),
        other => panic!("expected a breakdown at iteration 1, got {other:?}"),
    }
    let nan = vec![Vector3::new(f64::NAN, 1.0, 0.0)];
    let (_, result) = solve(&DMatrix::identity(3, 3), &nan, &mut Identity, &CgOptions { tolerance: 1e-12, max_iterations: 10 });
    assert!(matches!(result, Err(CgError::Breakdown { iteration: 0, .. })), "got {result:?}");
}

#[test]
fn grid_dot_products_are_bitwise_the_same_on_one_thread_and_on_two() {
    let mut next = numbers(3);
    let v: [Vec<f64>; 3] = [0, 1, 2].map(|c| (0..3 * REDUCE_CHUNK + 17 + c).map(|_| next()).collect());
    let w: [Vec<f64>; 3] = [0, 1, 2].map(|c| (0..3 * REDUCE_CHUNK + 17 + c).map(|_| next()).collect());
    let on = |threads: usize| rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| v.dot(&w));
    let one = on(1);
    assert_eq!(one.to_bits(), on(2).to_bits());
    // The order is the documented one: chunks of REDUCE_CHUNK, then chunks, then components.
    let sequential: f64 = (0..3)
        .map(|c| v[c].chunks(REDUCE_CHUNK).zip(w[c].chunks(REDUCE_CHUNK)).map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>()).sum::<f64>())
        .fold(0.0, |t, s| t + s);
    assert_eq!(one.to_bits(), sequential.to_bits());
}
