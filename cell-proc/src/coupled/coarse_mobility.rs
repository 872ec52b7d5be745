//! The coarse level of the two-level implicit membrane viscosity (module docs of
//! [`super`], "Two levels"): an approximate plasma mobility of the membrane's smooth,
//! cell-scale motions, added to the local mobility m of the semi-implicit step,
//!
//! M_a = m I + B W Bᵀ,
//!
//! with B the piecewise-constant prolongation from P patches of vertices to the vertices
//! (B_ip = 1 if vertex i lies in patch p) and W the Rotne–Prager–Yamakawa mobility of P
//! spheres of radius a at the patch centres in a fluid of viscosity μ_eff. A force f on
//! every vertex of patch p moves the patch at n_p W_pp f = n_p f/(6πμ_eff a), the Stokes
//! mobility of a body of the patch's size; a force with zero sum over every patch (the
//! mesh-scale modes) sees m alone. W is symmetric positive definite for any positions
//! (the RPY tensor's property), so M_a is too.
//!
//! Choices, each an approximation on the stable side of the split (M_a ≥ M/2 is what the
//! split needs, `docs/notes/2026-12-23-two-level-viscosity.md`):
//! - the free-space RPY tensor: no walls, no periodic images, no plasma inertia, all of
//!   which make the real one-step mobility smaller;
//! - μ_eff = (μ_o + μ_i)/2, the viscosity a planar membrane between the plasma μ_o and the
//!   cytosol μ_i sees (its mobility is 1/(2(μ_o + μ_i)k) for a force of wavenumber k);
//! - a = √(A/(πP)), the radius of a disc of the patch's area;
//! - patches by farthest-point sampling of the rest mesh from vertex 0, each vertex in
//!   the patch of its nearest seed: fixed for the run, deterministic.
//!
//! The implicit solve needs M_a⁻¹ ([`CoarseMobility::apply_inverse`]), by Woodbury:
//! M_a⁻¹ = (1/m)[I − B (m W⁻¹ + D)⁻¹ Bᵀ], D = BᵀB = diag(n_p), with
//! (m W⁻¹ + D)⁻¹ = W S (m I + S W S)⁻¹ S⁻¹, S = D^½: one Cholesky factorisation of the
//! 3P × 3P matrix m I + S W S per refresh ([`CoarseMobility::refresh`], every step from
//! the current positions: the state is the positions, so a restored run continues bit for
//! bit).

use nalgebra::{DMatrix, DVector};

use crate::geometry::Vec3;

/// The coarse patch mobility (model units throughout).
#[derive(Clone, Debug)]
pub struct CoarseMobility {
    /// The patch of every vertex.
    patch_of: Vec<usize>,
    /// n_p, vertices per patch.
    counts: Vec<f64>,
    /// Sphere radius a of a patch.
    radius: f64,
    /// 1/μ_eff.
    inverse_viscosity: f64,
    /// The local mobility m.
    local: f64,
    /// W at the last refresh (3P × 3P).
    w: DMatrix<f64>,
    /// Cholesky factor of m I + S W S at the last refresh.
    factor: Option<nalgebra::Cholesky<f64, nalgebra::Dyn>>,
    /// A given W, never refreshed ([`Self::frozen`]).
    frozen: bool,
}

/// Farthest-point seeds on `x` from vertex 0, then each vertex in the patch of its
/// nearest seed (ties to the lower seed). Returns the patch of every vertex.
pub fn farthest_point_patches(x: &[Vec3], patches: usize) -> Vec<usize> {
    let n = x.len();
    let patches = patches.clamp(1, n);
    let mut nearest = vec![f64::INFINITY; n];
    let mut patch_of = vec![0usize; n];
    let mut seed = 0usize;
    for p in 0..patches {
        for (i, xi) in x.iter().enumerate() {
            let d = (xi - x[seed]).norm_squared();
            if d < nearest[i] {
                nearest[i] = d;
                patch_of[i] = p;
            }
        }
        // The next seed: the vertex farthest from every seed so far (lowest index on ties).
        seed = (0..n).fold(0, |best, i| if nearest[i] > nearest[best] { i } else { best });
    }
    patch_of
}

impl CoarseMobility {
    /// The coarse mobility of the membrane with rest positions `rest` and area `area`, in
    /// `patches` patches, in a fluid of viscosity μ_eff given as `inverse_viscosity` =
    /// 1/μ_eff, beside the local mobility `local` (all model units).
    pub fn new(rest: &[Vec3], area: f64, patches: usize, inverse_viscosity: f64, local: f64) -> Self {
        let patch_of = farthest_point_patches(rest, patches);
        let np = patch_of.iter().max().map_or(0, |p| p + 1);
        let mut counts = vec![0.0; np];
        patch_of.iter().for_each(|&p| counts[p] += 1.0);
        let radius = (area / (std::f64::consts::PI * np as f64)).sqrt();
        CoarseMobility { patch_of, counts, radius, inverse_viscosity, local, w: DMatrix::zeros(3 * np, 3 * np), factor: None, frozen: false }
    }

