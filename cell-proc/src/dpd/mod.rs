//! Groot–Warren (1997) dissipative particle dynamics for the cytosol, in model units.
//!
//! For a pair at distance r < r_c, with ê = (x_i − x_j)/r and v_ij = v_i − v_j, the force
//! on particle i is
//!
//! * conservative  F^C = a (1 − r/r_c) ê,
//! * dissipative   F^D = −γ ω^D(r) (v_ij·ê) ê,
//! * random        F^R = σ ω^R(r) ϑ_ij ê / √dt,
//!
//! with ω^R = (1 − r/r_c)^k, ω^D = (ω^R)², σ² = 2 γ k_BT and ϑ_ij = ϑ_ji a zero-mean,
//! unit-variance sample drawn from the counter-based generator [`crate::noise`]
//! (`key(seed, step, i, j, stream)` is symmetric in i, j). Within one set each pair is
//! evaluated once, by tasks over fixed cell ranges whose results are summed in cell order
//! ([`add_pair_forces`]); between two sets the forces are gathered from one side
//! ([`add_cross_forces`]). Either way the order of every sum is fixed by the particles, so
//! results are bitwise independent of the number of threads.
//!
//! Every pair interaction goes through the single kernel [`PairKernel::force`].
//!
//! [`DpdBox`] (in `sim.rs`) is a periodic DPD fluid with the Groot–Warren modified
//! velocity-Verlet integrator and a reverse-Poiseuille viscosity measurement.

use crate::geometry::Vec3;
use crate::noise::{pair_key, step_key, unit_uniform};
use rayon::prelude::*;

mod sim;
pub use sim::{measure_viscosity_reverse_poiseuille, DpdBox, ReversePoiseuille, ViscosityMeasurement};

#[cfg(test)]
mod tests;

/// Stream tag of the random pair force among one particle set.
pub const PAIR_STREAM: u64 = 0x0D9D_0001;
/// Stream tag of the random pair force between two particle sets ([`add_cross_forces`]).
pub const CROSS_STREAM: u64 = 0x0D9D_0002;

/// Parameters of the Groot–Warren DPD pair interaction (model units).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct DpdParams {
    /// Maximum conservative repulsion a (force units).
    pub a: f64,
    /// Dissipative coefficient γ.
    pub gamma: f64,
    /// Thermal energy k_BT.
    pub kbt: f64,
    /// Cut-off radius r_c.
    pub rc: f64,
    /// Exponent k of the random weight ω^R = (1 − r/r_c)^k (k = 1 is standard DPD).
    pub k: f64,
    /// Particle mass m.
    pub mass: f64,
}

/// Π_{i=1..j} (s + i) for s = 2k.
fn rising(s: f64, j: usize) -> f64 {
    (1..=j).map(|i| s + i as f64).product()
}

impl DpdParams {
    /// Standard Groot–Warren water-like fluid: a = 25, γ = 4.5, k_BT = 1, r_c = 1, k = 1, m = 1.
    pub fn groot_warren() -> Self {
        DpdParams { a: 25.0, gamma: 4.5, kbt: 1.0, rc: 1.0, k: 1.0, mass: 1.0 }
    }

    /// Volume average of ω_D = (1 − r/r_c)^(2k) over the cut-off sphere,
    /// 6/((2k+1)(2k+2)(2k+3)): 0.1 at k = 1, 0.46 at k = 0.25 (friction-limit estimates).
    pub fn mean_dissipative_weight(&self) -> f64 {
        6.0 / rising(2.0 * self.k, 3)
    }

    /// Random-force amplitude σ = √(2 γ k_BT) (fluctuation–dissipation).
    pub fn sigma(&self) -> f64 {
        (2.0 * self.gamma * self.kbt).sqrt()
    }

    /// Self-diffusivity from kinetic theory (valid for g(r) ≈ 1), s = 2k:
    /// D = 3 k_BT (s+1)(s+2)(s+3) / (8π γ n r_c³), n the number density.
    pub fn diffusivity(&self, n: f64) -> f64 {
        let s = 2.0 * self.k;
        3.0 * self.kbt * rising(s, 3) / (8.0 * std::f64::consts::PI * self.gamma * n * self.rc.powi(3))
    }

