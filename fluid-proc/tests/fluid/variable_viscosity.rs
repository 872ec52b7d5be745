//! The variable-viscosity stress form and its PCG solver: symmetry and definiteness, the
//! constant-μ identity with the vector Laplacian, one-iteration convergence for constant μ,
//! second order on a manufactured solution with a viscosity ratio of 5, and the iteration
//! counts of the λ = 5 sphere.

use std::f64::consts::PI;
use std::time::Instant;

use fluid_proc::variable_viscosity::{
    ChannelComponents, EdgeAverage, PcgOptions, ReferenceViscosity, Scaling, StressOperator, VariableViscositySolver, ViscosityField, ViscousError,
};
use fluid_proc::{apply_operator, Grid};

use crate::common;
use common::Rng;

type Vel = [Vec<f64>; 3];

/// A random velocity field of amplitude `scale` on the components' grids.
fn random_vel(rng: &mut Rng, comps: &ChannelComponents, scale: f64) -> Vel {
    comps.lens().map(|n| rng.vec(n).into_iter().map(|x| scale * x).collect())
}

fn dot(a: &Vel, b: &Vel) -> f64 {
    (0..3).map(|c| a[c].iter().zip(&b[c]).map(|(x, y)| x * y).sum::<f64>()).sum()
}

fn max_abs(a: &Vel) -> f64 {
    a.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()))
}

fn max_diff(a: &Vel, b: &Vel) -> f64 {
    (0..3).map(|c| a[c].iter().zip(&b[c]).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))).fold(0.0, f64::max)
}

const MU_O: f64 = 1.2e-3;
const RHO: f64 = 1000.0;

/// Cell-centred divergence (wall faces carry zero normal velocity).
fn divergence(comps: &ChannelComponents, vel: &Vel) -> Vec<f64> {
    let g = comps.cells;
    let [nx, ny, nz] = g.n;
    let [hx, hy, hz] = g.h;
    let (gv, gw) = (comps.grids[1], comps.grids[2]);
    let mut d = vec![0.0; g.len()];
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let du = vel[0][g.idx((i + 1) % nx, j, k)] - vel[0][g.idx(i, j, k)];
                let vt = if j + 1 < ny { vel[1][gv.idx(i, j, k)] } else { 0.0 };
                let vb = if j > 0 { vel[1][gv.idx(i, j - 1, k)] } else { 0.0 };
                let wt = if k + 1 < nz { vel[2][gw.idx(i, j, k)] } else { 0.0 };
                let wb = if k > 0 { vel[2][gw.idx(i, j, k - 1)] } else { 0.0 };
                d[g.idx(i, j, k)] = du / hx + (vt - vb) / hy + (wt - wb) / hz;
            }
        }
    }
    d
}

/// The MAC gradient of a cell-centred scalar onto the velocity points.
fn gradient(comps: &ChannelComponents, d: &[f64]) -> Vel {
    let g = comps.cells;
    let [nx, ny, nz] = g.n;
    let [hx, hy, hz] = g.h;
    let mut out = comps.zero_velocity();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                out[0][g.idx(i, j, k)] = (d[g.idx(i, j, k)] - d[g.idx((i + nx - 1) % nx, j, k)]) / hx;
                if j + 1 < ny {
                    out[1][comps.grids[1].idx(i, j, k)] = (d[g.idx(i, j + 1, k)] - d[g.idx(i, j, k)]) / hy;
                }
                if k + 1 < nz {
                    out[2][comps.grids[2].idx(i, j, k)] = (d[g.idx(i, j, k + 1)] - d[g.idx(i, j, k)]) / hz;
                }
            }
        }
    }
    out
}

/// −μ L_h u per component, by the transform crate's own stencil (α = 0, β = μ).
fn minus_mu_laplacian(comps: &ChannelComponents, mu: f64, u: &Vel) -> Vel {
    let mut out = comps.zero_velocity();
    for c in 0..3 {
        apply_operator(&comps.grids[c], comps.bc(c), 0.0, mu, &u[c], &mut out[c]);
    }
    out
}

