//! The coupled membrane's split step under thermal noise, with the plasma replaced by a known
//! mobility M and its noise √(2k_BT/Δt) M^½ ξ, less the volume flux (the plasma's
//! incompressibility). Two plasmas:
//! - a **point mobility**, M = μ I: no hydrodynamic interaction. μ I commutes with the
//!   membrane viscosity K, and a linear model of the split then samples k_BT exactly with
//!   both noises on (docs/notes/2026-12-23-split-noise-model.py). This isolates what the split
//!   itself does with a configuration-dependent K, the random edge directions and the local
//!   correction.
//! - a **Rotne–Prager plasma**, M the RPY tensor among the markers (radius a with the
//!   self-mobility μ), frozen at the rest shape: the long-range mobility of the cell-scale
//!   modes, without the immersed boundary and without the plasma's inertia. Under the
//!   coupled runs' split it heats and folds as the IB-coupled cell does; with the split's
//!   implicit mobility equal to M (the exact implicit step) it holds equipartition
//!   (docs/notes/2026-12-23-two-level-viscosity.md).
//!
//! The reference is independent of the coupling: the stand-alone DPD membrane of the same
//! model at rest, W = 4.121 ± 0.011 µm (docs/notes/2026-12-18-thermal-noise.md), and
//! equipartition of the membrane energy above its rest shape.
//!
//! Knobs for investigation (`-- --nocapture` prints W(t)): `POINT_NOISE` = `both`
//! (default), `membrane`, `plasma` or `none`; `POINT_SAFETY`, a factor on the plan's step
//! (default 1); `POINT_MOBILITY`, μ as a multiple of the split's local mobility m (default
//! 0.1: μ = m is beyond the explicit elastic limit of a point mobility, which has no
//! kernel to smooth the mesh-scale modes); `POINT_PATCHES`, `coupling.viscous_patches` of
//! the two-level step; `POINT_SPLIT=local`, the Rotne–Prager test under the coupled runs'
//! split instead of the exact implicit step.

use std::path::PathBuf;

use cell_proc::coupled::coarse_mobility::{rpy_tensor, CoarseMobility};
use cell_proc::coupled::{remove_volume_flux, CoupledMembrane};
use cell_proc::geometry::Vec3;
use nalgebra::{DMatrix, DVector};

use cell_proc::noise;
use coupling::observe::Observer;
use coupling::{derive, Derived};

/// The plasma of the harness.
enum Plasma {
    /// M = μ I.
    Point,
    /// M = RPY among the markers at the rest shape; `exact`: the split's implicit mobility
    /// is M itself (plus 1 % of μ locally) instead of the local m.
    RotnePrager { exact: bool },
}

/// What a run at rest measured after its first 2 ms.
struct AtRest {
    /// Mean membrane energy above the rest shape over (3N − 7)/2 k_BT.
    energy_ratio: f64,
    /// Mean and SD of the shortest principal length W (µm).
    width_um: (f64, f64),
    smallest_area: f64,
    worst_volume: f64,
}

/// The dense RPY mobility (m/(N s)) among the markers of `membrane`, radius a such that
/// the self-mobility is `mu_self`.
fn rpy_mobility(membrane: &CoupledMembrane, mu_plasma: f64, mu_self: f64) -> DMatrix<f64> {
    let x: Vec<Vec3> = membrane.positions_m().into_iter().map(Vec3::from).collect();
    let a = 1.0 / (6.0 * std::f64::consts::PI * mu_plasma * mu_self);
    let n = x.len();
    let mut m = DMatrix::<f64>::zeros(3 * n, 3 * n);
    for i in 0..n {
        for j in 0..n {
            let b = rpy_tensor(&(x[i] - x[j]), a) / mu_plasma;
            m.view_mut((3 * i, 3 * j), (3, 3)).copy_from(&b);
        }
    }
    println!("RPY among {n} markers, a = {a:.3e} m");
    m
}

