//! `rbc converge SCENE --ladder KEY=V1,V2,... --out DIR`: a resolution ladder run as a study
//! (`crate::study`: each rung a case `rung-N`, resumable), and its work–precision table.
//! Each rung's quantities are read from its `summary.json`; a quantity's error is either
//! the value itself when it already is an error against a reference (`--error`, e.g. the
//! stretch's RMS against Mills) or its distance to the finest rung (`--quantity`); with
//! three rungs or more the observed order between successive rungs and the Richardson
//! estimate of the converged value are given. `DIR/work_precision.csv` (for `rbc plot`),
//! `DIR/work_precision.md`, and one line naming the cheapest rung within `--tolerance`.

use std::path::Path;

use crate::study::{Case, Study};

/// A quantity of the ladder: its dotted path into `summary.json` (numeric segments index
/// arrays: `results.cell-proc.final_centroid_m.0`) and what its error is measured against.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantity {
    /// The path.
    pub path: String,
    /// The value is an error against an independent reference (not against the finest rung).
    pub is_error: bool,
    /// The path of a reference value in the same summary (an analytic solution the run
    /// reports, e.g. the duct series' pressure drop): the error is |value − reference|.
    pub reference: Option<String>,
}

impl Quantity {
    /// A quantity measured against the finest rung (`PATH`) or against a reference value of
    /// the same summary (`PATH:REFERENCE_PATH`).
    pub fn parse(arg: &str) -> Quantity {
        match arg.split_once(':') {
            Some((p, r)) => Quantity { path: p.into(), is_error: false, reference: Some(r.into()) },
            None => Quantity { path: arg.into(), is_error: false, reference: None },
        }
    }

    /// Whether the error is against something independent of the ladder (its order can be
    /// taken from two rungs).
    fn has_reference(&self) -> bool {
        self.is_error || self.reference.is_some()
    }
}

/// The default quantities of a scene kind: the stretch's RMS against Mills et al. (2004);
/// a periodic channel at constant inflow: its pressure drop against the duct series; other
/// fluid-only runs: the pressure drop against the finest rung; a coupled run: its final
/// centroid x against the finest rung.
pub fn default_quantities(scene: &scene::Scene) -> Vec<Quantity> {
    let q = |path: &str, is_error: bool, reference: Option<&str>| Quantity { path: path.into(), is_error, reference: reference.map(String::from) };
    if scene.stretch.is_some() {
        vec![q("results.cell-proc.mills.rms_um", true, None)]
    } else if scene.coupling.is_some() {
        vec![q("results.cell-proc.final_centroid_m.0", false, None)]
    } else if let Some(f) = &scene.fluid {
        let duct = f.backend == scene::FluidBackend::PeriodicChannel && f.inflow.as_ref().is_some_and(|i| i.kind == scene::InflowKind::Constant);
        vec![q("results.fluid-proc.final_pressure_drop_pa", false, duct.then_some("results.fluid-proc.duct_series_pressure_drop_pa"))]
    } else {
        vec![q("results.cell-proc.final_volume_rel_err", true, None)]
    }
}

/// The default ladder of a scene kind (documented in docs/studies.md): the stretch over
/// Nv = 500, 1000, 3000; a coupled run over the coupled step (`coupling.safety` S, S/2,
/// S/4 with `coupling.strain_per_step` ε, ε/2, ε/4: the step rule's two factors together);
/// a fluid-only run over the grid (the cross-section halved and doubled for the periodic
/// channel, whose developed flow does not depend on x; every direction for the
/// others).
pub fn default_ladder(scene: &scene::Scene) -> Result<Vec<(String, Vec<String>)>, String> {
    if scene.stretch.is_some() {
        return Ok(vec![("cell.vertices".into(), ["500", "1000", "3000"].map(String::from).to_vec())]);
    }
    if let Some(cp) = &scene.coupling {
        // Both of the step rule's factors together, so the rungs halve Δt whichever binds.
        let s = cp.safety.unwrap_or(coupling::plan::DEFAULT_SAFETY);
        let e = cp.strain_per_step.unwrap_or(coupling::plan::DEFAULT_STRAIN_PER_STEP);
        let halved = |x: f64| [x, x / 2.0, x / 4.0].map(|x| format!("{x}")).to_vec();
        return Ok(vec![("coupling.safety".into(), halved(s)), ("coupling.strain_per_step".into(), halved(e))]);
    }
    let Some(f) = &scene.fluid else { return Err("this scene has no default ladder: give --ladder".into()) };
    let [nx, ny, nz] = f.cells;
    let along = f.backend != scene::FluidBackend::PeriodicChannel;
    let grid = |num: usize, den: usize| -> String {
        let g = |n: usize| (n * num / den).max(2);
        format!("[{}, {}, {}]", if along { g(nx) } else { nx }, g(ny), g(nz))
    };
    Ok(vec![("fluid.cells".into(), vec![grid(1, 2), grid(1, 1), grid(2, 1)])])
}