    /// Dynamic viscosity from kinetic theory (valid for g(r) ≈ 1), s = 2k:
    /// μ = n m D/2 + 16π γ n² r_c⁵ / (5 (s+1)(s+2)(s+3)(s+4)(s+5)).
    /// The first (kinetic) term dominates at small γ, the second (dissipative) at large γ.
    pub fn viscosity(&self, n: f64) -> f64 {
        let s = 2.0 * self.k;
        n * self.mass * self.diffusivity(n) / 2.0 + 16.0 * std::f64::consts::PI * self.gamma * n * n * self.rc.powi(5) / (5.0 * rising(s, 5))
    }

    /// γ giving viscosity `mu` at density `n` by inverting [`DpdParams::viscosity`]:
    /// μ = A/γ + B γ is a quadratic in γ with two positive roots when μ² ≥ 4AB. The larger
    /// root is returned (the dissipative part B γ dominates, i.e. B γ ≥ A/γ, the regime in
    /// which the kinetic theory is reliable); `None` if no γ reaches `mu` (μ < 2√(AB), the
    /// minimum of the formula) or an input is not positive.
    pub fn gamma_for_viscosity(mu: f64, n: f64, kbt: f64, rc: f64, k: f64, mass: f64) -> Option<f64> {
        if !(mu > 0.0 && n > 0.0 && kbt > 0.0 && rc > 0.0 && mass > 0.0 && k >= 0.0) {
            return None;
        }
        let s = 2.0 * k;
        let pi = std::f64::consts::PI;
        let a_kin = 3.0 * mass * kbt * rising(s, 3) / (16.0 * pi * rc.powi(3));
        let b_dis = 16.0 * pi * n * n * rc.powi(5) / (5.0 * rising(s, 5));
        let disc = mu * mu - 4.0 * a_kin * b_dis;
        if disc < 0.0 {
            return None;
        }
        Some((mu + disc.sqrt()) / (2.0 * b_dis))
    }
}

/// Kinetic temperature m⟨|v − v̄|²⟩/3 of a set of equal-mass particles (the mean velocity
/// is removed, so a drifting set is not counted as hot).
pub fn kinetic_temperature(v: &[Vec3], mass: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mean = v.iter().sum::<Vec3>() / v.len() as f64;
    mass * v.iter().map(|u| (u - mean).norm_squared()).sum::<f64>() / (3.0 * v.len() as f64)
}

/// The simulation box: bounds and periodicity per axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Space {
    /// Lower corner.
    pub lo: Vec3,
    /// Upper corner.
    pub hi: Vec3,
    /// Periodic flag per axis (minimum image is applied on periodic axes only).
    pub periodic: [bool; 3],
}

impl Space {
    /// Box [lo, hi] with the given periodicity.
    pub fn new(lo: Vec3, hi: Vec3, periodic: [bool; 3]) -> Self {
        Space { lo, hi, periodic }
    }

    /// The open (non-periodic) box around the point sets `a` and `b`, grown by `margin` on
    /// every side: where a cytosol's particles and its membrane's vertices meet.
    pub fn enclosing(a: &[Vec3], b: &[Vec3], margin: f64) -> Self {
        let (lo_a, hi_a) = crate::solver::bounding_box(a, margin);
        let (lo_b, hi_b) = crate::solver::bounding_box(b, margin);
        Space::new(lo_a.inf(&lo_b), hi_a.sup(&hi_b), [false; 3])
    }

    /// Fully periodic box [0, size].
    pub fn periodic_box(size: Vec3) -> Self {
        Space { lo: Vec3::zeros(), hi: size, periodic: [true; 3] }
    }

    /// Edge lengths hi − lo.
    pub fn lengths(&self) -> Vec3 {
        self.hi - self.lo
    }

    /// Volume of the box.
    pub fn volume(&self) -> f64 {
        let l = self.lengths();
        l.x * l.y * l.z
    }