    /// A given vertex mobility `w` (3N × 3N, SPD, model units), one patch per vertex, kept
    /// for the run: M_a = m I + W with m = `local`. For checks of the split against a known
    /// mobility (a test's dense Rotne–Prager plasma), not for coupled runs.
    pub fn frozen(w: DMatrix<f64>, local: f64) -> Self {
        let n = w.nrows() / 3;
        let mut g = w.clone();
        for i in 0..3 * n {
            g[(i, i)] += local;
        }
        let factor = g.cholesky();
        CoarseMobility { patch_of: (0..n).collect(), counts: vec![1.0; n], radius: 0.0, inverse_viscosity: 0.0, local, w, factor, frozen: true }
    }

    /// Number of patches P.
    pub fn patches(&self) -> usize {
        self.counts.len()
    }

    /// The patch sphere radius a.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// The patch of every vertex.
    pub fn patch_of(&self) -> &[usize] {
        &self.patch_of
    }

    /// W and the factorisation at the vertex positions `x` (patch centres = the means of
    /// their vertices). Returns false if m I + S W S is not positive definite (not for
    /// finite positions: W is SPD).
    pub fn refresh(&mut self, x: &[Vec3]) -> bool {
        if self.frozen {
            return self.factor.is_some();
        }
        let np = self.patches();
        let mut centres = vec![Vec3::zeros(); np];
        for (xi, &p) in x.iter().zip(&self.patch_of) {
            centres[p] += xi;
        }
        centres.iter_mut().zip(&self.counts).for_each(|(c, n)| *c /= *n);
        let a = self.radius;
        for p in 0..np {
            for q in 0..=p {
                let block = rpy_tensor(&(centres[p] - centres[q]), a) * self.inverse_viscosity;
                for r in 0..3 {
                    for c in 0..3 {
                        self.w[(3 * p + r, 3 * q + c)] = block[(r, c)];
                        self.w[(3 * q + c, 3 * p + r)] = block[(r, c)];
                    }
                }
            }
        }
        let s: Vec<f64> = (0..3 * np).map(|k| self.counts[k / 3].sqrt()).collect();
        let mut g = self.w.clone();
        for i in 0..3 * np {
            for j in 0..3 * np {
                g[(i, j)] *= s[i] * s[j];
            }
            g[(i, i)] += self.local;
        }
        self.factor = g.cholesky();
        self.factor.is_some()
    }

    /// Bᵀ v: the sum of `v` over every patch (3P).
    fn restrict(&self, v: &[Vec3]) -> DVector<f64> {
        let mut out = DVector::zeros(3 * self.patches());
        for (vi, &p) in v.iter().zip(&self.patch_of) {
            for c in 0..3 {
                out[3 * p + c] += vi[c];
            }
        }
        out
    }

    /// out = M_a v = m v + B W Bᵀ v.
    pub fn apply(&self, v: &[Vec3], out: &mut [Vec3]) {
        let coarse = &self.w * self.restrict(v);
        for ((o, vi), &p) in out.iter_mut().zip(v).zip(&self.patch_of) {
            *o = self.local * vi + Vec3::new(coarse[3 * p], coarse[3 * p + 1], coarse[3 * p + 2]);
        }
    }

    /// out = M_a⁻¹ v = (1/m)[v − B W S (m I + S W S)⁻¹ S⁻¹ Bᵀ v] (module docs); needs a
    /// successful [`Self::refresh`].
    pub fn apply_inverse(&self, v: &[Vec3], out: &mut [Vec3]) {
        let factor = self.factor.as_ref().expect("CoarseMobility::refresh before apply_inverse");
        let mut y = self.restrict(v);
        for (k, yk) in y.iter_mut().enumerate() {
            *yk /= self.counts[k / 3].sqrt();
        }
        let mut t = factor.solve(&y);
        for (k, tk) in t.iter_mut().enumerate() {
            *tk *= self.counts[k / 3].sqrt();
        }
        let coarse = &self.w * t;
        let inv_m = 1.0 / self.local;
        for ((o, vi), &p) in out.iter_mut().zip(v).zip(&self.patch_of) {
            *o = inv_m * (vi - Vec3::new(coarse[3 * p], coarse[3 * p + 1], coarse[3 * p + 2]));
        }
    }
}

