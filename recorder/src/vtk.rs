//! The ParaView export (`--vtk DIR`): one XML VTK file per frame and a `.pvd` collection
//! per series, which ParaView opens as a time series (File → Open → `membrane.pvd`).
//!
//! | file | VTK type | arrays |
//! |---|---|---|
//! | `membrane_NNNNN.vtp` | PolyData (points in m, triangles) | point data `area_strain` (A/A0 − 1), `relative_speed_m_s` |
//! | `cytosol_NNNNN.vtp` | PolyData (points, one vertex cell each) | — (scenes with a cytosol) |
//! | `flow_NNNNN.vti` | ImageData (origin and spacing in m, the window around the cell) | point data `velocity_m_s` (3), `comoving_velocity_m_s` (3, minus the cell's velocity) |
//! | `membrane.pvd`, `cytosol.pvd`, `flow.pvd` | Collection | one `DataSet` per frame, `timestep` = simulated time (s); for the stretching test the number of force levels done (0 = the unloaded start; the forces are in `stretch.csv`) |
//!
//! `NNNNN` is the frame's index in its stream. The flow window moves with the cell, so
//! each `.vti` has its own origin.

use std::path::{Path, PathBuf};

use ipc::frames::{FrameSource, ReceivedFrame};
use vtkio::model::{Attribute, Attributes, ByteOrder, DataArray, DataSet, Extent, ImageDataPiece, Piece, PolyDataPiece, Version, VertexNumbers, Vtk};

/// One `.pvd` series.
#[derive(Default)]
struct Series {
    entries: Vec<(f64, String)>,
}

/// Writes frames as VTK files into a directory.
pub struct VtkSink {
    dir: PathBuf,
    triangles: Vec<[u32; 3]>,
    membrane: Series,
    cytosol: Series,
    flow: Series,
    /// The first write error; frames after it are counted as lost.
    pub error: Option<String>,
    /// Files written.
    pub files_written: u64,
    /// Frames that could not be written.
    pub frames_lost: u64,
    repeated: crate::RepeatedStep,
}

impl VtkSink {
    /// A sink writing into `dir` (created if missing) for a membrane of `triangles`.
    pub fn create(dir: &Path, triangles: Vec<[u32; 3]>) -> Result<VtkSink, String> {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create the VTK directory {}: {e}", dir.display()))?;
        Ok(VtkSink {
            dir: dir.to_path_buf(),
            triangles,
            membrane: Series::default(),
            cytosol: Series::default(),
            flow: Series::default(),
            error: None,
            files_written: 0,
            frames_lost: 0,
            repeated: Default::default(),
        })
    }

    /// Writes one frame's files (none for a last frame that repeats its stream's previous
    /// step: ParaView refuses repeated times).
    pub fn frame(&mut self, f: &ReceivedFrame) {
        if self.error.is_some() {
            self.frames_lost += 1;
            return;
        }
        if self.repeated.is_repeat(&f.header) {
            return;
        }
        let r = match f.header.source() {
            Some(FrameSource::Cell) | Some(FrameSource::Stretch) => self.cell(f),
            Some(FrameSource::Fluid) => self.fluid(f),
            None => Ok(()),
        };
        if let Err(e) = r {
            self.error = Some(e);
            self.frames_lost += 1;
        }
    }

    fn write(&mut self, name: &str, data: DataSet) -> Result<(), String> {
        let path = self.dir.join(name);
        let vtk = Vtk { version: Version::new((1, 0)), title: name.to_string(), byte_order: ByteOrder::LittleEndian, data, file_path: None };
        vtk.export(&path).map_err(|e| format!("writing {}: {e:?}", path.display()))?;
        self.files_written += 1;
        Ok(())
    }