    /// Minimum-image separation of `d` on periodic axes (exactly odd: mi(−d) = −mi(d)).
    #[inline]
    pub fn min_image(&self, mut d: Vec3) -> Vec3 {
        for ax in 0..3 {
            if self.periodic[ax] {
                let l = self.hi[ax] - self.lo[ax];
                let t = d[ax] / l;
                // Round half away from zero without a libm call; odd in t by construction.
                let n = ((t.abs() + 0.5) as i64) as f64;
                d[ax] -= l * if t < 0.0 { -n } else { n };
            }
        }
        d
    }

    /// Position wrapped into [lo, hi) on periodic axes.
    #[inline]
    pub fn wrap(&self, mut p: Vec3) -> Vec3 {
        for ax in 0..3 {
            if self.periodic[ax] {
                let l = self.hi[ax] - self.lo[ax];
                let mut s = (p[ax] - self.lo[ax]).rem_euclid(l);
                if s >= l {
                    s = 0.0;
                }
                p[ax] = self.lo[ax] + s;
            }
        }
        p
    }
}

/// Particles per parallel task: below a few hundred particles the rayon hand-off costs
/// more than the pair work (measured on the 100-particle cytosol), so small sets run serially.
const PARALLEL_CHUNK: usize = 256;

/// Result of a pair-force evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairStats {
    /// Number of interacting pairs (r < r_c), each counted once.
    pub pairs: usize,
    /// Conservative energy Σ a r_c (1 − r/r_c)²/2 over those pairs.
    pub energy: f64,
}

/// Pre-computed pair kernel for one time step: the single implementation of the DPD pair
/// force used by [`add_pair_forces`] and [`add_cross_forces`].
#[derive(Clone, Copy, Debug)]
pub struct PairKernel {
    a: f64,
    gamma: f64,
    sigma_dt: f64,
    rc: f64,
    rc2: f64,
    inv_rc: f64,
    k: f64,
}

impl PairKernel {
    /// Kernel for `params` and time step `dt` (σ/√dt is folded in).
    pub fn new(params: &DpdParams, dt: f64) -> Self {
        PairKernel {
            a: params.a,
            gamma: params.gamma,
            sigma_dt: params.sigma() / dt.sqrt(),
            rc: params.rc,
            rc2: params.rc * params.rc,
            inv_rc: 1.0 / params.rc,
            k: params.k,
        }
    }

    /// Squared cut-off.
    #[inline]
    pub fn rc2(&self) -> f64 {
        self.rc2
    }

    /// Force on i and pair energy for separation `dx = x_i − x_j` (minimum image already
    /// applied), relative velocity `dv = v_i − v_j` and random sample `theta`; `None` for
    /// r ≥ r_c. At r = 0 (direction undefined) the force is zero. The result is exactly odd
    /// in (dx, dv): swapping i and j negates the force bit for bit.
    #[inline]
    pub fn force(&self, dx: &Vec3, dv: &Vec3, theta: f64) -> Option<(Vec3, f64)> {
        let r2 = dx.norm_squared();
        if r2 >= self.rc2 {
            return None;
        }
        let r = r2.sqrt();
        let w = 1.0 - r * self.inv_rc;
        let energy = 0.5 * self.a * self.rc * w * w;
        if r < 1e-12 * self.rc {
            return Some((Vec3::zeros(), energy));
        }
        let e = dx / r;
        let wr = if self.k == 1.0 {
            w
        } else if self.k == 0.5 {
            w.sqrt()
        } else if self.k == 0.25 {
            w.sqrt().sqrt()
        } else {
            w.powf(self.k)
        };
        let mag = self.a * w - self.gamma * wr * wr * dv.dot(&e) + self.sigma_dt * wr * theta;
        Some((e * mag, energy))
    }
}

/// Convenience wrapper of [`PairKernel::force`] for one pair.
pub fn pair_force(params: &DpdParams, dx: &Vec3, dv: &Vec3, theta: f64, dt: f64) -> Option<(Vec3, f64)> {
    PairKernel::new(params, dt).force(dx, dv, theta)
}

/// Cell list for neighbour search in a box, optionally periodic per axis. Cells have edge
/// ≥ cutoff; particles outside a non-periodic axis' range go to the edge cells (still
/// correct). Periodic axes shorter than 2·cutoff are not supported (single image).
#[derive(Clone, Debug)]
pub struct CellList {
    lo: Vec3,
    len: Vec3,
    inv_h: Vec3,
    n: [usize; 3],
    periodic: [bool; 3],
    /// `start[c]..start[c+1]` indexes `order` for cell c.
    start: Vec<usize>,
    /// Particle indices sorted by cell (stable: increasing index within a cell).
    order: Vec<usize>,
    /// Cell of each entry of `order`.
    cell_of_sorted: Vec<usize>,
}

