//! A periodic DPD fluid box, the Groot–Warren modified velocity-Verlet integrator and the
//! reverse-Poiseuille viscosity measurement.

use super::{add_pair_forces, DpdParams, PairStats, Space};
use crate::geometry::Vec3;
use crate::noise::{gaussian, key, uniform};

/// Stream tag of the initial-condition draws.
const INIT_STREAM: u64 = 0x0D9D_1001;

/// Body force per particle as a function of position.
pub type BodyForce = Box<dyn Fn(&Vec3) -> Vec3 + Send + Sync>;

/// DPD particles in a fully periodic box, advanced with the Groot–Warren modified
/// velocity-Verlet scheme:
/// x(t+dt) = x + dt v + ½dt² f/m; ṽ = v + λ dt f/m; f(t+dt) = F(x(t+dt), ṽ);
/// v(t+dt) = v + ½dt (f + f(t+dt))/m. λ = 0.5 is plain velocity-Verlet.
pub struct DpdBox {
    /// Pair-interaction parameters.
    pub params: DpdParams,
    /// The periodic box.
    pub space: Space,
    /// Positions (wrapped into the box).
    pub x: Vec<Vec3>,
    /// Velocities.
    pub v: Vec<Vec3>,
    /// Forces at the current positions (pair + body), valid after the first step.
    pub f: Vec<Vec3>,
    /// Seed of the random pair forces.
    pub seed: u64,
    /// Number of steps taken (also the counter of the random stream).
    pub step_count: u64,
    /// Pair statistics of the last force evaluation.
    pub last_stats: PairStats,
    body_force: Option<BodyForce>,
    force_dt: Option<f64>,
}

