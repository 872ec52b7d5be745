//! The transform solvers against the stencil: residuals for every boundary condition on
//! every axis, 1-D eigenvalues and normalisation against dense matrices, determinism.

use crate::common;

use common::{max_abs, solve_residual, Rng};
use fluid_proc::{apply_operator, Bc, FluidError, Grid, HelmholtzSolver, Transform1d};

/// Plasma-like coefficients: α = ρ/Δt (1 µs step), β = μ.
const ALPHA: f64 = 1000.0 / 1e-6;
const BETA: f64 = 1.2e-3;

fn boxes() -> [Grid; 3] {
    [
        Grid::new([7, 6, 5], [1.0e-7, 1.3e-7, 0.8e-7]).unwrap(),
        Grid::new([16, 12, 10], [0.2e-6, 0.15e-6, 0.25e-6]).unwrap(),
        // Lengths ≥ 25 take rustdct's FFT-based paths (31 prime, 26 = 2·13).
        Grid::new([31, 26, 28], [0.2e-6, 0.21e-6, 0.19e-6]).unwrap(),
    ]
}

/// Every BC on every axis: each variant alone on all axes, plus the 7 cyclic rotations
/// [b_r, b_{r+1}, b_{r+2}] that put each variant on x, y and z beside different partners;
/// the MAC sets (u, v, w, φ) by name. α = 0 and α > 0, on both boxes.
#[test]
fn residual_every_bc_every_axis() {
    let all = Bc::ALL;
    let mut sets: Vec<[Bc; 3]> = all.iter().map(|&b| [b; 3]).collect();
    sets.extend((0..7).map(|r| [all[r], all[(r + 1) % 7], all[(r + 2) % 7]]));
    use Bc::*;
    sets.push([DirichletNeumannNode, DirichletFace, DirichletFace]); // u
    sets.push([DirichletNeumann, DirichletNode, DirichletFace]); // v
    sets.push([DirichletNeumann, DirichletFace, DirichletNode]); // w
    sets.push([NeumannDirichlet, NeumannFace, NeumannFace]); // φ
    sets.push([Periodic, NeumannFace, Periodic]); // singular mixed null modes
    let mut rng = Rng(7);
    let mut worst = 0.0f64;
    for grid in boxes() {
        for bc in &sets {
            for alpha in [0.0, ALPHA] {
                let mut f = rng.vec(grid.len());
                let singular = alpha == 0.0 && bc.iter().all(|b| b.has_null_mode());
                if singular {
                    // Compatible right-hand side: the singular problem needs mean(f) = 0.
                    let mean = f.iter().sum::<f64>() / f.len() as f64;
                    f.iter_mut().for_each(|v| *v -= mean);
                }
                let (phi, res) = solve_residual(grid, *bc, alpha, BETA, &f);
                println!("{:?} {bc:?} α = {alpha:.1e}: residual {res:.2e}", grid.n);
                assert!(res <= 1e-12, "{:?} {bc:?} α = {alpha}: residual {res:.3e}", grid.n);
                if singular {
                    let mean = phi.iter().sum::<f64>() / phi.len() as f64;
                    assert!(mean.abs() <= 1e-12 * max_abs(&phi), "solution mean {mean:e}");
                }
                worst = worst.max(res);
            }
        }
    }
    println!("worst residual over {} cases: {worst:.2e}", sets.len() * 6);
}

/// Pure-Neumann Poisson with a non-zero-mean f: the solver projects out the mean, so the
/// stencil reproduces f − mean(f) and φ has zero mean.
#[test]
fn singular_neumann_projects_mean() {
    let grid = boxes()[1];
    let mut rng = Rng(11);
    let f: Vec<f64> = rng.vec(grid.len()).iter().map(|v| v + 0.75).collect();
    let mean = f.iter().sum::<f64>() / f.len() as f64;
    let mut solver = HelmholtzSolver::new(grid, [Bc::NeumannFace; 3], 0.0, 1.0).unwrap();
    assert!(solver.is_singular());
    let mut phi = vec![0.0; grid.len()];
    solver.solve(&f, &mut phi);
    let mut r = vec![0.0; grid.len()];
    solver.apply(&phi, &mut r);
    let res = r.iter().zip(&f).fold(0.0f64, |m, (a, b)| m.max((a - (b - mean)).abs())) / max_abs(&f);
    let phi_mean = phi.iter().sum::<f64>() / phi.len() as f64;
    println!("singular Neumann: residual vs f − mean {res:.2e}, mean(φ) = {phi_mean:.1e}");
    assert!(res <= 1e-12);
    assert!(phi_mean.abs() <= 1e-12 * max_abs(&phi));
}

