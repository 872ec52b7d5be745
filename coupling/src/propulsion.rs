//! The centroid's travel against the drive's periods: the phase-resolved displacement
//! metrics of `summary.json`'s `results.propulsion` (written by `rbc run` from
//! `cell_series.csv`) and of `rbc report`, computed in one place from the same file.
//!
//! Conventions (`docs/oscillatory.md`):
//! - displacements are from the first row of the series, Δx_c = x_c(t) − x_c(0), with the
//!   centroid unwrapped across the periodic section (the cell side writes it so);
//! - the paper's length scale L_s = 8 µm ([`LENGTH_SCALE_M`]) gives the `_ls` values;
//! - the plasma's mean displacement X_p(t) = ∫₀ᵗ U is the waveform's, exact
//!   ([`Waveform::displacement`]);
//! - the lateral offset is the distance of the centroid from the channel's axis
//!   (y, z) = (L_y/2, L_z/2).

use std::collections::BTreeMap;
use std::path::Path;

use fluid_proc::waveform::Waveform;
use serde::{Deserialize, Serialize};

/// The paper's length scale L_s (m): displacements are reported as Δx_c/L_s (line 361).
pub const LENGTH_SCALE_M: f64 = fluid_proc::waveform::PAPER_LENGTH_SCALE;

/// The centroid over time, as `cell_series.csv` (or the joined `series.csv`) holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// Sample times (s), increasing.
    pub t_s: Vec<f64>,
    /// The centroid at each time (m).
    pub centroid_m: Vec<[f64; 3]>,
}

impl Track {
    /// Reads the columns `t_s`, `centroid_x_m`, `centroid_y_m`, `centroid_z_m` (found by
    /// name) of a coupled run's series. An error names the missing column or the row and
    /// field that is not a finite number, or says that the times do not increase.
    ///
    /// A last line without its newline (a writer killed mid-row) is left out.
    pub fn parse(text: &str) -> Result<Self, String> {
        let [t_s, x, y, z]: [Vec<f64>; 4] =
            crate::series::read_columns(text, &["t_s", "centroid_x_m", "centroid_y_m", "centroid_z_m"])?.try_into().expect("four columns asked");
        if let Some(n) = t_s.windows(2).position(|w| w[1] <= w[0]) {
            return Err(format!("row {}: t_s = {} does not increase", n + 2, t_s[n + 1]));
        }
        let centroid_m = (0..t_s.len()).map(|i| [x[i], y[i], z[i]]).collect();
        Ok(Track { t_s, centroid_m })
    }

    /// The centroid at `t` (linear between samples); `None` outside the series.
    pub fn at(&self, t: f64) -> Option<[f64; 3]> {
        let (first, last) = (self.t_s[0], *self.t_s.last()?);
        if !(first..=last).contains(&t) {
            return None;
        }
        let k = self.t_s.partition_point(|&s| s <= t).clamp(1, self.t_s.len()) - 1;
        if k + 1 == self.t_s.len() {
            return Some(self.centroid_m[k]);
        }
        let w = (t - self.t_s[k]) / (self.t_s[k + 1] - self.t_s[k]);
        let (a, b) = (self.centroid_m[k], self.centroid_m[k + 1]);
        Some([0, 1, 2].map(|i| a[i] + w * (b[i] - a[i])))
    }

    /// The last sample's time (s).
    pub fn end_s(&self) -> f64 {
        *self.t_s.last().expect("a parsed track has a row")
    }

    /// Δ of the centroid from the first sample at `t` (m).
    fn displacement(&self, t: f64) -> Option<[f64; 3]> {
        let (a, b) = (self.centroid_m[0], self.at(t)?);
        Some([0, 1, 2].map(|i| b[i] - a[i]))
    }
}

/// The displacement at one named time of the drive.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhasePoint {
    /// The time (s).
    pub t_s: f64,
    /// t/T for a periodic drive.
    pub t_over_period: Option<f64>,
    /// (Δx_c, Δy_c, Δz_c) (m).
    pub displacement_m: [f64; 3],
    /// The same in L_s.
    pub displacement_ls: [f64; 3],
    /// X_p(t) = ∫₀ᵗ U (m) of a channel's waveform; `None` for the shear box.
    pub plasma_displacement_m: Option<f64>,
    /// The distance of the centroid from the channel's axis (m).
    pub lateral_offset_m: f64,
}