/// The harness scene's membrane at rest for 10 ms under `plasma`, the noises of
/// `POINT_NOISE` (default both), printing W(t).
fn membrane_at_rest(plasma: Plasma) -> AtRest {
    let which = std::env::var("POINT_NOISE").unwrap_or_else(|_| "both".into());
    let safety: f64 = std::env::var("POINT_SAFETY").ok().and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let factor: f64 = std::env::var("POINT_MOBILITY").ok().and_then(|s| s.parse().ok()).unwrap_or(0.1);
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs/coupled/rbc-periodic-channel1-U3.toml");
    let membrane_noise = if which == "both" || which == "membrane" { "membrane" } else { "off" };
    let mut overrides = vec!["fluid.inflow.velocity=0 m/s".to_string(), format!("coupling.thermal_noise={membrane_noise}")];
    if let Ok(p) = std::env::var("POINT_PATCHES") {
        overrides.push(format!("coupling.viscous_patches={p}"));
    }
    let scene = scene::load_scene(&path, &overrides).unwrap();
    let Derived { plan, mut membrane } = derive(&scene, &path).unwrap();
    let dt = plan.dt_s * safety;
    membrane.set_step_s(dt);
    let mu = plan.viscous_mobility_m_per_n_s * factor;
    let kt = scene::units::BOLTZMANN * scene.cell.as_ref().unwrap().temperature.si();
    let plasma_noise = which == "both" || which == "plasma";
    // M and its Cholesky factor L (L Lᵀ = M) for the RPY plasma.
    let dense = match plasma {
        Plasma::Point => None,
        Plasma::RotnePrager { exact } => {
            let m = rpy_mobility(&membrane, scene.fluid.as_ref().unwrap().viscosity.si(), mu);
            if exact {
                let units = membrane.solver().model.units;
                let to_model = units.force_n * units.time_s / units.length_m;
                membrane.set_coarse_mobility(CoarseMobility::frozen(&m * to_model, 0.01 * mu * to_model)).unwrap();
            }
            let l = m.clone().cholesky().expect("RPY is SPD").l();
            Some((m, l))
        }
    };
    let mut observer = Observer::new(&scene, &membrane);
    let steps = (10e-3 / dt).round() as u64;
    let every = steps / 50;
    println!("noise {which}, dt = {dt:.3e} s, mu = {mu:.3e} m/(N s) ({factor} m), {steps} steps");
    let (mut widths, mut smallest_area, mut worst_volume) = (Vec::new(), f64::INFINITY, 0.0f64);
    // The membrane energy above its rest value (the first evaluation, at the rest shape).
    let (mut rest_energy, mut energy_sum, mut energy_samples) = (None, 0.0, 0usize);
    for step in 0..steps {
        let (f, energy) = membrane.forces_n();
        let rest = *rest_energy.get_or_insert(energy);
        if step as f64 * dt >= 2e-3 {
            energy_sum += energy - rest;
            energy_samples += 1;
        }
        let xi: Vec<[f64; 3]> = (0..f.len())
            .map(|i| {
                let key = noise::key(scene.run_spec().seed, step, i, 0, 0x504F_494E);
                std::array::from_fn(|c| if plasma_noise { noise::gaussian(key, c as u64) } else { 0.0 })
            })
            .collect();
        let amplitude = (2.0 * kt / dt).sqrt();
        let mut v: Vec<Vec3> = match &dense {
            None => f.iter().zip(&xi).map(|(f, xi)| Vec3::from(std::array::from_fn(|c| mu * f[c] + amplitude * mu.sqrt() * xi[c]))).collect(),
            Some((m, l)) => {
                let flat = |v: &[[f64; 3]]| DVector::from_iterator(3 * v.len(), v.iter().flat_map(|a| a.iter().copied()));
                let u = m * flat(&f) + amplitude * (l * flat(&xi));
                (0..f.len()).map(|i| Vec3::new(u[3 * i], u[3 * i + 1], u[3 * i + 2])).collect()
            }
        };
        let x: Vec<Vec3> = membrane.positions_m().into_iter().map(Vec3::from).collect();
        remove_volume_flux(&x, membrane.triangles(), &vec![Vec3::zeros(); v.len()], &mut v);
        let u: Vec<[f64; 3]> = v.into_iter().map(Into::into).collect();
        membrane.advance(&u, dt).unwrap_or_else(|e| panic!("unstable at {:.2} ms: {e}", step as f64 * dt * 1e3));
        if (step + 1) % every == 0 {
            let t = (step + 1) as f64 * dt;
            let s = observer.sample(t, &membrane);
            let v = membrane.summary();
            if t >= 2e-3 {
                widths.push(s.lengths_m[2] * 1e6);
            }
            smallest_area = smallest_area.min(s.element.min_area_ratio);
            worst_volume = worst_volume.max(v.volume_rel_err.abs());
            if (step + 1) % (5 * every) == 0 {
                println!(
                    "t = {:5.2} ms: W {:.3} µm, L {:.3}, B {:.3}, A/A0 min {:.3} max {:.3}, l/l0 min {:.3}, volume {:+.1e}",
                    t * 1e3,
                    s.lengths_m[2] * 1e6,
                    s.lengths_m[0] * 1e6,
                    s.lengths_m[1] * 1e6,
                    s.element.min_area_ratio,
                    s.element.max_area_ratio,
                    s.element.min_edge_ratio,
                    v.volume_rel_err
                );
            }
        }
    }
    let n = widths.len() as f64;
    let mean = widths.iter().sum::<f64>() / n;
    let sd = (widths.iter().map(|w| (w - mean).powi(2)).sum::<f64>() / n).sqrt();
    let equipartition = (3.0 * membrane.marker_count() as f64 - 7.0) / 2.0;
    let energy_kt = energy_sum / energy_samples as f64 / kt;
    println!("energy above rest after 2 ms: {energy_kt:.1} k_BT against (3N − 7)/2 = {equipartition:.1}: {:.3}", energy_kt / equipartition);
    println!("W after 2 ms: {mean:.3} ± {sd:.3} µm (canonical 4.121 ± 0.011); smallest A/A0 {smallest_area:.3}; |ΔV/V0| ≤ {worst_volume:.1e}");
    AtRest { energy_ratio: energy_kt / equipartition, width_um: (mean, sd), smallest_area, worst_volume }
}