/// Dense 1-D matrix of −d²/dx²_h, written from each BC's definition (independently of
/// the library's ghost table).
fn dense_minus_laplacian(bc: Bc, n: usize, h: f64) -> Vec<Vec<f64>> {
    let mut a = vec![vec![0.0; n]; n];
    let s = 1.0 / (h * h);
    for i in 0..n {
        a[i][i] += 2.0 * s;
        if i > 0 {
            a[i][i - 1] -= s;
        }
        if i + 1 < n {
            a[i][i + 1] -= s;
        }
    }
    let l = n - 1;
    match bc {
        Bc::DirichletNode => {}
        Bc::DirichletFace => {
            a[0][0] += s; // ghost −u₀
            a[l][l] += s;
        }
        Bc::NeumannFace => {
            a[0][0] -= s; // ghost +u₀
            a[l][l] -= s;
        }
        Bc::DirichletNeumann => {
            a[0][0] += s;
            a[l][l] -= s;
        }
        Bc::NeumannDirichlet => {
            a[0][0] -= s;
            a[l][l] += s;
        }
        Bc::DirichletNeumannNode => {
            if n >= 2 {
                a[l][l - 1] -= s; // mirror ghost u_{N+1} = u_{N−1}
            }
        }
        Bc::Periodic => {
            a[0][l] -= s;
            a[l][0] -= s;
        }
    }
    a
}

fn matvec(a: &[Vec<f64>], x: &[f64]) -> Vec<f64> {
    a.iter().map(|row| row.iter().zip(x).map(|(p, q)| p * q).sum()).collect()
}

/// Each inverse-transform basis vector is an eigenvector of the dense stencil matrix with
/// the eigenvalue the solver divides by; the forward transform's rows are left
/// eigenvectors; inverse∘forward = forward∘inverse = norm · I. N = 9, and the edge sizes 1
/// and 2.
#[test]
fn eigenvalues_and_normalisation_1d() {
    let h = 0.3;
    let mut rng = Rng(3);
    for bc in Bc::ALL {
        // 1, 2: edge sizes; 9: the reference size; 25+: rustdct switches to its FFT-based
        // algorithms (and the scratch is reused, as in the solver); 97: a prime length.
        for n in [1usize, 2, 9, 24, 25, 30, 64, 97, 100] {
            let t = Transform1d::new(bc, n).unwrap();
            let mut s = t.scratch();
            let a = dense_minus_laplacian(bc, n, h);
            let lam = bc.eigenvalues(n, h);
            let lmax = 4.0 / (h * h);
            let mut worst_eig = 0.0f64;
            for k in 0..n {
                let mut v = vec![0.0; n];
                v[k] = 1.0;
                t.inverse(&mut v, &mut s);
                let av = matvec(&a, &v);
                let err = av.iter().zip(&v).fold(0.0f64, |m, (p, q)| m.max((p - lam[k] * q).abs()));
                worst_eig = worst_eig.max(err / (lmax * max_abs(&v)));
            }
            // Left eigenvectors: forward(A x) = Λ forward(x).
            let x = rng.vec(n);
            let mut fx = x.clone();
            t.forward(&mut fx, &mut s);
            let mut fax = matvec(&a, &x);
            t.forward(&mut fax, &mut s);
            let left = fax.iter().zip(&fx).zip(&lam).fold(0.0f64, |m, ((p, q), l)| m.max((p - l * q).abs())) / (lmax * max_abs(&fx));
            // Normalisation both ways.
            let c = t.norm();
            let mut y = x.clone();
            t.forward(&mut y, &mut s);
            t.inverse(&mut y, &mut s);
            let mut z = x.clone();
            t.inverse(&mut z, &mut s);
            t.forward(&mut z, &mut s);
            let norm_err = y.iter().chain(&z).zip(x.iter().chain(&x)).fold(0.0f64, |m, (p, q)| m.max((p - c * q).abs())) / (c * max_abs(&x));
            if n == 9 {
                println!(
                    "{bc:?} N = 9: eigen {worst_eig:.1e}, left {left:.1e}, norm c = {c} err {norm_err:.1e}, λh² = {:.4?}",
                    lam.iter().map(|l| l * h * h).collect::<Vec<_>>()
                );
            }
            assert!(worst_eig <= 1e-13, "{bc:?} n = {n}: eigenvector error {worst_eig:e}");
            assert!(left <= 1e-13, "{bc:?} n = {n}: left eigenvector error {left:e}");
            assert!(norm_err <= 1e-14, "{bc:?} n = {n}: normalisation error {norm_err:e}");
            // The stencil operator of the library is the same matrix.
            let grid = Grid::new([n, 1, 1], [h, 1.0, 1.0]).unwrap();
            let mut out = vec![0.0; n];
            apply_operator(&grid, [bc, Bc::Periodic, Bc::Periodic], 0.0, 1.0, &x, &mut out);
            let ax = matvec(&a, &x);
            let diff = out.iter().zip(&ax).fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
            assert!(diff <= 1e-14 * lmax, "{bc:?} n = {n}: stencil vs dense {diff:e}");
        }
    }
}