/// One axis of a neighbour-cell stencil: cell index, image shift, or "use minimum image".
#[derive(Clone, Copy, Debug, Default)]
struct AxisNeighbour {
    cell: usize,
    shift: f64,
    min_image: bool,
}

impl CellList {
    /// Builds the list of positions `x` in `space` for interaction range `cutoff`.
    pub fn new(x: &[Vec3], space: &Space, cutoff: f64) -> Self {
        let len = space.lengths();
        // Cell edge h ≥ cutoff, enlarged if needed so that there are at most ~4 cells per
        // particle (sparse or huge boxes).
        let cap = (4 * x.len()).max(64) as f64;
        let mut h = cutoff;
        // A non-finite length (a point at infinity or NaN, which the callers' checks stop
        // first) is one cell along its axis, not an endless loop or an empty list.
        let count = |h: f64| [0, 1, 2].map(|ax| if (len[ax] / h).is_finite() { (len[ax] / h).floor().clamp(1.0, 1e6) } else { 1.0 });
        while count(h).iter().product::<f64>() > cap {
            h *= 1.2;
        }
        let n = count(h).map(|c| c as usize);
        let mut inv_h = Vec3::zeros();
        for ax in 0..3 {
            inv_h[ax] = n[ax] as f64 / len[ax];
        }
        let mut cl = CellList {
            lo: space.lo,
            len,
            inv_h,
            n,
            periodic: space.periodic,
            start: vec![0; n[0] * n[1] * n[2] + 1],
            order: vec![0; x.len()],
            cell_of_sorted: vec![0; x.len()],
        };
        let cells: Vec<usize> = x.iter().map(|p| cl.cell_index(p)).collect();
        for &c in &cells {
            cl.start[c + 1] += 1;
        }
        for c in 0..cl.start.len() - 1 {
            cl.start[c + 1] += cl.start[c];
        }
        let mut fill = cl.start.clone();
        for (i, &c) in cells.iter().enumerate() {
            cl.order[fill[c]] = i;
            cl.cell_of_sorted[fill[c]] = c;
            fill[c] += 1;
        }
        cl
    }