/// A discretely divergence-free field: the MAC curl of a random vector potential on the
/// edges, zero on the wall edges of the components tangential to each wall (so the wall
/// normal velocity is zero).
fn divergence_free_field(comps: &ChannelComponents, rng: &mut Rng) -> Vel {
    let [nx, ny, nz] = comps.cells.n;
    let [hx, hy, hz] = comps.cells.h;
    let exy = |i: usize, j: usize, k: usize| i + nx * (j + (ny + 1) * k);
    let exz = |i: usize, j: usize, k: usize| i + nx * (j + ny * k);
    let eyz = exy;
    let mut psi_z = vec![0.0; nx * (ny + 1) * nz]; // xy-edges, zero on y-walls
    let mut psi_y = vec![0.0; nx * ny * (nz + 1)]; // xz-edges, zero on z-walls
    let mut psi_x = vec![0.0; nx * (ny + 1) * (nz + 1)]; // yz-edges, zero on both walls
    for k in 0..nz {
        for j in 1..ny {
            for i in 0..nx {
                psi_z[exy(i, j, k)] = rng.next_f64();
            }
        }
    }
    for k in 1..nz {
        for j in 0..ny {
            for i in 0..nx {
                psi_y[exz(i, j, k)] = rng.next_f64();
            }
        }
    }
    for k in 1..nz {
        for j in 1..ny {
            for i in 0..nx {
                psi_x[eyz(i, j, k)] = rng.next_f64();
            }
        }
    }
    let mut vel = comps.zero_velocity();
    let ip = |i: usize| (i + 1) % nx;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                vel[0][comps.grids[0].idx(i, j, k)] =
                    (psi_z[exy(i, j + 1, k)] - psi_z[exy(i, j, k)]) / hy - (psi_y[exz(i, j, k + 1)] - psi_y[exz(i, j, k)]) / hz;
                if j + 1 < ny {
                    vel[1][comps.grids[1].idx(i, j, k)] =
                        (psi_x[eyz(i, j + 1, k + 1)] - psi_x[eyz(i, j + 1, k)]) / hz - (psi_z[exy(ip(i), j + 1, k)] - psi_z[exy(i, j + 1, k)]) / hx;
                }
                if k + 1 < nz {
                    vel[2][comps.grids[2].idx(i, j, k)] =
                        (psi_y[exz(ip(i), j, k + 1)] - psi_y[exz(i, j, k + 1)]) / hx - (psi_x[eyz(i, j + 1, k + 1)] - psi_x[eyz(i, j, k + 1)]) / hy;
                }
            }
        }
    }
    vel
}

fn random_viscosity(grid: Grid, rng: &mut Rng, average: EdgeAverage) -> ViscosityField {
    // μ ∈ [μ_o e^{−1.5}, μ_o e^{1.5}]: a ratio of 20, random from cell to cell.
    let mu = (0..grid.len()).map(|_| MU_O * (1.5 * rng.next_f64()).exp()).collect();
    ViscosityField::new(grid, mu, average).unwrap()
}