impl DpdBox {
    /// Box of edge lengths `box_size` with round(density·V) particles at uniformly random
    /// positions and Maxwell velocities at k_BT, net momentum removed exactly.
    pub fn new(params: DpdParams, box_size: Vec3, density: f64, seed: u64) -> Self {
        let space = Space::periodic_box(box_size);
        let n = (density * space.volume()).round() as usize;
        let sv = (params.kbt / params.mass).sqrt();
        let mut x = Vec::with_capacity(n);
        let mut v = Vec::with_capacity(n);
        for i in 0..n {
            let kx = key(seed, u64::MAX, i, i, INIT_STREAM);
            x.push(Vec3::new(uniform(kx, 0) * box_size.x, uniform(kx, 1) * box_size.y, uniform(kx, 2) * box_size.z));
            v.push(Vec3::new(gaussian(kx, 2), gaussian(kx, 3), gaussian(kx, 4)) * sv);
        }
        let mean = crate::geometry::centroid(&v);
        for vi in &mut v {
            *vi -= mean;
        }
        DpdBox { params, space, f: vec![Vec3::zeros(); n], x, v, seed, step_count: 0, last_stats: PairStats::default(), body_force: None, force_dt: None }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True if the box holds no particle.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Sets (or clears) the body force per particle, a function of position.
    pub fn set_body_force(&mut self, body: Option<BodyForce>) {
        self.body_force = body;
        self.force_dt = None;
    }

    /// Total force at positions `x` with velocities `v` for random-stream step `step`.
    fn compute_forces(&mut self, v: &[Vec3], step: u64, dt: f64) -> Vec<Vec3> {
        let mut f = vec![Vec3::zeros(); self.x.len()];
        self.last_stats = add_pair_forces(&self.params, &self.x, v, &mut f, &self.space, self.seed, step, dt);
        if let Some(b) = &self.body_force {
            for (fi, xi) in f.iter_mut().zip(&self.x) {
                *fi += b(xi);
            }
        }
        f
    }

    /// One modified velocity-Verlet step of length `dt` with parameter `lambda`.
    pub fn step(&mut self, dt: f64, lambda: f64) {
        if self.force_dt != Some(dt) {
            let v = self.v.clone();
            self.f = self.compute_forces(&v, self.step_count, dt);
            self.force_dt = Some(dt);
        }
        let im = 1.0 / self.params.mass;
        let mut vt = Vec::with_capacity(self.x.len());
        for i in 0..self.x.len() {
            let a = self.f[i] * im;
            self.x[i] = self.space.wrap(self.x[i] + self.v[i] * dt + a * (0.5 * dt * dt));
            vt.push(self.v[i] + a * (lambda * dt));
        }
        self.step_count += 1;
        let f_new = self.compute_forces(&vt, self.step_count, dt);
        for ((v, f0), f1) in self.v.iter_mut().zip(&self.f).zip(&f_new) {
            *v += (f0 + f1) * (0.5 * dt * im);
        }
        self.f = f_new;
    }

    /// Kinetic temperature m⟨|v − v̄|²⟩/3 (the box starts with zero net momentum and keeps it).
    pub fn kinetic_temperature(&self) -> f64 {
        super::kinetic_temperature(&self.v, self.params.mass)
    }

    /// Total momentum m Σ v.
    pub fn momentum(&self) -> Vec3 {
        self.v.iter().fold(Vec3::zeros(), |a, v| a + v) * self.params.mass
    }
}

/// Set-up of a reverse-Poiseuille viscosity measurement: body force +g x̂ per particle for
/// z in the upper half of the periodic box, −g x̂ in the lower half.
#[derive(Clone, Debug)]
pub struct ReversePoiseuille {
    /// Box edge lengths (z is the gradient direction).
    pub box_size: Vec3,
    /// Number density n.
    pub density: f64,
    /// Body force per particle g.
    pub g: f64,
    /// Time step.
    pub dt: f64,
    /// Velocity-Verlet λ.
    pub lambda: f64,
    /// Steps discarded before sampling.
    pub equilibration_steps: usize,
    /// Sampled steps.
    pub production_steps: usize,
    /// Number of z bins (even, so no bin straddles the mid-plane).
    pub bins: usize,
    /// Number of blocks for the standard error.
    pub blocks: usize,
    /// Random seed.
    pub seed: u64,
}

/// Result of [`measure_viscosity_reverse_poiseuille`].
#[derive(Clone, Debug)]
pub struct ViscosityMeasurement {
    /// Fitted dynamic viscosity μ.
    pub viscosity: f64,
    /// Standard error of μ from block averages.
    pub std_error: f64,
    /// Kinetic-theory value [`DpdParams::viscosity`] at the measured density.
    pub theory: f64,
    /// Mean kinetic temperature over production (flow included).
    pub temperature: f64,
    /// Largest |u_x| of the fitted profile.
    pub peak_velocity: f64,
    /// (bin centre z, mean u_x) over the whole production.
    pub profile: Vec<(f64, f64)>,
    /// Number of particles.
    pub particles: usize,
}

/// Mean over [za, zb] of φ(z) = (z − z0)(z1 − z).
fn parabola_bin_mean(za: f64, zb: f64, z0: f64, z1: f64) -> f64 {
    let prim = |z: f64| -z * z * z / 3.0 + (z0 + z1) * z * z / 2.0 - z0 * z1 * z;
    (prim(zb) - prim(za)) / (zb - za)
}

/// Measures μ by reverse Poiseuille flow. The steady profile is
/// u_x(z) = ±(n m g / 2μ)(z − z0)(z1 − z) in each half [z0, z1] (+ upper, − lower);
/// the amplitude A = n m g/(2μ) is the least-squares fit of the bin-averaged profile
/// (bin means of the parabola, not centre values) over both halves.
pub fn measure_viscosity_reverse_poiseuille(params: &DpdParams, setup: &ReversePoiseuille) -> ViscosityMeasurement {
    let mut bx = DpdBox::new(params.clone(), setup.box_size, setup.density, setup.seed);
    let lz = setup.box_size.z;
    let half = 0.5 * lz;
    let g = setup.g;
    bx.set_body_force(Some(Box::new(move |p: &Vec3| Vec3::new(if p.z >= half { g } else { -g }, 0.0, 0.0))));
    for _ in 0..setup.equilibration_steps {
        bx.step(setup.dt, setup.lambda);
    }
    let nb = setup.bins.max(2) & !1;
    let w = lz / nb as f64;
    // Bin-averaged model profile φ_b (sign included).
    let phi: Vec<f64> = (0..nb)
        .map(|b| {
            let (za, zb) = (b as f64 * w, (b + 1) as f64 * w);
            if za >= half - 1e-12 {
                parabola_bin_mean(za, zb, half, lz)
            } else {
                -parabola_bin_mean(za, zb, 0.0, half)
            }
        })
        .collect();
    let phi2: f64 = phi.iter().map(|p| p * p).sum();
    let fit = |sum: &[f64], cnt: &[f64]| -> f64 {
        let mut s = 0.0;
        for b in 0..nb {
            if cnt[b] > 0.0 {
                s += phi[b] * sum[b] / cnt[b];
            }
        }
        s / phi2
    };
    let n = bx.len() as f64 / bx.space.volume();
    let rho = n * params.mass;
    let blocks = setup.blocks.max(2);
    let per_block = (setup.production_steps / blocks).max(1);
    let mut tot_sum = vec![0.0; nb];
    let mut tot_cnt = vec![0.0; nb];
    let mut block_mu = Vec::with_capacity(blocks);
    let mut temp = 0.0;
    for _ in 0..blocks {
        let mut sum = vec![0.0; nb];
        let mut cnt = vec![0.0; nb];
        for _ in 0..per_block {
            bx.step(setup.dt, setup.lambda);
            temp += bx.kinetic_temperature();
            for (x, v) in bx.x.iter().zip(&bx.v) {
                let b = ((x.z / w) as usize).min(nb - 1);
                sum[b] += v.x;
                cnt[b] += 1.0;
            }
        }
        block_mu.push(rho * g / (2.0 * fit(&sum, &cnt)));
        for b in 0..nb {
            tot_sum[b] += sum[b];
            tot_cnt[b] += cnt[b];
        }
    }
    let amp = fit(&tot_sum, &tot_cnt);
    let mean_mu: f64 = block_mu.iter().sum::<f64>() / blocks as f64;
    let var: f64 = block_mu.iter().map(|m| (m - mean_mu).powi(2)).sum::<f64>() / (blocks - 1) as f64;
    ViscosityMeasurement {
        viscosity: rho * g / (2.0 * amp),
        std_error: (var / blocks as f64).sqrt(),
        theory: params.viscosity(n),
        temperature: temp / (blocks * per_block) as f64,
        peak_velocity: amp * lz * lz / 16.0,
        profile: (0..nb).map(|b| ((b as f64 + 0.5) * w, tot_sum[b] / tot_cnt[b].max(1.0))).collect(),
        particles: bx.len(),
    }
}