    /// Cells per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.n
    }

    /// Particle indices sorted by cell.
    pub fn order(&self) -> &[usize] {
        &self.order
    }

    #[inline]
    fn axis_cell(&self, ax: usize, coord: f64) -> usize {
        let mut s = coord - self.lo[ax];
        if self.periodic[ax] {
            // Same arithmetic as Space::wrap, so the cell matches the wrapped position.
            s = s.rem_euclid(self.len[ax]);
            if s >= self.len[ax] {
                s = 0.0;
            }
        }
        // For c ≥ 0 the saturating cast truncates, which is the floor, without a call of
        // libm's `floor` (not inlined on the baseline x86-64 target); NaN and c < 0 go to 0.
        let c = s * self.inv_h[ax];
        if c >= 0.0 {
            (c as usize).min(self.n[ax] - 1)
        } else {
            0
        }
    }

    /// Linear index of the cell containing `p` (periodic axes wrapped).
    #[inline]
    pub fn cell_index(&self, p: &Vec3) -> usize {
        let c = [self.axis_cell(0, p.x), self.axis_cell(1, p.y), self.axis_cell(2, p.z)];
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }

    /// Distinct neighbour cells (including itself) of axis cell c along `ax`, with the
    /// image shift to subtract from x_i − x_j (positions wrapped into the box).
    #[inline]
    fn axis_stencil(&self, ax: usize, c: usize) -> ([AxisNeighbour; 3], usize) {
        let n = self.n[ax];
        let mut out = [AxisNeighbour::default(); 3];
        let mut m = 0;
        let mi = self.periodic[ax] && n < 3;
        for d in [-1i64, 0, 1] {
            let mut cc = c as i64 + d;
            let mut shift = 0.0;
            if self.periodic[ax] {
                if cc < 0 {
                    shift = -self.len[ax];
                } else if cc >= n as i64 {
                    shift = self.len[ax];
                }
                cc = cc.rem_euclid(n as i64);
            } else if cc < 0 || cc >= n as i64 {
                continue;
            }
            let cc = cc as usize;
            if !out[..m].iter().any(|o| o.cell == cc) {
                out[m] = AxisNeighbour { cell: cc, shift: if mi { 0.0 } else { shift }, min_image: mi };
                m += 1;
            }
        }
        (out, m)
    }

    /// Calls `f(j)` for every particle j in the cells neighbouring the cell of `p`
    /// (a superset of the particles within the cutoff), in a fixed order.
    #[inline]
    pub fn for_each_candidate<F: FnMut(usize)>(&self, p: &Vec3, mut f: F) {
        let c = self.cell_index(p);
        self.for_each_in_stencil(c, |k, _, _| f(self.order[k]));
    }

    /// Calls `f(k, shift, min_image)` with the sorted slot k of every particle in the
    /// stencil of cell `c`, the image shift per axis and the per-axis minimum-image flags.
    #[inline]
    fn for_each_in_stencil<F: FnMut(usize, &Vec3, &[bool; 3])>(&self, c: usize, mut f: F) {
        self.for_each_stencil_cell(c, |cell, shift, mi| {
            for k in self.start[cell]..self.start[cell + 1] {
                f(k, shift, mi);
            }
        });
    }

    /// Calls `f(l, shift, min_image)` for the sorted slot l of every particle that forms a
    /// pair with slot `k` (in cell `c`) counted once: the particles after k in its own cell
    /// and every particle of the stencil's cells with a larger index than c. Over all k this
    /// visits each pair of neighbouring particles exactly once, also on short periodic axes
    /// where the stencil folds onto itself (its cells are distinct there).
    #[inline(always)]
    fn for_each_forward<F: FnMut(usize, &Vec3, &[bool; 3])>(&self, c: usize, k: usize, mut f: F) {
        self.for_each_stencil_cell(c, |cell, shift, mi| {
            if cell < c {
                return;
            }
            let from = if cell == c { k + 1 } else { self.start[cell] };
            for l in from..self.start[cell + 1] {
                f(l, shift, mi);
            }
        });
    }

    /// Calls `f(cell, shift, min_image)` for each distinct cell of the stencil of cell `c`,
    /// in a fixed order, with the image shift per axis and the per-axis minimum-image flags.
    /// Always inlined: its callers' pair loops run inside its closure (the pair forces were
    /// 30 % slower when the compiler kept it out of line).
    #[inline(always)]
    fn for_each_stencil_cell<F: FnMut(usize, &Vec3, &[bool; 3])>(&self, c: usize, mut f: F) {
        let cx = c % self.n[0];
        let cy = (c / self.n[0]) % self.n[1];
        let cz = c / (self.n[0] * self.n[1]);
        let (sx, mx) = self.axis_stencil(0, cx);
        let (sy, my) = self.axis_stencil(1, cy);
        let (sz, mz) = self.axis_stencil(2, cz);
        for z in &sz[..mz] {
            for y in &sy[..my] {
                let row = (z.cell * self.n[1] + y.cell) * self.n[0];
                for x in &sx[..mx] {
                    f(row + x.cell, &Vec3::new(x.shift, y.shift, z.shift), &[x.min_image, y.min_image, z.min_image]);
                }
            }
        }
    }
}

/// Separation x_i − x_j of wrapped positions with the stencil's image shift (or the
/// minimum image on short periodic axes). Exactly odd under i ↔ j.
#[inline]
fn separation(xi: &Vec3, xj: &Vec3, shift: &Vec3, mi: &[bool; 3], len: &Vec3) -> Vec3 {
    let mut d = xi - xj - shift;
    if !(mi[0] || mi[1] || mi[2]) {
        return d;
    }
    for ax in 0..3 {
        if mi[ax] {
            let t = d[ax] / len[ax];
            let n = ((t.abs() + 0.5) as i64) as f64;
            d[ax] -= len[ax] * if t < 0.0 { -n } else { n };
        }
    }
    d
}