#[test]
fn operator_is_symmetric_and_positive_definite() {
    let grid = Grid::new([7, 6, 5], [0.3e-6, 0.25e-6, 0.2e-6]).unwrap();
    let comps = ChannelComponents::new(grid).unwrap();
    let mut rng = Rng(11);
    for average in [EdgeAverage::Arithmetic, EdgeAverage::Harmonic] {
        let mut op = StressOperator::new(random_viscosity(grid, &mut rng, average)).unwrap();
        for trial in 0..3 {
            let (a, b) = (random_vel(&mut rng, &comps, 1e-3), random_vel(&mut rng, &comps, 1e-3));
            let (mut aa, mut ab) = (comps.zero_velocity(), comps.zero_velocity());
            op.apply(0.0, &a, &mut aa);
            op.apply(0.0, &b, &mut ab);
            let (x, y) = (dot(&aa, &b), dot(&a, &ab));
            let rel = (x - y).abs() / x.abs();
            let energy = dot(&aa, &a);
            println!("{average:?} trial {trial}: <Au,v> = {x:.6e}, <u,Av> = {y:.6e}, rel diff {rel:.2e}, <Au,u> = {energy:.3e}");
            assert!(rel < 1e-12, "symmetry: relative difference {rel:e}");
            assert!(energy > 0.0, "<Au,u> = {energy:e} must be > 0");
        }
        // A uniform x-translation is strain-free in the bulk; the no-slip walls still see it.
        let mut t = comps.zero_velocity();
        t[0].iter_mut().for_each(|x| *x = 1e-3);
        let mut at = comps.zero_velocity();
        op.apply(0.0, &t, &mut at);
        assert!(dot(&at, &t) > 0.0, "translation energy must be > 0 (walls)");
    }

    // Dense matrix on a 3 × 3 × 3 box: exact symmetry, and a Cholesky factorisation that
    // succeeds (positive definite) with αρ = 0.
    let grid = Grid::new([3, 3, 3], [0.3e-6, 0.25e-6, 0.2e-6]).unwrap();
    let comps = ChannelComponents::new(grid).unwrap();
    let mut op = StressOperator::new(random_viscosity(grid, &mut rng, EdgeAverage::Arithmetic)).unwrap();
    let lens = comps.lens();
    let n: usize = lens.iter().sum();
    let mut m = vec![0.0; n * n];
    let unpack = |v: &Vel| v.iter().flatten().copied().collect::<Vec<f64>>();
    for col in 0..n {
        let mut e = comps.zero_velocity();
        let (c, off) = if col < lens[0] {
            (0, col)
        } else if col < lens[0] + lens[1] {
            (1, col - lens[0])
        } else {
            (2, col - lens[0] - lens[1])
        };
        e[c][off] = 1.0;
        let mut ae = comps.zero_velocity();
        op.apply(0.0, &e, &mut ae);
        for (row, v) in unpack(&ae).into_iter().enumerate() {
            m[row * n + col] = v;
        }
    }
    let scale = m.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let asym = (0..n).flat_map(|r| (0..n).map(move |c| (r, c))).map(|(r, c)| (m[r * n + c] - m[c * n + r]).abs()).fold(0.0, f64::max);
    println!("dense {n}×{n}: max |A − Aᵀ| / max |A| = {:.2e}", asym / scale);
    assert!(asym <= 1e-14 * scale, "dense asymmetry {asym:e} (scale {scale:e})");
    let mut l = m.clone();
    let mut min_pivot = f64::INFINITY;
    for j in 0..n {
        let mut d = l[j * n + j];
        for k in 0..j {
            d -= l[j * n + k] * l[j * n + k];
        }
        assert!(d > 0.0, "Cholesky pivot {j} = {d:e}: not positive definite");
        min_pivot = min_pivot.min(d / scale);
        let d = d.sqrt();
        l[j * n + j] = d;
        for i in j + 1..n {
            let mut s = l[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            l[i * n + j] = s / d;
        }
    }
    println!("dense Cholesky: smallest pivot / max|A| = {min_pivot:.3e}");
}

#[test]
fn constant_viscosity_is_the_vector_laplacian_and_pcg_takes_one_iteration() {
    let grid = Grid::new([12, 10, 8], [0.25e-6, 0.3e-6, 0.35e-6]).unwrap();
    let comps = ChannelComponents::new(grid).unwrap();
    let mut rng = Rng(5);
    let mu = ViscosityField::uniform(grid, MU_O).unwrap();
    let mut op = StressOperator::new(mu.clone()).unwrap();

    // A general field: A u = −μ (L_h u + G D u).
    let u = random_vel(&mut rng, &comps, 1e-3);
    let mut au = comps.zero_velocity();
    op.apply(0.0, &u, &mut au);
    let lap = minus_mu_laplacian(&comps, MU_O, &u);
    let gd = gradient(&comps, &divergence(&comps, &u));
    let mut expect = lap.clone();
    for c in 0..3 {
        for (e, g) in expect[c].iter_mut().zip(&gd[c]) {
            *e -= MU_O * g;
        }
    }
    let general = max_diff(&au, &expect) / max_abs(&au);
    println!("general field: max|A u + μ(L_h + G D) u| / max|A u| = {general:.2e} (vs −μ L_h alone: {:.2e})", max_diff(&au, &lap) / max_abs(&au));
    assert!(general < 1e-13, "A u = −μ(L_h + G D) u to {general:e}");

    // A discretely divergence-free field: A u = −μ L_h u.
    let udf = divergence_free_field(&comps, &mut rng);
    let div = divergence(&comps, &udf);
    let div_max = div.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let scale = max_abs(&udf) / grid.h[0];
    println!("curl field: max|D u| = {div_max:.2e} (scale {scale:.2e})");
    assert!(div_max < 1e-14 * scale, "the curl field must be divergence-free: {div_max:e}");
    let mut adf = comps.zero_velocity();
    op.apply(0.0, &udf, &mut adf);
    let lap = minus_mu_laplacian(&comps, MU_O, &udf);
    let rel = max_diff(&adf, &lap) / max_abs(&adf);
    println!("divergence-free field: max|A u + μ L_h u| / max|A u| = {rel:.2e}");
    assert!(rel < 1e-13, "A u = −μ L_h u on a divergence-free field to {rel:e}");

    // PCG with μ_ref = μ: f = (αρ + A) u_df converges in one iteration.
    let alpha = 1.0 / 1e-5;
    let options = PcgOptions { tolerance: 1e-12, max_iterations: 50, ..PcgOptions::default() };
    let mut solver = VariableViscositySolver::new(mu, alpha, RHO, options).unwrap();
    assert_eq!(solver.reference_viscosity(), MU_O);
    let mut f = comps.zero_velocity();
    solver.apply(&udf, &mut f);
    let mut x = comps.zero_velocity();
    let stats = solver.solve(&f, &mut x).unwrap();
    let err = max_diff(&x, &udf) / max_abs(&udf);
    println!("constant μ, divergence-free solution: {} iteration(s), residual {:.2e}, error {err:.2e}", stats.iterations, stats.relative_residual);
    assert_eq!(stats.iterations, 1);
    assert!(stats.relative_residual <= 1e-12);
    assert!(err <= 1e-12, "error {err:e}");

    // A general right-hand side also has the grad-div part: a few iterations (κ ≤ 2).
    for (dt, bound) in [(1e-5, 16), (1.0, 16)] {
        let mut solver = VariableViscositySolver::new(ViscosityField::uniform(grid, MU_O).unwrap(), 1.0 / dt, RHO, options).unwrap();
        let f = random_vel(&mut rng, &comps, 1.0);
        let mut x = comps.zero_velocity();
        let stats = solver.solve(&f, &mut x).unwrap();
        let [lo, hi] = stats.eigenvalue_estimate;
        println!(
            "constant μ, random f, Δt = {dt:e}: {} iterations to {:.1e}, eigenvalues of P⁻¹A in [{lo:.3}, {hi:.3}]",
            stats.iterations, stats.relative_residual
        );
        assert!(stats.iterations <= bound, "{} iterations > {bound}", stats.iterations);
    }
}

/// c0 + a cos(k x) + b sin(k x) and its derivatives.
#[derive(Clone, Copy)]
struct Trig {
    c0: f64,
    a: f64,
    b: f64,
    k: f64,
}

impl Trig {
    fn d(&self, x: f64, n: u8) -> f64 {
        let (c, s) = ((self.k * x).cos(), (self.k * x).sin());
        match n {
            0 => self.c0 + self.a * c + self.b * s,
            1 => self.k * (-self.a * s + self.b * c),
            2 => -self.k * self.k * (self.a * c + self.b * s),
            _ => unreachable!(),
        }
    }
}

/// A sum of separable products amp · X(x) Y(y) Z(z).
struct Field(Vec<(f64, [Trig; 3])>);

impl Field {
    fn d(&self, p: [f64; 3], ord: [u8; 3]) -> f64 {
        self.0.iter().map(|(amp, f)| amp * f[0].d(p[0], ord[0]) * f[1].d(p[1], ord[1]) * f[2].d(p[2], ord[2])).sum()
    }
}

fn unit(a: usize) -> [u8; 3] {
    let mut o = [0; 3];
    o[a] = 1;
    o
}

fn pair(a: usize, b: usize) -> [u8; 3] {
    let mut o = [0; 3];
    o[a] += 1;
    o[b] += 1;
    o
}

/// The manufactured problem: smooth μ with max/min = 5 and a non-zero normal derivative on
/// the walls; an exact velocity periodic in x, zero on every wall (no-slip), not
/// divergence-free, with a non-zero second normal derivative at the walls (so the no-slip
/// ghost is not accidentally exact).
struct Manufactured {
    l: [f64; 3],
    mu: Field,
    vel: [Field; 3],
}

impl Manufactured {
    fn new() -> Self {
        let l = [24e-6, 12e-6, 10e-6];
        let (kx, ky, kz) = (2.0 * PI / l[0], PI / l[1], PI / l[2]);
        let t = |c0: f64, a: f64, b: f64, k: f64| Trig { c0, a, b, k };
        let one = t(1.0, 0.0, 0.0, 0.0);
        // μ = μ_o (3 + 2 cos(kx x) cos(π(y/L_y − 0.3)) cos(π(z/L_z − 0.6))) ∈ [μ_o, 5μ_o].
        let cy = t(0.0, (0.3 * PI).cos(), (0.3 * PI).sin(), ky); // cos(ky y − 0.3π)
        let cz = t(0.0, (0.6 * PI).cos(), (0.6 * PI).sin(), kz); // cos(kz z − 0.6π)
        let mu = Field(vec![(3.0 * MU_O, [one, one, one]), (2.0 * MU_O, [t(0.0, 1.0, 0.0, kx), cy, cz])]);
        let sy = t(0.0, 0.0, 1.0, ky); // sin(π y/L_y)
        let sz = t(0.0, 0.0, 1.0, kz);
        let qy = t(1.0, -1.0, 0.0, 2.0 * ky); // 1 − cos(2π y/L_y): zero value and slope at walls
        let qz = t(1.0, -1.0, 0.0, 2.0 * kz);
        let s2y = t(0.0, 0.0, 1.0, 2.0 * ky);
        let s2z = t(0.0, 0.0, 1.0, 2.0 * kz);
        let u0 = 1e-3;
        let vel = [
            Field(vec![(u0, [t(0.6, 1.0, 0.4, kx), sy, sz]), (0.5 * u0, [t(0.0, 0.7, -0.5, kx), qy, sz])]),
            Field(vec![(0.8 * u0, [t(0.2, 0.3, 1.0, kx), s2y, sz]), (0.4 * u0, [t(1.0, 0.0, 0.0, kx), sy, qz])]),
            Field(vec![(0.7 * u0, [t(-0.3, 1.0, 0.6, kx), sy, s2z]), (0.3 * u0, [t(0.0, 0.0, 1.0, kx), qy, sz])]),
        ];
        Self { l, mu, vel }
    }

    /// ∂_j σ_cj with σ = μ(∇u + ∇uᵀ), from the analytic derivatives (product rule).
    fn div_stress(&self, c: usize, p: [f64; 3]) -> f64 {
        let mu = self.mu.d(p, [0; 3]);
        (0..3)
            .map(|j| {
                let dmu = self.mu.d(p, unit(j));
                let strain = self.vel[c].d(p, unit(j)) + self.vel[j].d(p, unit(c));
                let dstrain = self.vel[c].d(p, pair(j, j)) + self.vel[j].d(p, pair(c, j));
                dmu * strain + mu * dstrain
            })
            .sum()
    }

    /// The same by a 4th-order central difference of the analytic stress (check of the
    /// hand-written product rule).
    fn div_stress_fd(&self, c: usize, p: [f64; 3], delta: f64) -> f64 {
        let sigma = |j: usize, q: [f64; 3]| self.mu.d(q, [0; 3]) * (self.vel[c].d(q, unit(j)) + self.vel[j].d(q, unit(c)));
        (0..3)
            .map(|j| {
                let at = |s: f64| {
                    let mut q = p;
                    q[j] += s * delta;
                    sigma(j, q)
                };
                (-at(2.0) + 8.0 * at(1.0) - 8.0 * at(-1.0) + at(-2.0)) / (12.0 * delta)
            })
            .sum()
    }

    /// Max-norm error (relative to max |u|) and iterations on `n` cells.
    fn solve(&self, n: [usize; 3], alpha: f64, average: EdgeAverage) -> (f64, usize, f64) {
        let h = [0, 1, 2].map(|a| self.l[a] / n[a] as f64);
        let grid = Grid::new(n, h).unwrap();
        let comps = ChannelComponents::new(grid).unwrap();
        let mu: Vec<f64> = (0..grid.len())
            .map(|p| {
                let [i, j, k] = grid.ijk(p);
                self.mu.d(grid.cell_centre(i, j, k), [0; 3])
            })
            .collect();
        let field = ViscosityField::new(grid, mu, average).unwrap();
        let (lo, hi) = (field.min(), field.max());
        assert!(hi / lo > 4.5, "μ ratio on the grid {}", hi / lo);
        let options = PcgOptions { tolerance: 1e-11, max_iterations: 300, ..PcgOptions::default() };
        let mut solver = VariableViscositySolver::new(field, alpha, RHO, options).unwrap();
        let mut f = comps.zero_velocity();
        let mut exact = comps.zero_velocity();
        for c in 0..3 {
            let g = comps.grids[c];
            for p in 0..g.len() {
                let [i, j, k] = g.ijk(p);
                let x = comps.position(c, i, j, k);
                exact[c][p] = self.vel[c].d(x, [0; 3]);
                f[c][p] = alpha * RHO * exact[c][p] - self.div_stress(c, x);
            }
        }
        let mut u = comps.zero_velocity();
        let t0 = Instant::now();
        let stats = solver.solve(&f, &mut u).unwrap();
        let secs = t0.elapsed().as_secs_f64();
        (max_diff(&u, &exact) / max_abs(&exact), stats.iterations, secs)
    }
}

#[test]
fn manufactured_variable_viscosity_is_second_order() {
    let m = Manufactured::new();
    // The hand-written forcing against finite differences of the analytic stress.
    let mut rng = Rng(3);
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        let p = [0, 1, 2].map(|a| (0.5 + 0.5 * rng.next_f64()) * m.l[a]);
        for c in 0..3 {
            let (a, b) = (m.div_stress(c, p), m.div_stress_fd(c, p, 1e-3 * m.l[2]));
            worst = worst.max((a - b).abs() / a.abs().max(1.0));
        }
    }
    println!("analytic vs finite-difference ∇·σ: worst relative difference {worst:.2e}");
    assert!(worst < 1e-7, "forcing check {worst:e}");

    let ladder = [[24, 12, 10], [48, 24, 20], [96, 48, 40]];
    for (label, alpha) in [("Δt = 1e-5 s", 1e5), ("Stokes α = 0", 0.0)] {
        for average in [EdgeAverage::Arithmetic, EdgeAverage::Harmonic] {
            let mut prev: Option<f64> = None;
            for n in ladder {
                let (err, it, secs) = m.solve(n, alpha, average);
                let order = prev.map(|p| (p / err).log2());
                println!(
                    "{label}, {average:?}, {n:?}: max error {err:.3e}, order {}, {it} iterations, {secs:.2} s",
                    order.map_or("  -  ".into(), |o| format!("{o:.3}"))
                );
                if let Some(o) = order {
                    assert!(o >= 1.8, "observed order {o:.3} < 1.8 at {n:?} ({label}, {average:?})");
                }
                prev = Some(err);
            }
        }
    }
}

