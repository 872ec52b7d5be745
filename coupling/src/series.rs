//! The files of a coupled run, one format each: `cell_series.csv` (the cell side),
//! `fluid_series.csv` (the fluid side), their join `series.csv` (the supervisor) and the
//! final membrane (`membrane_final.csv`, or `membrane_last_good.csv` after a stop).

use std::io::Write;
use std::path::Path;

use cell_proc::coupled::CoupledMembrane;

use crate::observe::ShapeSample;

/// Header of the cell's `cell_series.csv`: these columns, then [`ShapeSample::HEADER`].
pub const CELL_SERIES_HEADER: &str = "t_s,centroid_x_m,centroid_y_m,centroid_z_m,area_rel_err,volume_rel_err";
/// Header of the fluid's `fluid_series.csv`.
pub const FLUID_SERIES_HEADER: &str = "t_s,inflow_velocity_m_s,flow_rate_m3_s,pressure_drop_pa,max_divergence,force_residual";
/// Header of the joined `series.csv`.
pub const SERIES_HEADER: &str = "t_s,inflow_velocity_m_s,centroid_x_m,centroid_y_m,centroid_z_m,area_rel_err,volume_rel_err,pressure_drop_pa,force_residual";

/// The header line of `cell_series.csv`.
pub fn cell_series_header() -> String {
    format!("{CELL_SERIES_HEADER},{}", ShapeSample::HEADER)
}

/// One row of `cell_series.csv` at time `t` (s), with the shape descriptors `shape`.
pub fn write_cell_row(out: &mut dyn Write, t: f64, m: &CoupledMembrane, shape: &ShapeSample) -> std::io::Result<()> {
    let s = m.summary();
    writeln!(
        out,
        "{t:.9e},{:.9e},{:.9e},{:.9e},{:.6e},{:.6e}{}",
        s.centroid_m[0],
        s.centroid_m[1],
        s.centroid_m[2],
        s.area_rel_err,
        s.volume_rel_err,
        shape.columns()
    )
}

/// One row of `fluid_series.csv`.
#[derive(Clone, Copy, Debug)]
pub struct FluidRow {
    /// Time (s).
    pub t_s: f64,
    /// The inflow's bulk velocity U(t) (m/s).
    pub inflow_velocity_m_s: f64,
    /// The flow rate through x = 0 (m³/s).
    pub flow_rate_m3_s: f64,
    /// The pressure drop over L_x (Pa).
    pub pressure_drop_pa: f64,
    /// Max |div u| after the step (1/s).
    pub max_divergence: f64,
    /// Worst relative force residual of the spreads so far.
    pub force_residual: f64,
}

/// Writes a row of `fluid_series.csv`.
pub fn write_fluid_row(out: &mut dyn Write, r: &FluidRow) -> std::io::Result<()> {
    writeln!(
        out,
        "{:.9e},{:.12e},{:.15e},{:.12e},{:.6e},{:.3e}",
        r.t_s, r.inflow_velocity_m_s, r.flow_rate_m3_s, r.pressure_drop_pa, r.max_divergence, r.force_residual
    )
}

/// The columns `names` (found by name in the header) of a series' CSV `text`, as finite
/// numbers, one vector per name. A last line without its newline (a writer killed mid-row)
/// is left out. An error names the missing column, or the row and column of a field that
/// is not a finite number; a file without data rows is an error.
pub fn read_columns(text: &str, names: &[&str]) -> Result<Vec<Vec<f64>>, String> {
    let whole = if text.ends_with('\n') { text } else { text.rsplit_once('\n').map_or("", |(head, _)| head) };
    let mut lines = whole.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines.next().ok_or("empty file")?.split(',').map(str::trim).collect();
    let cols = names
        .iter()
        .map(|name| header.iter().position(|h| h == name).ok_or_else(|| format!("no column `{name}` (columns: {})", header.join(","))))
        .collect::<Result<Vec<usize>, String>>()?;
    let mut out = vec![Vec::new(); names.len()];
    for (n, line) in lines.enumerate() {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        for (k, &c) in cols.iter().enumerate() {
            let field = fields.get(c).ok_or_else(|| format!("row {}: {} fields, column `{}` is field {}", n + 1, fields.len(), header[c], c + 1))?;
            let v = field
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("row {}: `{}` = `{field}` is not a finite number", n + 1, header[c]))?;
            out[k].push(v);
        }
    }
    if out.first().is_none_or(|c| c.is_empty()) {
        return Err("no data rows".into());
    }
    Ok(out)
}

/// The name of the membrane file: `membrane_final.csv` after a whole run, else
/// `membrane_last_good.csv`.
pub fn membrane_file(completed: bool) -> &'static str {
    if completed {
        "membrane_final.csv"
    } else {
        "membrane_last_good.csv"
    }
}

/// The name of the membrane's triangles, written beside its positions: the mesh does not
/// change in a run, so one file serves the final and the last good membrane alike.
pub const TRIANGLES_FILE: &str = "membrane_triangles.csv";

/// The membrane's triangles as CSV (`a,b,c`: the vertices, rows of the positions file,
/// counter-clockwise seen from outside).
pub fn triangles_csv(triangles: &[[usize; 3]]) -> String {
    let mut text = String::from("a,b,c\n");
    for t in triangles {
        text.push_str(&format!("{},{},{}\n", t[0], t[1], t[2]));
    }
    text
}

/// The membrane positions as CSV (`x_m,y_m,z_m` per marker).
pub fn membrane_csv(m: &CoupledMembrane) -> String {
    let mut text = String::from("x_m,y_m,z_m\n");
    for p in m.positions_m() {
        text.push_str(&format!("{:.12e},{:.12e},{:.12e}\n", p[0], p[1], p[2]));
    }
    text
}

/// Joins `cell_series.csv` and `fluid_series.csv` (same rows: step 0 and every
/// `series_every` steps) into `series.csv`; returns the number of rows.
pub fn join_series(out: &Path) -> std::io::Result<usize> {
    let cell = std::fs::read_to_string(out.join("cell_series.csv"))?;
    let fluid = std::fs::read_to_string(out.join("fluid_series.csv"))?;
    let mut text = String::from(SERIES_HEADER);
    text.push('\n');
    let mut rows = 0;
    for (c, f) in cell.lines().skip(1).zip(fluid.lines().skip(1)) {
        let c: Vec<&str> = c.split(',').collect();
        let f: Vec<&str> = f.split(',').collect();
        if c.len() < 6 || f.len() < 6 {
            break;
        }
        // t, U, centroid (3), area, volume, Δp, residual.
        text.push_str(&[c[0], f[1], c[1], c[2], c[3], c[4], c[5], f[3], f[5]].join(","));
        text.push('\n');
        rows += 1;
    }
    std::fs::write(out.join("series.csv"), text)?;
    Ok(rows)
}