/// The closed-form eigenvalues for N = 9 at h = 1 (values of 2 − 2cos θ): spot checks of
/// the θ_k conventions.
#[test]
fn eigenvalue_formulas() {
    let pi = std::f64::consts::PI;
    let two = |t: f64| 2.0 - 2.0 * t.cos();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-14;
    assert!(close(Bc::DirichletNode.eigenvalues(9, 1.0)[0], two(pi / 10.0)));
    assert!(close(Bc::DirichletFace.eigenvalues(9, 1.0)[8], 4.0));
    assert!(close(Bc::NeumannFace.eigenvalues(9, 1.0)[0], 0.0));
    assert!(close(Bc::DirichletNeumann.eigenvalues(9, 1.0)[0], two(pi / 18.0)));
    assert!(close(Bc::DirichletNeumannNode.eigenvalues(9, 1.0)[4], two(pi * 9.0 / 18.0)));
    assert!(close(Bc::Periodic.eigenvalues(9, 1.0)[3], two(2.0 * pi * 3.0 / 9.0)));
    assert!(close(Bc::Periodic.eigenvalues(9, 2.0)[3], two(2.0 * pi / 3.0) / 4.0));
}

/// A solve is bitwise identical on 1, 2 and 3 threads: lines are paired by index, never by
/// thread. The second box has odd line counts on every axis (an unpaired last line in
/// every pass) and puts DST-I, the odd-length type-4 fallback and Hartley on it.
#[test]
fn deterministic_across_threads() {
    let cases = [
        (boxes()[1], [Bc::DirichletNeumannNode, Bc::DirichletFace, Bc::Periodic]),
        (Grid::new([27, 25, 29], [0.2e-6, 0.21e-6, 0.19e-6]).unwrap(), [Bc::DirichletNode, Bc::NeumannDirichlet, Bc::Periodic]),
        (Grid::new([27, 25, 29], [0.2e-6, 0.21e-6, 0.19e-6]).unwrap(), [Bc::DirichletNeumann, Bc::Periodic, Bc::DirichletNode]),
    ];
    for (grid, bc) in cases {
        let f = Rng(5).vec(grid.len());
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut solver = HelmholtzSolver::new(grid, bc, ALPHA, BETA).unwrap();
            let mut out = vec![0.0; grid.len()];
            pool.install(|| solver.solve(&f, &mut out));
            out
        };
        let a = run(1);
        for threads in [2, 3] {
            let b = run(threads);
            assert!(a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()), "{:?} {bc:?}: 1 vs {threads} threads differ", grid.n);
        }
    }
}