/// Splits `KEY=V1,V2,...` at the commas outside brackets and quotes (`fluid.cells=[8, 24,
/// 20],[8, 48, 40]` is two values).
pub fn parse_ladder(arg: &str) -> Result<(String, Vec<String>), String> {
    let (key, values) = arg.split_once('=').ok_or_else(|| format!("--ladder {arg}: expected KEY=V1,V2,..."))?;
    let (mut out, mut cur, mut depth, mut quoted) = (Vec::new(), String::new(), 0i32, false);
    for ch in values.chars() {
        match ch {
            '"' => quoted = !quoted,
            '[' if !quoted => depth += 1,
            ']' if !quoted => depth -= 1,
            ',' if depth == 0 && !quoted => {
                out.push(std::mem::take(&mut cur).trim().to_string());
                continue;
            }
            _ => {}
        }
        cur.push(ch);
    }
    out.push(cur.trim().to_string());
    if key.trim().is_empty() || out.len() < 2 || out.iter().any(|v| v.is_empty()) {
        return Err(format!("--ladder {arg}: a key and at least two values, e.g. fluid.cells=[8, 24, 20],[8, 48, 40]"));
    }
    Ok((key.trim().to_string(), out))
}

/// The study of a ladder: rung i sets the i-th value of every ladder (all as long).
pub fn ladder_study(scene_path: &Path, ladders: &[(String, Vec<String>)], overrides: &[String]) -> Result<Study, String> {
    let n = ladders.first().map_or(0, |l| l.1.len());
    if ladders.iter().any(|l| l.1.len() != n) {
        return Err(format!("every --ladder needs as many values; they have {:?}", ladders.iter().map(|l| l.1.len()).collect::<Vec<_>>()));
    }
    let scene = std::fs::canonicalize(scene_path).map_err(|e| format!("{}: {e}", scene_path.display()))?;
    let mut cases = Vec::new();
    for i in 0..n {
        let values: Vec<(String, String)> = ladders.iter().map(|(k, v)| (k.clone(), v[i].clone())).collect();
        let mut o = overrides.to_vec();
        o.extend(values.iter().map(|(k, v)| format!("{k}={v}")));
        scene::load_scene(&scene, &o).map_err(|e| format!("rung {i}: {e}"))?;
        cases.push(Case { name: format!("rung-{i}"), values, overrides: o });
    }
    Ok(Study { path: scene.clone(), scene, cases, metrics: Vec::new(), keys: ladders.iter().map(|l| l.0.clone()).collect(), sets: Vec::new() })
}

/// A number of a summary at a dotted path (numeric segments index arrays).
pub fn number_at(summary: &serde_json::Value, path: &str) -> Option<f64> {
    let mut v = summary;
    for part in path.split('.') {
        v = match part.parse::<usize>() {
            Ok(i) if v.is_array() => v.get(i)?,
            _ => v.get(part)?,
        };
    }
    v.as_f64()
}

/// The refinement ratio (≥ 1) between two ladder values: for arrays (`[4, 12, 10]` →
/// `[4, 24, 20]`) the largest ratio of their entries (the refined directions: 2 here, not
/// the mean over a direction that is kept), for a quantity with a unit or a plain number the
/// ratio of the two (in SI). `None` when either cannot be read or they are equal.
pub fn refinement_ratio(a: &str, b: &str) -> Option<f64> {
    let numbers = |v: &str| -> Option<Vec<f64>> {
        let v = v.trim();
        if let Some(inner) = v.strip_prefix('[').and_then(|s| s.strip_suffix(']')) {
            return inner.split(',').map(|x| x.trim().parse().ok()).collect();
        }
        if let Ok(x) = v.parse::<f64>() {
            return Some(vec![x]);
        }
        let (x, unit) = scene::units::split_value(v).ok()?;
        let (factor, _) = scene::units::parse_unit(unit.trim()).ok()?;
        Some(vec![x * factor])
    };
    let (xa, xb) = (numbers(a)?, numbers(b)?);
    if xa.len() != xb.len() || xa.iter().chain(&xb).any(|x| *x <= 0.0) {
        return None;
    }
    let r = xa.iter().zip(&xb).map(|(p, q)| (p / q).max(q / p)).fold(1.0, f64::max);
    (r > 1.0).then_some(r)
}

