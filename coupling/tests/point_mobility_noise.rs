//! The coupled membrane's split step under thermal noise, with the plasma replaced by a point
//! mobility: U = μ F + √(2k_BT μ/Δt) ξ per marker, less its volume flux (the plasma's
//! incompressibility), with no hydrodynamic interaction. μ I commutes with the membrane
//! viscosity K, and a linear model of the split then samples k_BT exactly with both noises
//! on (docs/notes/2026-12-23-split-noise-model.py). So this isolates what the split itself
//! does with a configuration-dependent K, the random edge directions and the local
//! correction, from what the immersed boundary's mobility adds.
//!
//! The reference is independent of the coupling: the stand-alone DPD membrane of the same
//! model at rest, W = 4.121 ± 0.011 µm (docs/notes/2026-12-18-thermal-noise.md).
//!
//! Knobs for investigation (`-- --nocapture` prints W(t)): `POINT_NOISE` = `both`
//! (default), `membrane`, `plasma` or `none`; `POINT_SAFETY`, a factor on the plan's step
//! (default 1); `POINT_MOBILITY`, μ as a multiple of the split's local mobility m (default
//! 0.1: μ = m is beyond the explicit elastic limit of a point mobility, which has no
//! kernel to smooth the mesh-scale modes).

use std::path::PathBuf;

use cell_proc::coupled::remove_volume_flux;
use cell_proc::geometry::Vec3;

use cell_proc::noise;
use coupling::observe::Observer;
use coupling::{derive, Derived};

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
    let which = std::env::var("POINT_NOISE").unwrap_or_else(|_| "both".into());
    let safety: f64 = std::env::var("POINT_SAFETY").ok().and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let factor: f64 = std::env::var("POINT_MOBILITY").ok().and_then(|s| s.parse().ok()).unwrap_or(0.1);
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs/coupled/rbc-periodic-channel1-U3.toml");
    let membrane_noise = if which == "both" || which == "membrane" { "membrane" } else { "off" };
    let overrides = vec!["fluid.inflow.velocity=0 m/s".to_string(), format!("coupling.thermal_noise={membrane_noise}")];
    let scene = scene::load_scene(&path, &overrides).unwrap();
    let Derived { plan, mut membrane } = derive(&scene).unwrap();
    let dt = plan.dt_s * safety;
    membrane.set_step_s(dt);
    let mu = plan.viscous_mobility_m_per_n_s * factor;
    let kt = scene::units::BOLTZMANN * scene.cell.as_ref().unwrap().temperature.si();
    let amplitude = if which == "both" || which == "plasma" { (2.0 * kt * mu / dt).sqrt() } else { 0.0 };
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
        let u: Vec<[f64; 3]> = f
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let key = noise::key(scene.run_spec().seed, step, i, 0, 0x504F_494E);
                std::array::from_fn(|c| mu * f[c] + amplitude * noise::gaussian(key, c as u64))
            })
            .collect();
        let x: Vec<Vec3> = membrane.positions_m().into_iter().map(Vec3::from).collect();
        let mut v: Vec<Vec3> = u.iter().map(|u| Vec3::from(*u)).collect();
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
    assert!((energy_kt / equipartition - 1.0).abs() < 0.1, "energy {energy_kt:.1} k_BT against {equipartition:.1}: the split heats or cools the membrane");
    assert!((mean - 4.121).abs() < 0.03, "W {mean:.3} µm: the split heats the membrane's shape");
    assert!(smallest_area > 0.9, "a triangle fell to {smallest_area:.3} of its area");
    assert!(worst_volume < 1e-3, "volume error {worst_volume:.1e}");
}