/// Ill-posed coefficients are refused with an error that says why.
#[test]
fn rejects_bad_coefficients() {
    let grid = boxes()[0];
    for (alpha, beta) in [(0.0, 0.0), (-1.0, 1.0), (1.0, -1.0), (f64::NAN, 1.0), (1.0, f64::INFINITY)] {
        let e = HelmholtzSolver::new(grid, [Bc::NeumannFace; 3], alpha, beta).err().unwrap();
        assert!(matches!(e, FluidError::InvalidCoefficients(_)), "{e}");
    }
    let bad = Grid { n: [0, 1, 1], h: [1.0; 3] };
    assert!(matches!(HelmholtzSolver::new(bad, [Bc::Periodic; 3], 1.0, 1.0), Err(FluidError::InvalidGrid(_))));
}

/// The paired transforms (two lines per complex FFT) equal the single-line rustdct ones,
/// forward and inverse, for every BC and lengths covering the edge sizes, odd, even,
/// prime, rustdct's butterfly/split-radix/FFT regimes and the production sizes. The scratch
/// is reused across sizes' calls (as in the solver), and each line of a pair is compared
/// against its own single-line transform, so cross-talk between the two lines would show.
#[test]
fn paired_equals_single_line() {
    let sizes = [1usize, 2, 3, 5, 7, 8, 20, 23, 24, 25, 30, 42, 50, 64, 99, 100, 101, 150, 180, 450];
    let mut rng = Rng(17);
    let mut worst = 0.0f64;
    for bc in Bc::ALL {
        let mut worst_bc = 0.0f64;
        for n in sizes {
            let t = Transform1d::new(bc, n).unwrap();
            let mut s = t.scratch();
            for trial in 0..3 {
                let (a0, b0) = (rng.vec(n), rng.vec(n));
                // Third trial: a line of zeros beside a random one (the odd-count partner).
                let b0 = if trial == 2 { vec![0.0; n] } else { b0 };
                for forward in [true, false] {
                    let (mut a, mut b) = (a0.clone(), b0.clone());
                    let (mut ra, mut rb) = (a0.clone(), b0.clone());
                    if forward {
                        t.forward_pair(&mut a, &mut b, &mut s);
                        t.forward(&mut ra, &mut s);
                        t.forward(&mut rb, &mut s);
                    } else {
                        t.inverse_pair(&mut a, &mut b, &mut s);
                        t.inverse(&mut ra, &mut s);
                        t.inverse(&mut rb, &mut s);
                    }
                    // Relative to the pair's largest entry (the zero line has no scale
                    // of its own; leakage into it is measured against its partner).
                    let scale = max_abs(&ra).max(max_abs(&rb));
                    for (x, r) in [(&a, &ra), (&b, &rb)] {
                        let err = x.iter().zip(r.iter()).fold(0.0f64, |m, (p, q)| m.max((p - q).abs())) / scale;
                        assert!(err <= 1e-13, "{bc:?} n = {n} forward = {forward}: paired vs single {err:e}");
                        worst_bc = worst_bc.max(err);
                    }
                }
                // Round trip of the pair: inverse_pair(forward_pair(x)) = norm · x.
                let (mut a, mut b) = (a0.clone(), b0.clone());
                t.forward_pair(&mut a, &mut b, &mut s);
                t.inverse_pair(&mut a, &mut b, &mut s);
                let c = t.norm();
                let err = a.iter().chain(&b).zip(a0.iter().chain(&b0)).fold(0.0f64, |m, (p, q)| m.max((p - c * q).abs())) / (c * max_abs(&a0));
                assert!(err <= 1e-13, "{bc:?} n = {n}: pair round trip {err:e}");
            }
        }
        println!("{bc:?}: worst paired vs single-line relative difference {worst_bc:.2e}");
        worst = worst.max(worst_bc);
    }
    println!("worst over all BCs and sizes: {worst:.2e}");
}