/// The phase-resolved travel of a run (`results.propulsion`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Propulsion {
    /// L_s (m) of the `_ls` values.
    pub length_scale_m: f64,
    /// T of a periodic waveform (s).
    pub period_s: Option<f64>,
    /// The series' last time (s).
    pub end_s: f64,
    /// The centroid at the first sample (m).
    pub start_m: [f64; 3],
    /// The channel's axis (y, z) the lateral offsets are measured from (m).
    pub axis_yz_m: [f64; 2],
    /// The displacements at `T/5` (the stepwise waveform's end of forward flow), `T`, `2T`,
    /// … up to the end of the series, and at `end` (the last sample); only `end` for an
    /// aperiodic drive. Keyed by those labels, so that a study metric can name one
    /// (`results.propulsion.at.2T.displacement_ls.0`).
    pub at: BTreeMap<String, PhasePoint>,
    /// x_c((n+1)T) − x_c(nT) (m) for n ≥ 1: the per-period step once the first period,
    /// which starts from rest, is over.
    pub per_period_step_m: Vec<f64>,
    /// The largest Δx_c (m) and when (s).
    pub peak_forward_m: f64,
    /// When the largest Δx_c was reached (s).
    pub peak_forward_at_s: f64,
    /// The largest distance from the axis (m).
    pub largest_lateral_offset_m: f64,
    /// When it was reached (s).
    pub largest_lateral_offset_at_s: f64,
    /// The largest |Δy_c| and |Δz_c| (m), with their signs.
    pub largest_lateral_displacement_m: [f64; 2],
}

/// The distance of `c` from the axis `axis` in (y, z).
fn lateral_offset(c: [f64; 3], axis: [f64; 2]) -> f64 {
    (c[1] - axis[0]).hypot(c[2] - axis[1])
}

/// Measures [`Propulsion`] of `track` driven by `waveform` (`None`: the shear box) in a
/// channel whose axis is at `axis_yz_m`, the run's step being `dt_s`.
///
/// A run of whole steps lasts within half a step of its duration (`scene::steps_for`), so
/// a time nT counts as reached when the series ends within half a step (and a millionth of
/// a period) of it; its point is then the last sample's.
pub fn measure(track: &Track, waveform: Option<&Waveform>, axis_yz_m: [f64; 2], dt_s: f64) -> Propulsion {
    let period_s = waveform.and_then(Waveform::period);
    let end_s = track.end_s();
    let slack = period_s.map_or(0.0, |p| 1e-6 * p + 0.5 * dt_s.max(0.0));
    // The whole periods reached (1, 2, …), each with its time nT.
    let periods: Vec<(u32, f64)> = match period_s {
        Some(p) => (1u32..).map(|n| (n, f64::from(n) * p)).take_while(|&(_, t)| t <= end_s + slack).collect(),
        None => Vec::new(),
    };
    let point = |t: f64| {
        let t = t.min(end_s);
        let d = track.displacement(t).expect("t within the series");
        PhasePoint {
            t_s: t,
            t_over_period: period_s.map(|p| t / p),
            displacement_m: d,
            displacement_ls: d.map(|x| x / LENGTH_SCALE_M),
            plasma_displacement_m: waveform.map(|w| w.displacement(t)),
            lateral_offset_m: lateral_offset(track.at(t).expect("t within the series"), axis_yz_m),
        }
    };
    let nt: Vec<(String, PhasePoint)> = periods.iter().map(|&(n, t)| (if n == 1 { "T".into() } else { format!("{n}T") }, point(t))).collect();
    // x_c((n+1)T) − x_c(nT) for n ≥ 1: consecutive whole periods after the first.
    let per_period_step_m = nt.windows(2).map(|w| w[1].1.displacement_m[0] - w[0].1.displacement_m[0]).collect();
    let mut at: BTreeMap<String, PhasePoint> = nt.into_iter().collect();
    if let Some(p) = period_s.filter(|p| 0.2 * p <= end_s + slack) {
        at.insert("T/5".into(), point(0.2 * p));
    }
    at.insert("end".into(), point(end_s));
    let start = track.centroid_m[0];
    let (mut peak, mut peak_at, mut lat, mut lat_at, mut dy, mut dz) = (f64::NEG_INFINITY, 0.0, 0.0, 0.0, 0.0_f64, 0.0_f64);
    for (&t, &c) in track.t_s.iter().zip(&track.centroid_m) {
        if c[0] - start[0] > peak {
            (peak, peak_at) = (c[0] - start[0], t);
        }
        let r = lateral_offset(c, axis_yz_m);
        if r > lat {
            (lat, lat_at) = (r, t);
        }
        if (c[1] - start[1]).abs() > dy.abs() {
            dy = c[1] - start[1];
        }
        if (c[2] - start[2]).abs() > dz.abs() {
            dz = c[2] - start[2];
        }
    }
    Propulsion {
        length_scale_m: LENGTH_SCALE_M,
        period_s,
        end_s,
        start_m: start,
        axis_yz_m,
        at,
        per_period_step_m,
        peak_forward_m: peak,
        peak_forward_at_s: peak_at,
        largest_lateral_offset_m: lat,
        largest_lateral_offset_at_s: lat_at,
        largest_lateral_displacement_m: [dy, dz],
    }
}