/// The λ = 5 sphere: radius L_z/4 at the centre of a 64 × 32 × 32 channel with h = 0.25 µm.
/// `width` = 0 is a sharp 0/1 indicator at the cell centres, otherwise the tanh profile
/// I = ½(1 − tanh((r − R)/width)).
fn sphere_viscosity(grid: Grid, width: f64, average: EdgeAverage) -> ViscosityField {
    let l = grid.extent();
    let centre = [0.5 * l[0], 0.5 * l[1], 0.5 * l[2]];
    let radius = 0.25 * l[2];
    let indicator: Vec<f64> = (0..grid.len())
        .map(|p| {
            let [i, j, k] = grid.ijk(p);
            let x = grid.cell_centre(i, j, k);
            let r = ((x[0] - centre[0]).powi(2) + (x[1] - centre[1]).powi(2) + (x[2] - centre[2]).powi(2)).sqrt();
            if width == 0.0 {
                f64::from(u8::from(r < radius))
            } else {
                0.5 * (1.0 - ((r - radius) / width).tanh())
            }
        })
        .collect();
    ViscosityField::from_indicator(grid, &indicator, MU_O, 5.0 * MU_O, average).unwrap()
}

fn sphere_grid() -> Grid {
    Grid::new([64, 32, 32], [0.25e-6; 3]).unwrap()
}