/// Sorted, wrapped copies of positions and velocities for a cell list.
fn sorted_copies(cl: &CellList, space: &Space, x: &[Vec3], v: &[Vec3]) -> (Vec<Vec3>, Vec<Vec3>) {
    (cl.order.iter().map(|&i| space.wrap(x[i])).collect(), cl.order.iter().map(|&i| v[i]).collect())
}

/// Adds the DPD forces of all pairs among `x` within r_c into `f` (`v` the velocities) and
/// returns the number of interacting pairs (each counted once) and their conservative
/// energy. Each pair is evaluated once (Newton's third law: +F on one, −F on the other),
/// by tasks over fixed ranges of cells that run in parallel and are summed in cell order
/// afterwards: deterministic and independent of the thread count. Random samples use
/// `key(seed, step, i, j, PAIR_STREAM)`.
#[allow(clippy::too_many_arguments)]
pub fn add_pair_forces(params: &DpdParams, x: &[Vec3], v: &[Vec3], f: &mut [Vec3], space: &Space, seed: u64, step: u64, dt: f64) -> PairStats {
    assert_eq!(x.len(), v.len());
    assert_eq!(x.len(), f.len());
    let kernel = PairKernel::new(params, dt);
    let cl = CellList::new(x, space, params.rc);
    let (xs, vs) = sorted_copies(&cl, space, x, v);
    let len = space.lengths();
    let cells = cl.start.len() - 1;
    // Cells per task: about PARALLEL_CHUNK particles (fixed by the set, not the threads).
    let per_task = (PARALLEL_CHUNK * cells).div_ceil(x.len().max(1)).clamp(1, cells);
    let sk = step_key(seed, step, PAIR_STREAM);
    let tasks: Vec<HalfStencilTask> = (0..cells.div_ceil(per_task))
        .into_par_iter()
        .map(|t| {
            let (c0, c1) = (t * per_task, ((t + 1) * per_task).min(cells));
            let (base, end) = (cl.start[c0], cl.start[c1]);
            let mut task = HalfStencilTask { base, own: vec![Vec3::zeros(); end - base], others: Vec::new(), stats: PairStats::default() };
            for c in c0..c1 {
                for k in cl.start[c]..cl.start[c + 1] {
                    let (xk, vk, i) = (xs[k], vs[k], cl.order[k]);
                    let mut fk = Vec3::zeros();
                    cl.for_each_forward(c, k, |l, shift, mi| {
                        let dx = separation(&xk, &xs[l], shift, mi, &len);
                        if dx.norm_squared() >= kernel.rc2 {
                            return;
                        }
                        let theta = unit_uniform(pair_key(sk, i, cl.order[l]), 0);
                        if let Some((fkl, e)) = kernel.force(&dx, &(vk - vs[l]), theta) {
                            fk += fkl;
                            task.stats.pairs += 1;
                            task.stats.energy += e;
                            if l < end {
                                task.own[l - base] -= fkl;
                            } else {
                                task.others.push((l, fkl));
                            }
                        }
                    });
                    task.own[k - base] += fk;
                }
            }
            task
        })
        .collect();
    let mut sorted = vec![Vec3::zeros(); x.len()];
    let mut stats = PairStats::default();
    for task in tasks {
        for (s, o) in sorted[task.base..].iter_mut().zip(&task.own) {
            *s += o;
        }
        for (l, fkl) in task.others {
            sorted[l] -= fkl;
        }
        stats.pairs += task.stats.pairs;
        stats.energy += task.stats.energy;
    }
    for (k, fk) in sorted.into_iter().enumerate() {
        f[cl.order[k]] += fk;
    }
    stats
}

/// What one task of [`add_pair_forces`] computed: the forces on its own particles (sorted
/// slots from `base`), the reactions on particles of later cells, and its pairs.
struct HalfStencilTask {
    base: usize,
    own: Vec<Vec3>,
    others: Vec<(usize, Vec3)>,
    stats: PairStats,
}

/// What a run of consecutive particles of set a gathers from set b: per particle its force,
/// its pairs' conservative energy and its number of pairs; every pair's (index in b, force
/// on a), in a's order and then the stencil's, in one buffer.
struct CrossChunk {
    per_a: Vec<(Vec3, f64, usize)>,
    on_b: Vec<(usize, Vec3)>,
}

