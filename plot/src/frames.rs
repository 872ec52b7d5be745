//! Membrane frames of a run's ParaView export read back (`rbc shapes RUN --frames`): the
//! writer is `recorder::vtk`; this reader knows its file names and layout (points in m,
//! triangles as three-vertex polys).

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
    let pvd = dir.join("membrane.pvd");
    let text = std::fs::read_to_string(&pvd).map_err(|e| PlotError::Read { path: pvd.clone(), message: e.to_string() })?;
    let attribute = |line: &str, key: &str| -> Option<String> {
        let start = line.find(&format!("{key}=\""))? + key.len() + 2;
        Some(line[start..].split('"').next()?.to_string())
    };
    let mut frames = Vec::new();
    for line in text.lines().filter(|l| l.contains("<DataSet")) {
        let bad = |what: &str| PlotError::Read { path: pvd.clone(), message: format!("{what} in `{}`", line.trim()) };
        let time: f64 = attribute(line, "timestep").and_then(|t| t.parse().ok()).ok_or_else(|| bad("no numeric timestep"))?;
        let file = attribute(line, "file").ok_or_else(|| bad("no file"))?;
        let (positions_m, triangles) = read_membrane(&dir.join(&file))?;
        frames.push(MembraneFrame { time, path: dir.join(file), positions_m, triangles });
    }
    Ok(frames)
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