/// Right-hand sides: a random one (every mode) and a uniform body force along x (a
/// pressure-gradient-driven channel with the viscous sphere in it).
fn rhs(comps: &ChannelComponents, which: &str) -> Vel {
    match which {
        "random" => random_vel(&mut Rng(99), comps, 1e5),
        _ => {
            let mut f = comps.zero_velocity();
            f[0].iter_mut().for_each(|x| *x = 2.89e5);
            f
        }
    }
}

/// The λ = 5 sphere: PCG converges (true residual checked) within the measured bound.
/// Measured (tolerance 1e-10, zero initial guess, default options: μ_ref = mean, no scaling):
/// 34–38 iterations for every case below; the bound asserted is 45.
#[test]
fn lambda_five_sphere_converges_within_the_measured_bound() {
    let grid = sphere_grid();
    let comps = ChannelComponents::new(grid).unwrap();
    let options = PcgOptions { tolerance: 1e-10, max_iterations: 200, ..PcgOptions::default() };
    const BOUND: usize = 45;
    let mut worst = 0;
    for (label, width) in [("tanh, width h", 0.25e-6), ("sharp 0/1", 0.0)] {
        for dt in [1e-5, 1.0] {
            for which in ["random", "body"] {
                let mu = sphere_viscosity(grid, width, EdgeAverage::Arithmetic);
                let (lo, hi) = (mu.min(), mu.max());
                let t0 = Instant::now();
                let mut solver = VariableViscositySolver::new(mu, 1.0 / dt, RHO, options).unwrap();
                let setup = t0.elapsed().as_secs_f64();
                let f = rhs(&comps, which);
                let mut u = comps.zero_velocity();
                let t0 = Instant::now();
                let stats = solver.solve(&f, &mut u).unwrap();
                let secs = t0.elapsed().as_secs_f64();
                // The true residual, not just the recursively updated one.
                let mut r = comps.zero_velocity();
                solver.apply(&u, &mut r);
                for c in 0..3 {
                    for (a, b) in r[c].iter_mut().zip(&f[c]) {
                        *a -= b;
                    }
                }
                let true_res = (dot(&r, &r) / dot(&f, &f)).sqrt();
                let [el, eh] = stats.eigenvalue_estimate;
                println!(
                    "λ=5 sphere ({label}, μ ∈ [{lo:.2e}, {hi:.2e}]), Δt = {dt:e} s, f {which}: {} iterations, residual {:.2e} (true {true_res:.2e}), \
                     eigenvalues [{el:.3}, {eh:.3}] κ ≈ {:.2}, μ_ref {:.3e}; setup {:.1} ms, solve {:.3} s ({:.1} ms/iteration)",
                    stats.iterations,
                    stats.relative_residual,
                    eh / el,
                    solver.reference_viscosity(),
                    1e3 * setup,
                    secs,
                    1e3 * secs / stats.iterations as f64
                );
                assert!(stats.iterations <= BOUND, "{} iterations > {BOUND}", stats.iterations);
                assert!(true_res < 1e-9, "true relative residual {true_res:e}");
                worst = worst.max(stats.iterations);
            }
        }
    }
    println!("worst: {worst} iterations (bound {BOUND})");

    // Where the time of one iteration goes on 64 × 32 × 32: one operator application and one
    // preconditioner application (three transform solves).
    let mut op = StressOperator::new(sphere_viscosity(grid, 0.25e-6, EdgeAverage::Arithmetic)).unwrap();
    let u = random_vel(&mut Rng(1), &comps, 1e-3);
    let mut out = comps.zero_velocity();
    let reps = 20;
    let t0 = Instant::now();
    for _ in 0..reps {
        op.apply(1e8, &u, &mut out);
    }
    let t_op = t0.elapsed().as_secs_f64() / reps as f64;
    let mut pre: Vec<_> = (0..3).map(|c| fluid_proc::HelmholtzSolver::new(comps.grids[c], comps.bc(c), 1e8, MU_O).unwrap()).collect();
    let t0 = Instant::now();
    for _ in 0..reps {
        for c in 0..3 {
            pre[c].solve(&u[c], &mut out[c]);
        }
    }
    let t_pre = t0.elapsed().as_secs_f64() / reps as f64;
    println!("64×32×32: stress operator {:.2} ms, preconditioner (3 transform solves) {:.2} ms per application", 1e3 * t_op, 1e3 * t_pre);
}