    fn cell(&mut self, f: &ReceivedFrame) -> Result<(), String> {
        let h = &f.header;
        let nv = h.cell.vertices as usize;
        if f.payload.len() < 5 * nv {
            return Ok(());
        }
        let (pos, rest) = f.payload.split_at(3 * nv);
        let (strain, rest) = rest.split_at(nv);
        let (speed, cytosol) = rest.split_at(nv);
        let time = if h.source() == Some(FrameSource::Stretch) { h.step as f64 } else { h.time_s };
        let mut connectivity = Vec::with_capacity(3 * self.triangles.len());
        for t in &self.triangles {
            connectivity.extend(t.iter().map(|&i| i as u64));
        }
        let offsets = (1..=self.triangles.len() as u64).map(|i| 3 * i).collect();
        let piece = PolyDataPiece {
            points: pos.to_vec().into(),
            verts: None,
            lines: None,
            polys: Some(VertexNumbers::XML { connectivity, offsets }),
            strips: None,
            data: Attributes {
                point: vec![
                    Attribute::DataArray(DataArray::scalars("area_strain", 1).with_data(strain.to_vec())),
                    Attribute::DataArray(DataArray::scalars("relative_speed_m_s", 1).with_data(speed.to_vec())),
                ],
                cell: vec![],
            },
        };
        let name = format!("membrane_{:05}.vtp", h.frame);
        self.write(&name, DataSet::inline(piece))?;
        self.membrane.entries.push((time, name));
        if !cytosol.is_empty() {
            let n = cytosol.len() / 3;
            let piece = PolyDataPiece {
                points: cytosol.to_vec().into(),
                verts: Some(VertexNumbers::XML { connectivity: (0..n as u64).collect(), offsets: (1..=n as u64).collect() }),
                lines: None,
                polys: None,
                strips: None,
                data: Attributes::new(),
            };
            let name = format!("cytosol_{:05}.vtp", h.frame);
            self.write(&name, DataSet::inline(piece))?;
            self.cytosol.entries.push((time, name));
        }
        Ok(())
    }

    fn fluid(&mut self, f: &ReceivedFrame) -> Result<(), String> {
        let h = &f.header.fluid;
        let dims = h.dims.map(|d| d as u32);
        let n: usize = dims.iter().map(|&d| d as usize).product();
        if n == 0 || f.payload.len() != 3 * n {
            return Ok(());
        }
        let cv = h.cell_velocity_m_s;
        let comoving: Vec<f64> = f.payload.chunks_exact(3).flat_map(|u| [u[0] - cv[0], u[1] - cv[1], u[2] - cv[2]]).collect();
        let extent = Extent::Ranges([0..=(dims[0] as i32 - 1), 0..=(dims[1] as i32 - 1), 0..=(dims[2] as i32 - 1)]);
        let data = DataSet::ImageData {
            extent: extent.clone(),
            origin: h.origin_m.map(|v| v as f32),
            spacing: h.spacing_m.map(|v| v as f32),
            meta: None,
            pieces: vec![Piece::Inline(Box::new(ImageDataPiece {
                extent,
                data: Attributes {
                    point: vec![
                        Attribute::DataArray(DataArray::vectors("velocity_m_s").with_data(f.payload.clone())),
                        Attribute::DataArray(DataArray::vectors("comoving_velocity_m_s").with_data(comoving)),
                    ],
                    cell: vec![],
                },
            }))],
        };
        let name = format!("flow_{:05}.vti", f.header.frame);
        self.write(&name, data)?;
        self.flow.entries.push((f.header.time_s, name));
        Ok(())
    }

    /// Writes the `.pvd` collections; returns (files written, error, frames lost).
    pub fn finish(mut self) -> (u64, Option<String>, u64) {
        for (name, series) in [("membrane.pvd", &self.membrane), ("cytosol.pvd", &self.cytosol), ("flow.pvd", &self.flow)] {
            if series.entries.is_empty() {
                continue;
            }
            let mut text = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n");
            for (t, file) in &series.entries {
                text.push_str(&format!("    <DataSet timestep=\"{t:.9e}\" group=\"\" part=\"0\" file=\"{file}\"/>\n"));
            }
            text.push_str("  </Collection>\n</VTKFile>\n");
            let path = self.dir.join(name);
            match std::fs::write(&path, text) {
                Ok(()) => self.files_written += 1,
                Err(e) => {
                    self.error.get_or_insert(format!("writing {}: {e}", path.display()));
                }
            }
        }
        (self.files_written, self.error, self.frames_lost)
    }
}