/// Gathers onto every particle of set `xa` the forces from set `xb` (cell list of `xb`),
/// keeping each pair's force so that set b can receive the opposite one without a second
/// neighbour search. Chunks of [`PARALLEL_CHUNK`] particles of a, in a's order (fixed by the
/// set, not the threads). Particle i of a and j of b draw `pair_key(sk, i, offset_b + j)`.
#[allow(clippy::too_many_arguments)]
fn gather_cross(kernel: &PairKernel, xa: &[Vec3], va: &[Vec3], xb: &[Vec3], vb: &[Vec3], space: &Space, rc: f64, sk: u64, offset_b: usize) -> Vec<CrossChunk> {
    let cl = CellList::new(xb, space, rc);
    let (xs, vs) = sorted_copies(&cl, space, xb, vb);
    let len = space.lengths();
    (0..xa.len().div_ceil(PARALLEL_CHUNK))
        .into_par_iter()
        .map(|c| {
            let range = c * PARALLEL_CHUNK..((c + 1) * PARALLEL_CHUNK).min(xa.len());
            let mut chunk = CrossChunk { per_a: Vec::with_capacity(range.len()), on_b: Vec::new() };
            for i in range {
                let (xi, vi) = (space.wrap(xa[i]), va[i]);
                let (mut force, mut energy, first) = (Vec3::zeros(), 0.0, chunk.on_b.len());
                cl.for_each_in_stencil(cl.cell_index(&xa[i]), |l, shift, mi| {
                    let dx = separation(&xi, &xs[l], shift, mi, &len);
                    if dx.norm_squared() >= kernel.rc2 {
                        return;
                    }
                    let j = cl.order[l];
                    let theta = unit_uniform(pair_key(sk, i, offset_b + j), 0);
                    if let Some((fij, e)) = kernel.force(&dx, &(vi - vs[l]), theta) {
                        force += fij;
                        chunk.on_b.push((j, fij));
                        energy += e;
                    }
                });
                chunk.per_a.push((force, energy, chunk.on_b.len() - first));
            }
            chunk
        })
        .collect()
}

/// Adds the DPD forces between particle set a (`xa`, `va`, forces into `fa`) and set b
/// (`xb`, `vb`, forces into `fb`), e.g. cytosol particles vs membrane vertices; pairs within
/// a set are not included. Both sets receive their (equal and opposite) forces. Set-a
/// particle i and set-b particle j draw `key(seed, step, i, offset_b + j, CROSS_STREAM)`;
/// `offset_b` must be ≥ `xa.len()` so that keys never collide. The same `params` (a, γ,
/// r_c, k) apply to the cross pairs. Returns the pairs (each counted once) and energy.
#[allow(clippy::too_many_arguments)]
pub fn add_cross_forces(
    params: &DpdParams,
    xa: &[Vec3],
    va: &[Vec3],
    fa: &mut [Vec3],
    xb: &[Vec3],
    vb: &[Vec3],
    fb: &mut [Vec3],
    space: &Space,
    seed: u64,
    step: u64,
    dt: f64,
    offset_b: usize,
) -> PairStats {
    assert!(offset_b >= xa.len(), "offset_b must be >= xa.len() for distinct random keys");
    assert_eq!(xa.len(), va.len());
    assert_eq!(xa.len(), fa.len());
    assert_eq!(xb.len(), vb.len());
    assert_eq!(xb.len(), fb.len());
    let kernel = PairKernel::new(params, dt);
    // One neighbour search from set a; set b takes −F of each pair, in a's order then the
    // stencil's (deterministic, independent of the thread count).
    let chunks = gather_cross(&kernel, xa, va, xb, vb, space, params.rc, step_key(seed, step, CROSS_STREAM), offset_b);
    let mut stats = PairStats::default();
    let mut i = 0;
    for chunk in chunks {
        for (force, energy, pairs) in chunk.per_a {
            fa[i] += force;
            stats.pairs += pairs;
            stats.energy += energy;
            i += 1;
        }
        for (j, f) in chunk.on_b {
            fb[j] -= f;
        }
    }
    stats
}
