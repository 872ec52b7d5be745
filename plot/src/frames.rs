//! A run's ParaView export read back: its membrane frames (`rbc shapes`, `rbc report`'s
//! class snapshots) and its flow frames (`rbc report`'s streamlines). The writer is
//! `recorder::vtk`; this reader knows its file names and layout (points in m, triangles as
//! three-vertex polys, the flow window's `comoving_velocity_m_s` on an ImageData lattice).

use std::path::{Path, PathBuf};

use vtkio::model::{DataSet, VertexNumbers};
use vtkio::Vtk;

use crate::PlotError;

/// One membrane frame read back from an export.
#[derive(Debug, Clone, PartialEq)]
pub struct MembraneFrame {
    /// The frame's simulated time (s; for a stretching test the force levels done).
    pub time: f64,
    /// The `.vtp` file.
    pub path: PathBuf,
    /// Its vertices (m).
    pub positions_m: Vec<[f64; 3]>,
    /// Its triangles.
    pub triangles: Vec<[usize; 3]>,
}

/// The membrane frames of the ParaView export in `dir` (`membrane.pvd` and its
/// `membrane_NNNNN.vtp`, as `recorder::vtk` writes them), in the order of the collection.
pub fn read_membrane_frames(dir: &Path) -> Result<Vec<MembraneFrame>, PlotError> {
    collection(&dir.join("membrane.pvd"))?
        .into_iter()
        .map(|(time, path)| {
            let (positions_m, triangles) = read_membrane(&path)?;
            Ok(MembraneFrame { time, path, positions_m, triangles })
        })
        .collect()
}

/// A membrane's vertices (m) and triangles.
pub type Membrane = (Vec<[f64; 3]>, Vec<[usize; 3]>);

/// The vertices (m) and triangles of a `membrane_NNNNN.vtp`.
pub fn read_membrane(path: &Path) -> Result<Membrane, PlotError> {
    let bad = |message: String| PlotError::Read { path: path.to_path_buf(), message };
    let vtk = Vtk::import(path).map_err(|e| bad(e.to_string()))?;
    let DataSet::PolyData { pieces, .. } = vtk.data else { return Err(bad("not PolyData".into())) };
    let piece = pieces.into_iter().next().ok_or_else(|| bad("no piece".into()))?;
    let piece = piece.into_loaded_piece_data(None).map_err(|e| bad(e.to_string()))?;
    let points: Vec<f64> = piece.points.cast_into().ok_or_else(|| bad("points are not numbers".into()))?;
    let positions_m: Vec<[f64; 3]> = points.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    let triangles = match piece.polys {
        Some(VertexNumbers::XML { connectivity, offsets }) if offsets.iter().enumerate().all(|(k, &o)| o == 3 * (k as u64 + 1)) => connectivity
            .chunks_exact(3)
            .map(|t| t.iter().map(|&i| usize::try_from(i).ok().filter(|&i| i < positions_m.len())).collect::<Option<Vec<_>>>().map(|v| [v[0], v[1], v[2]]))
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| bad("a triangle's vertex is out of range".into()))?,
        _ => return Err(bad("no triangles (polys of three vertices each)".into())),
    };
    Ok((positions_m, triangles))
}

/// One flow frame of a ParaView export: the co-moving velocity (the cell's subtracted) on
/// the recorded window's lattice.
#[derive(Debug, Clone, PartialEq)]
pub struct FlowFrame {
    /// The frame's simulated time (s).
    pub time: f64,
    /// The `.vti` file.
    pub path: PathBuf,
    /// The first lattice point (m).
    pub origin_m: [f64; 3],
    /// The lattice spacing (m).
    pub spacing_m: [f64; 3],
    /// Points per axis.
    pub dims: [usize; 3],
    /// `comoving_velocity_m_s`, three values a point, x fastest.
    pub comoving_m_s: Vec<f64>,
}

impl FlowFrame {
    /// The lattice as the `streamlines` crate samples it.
    pub fn field(&self) -> streamlines::LatticeField<'_> {
        streamlines::LatticeField { origin_m: self.origin_m, spacing_m: self.spacing_m, dims: self.dims, data: &self.comoving_m_s }
    }
}

/// The flow frames of the ParaView export in `dir` (`flow.pvd` and its `flow_NNNNN.vti`).
pub fn read_flow_frames(dir: &Path) -> Result<Vec<FlowFrame>, PlotError> {
    collection(&dir.join("flow.pvd"))?
        .into_iter()
        .map(|(time, path)| {
            let bad = |message: String| PlotError::Read { path: path.clone(), message };
            let vtk = Vtk::import(&path).map_err(|e| bad(e.to_string()))?;
            let DataSet::ImageData { extent, origin, spacing, pieces, .. } = vtk.data else { return Err(bad("not ImageData".into())) };
            let vtkio::model::Extent::Ranges(r) = extent else { return Err(bad("no extent ranges".into())) };
            let dims = [0, 1, 2].map(|a| (r[a].end() - r[a].start() + 1).max(0) as usize);
            let piece = pieces.into_iter().next().ok_or_else(|| bad("no piece".into()))?.into_loaded_piece_data(None).map_err(|e| bad(e.to_string()))?;
            let comoving = piece
                .data
                .point
                .into_iter()
                .find_map(|a| match a {
                    vtkio::model::Attribute::DataArray(d) if d.name == "comoving_velocity_m_s" => d.data.cast_into::<f64>(),
                    _ => None,
                })
                .ok_or_else(|| bad("no comoving_velocity_m_s".into()))?;
            if comoving.len() != 3 * dims.iter().product::<usize>() {
                return Err(bad(format!("{} velocity values for a {dims:?} lattice", comoving.len())));
            }
            Ok(FlowFrame { time, path: path.clone(), origin_m: origin.map(f64::from), spacing_m: spacing.map(f64::from), dims, comoving_m_s: comoving })
        })
        .collect()
}

/// The (time, file) entries of a `.pvd` collection, files relative to its folder.
fn collection(pvd: &Path) -> Result<Vec<(f64, PathBuf)>, PlotError> {
    let text = std::fs::read_to_string(pvd).map_err(|e| PlotError::Read { path: pvd.to_path_buf(), message: e.to_string() })?;
    let dir = pvd.parent().unwrap_or(Path::new("."));
    let attribute = |line: &str, key: &str| -> Option<String> {
        let start = line.find(&format!("{key}=\""))? + key.len() + 2;
        Some(line[start..].split('"').next()?.to_string())
    };
    text.lines()
        .filter(|l| l.contains("<DataSet"))
        .map(|line| {
            let bad = |what: &str| PlotError::Read { path: pvd.to_path_buf(), message: format!("{what} in `{}`", line.trim()) };
            let time: f64 = attribute(line, "timestep").and_then(|t| t.parse().ok()).ok_or_else(|| bad("no numeric timestep"))?;
            let file = attribute(line, "file").ok_or_else(|| bad("no file"))?;
            Ok((time, dir.join(file)))
        })
        .collect()
}