/// Equipartition within 10 %, W within 0.03 µm of the canonical 4.121 µm, no triangle
/// below 0.9 of its area, the volume to 1e-3.
fn assert_at_equilibrium(r: &AtRest) {
    assert!((r.energy_ratio - 1.0).abs() < 0.1, "energy {:.3} × equipartition: the split heats or cools the membrane", r.energy_ratio);
    assert!((r.width_um.0 - 4.121).abs() < 0.03, "W {:.3} µm: the split heats the membrane's shape", r.width_um.0);
    assert!(r.smallest_area > 0.9, "a triangle fell to {:.3} of its area", r.smallest_area);
    assert!(r.worst_volume < 1e-3, "volume error {:.1e}", r.worst_volume);
}

/// With both noises and a point mobility the membrane at rest stays at equilibrium over
/// 10 ms. After 2 ms its mean energy above the rest shape is equipartition within 10 %,
/// (3N − 7)/2 k_BT for N markers less the rigid motions and the volume mode the velocity may
/// not carry (measured 1.05; with the point noise alone 0.41, the membrane noise alone 0.63,
/// none 0: each source alone is cold, as the linear model says). Its mean W is within
/// 0.03 µm of the canonical 4.121 µm (the IB-coupled cell under the same split and noises
/// heats to 4.25 ± 0.12 µm and folds at 9.3 ms), no triangle falls below 0.9 of its area,
/// and the volume holds to 1e-3.
#[test]
fn a_membrane_at_rest_under_a_point_mobility_with_both_noises_holds_equipartition() {
    assert_at_equilibrium(&membrane_at_rest(Plasma::Point));
}

/// The Rotne–Prager plasma with the split's implicit mobility equal to the plasma's (the
/// exact implicit membrane viscosity), both noises, 10 ms at rest: the same equilibrium
/// checks as the point mobility's. Measured: energy 0.959 × equipartition, W 4.129 ± 0.006
/// µm, smallest A/A0 0.956. Under the coupled runs' split (local m; `membrane_at_rest` with
/// `exact: false`) the same membrane heats to W 4.68 µm and folds at 8.6 ms; with
/// `POINT_PATCHES=64` or `125` (the two-level step) it stays `ok` but runs hot, 2.40 and
/// 2.06 × equipartition (`POINT_SPLIT=local` runs that split here, which then fails).
/// Ignored: ≈ 10 min (a dense 1 500 × 1 500 mobility in every CG iteration);
/// `cargo test --release -p coupling --test point_mobility_noise -- --ignored --nocapture`.
#[test]
#[ignore]
fn a_membrane_under_a_rotne_prager_plasma_holds_equipartition_with_the_exact_implicit_step() {
    let exact = std::env::var("POINT_SPLIT").map_or(true, |s| s != "local");
    assert_at_equilibrium(&membrane_at_rest(Plasma::RotnePrager { exact }));
}