/// [`measure`] of the coupled run of `scene` (loaded from `scene_path`, against which a
/// waveform table is found) whose files are in `dir`: its `cell_series.csv`, the scene's
/// drive and the channel's axis (L_y/2, L_z/2), with the run's step `dt_s`; with the track
/// it read. An error says which file or key.
pub fn of_run(scene: &scene::Scene, scene_path: &Path, dir: &Path, dt_s: f64) -> Result<(Propulsion, Track), String> {
    let f = scene.fluid.as_ref().ok_or("the scene has no [fluid]")?;
    let drive = fluid_proc::scene_run::drive(scene, scene_path).map_err(|e| e.to_string())?;
    let path = dir.join("cell_series.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let track = Track::parse(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((measure(&track, drive.waveform(), [0.5 * f.width.si(), 0.5 * f.height.si()], dt_s), track))
}

/// The cell's steady speed ratio k: its mean axial speed over [`from_s`, end] of `track`
/// divided by the plasma's mean velocity over the same interval, from a run in constant
/// flow. `None` when the plasma does not move over the interval or it is empty.
pub fn steady_speed_ratio(track: &Track, waveform: &Waveform, from_s: f64) -> Option<f64> {
    let end = track.end_s();
    let (a, b) = (track.at(from_s)?, track.at(end)?);
    let xp = waveform.displacement(end) - waveform.displacement(from_s);
    (end > from_s && xp.abs() > 0.0).then(|| (b[0] - a[0]) / xp)
}

/// The shape-induced slip Δx_c(t) − k X_p(t) (m) at every sample of `track`, with k the
/// steady speed ratio measured in the same channel ([`steady_speed_ratio`]).
pub fn slip(track: &Track, waveform: &Waveform, k: f64) -> Vec<(f64, f64)> {
    let x0 = track.centroid_m[0][0];
    track.t_s.iter().zip(&track.centroid_m).map(|(&t, c)| (t, c[0] - x0 - k * waveform.displacement(t))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use fluid_proc::waveform::SinusoidalKind;

    /// A cell that moves exactly k times the plasma (x = x0 + k X_p(t)) and drifts
    /// sideways at a constant rate, sampled every `dt` over `end`.
    fn carried(w: &Waveform, k: f64, dt: f64, end: f64) -> Track {
        let n = (end / dt).round() as usize;
        let t_s: Vec<f64> = (0..=n).map(|i| i as f64 * dt).collect();
        let centroid_m = t_s.iter().map(|&t| [12e-6 + k * w.displacement(t), 6e-6 + 1e-5 * t, 5e-6 - 2e-5 * t]).collect();
        Track { t_s, centroid_m }
    }

    #[test]
    fn a_cell_carried_at_k_times_the_plasma_has_the_waveforms_displacements_and_no_slip() {
        let w = Waveform::sinusoidal(SinusoidalKind::I4, 1e-3).unwrap();
        let k = 1.7;
        let track = carried(&w, k, 1e-4, 0.1);
        let p = measure(&track, Some(&w), [6e-6, 5e-6], 1e-5);
        let labels: Vec<&str> = p.at.keys().map(String::as_str).collect();
        assert_eq!(labels, ["2T", "T", "T/5", "end"]);
        let net = w.net_displacement_per_period().unwrap();
        let at_t = &p.at["T"];
        // The samples fall on T and 2T, so the interpolation is exact up to rounding.
        assert!((at_t.displacement_m[0] - k * net).abs() < 1e-12, "{at_t:?}");
        assert!((at_t.displacement_ls[0] - k * net / LENGTH_SCALE_M).abs() < 1e-9);
        assert!((at_t.plasma_displacement_m.unwrap() - net).abs() < 1e-15);
        assert!((p.at["2T"].displacement_m[1] - 1e-6).abs() < 1e-15, "Δy_c at 2T = 1e-5 m/s × 0.1 s");
        assert_eq!(p.per_period_step_m.len(), 1);
        assert!((p.per_period_step_m[0] - k * net).abs() < 1e-12);
        // The largest forward excursion: the end of the first forward phase of the second
        // period (T + T_f), where X_p peaks.
        let t_f = SinusoidalKind::I4.phase_durations(0.05)[0];
        assert!((p.peak_forward_at_s - (0.05 + t_f)).abs() <= 1e-4 + 1e-12, "{}", p.peak_forward_at_s);
        assert!((p.largest_lateral_displacement_m[1] + 2e-6).abs() < 1e-15);
        let expected_offset = (1e-6_f64).hypot(2e-6);
        assert!((p.largest_lateral_offset_m - expected_offset).abs() < 1e-15);
        assert!((steady_speed_ratio(&track, &w, 0.0).unwrap() - k).abs() < 1e-9);
        assert!(slip(&track, &w, k).iter().all(|(_, s)| s.abs() < 1e-15));
    }

    #[test]
    fn a_run_stopped_early_reports_only_the_times_it_reached() {
        let w = Waveform::sinusoidal(SinusoidalKind::I1, 2e-3).unwrap();
        let track = carried(&w, 1.0, 1e-4, 0.037);
        let p = measure(&track, Some(&w), [6e-6, 5e-6], 1e-5);
        let labels: Vec<&str> = p.at.keys().map(String::as_str).collect();
        assert_eq!(labels, ["T/5", "end"]);
        assert!(p.per_period_step_m.is_empty());
        // Aperiodic: only the end.
        let c = Waveform::constant(1e-3, 0.0, 0.0).unwrap();
        let p = measure(&carried(&c, 1.0, 1e-4, 0.01), Some(&c), [6e-6, 5e-6], 1e-5);
        assert_eq!(p.at.len(), 1);
        assert!((p.at["end"].displacement_m[0] - 1e-5).abs() < 1e-12);
    }

    /// A run of whole steps that ends 0.4 steps short of 2T (`scene::steps_for` rounds to
    /// the nearest) still reports 2T and the per-period step, from its last sample; one
    /// that ends 0.6 steps short does not.
    #[test]
    fn a_run_within_half_a_step_of_2t_reports_2t() {
        let w = Waveform::sinusoidal(SinusoidalKind::I4, 1e-3).unwrap();
        let dt = 3e-5;
        for (short, reached) in [(0.4, true), (0.6, false)] {
            let end = 0.1 - short * dt;
            let mut track = carried(&w, 1.7, 1e-4, 0.0999);
            track.t_s.push(end);
            track.centroid_m.push([12e-6 + 1.7 * w.displacement(end), 6e-6 + 1e-5 * end, 5e-6 - 2e-5 * end]);
            let p = measure(&track, Some(&w), [6e-6, 5e-6], dt);
            assert_eq!(p.at.contains_key("2T"), reached, "{short} steps short");
            assert_eq!(p.per_period_step_m.len(), usize::from(reached));
            if reached {
                assert_eq!(p.at["2T"].t_s, end);
            }
        }
    }

    #[test]
    fn a_series_without_a_centroid_or_with_a_bad_row_is_refused_naming_it() {
        let e = Track::parse("t_s,centroid_x_m,centroid_y_m\n0,1,2\n").unwrap_err();
        assert!(e.contains("centroid_z_m"), "{e}");
        let e = Track::parse("t_s,centroid_x_m,centroid_y_m,centroid_z_m\n0,1,2,3\n1,NaN,2,3\n").unwrap_err();
        assert!(e.contains("row 2") && e.contains("centroid_x_m"), "{e}");
        let e = Track::parse("t_s,centroid_x_m,centroid_y_m,centroid_z_m\n0,1,2,3\n0,1,2,3\n").unwrap_err();
        assert!(e.contains("does not increase"), "{e}");
        // The last row cut short by a killed writer is left out.
        let t = Track::parse("t_s,centroid_x_m,centroid_y_m,centroid_z_m,extra\n0,1,2,3,9\n2,3,2,3,9\n4,5,").unwrap();
        assert_eq!(t.at(1.0), Some([2.0, 2.0, 3.0]));
        assert_eq!(t.at(2.5), None);
    }
}