/// The Rotne–Prager–Yamakawa tensor of two spheres of radius `a` at separation `r`, times
/// the viscosity: 1/(6π a) I at r = 0, the overlapping form for |r| < 2a.
pub fn rpy_tensor(r: &Vec3, a: f64) -> nalgebra::Matrix3<f64> {
    let pi = std::f64::consts::PI;
    let d = r.norm();
    let id = nalgebra::Matrix3::identity();
    if d == 0.0 {
        return id / (6.0 * pi * a);
    }
    let rr = (r / d) * (r / d).transpose();
    if d >= 2.0 * a {
        let s = a * a / (d * d);
        ((1.0 + 2.0 * s / 3.0) * id + (1.0 - 2.0 * s) * rr) / (8.0 * pi * d)
    } else {
        ((1.0 - 9.0 * d / (32.0 * a)) * id + (3.0 * d / (32.0 * a)) * rr) / (6.0 * pi * a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere_points(n: usize) -> Vec<Vec3> {
        // A Fibonacci sphere of radius 3.
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let phi = golden * i as f64;
                3.0 * Vec3::new(r * phi.cos(), r * phi.sin(), z)
            })
            .collect()
    }

    /// M_a⁻¹ M_a v = v to round-off, and M_a is symmetric: uᵀ M_a v = vᵀ M_a u.
    #[test]
    fn the_woodbury_inverse_inverts_the_two_level_mobility_and_it_is_symmetric() {
        let x = sphere_points(400);
        let mut cm = CoarseMobility::new(&x, 4.0 * std::f64::consts::PI * 9.0, 24, 0.7, 0.05);
        assert!(cm.refresh(&x));
        let v: Vec<Vec3> = (0..x.len()).map(|i| Vec3::new((i as f64).sin(), (1.3 * i as f64).cos(), (0.7 * i as f64).sin())).collect();
        let u: Vec<Vec3> = (0..x.len()).map(|i| Vec3::new((2.1 * i as f64).cos(), (0.3 * i as f64).sin(), 1.0)).collect();
        let mut mv = vec![Vec3::zeros(); x.len()];
        let mut mu = vec![Vec3::zeros(); x.len()];
        let mut back = vec![Vec3::zeros(); x.len()];
        cm.apply(&v, &mut mv);
        cm.apply(&u, &mut mu);
        cm.apply_inverse(&mv, &mut back);
        let err = back.iter().zip(&v).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        assert!(err < 1e-10, "M_a^-1 M_a v - v: {err}");
        let (uv, vu): (f64, f64) = (u.iter().zip(&mv).map(|(a, b)| a.dot(b)).sum(), v.iter().zip(&mu).map(|(a, b)| a.dot(b)).sum());
        assert!((uv - vu).abs() < 1e-12 * uv.abs().max(1.0), "{uv} vs {vu}");
    }

    /// A uniform force on one patch moves it at n_p/(6π μ_eff a) + m per unit vertex force
    /// (the patch self-mobility), a force with zero sum over every patch at m alone; every
    /// patch is non-empty and the sizes are balanced within a factor 3.
    #[test]
    fn a_patch_moves_at_its_stokes_mobility_and_mesh_scale_forces_see_the_local_one() {
        let x = sphere_points(600);
        let (inv_mu, m) = (0.7, 0.05);
        let mut cm = CoarseMobility::new(&x, 4.0 * std::f64::consts::PI * 9.0, 30, inv_mu, m);
        assert!(cm.refresh(&x));
        let (lo, hi) = cm.counts.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &c| (l.min(c), h.max(c)));
        assert!(lo >= 1.0 && hi <= 3.0 * lo, "patch sizes {lo}..{hi}");
        let p0 = cm.patch_of[0];
        let f: Vec<Vec3> = cm.patch_of.iter().map(|&p| if p == p0 { Vec3::x() } else { Vec3::zeros() }).collect();
        let mut v = vec![Vec3::zeros(); x.len()];
        cm.apply(&f, &mut v);
        let expected = m + cm.counts[p0] * inv_mu / (6.0 * std::f64::consts::PI * cm.radius());
        assert!((v[0].x - expected).abs() < 1e-12 * expected, "{} vs {expected}", v[0].x);
        // Alternating signs within each patch, zero sum per patch.
        let mut seen = vec![0usize; cm.patches()];
        let mut g = vec![Vec3::zeros(); x.len()];
        for (i, &p) in cm.patch_of.iter().enumerate() {
            seen[p] += 1;
            g[i] = Vec3::y() * if seen[p].is_multiple_of(2) { 1.0 } else { -1.0 };
        }
        for (i, &p) in cm.patch_of.iter().enumerate().rev() {
            if seen[p] % 2 == 1 {
                g[i] = Vec3::zeros();
                seen[p] = 0;
            }
        }
        cm.apply(&g, &mut v);
        let err = v.iter().zip(&g).map(|(a, b)| (a - m * b).norm()).fold(0.0, f64::max);
        assert!(err < 1e-12, "zero-sum force: {err}");
    }
}