#[test]
fn non_convergence_is_an_error_naming_iterations_and_residual() {
    let grid = Grid::new([16, 8, 8], [0.5e-6; 3]).unwrap();
    let comps = ChannelComponents::new(grid).unwrap();
    let options = PcgOptions { tolerance: 1e-12, max_iterations: 2, ..PcgOptions::default() };
    let mut solver = VariableViscositySolver::new(sphere_viscosity(grid, 0.0, EdgeAverage::Arithmetic), 0.0, RHO, options).unwrap();
    let f = rhs(&comps, "random");
    let mut u = comps.zero_velocity();
    let err = solver.solve(&f, &mut u).unwrap_err();
    let text = err.to_string();
    println!("{text}");
    assert!(text.contains("after 2 iterations") && text.contains("relative residual"), "{text}");
    match err {
        ViscousError::NotConverged { iterations, relative_residual, tolerance } => {
            assert_eq!(iterations, 2);
            assert!(relative_residual > tolerance);
        }
        other => panic!("expected NotConverged, got {other:?}"),
    }
    // Invalid inputs are errors, not panics.
    assert!(ViscosityField::uniform(grid, -1.0).is_err());
    assert!(ViscosityField::from_indicator(grid, &vec![f64::NAN; grid.len()], MU_O, 5.0 * MU_O, EdgeAverage::Arithmetic).is_err());
    assert!(VariableViscositySolver::new(ViscosityField::uniform(grid, MU_O).unwrap(), -1.0, RHO, PcgOptions::default()).is_err());
    let bad = PcgOptions { tolerance: 0.0, ..PcgOptions::default() };
    assert!(VariableViscositySolver::new(ViscosityField::uniform(grid, MU_O).unwrap(), 1.0, RHO, bad).is_err());
}