/// One rung of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct Rung {
    /// `rung-N`.
    pub name: String,
    /// The ladder values.
    pub values: Vec<String>,
    /// The run's status.
    pub status: String,
    /// Wall time (s) and steps.
    pub wall_time_s: f64,
    /// Steps.
    pub steps: u64,
    /// Each quantity's value.
    pub values_q: Vec<Option<f64>>,
    /// Each quantity's error (against its reference or the finest rung).
    pub errors: Vec<Option<f64>>,
    /// Each quantity's observed order between this rung and the next (three rungs or more).
    pub orders: Vec<Option<f64>>,
}

/// The ladder's table from the rungs' summaries in `out`.
pub fn table(study: &Study, out: &Path, quantities: &[Quantity]) -> Vec<Rung> {
    let summaries: Vec<Option<serde_json::Value>> =
        study.cases.iter().map(|c| std::fs::read_to_string(out.join(&c.name).join("summary.json")).ok().and_then(|t| serde_json::from_str(&t).ok())).collect();
    let q: Vec<Vec<Option<f64>>> = summaries.iter().map(|s| quantities.iter().map(|qn| s.as_ref().and_then(|s| number_at(s, &qn.path))).collect()).collect();
    let n = study.cases.len();
    let ratio = |i: usize| refinement_ratio(&study.cases[i].values.first()?.1, &study.cases[i + 1].values.first()?.1);
    study
        .cases
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let s = summaries[i].as_ref();
            let errors: Vec<Option<f64>> = quantities.iter().enumerate().map(|(k, qn)| error_of(qn, &q, &summaries, i, k)).collect();
            // Against a reference, from two rungs: p = ln(e_i / e_{i+1}) / ln r; against the
            // finest rung, from three: p = ln(|q_i − q_{i+1}| / |q_{i+1} − q_{i+2}|) / ln r.
            let orders = (0..quantities.len())
                .map(|k| {
                    if quantities[k].has_reference() {
                        let (a, b) = (errors[k]?, error_of(&quantities[k], &q, &summaries, i + 1, k)?);
                        let r = ratio(i)?;
                        return (a > 0.0 && b > 0.0).then(|| (a / b).ln() / r.ln());
                    }
                    if i + 2 >= n {
                        return None;
                    }
                    let (a, b, c2) = (q[i][k]?, q[i + 1][k]?, q[i + 2][k]?);
                    let r = ratio(i + 1)?;
                    let (d1, d2) = ((a - b).abs(), (b - c2).abs());
                    (d1 > 0.0 && d2 > 0.0).then(|| (d1 / d2).ln() / r.ln())
                })
                .collect();
            Rung {
                name: c.name.clone(),
                values: c.values.iter().map(|(_, v)| v.clone()).collect(),
                status: s.and_then(|s| s["status"].as_str()).unwrap_or("not run").to_string(),
                wall_time_s: s.and_then(|s| s["wall_time_s"].as_f64()).unwrap_or(f64::NAN),
                steps: s.and_then(|s| s["steps"].as_u64()).unwrap_or(0),
                values_q: q[i].clone(),
                errors,
                orders,
            }
        })
        .collect()
}

/// The error of quantity `k` on rung `i`: the value itself (an error already), its distance
/// to its reference in the same summary, or to the finest rung.
fn error_of(qn: &Quantity, q: &[Vec<Option<f64>>], summaries: &[Option<serde_json::Value>], i: usize, k: usize) -> Option<f64> {
    let n = q.len();
    if i >= n {
        return None;
    }
    if qn.is_error {
        return q[i][k].map(f64::abs);
    }
    match &qn.reference {
        Some(r) => q[i][k].zip(summaries[i].as_ref().and_then(|s| number_at(s, r))).map(|(a, b)| (a - b).abs()),
        None => q[i][k].zip(q[n - 1][k]).map(|(a, b)| (a - b).abs()),
    }
}

/// The Richardson estimate of each quantity from the last three rungs (None with fewer or a
/// resolution that cannot be read): q_N + (q_N − q_{N−1}) / (r^p − 1).
pub fn richardson(study: &Study, rungs: &[Rung], k: usize) -> Option<f64> {
    let n = rungs.len();
    if n < 3 {
        return None;
    }
    let p = rungs[n - 3].orders[k]?;
    let (a, b) = (rungs[n - 2].values_q[k]?, rungs[n - 1].values_q[k]?);
    let r = refinement_ratio(&study.cases[n - 2].values.first()?.1, &study.cases[n - 1].values.first()?.1)?;
    Some(b + (b - a) / (r.powf(p) - 1.0))
}

fn fmt(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| format!("{v:.6e}"))
}

/// Writes `work_precision.csv` (`label,wall_time_s,error`, then each quantity's value,
/// error and order: `rbc plot` draws the first error against the wall time) and
/// `work_precision.md`; returns the cheapest rung within `tolerance` of the first
/// quantity's error, if any.
pub fn write(study: &Study, out: &Path, quantities: &[Quantity], rungs: &[Rung], tolerance: Option<f64>) -> std::io::Result<Option<String>> {
    let num = |x: Option<f64>| x.map_or("NaN".to_string(), |v| format!("{v:.6e}"));
    let mut csv = String::from("label,wall_time_s,error");
    for (k, _) in quantities.iter().enumerate() {
        csv += &format!(",value_{k},error_{k},order_{k}");
    }
    csv += "\n";
    // The label without commas (the plot's CSV reader splits on every one).
    let label = |r: &Rung| format!("{} {}", r.name, r.values.join(" ")).replace(',', "");
    // The finest rung is left out when the first error is measured against it (it is 0).
    let plotted = if quantities.first().is_some_and(|q| !q.has_reference()) { &rungs[..rungs.len().saturating_sub(1)] } else { rungs };
    for r in plotted {
        csv += &format!("{},{:.6},{}", label(r), r.wall_time_s, num(r.errors.first().copied().flatten()));
        for k in 0..quantities.len() {
            csv += &format!(",{},{},{}", num(r.values_q[k]), num(r.errors[k]), num(r.orders[k]));
        }
        csv += "\n";
    }
    let cheapest = tolerance.and_then(|t| {
        rungs
            .iter()
            .filter(|r| {
                r.status == "ok"
                    && r.errors.first().copied().flatten().is_some_and(|e| e <= t)
                    // The finest rung is the reference of errors against it, not a candidate.
                    && (quantities[0].has_reference() || r.name != rungs[rungs.len() - 1].name)
            })
            .min_by(|a, b| a.wall_time_s.total_cmp(&b.wall_time_s))
            .map(|r| r.name.clone())
    });
    let mut md = format!("# Work–precision of `{}`\n\nLadder: {}.\n\n", study.scene.display(), study.keys.join(", "));
    for (k, q) in quantities.iter().enumerate() {
        let against = match (&q.reference, q.is_error) {
            (_, true) => "the value is an error against its reference".to_string(),
            (Some(r), _) => format!("error against `{r}`"),
            (None, _) => "error against the finest rung".to_string(),
        };
        md += &format!("- quantity {k}: `{}` ({against}); Richardson estimate: {}\n", q.path, fmt(richardson(study, rungs, k)));
    }
    md += &format!("\n| rung | {} | status | wall (s) | steps |", study.keys.join(" | "));
    for k in 0..quantities.len() {
        md += &format!(" q{k} | error {k} | order {k} |");
    }
    md += &format!("\n|{}|\n", vec!["---"; 5 + study.keys.len() + 3 * quantities.len()].join("|"));
    for r in rungs {
        md += &format!("| {} | {} | {} | {:.2} | {} |", r.name, r.values.join(" | "), r.status, r.wall_time_s, r.steps);
        for k in 0..quantities.len() {
            md += &format!(" {} | {} | {} |", fmt(r.values_q[k]), fmt(r.errors[k]), fmt(r.orders[k]));
        }
        md += "\n";
    }
    if let Some(t) = tolerance {
        md += &format!("\nThe cheapest rung within an error of {t:e} (quantity 0): {}.\n", cheapest.as_deref().unwrap_or("none"));
    }
    std::fs::write(out.join("work_precision.csv"), csv)?;
    std::fs::write(out.join("work_precision.md"), md)?;
    Ok(cheapest)
}