/// Time-stepping use: BDF2's α change, a moved indicator, and the warm start (the previous
/// solution as initial guess) on a 32 × 16 × 16 channel.
#[test]
fn warm_start_alpha_change_and_moved_indicator() {
    let grid = Grid::new([32, 16, 16], [0.5e-6; 3]).unwrap();
    let comps = ChannelComponents::new(grid).unwrap();
    let dt = 1e-5;
    let mut solver = VariableViscositySolver::new(sphere_viscosity(grid, 0.5e-6, EdgeAverage::Arithmetic), 1.0 / dt, RHO, PcgOptions::default()).unwrap();
    let f = rhs(&comps, "body");
    let mut u = comps.zero_velocity();
    let cold = solver.solve(&f, &mut u).unwrap();
    // The converged solution is its own initial guess: no iteration.
    let again = solver.solve(&f, &mut u).unwrap();
    assert_eq!(again.iterations, 0);
    // BDF2: α = 3/(2Δt), warm start from the backward-Euler solution.
    solver.set_alpha(1.5 / dt).unwrap();
    let bdf2 = solver.solve(&f, &mut u).unwrap();
    // The sphere moves by one cell along x (the indicator is rebuilt), warm start again.
    let mu_cells: Vec<f64> = sphere_viscosity(grid, 0.5e-6, EdgeAverage::Arithmetic).cell().to_vec();
    let [nx, _, _] = grid.n;
    let moved: Vec<f64> = (0..grid.len())
        .map(|p| {
            let [i, j, k] = grid.ijk(p);
            mu_cells[grid.idx((i + nx - 1) % nx, j, k)]
        })
        .collect();
    solver.set_viscosity(ViscosityField::new(grid, moved, EdgeAverage::Arithmetic).unwrap()).unwrap();
    let mut check = comps.zero_velocity();
    let moved_stats = solver.solve(&f, &mut u).unwrap();
    solver.apply(&u, &mut check);
    let res = (0..3).map(|c| check[c].iter().zip(&f[c]).map(|(a, b)| (a - b) * (a - b)).sum::<f64>()).sum::<f64>().sqrt() / dot(&f, &f).sqrt();
    println!(
        "cold {} iterations; BDF2 α warm {} (initial residual {:.2e}); moved sphere warm {} (initial {:.2e}), final true residual {res:.2e}",
        cold.iterations, bdf2.iterations, bdf2.initial_relative_residual, moved_stats.iterations, moved_stats.initial_relative_residual
    );
    assert!(bdf2.iterations < cold.iterations && moved_stats.iterations < cold.iterations);
    assert!(res < 1e-9);
}

/// The survey behind the defaults (run with `--ignored --nocapture`): iterations for each
/// reference viscosity and edge average, both time steps, both right-hand sides.
#[test]
#[ignore]
fn survey_reference_viscosity_and_edge_average() {
    let grid = sphere_grid();
    let comps = ChannelComponents::new(grid).unwrap();
    let refs = [
        ReferenceViscosity::Min,
        ReferenceViscosity::Mean,
        ReferenceViscosity::GeometricMinMax,
        ReferenceViscosity::Max,
        ReferenceViscosity::Value(2.0 * 5.0 * MU_O),
    ];
    // Iterations against the tolerance, default options and with the viscosity scaling.
    for (label, width) in [("tanh h", 0.25e-6), ("sharp", 0.0)] {
        for scaling in [Scaling::None, Scaling::Viscosity] {
            for dt in [1e-5, 1.0] {
                let mut line = format!("{label} {scaling:?} Δt {dt:e} f random:");
                for tolerance in [1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
                    let options = PcgOptions { tolerance, scaling, ..PcgOptions::default() };
                    let mut solver = VariableViscositySolver::new(sphere_viscosity(grid, width, EdgeAverage::Arithmetic), 1.0 / dt, RHO, options).unwrap();
                    let mut u = comps.zero_velocity();
                    let stats = solver.solve(&rhs(&comps, "random"), &mut u).unwrap();
                    line += &format!(" tol {tolerance:.0e}: {};", stats.iterations);
                }
                println!("{line}");
            }
        }
    }
    for width in [0.25e-6, 0.0] {
        for average in [EdgeAverage::Arithmetic, EdgeAverage::Harmonic] {
            for dt in [1e-5, 1.0] {
                for which in ["random", "body"] {
                    let mut line = format!("width {width:.2e} {average:?} Δt {dt:e} f {which}:");
                    for (reference, scaling) in refs.iter().flat_map(|&r| [(r, Scaling::None), (r, Scaling::Viscosity)]) {
                        let options = PcgOptions { tolerance: 1e-10, max_iterations: 500, reference, scaling };
                        let mut solver = VariableViscositySolver::new(sphere_viscosity(grid, width, average), 1.0 / dt, RHO, options).unwrap();
                        let f = rhs(&comps, which);
                        let mut u = comps.zero_velocity();
                        let it = solver
                            .solve(&f, &mut u)
                            .map(|s| format!("{} (κ≈{:.2})", s.iterations, s.eigenvalue_estimate[1] / s.eigenvalue_estimate[0]))
                            .unwrap_or_else(|e| e.to_string());
                        line += &format!(" {reference:?}/{scaling:?} {it};");
                    }
                    println!("{line}");
                }
            }
        }
    }
}

/// An edge's value by its definition: the mean of the four cells around it, the wrapped
/// neighbour across a periodic axis and the mirror (inside) cell beyond a wall.
fn edge_by_definition(mu: &[f64], n: [usize; 3], kinds: [fluid_proc::mac::AxisKind; 3], pair: (usize, usize), q: [usize; 3], average: EdgeAverage) -> f64 {
    let side = |a: usize, q: usize| {
        if kinds[a] == fluid_proc::mac::AxisKind::Periodic {
            [(q + n[a] - 1) % n[a], q % n[a]]
        } else {
            [q.saturating_sub(1), q.min(n[a] - 1)]
        }
    };
    let (c, d) = pair;
    let v: Vec<f64> = [(0, 0), (1, 0), (0, 1), (1, 1)]
        .iter()
        .map(|&(a, b)| {
            let mut r = q;
            r[c] = side(c, q[c])[a];
            r[d] = side(d, q[d])[b];
            mu[r[0] + n[0] * (r[1] + n[1] * r[2])]
        })
        .collect();
    match average {
        EdgeAverage::Arithmetic => 0.25 * (v[0] + v[1] + v[2] + v[3]),
        EdgeAverage::Harmonic => 4.0 / (1.0 / v[0] + 1.0 / v[1] + 1.0 / v[2] + 1.0 / v[3]),
    }
}

#[test]
fn edges_are_the_mean_of_their_four_cells_and_a_refill_equals_a_new_field() {
    use fluid_proc::mac::AxisKind::{Periodic, Walls};
    let mut rng = Rng(17);
    let n = [7usize, 5, 4];
    let grid = Grid::new(n, [1e-6; 3]).unwrap();
    for kinds in [[Periodic, Walls, Walls], [Walls, Walls, Periodic], [Periodic, Periodic, Periodic], [Walls, Walls, Walls]] {
        for average in [EdgeAverage::Arithmetic, EdgeAverage::Harmonic] {
            let mu: Vec<f64> = (0..grid.len()).map(|_| MU_O * (1.5 * rng.next_f64()).exp()).collect();
            let field = ViscosityField::with_kinds(grid, kinds, mu.clone(), average).unwrap();
            for (p, (pair, edges)) in [((0, 1), field.edge_xy()), ((0, 2), field.edge_xz()), ((1, 2), field.edge_yz())].into_iter().enumerate() {
                // Faces along the pair's axes (n, or n + 1 across walls), cells along the third.
                let e = 3 - pair.0 - pair.1;
                let mut dims = n;
                for a in [pair.0, pair.1] {
                    dims[a] = n[a] + usize::from(kinds[a] == Walls);
                }
                assert_eq!(edges.len(), dims.iter().product::<usize>(), "{kinds:?} pair {p}");
                for m in 0..edges.len() {
                    let q = [m % dims[0], (m / dims[0]) % dims[1], m / (dims[0] * dims[1])];
                    let want = edge_by_definition(&mu, n, kinds, pair, q, average);
                    assert!((edges[m] - want).abs() <= 1e-15 * want, "{kinds:?} {average:?} pair {p} (third axis {e}) edge {q:?}: {} against {want}", edges[m]);
                }
            }
            // Refilled in place with another μ: bit for bit the field built from it, whether
            // every cell changes (all edges recomputed) or a few do (only the edges around
            // them, as for a moving membrane; the first and last cells and wall layers among
            // them).
            let other: Vec<f64> = (0..grid.len()).map(|_| MU_O * (1.5 * rng.next_f64()).exp()).collect();
            let mut few = other.clone();
            for m in [0, 1, 9, grid.len() / 2, grid.len() - 1] {
                few[m] = MU_O * (1.5 * rng.next_f64()).exp();
            }
            assert!(5 * fluid_proc::variable_viscosity::INCREMENTAL_SHARE <= grid.len(), "the few changes take the incremental path");
            let mut refilled = field.clone();
            for next in [other, few] {
                refilled.refill(&next).unwrap();
                let fresh = ViscosityField::with_kinds(grid, kinds, next, average).unwrap();
                assert_eq!(refilled.edges(), fresh.edges(), "{kinds:?} {average:?}");
                assert_eq!((refilled.cell(), refilled.min(), refilled.max(), refilled.mean()), (fresh.cell(), fresh.min(), fresh.max(), fresh.mean()));
            }
            let fresh = refilled.clone();
            // A bad value is refused and named.
            let mut bad = fresh.clone();
            let mut nan = fresh.cell().to_vec();
            nan[3] = f64::NAN;
            assert!(bad.refill(&nan).unwrap_err().to_string().contains("must be finite and > 0"));
            // ... and leaves the field as it was.
            assert_eq!((bad.cell(), bad.edges()), (fresh.cell(), fresh.edges()));
        }
    }
}
