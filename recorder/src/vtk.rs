//! The ParaView export (`--vtk DIR`): one XML VTK file per frame and a `.pvd` collection
//! per series, which ParaView opens as a time series (File → Open → `membrane.pvd`).
//!
//! | file | VTK type | arrays |
//! |---|---|---|
//! | `membrane_NNNNN.vtp` | PolyData (points in m, triangles from the cell stream's topology frame) | point data `area_strain` (A/A0 − 1), `relative_speed_m_s` |
//! | `cytosol_NNNNN.vtp` | PolyData (points, one vertex cell each) | — (scenes with a cytosol) |
//! | `flow_NNNNN.vti` | ImageData (origin and spacing in m, the window around the cell) | point data `velocity_m_s` (3), `comoving_velocity_m_s` (3, minus the cell's velocity) |
//! | `membrane.pvd`, `cytosol.pvd`, `flow.pvd` | Collection | one `DataSet` per frame, `timestep` = simulated time (s); for the stretching test the number of force levels done (0 = the unloaded start; the forces are in `stretch.csv`) |
//!
//! `NNNNN` is the frame's index in its stream. The flow window moves with the cell, so
//! each `.vti` has its own origin.

use std::path::{Path, PathBuf};

use ipc::frames::{CellState, FluidState, Frame, FrameHeader, Topology};
use vtkio::model::{Attribute, Attributes, ByteOrder, DataArray, DataSet, Extent, ImageDataPiece, Piece, PolyDataPiece, Version, VertexNumbers, Vtk};

/// Why the VTK export cannot be created or written. Each names the directory or file.
#[derive(Debug, thiserror::Error)]
pub enum VtkError {
    /// The directory cannot be created.
    #[error("cannot create the VTK directory {}: {source}", dir.display())]
    CreateDir {
        /// The directory.
        dir: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A frame's file cannot be written.
    #[error("writing {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// vtkio's error.
        source: vtkio::Error,
    },
    /// A `.pvd` collection cannot be written.
    #[error("writing {}: {source}", path.display())]
    Collection {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// What a finished export holds.
#[derive(Debug)]
pub struct VtkSummary {
    /// Files written (frames and collections).
    pub files: u64,
    /// The first error, if any.
    pub error: Option<VtkError>,
    /// State frames that could not be written.
    pub frames_lost: u64,
}

/// One `.pvd` series.
#[derive(Default)]
struct Series {
    entries: Vec<(f64, String)>,
}

/// Writes frames as VTK files into a directory.
pub struct VtkSink {
    dir: PathBuf,
    /// The membrane's triangles, from the topology frame (none before it).
    triangles: Vec<[u32; 3]>,
    membrane: Series,
    cytosol: Series,
    flow: Series,
    /// The first write error; frames after it are counted as lost.
    error: Option<VtkError>,
    /// Files written.
    files_written: u64,
    /// State frames that could not be written.
    frames_lost: u64,
    repeated: crate::RepeatedStep,
}

impl VtkSink {
    /// A sink writing into `dir` (created if missing).
    pub fn create(dir: &Path) -> Result<VtkSink, VtkError> {
        std::fs::create_dir_all(dir).map_err(|source| VtkError::CreateDir { dir: dir.to_path_buf(), source })?;
        Ok(VtkSink {
            dir: dir.to_path_buf(),
            triangles: Vec::new(),
            membrane: Series::default(),
            cytosol: Series::default(),
            flow: Series::default(),
            error: None,
            files_written: 0,
            frames_lost: 0,
            repeated: Default::default(),
        })
    }

    /// Takes one frame: a state's files (none for a last state that repeats its stream's
    /// previous step: ParaView refuses repeated times), the topology's triangles for the
    /// membranes that follow; events are not exported.
    pub fn frame(&mut self, header: &FrameHeader, frame: &Frame) {
        let r = match frame {
            Frame::Topology(t) => return self.topology(t),
            Frame::Event(_) => return,
            Frame::Cell(_) | Frame::Fluid(_) if self.error.is_some() => {
                self.frames_lost += 1;
                return;
            }
            Frame::Cell(_) | Frame::Fluid(_) if self.repeated.is_repeat(header) => return,
            Frame::Cell(c) => self.cell(header, c),
            Frame::Fluid(f) => self.fluid(header, f),
        };
        if let Err(e) = r {
            self.error = Some(e);
            self.frames_lost += 1;
        }
    }

    fn topology(&mut self, t: &Topology) {
        self.triangles = t.triangles.clone();
    }

    fn write(&mut self, name: &str, data: DataSet) -> Result<(), VtkError> {
        let path = self.dir.join(name);
        let vtk = Vtk { version: Version::new((1, 0)), title: name.to_string(), byte_order: ByteOrder::LittleEndian, data, file_path: None };
        vtk.export(&path).map_err(|source| VtkError::Write { path, source })?;
        self.files_written += 1;
        Ok(())
    }

    fn cell(&mut self, h: &FrameHeader, c: &CellState) -> Result<(), VtkError> {
        let p = &c.payload;
        let time = if c.stretch.is_some() { h.step as f64 } else { h.time_s };
        let mut connectivity = Vec::with_capacity(3 * self.triangles.len());
        for t in &self.triangles {
            connectivity.extend(t.iter().map(|&i| i as u64));
        }
        let offsets = (1..=self.triangles.len() as u64).map(|i| 3 * i).collect();
        let piece = PolyDataPiece {
            points: p.positions_m.clone().into(),
            verts: None,
            lines: None,
            polys: Some(VertexNumbers::XML { connectivity, offsets }),
            strips: None,
            data: Attributes {
                point: vec![
                    Attribute::DataArray(DataArray::scalars("area_strain", 1).with_data(p.area_strain.clone())),
                    Attribute::DataArray(DataArray::scalars("relative_speed_m_s", 1).with_data(p.relative_speed_m_s.clone())),
                ],
                cell: vec![],
            },
        };
        let name = format!("membrane_{:05}.vtp", h.frame);
        self.write(&name, DataSet::inline(piece))?;
        self.membrane.entries.push((time, name));
        if !p.cytosol_m.is_empty() {
            let n = p.cytosol_m.len() / 3;
            let piece = PolyDataPiece {
                points: p.cytosol_m.clone().into(),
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

    fn fluid(&mut self, h: &FrameHeader, f: &FluidState) -> Result<(), VtkError> {
        let s = &f.scalars;
        let velocity = &f.payload.velocity_m_s;
        if velocity.is_empty() {
            return Ok(());
        }
        let dims = s.dims.map(|d| d as u32);
        let cv = s.cell_velocity_m_s;
        let comoving: Vec<f64> = velocity.chunks_exact(3).flat_map(|u| [u[0] - cv[0], u[1] - cv[1], u[2] - cv[2]]).collect();
        let extent = Extent::Ranges([0..=(dims[0] as i32 - 1), 0..=(dims[1] as i32 - 1), 0..=(dims[2] as i32 - 1)]);
        let data = DataSet::ImageData {
            extent: extent.clone(),
            origin: s.origin_m.map(|v| v as f32),
            spacing: s.spacing_m.map(|v| v as f32),
            meta: None,
            pieces: vec![Piece::Inline(Box::new(ImageDataPiece {
                extent,
                data: Attributes {
                    point: vec![
                        Attribute::DataArray(DataArray::vectors("velocity_m_s").with_data(velocity.clone())),
                        Attribute::DataArray(DataArray::vectors("comoving_velocity_m_s").with_data(comoving)),
                    ],
                    cell: vec![],
                },
            }))],
        };
        let name = format!("flow_{:05}.vti", h.frame);
        self.write(&name, data)?;
        self.flow.entries.push((h.time_s, name));
        Ok(())
    }

    /// Writes the `.pvd` collections and reports what the export holds.
    pub fn finish(mut self) -> VtkSummary {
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
                Err(source) => {
                    self.error.get_or_insert(VtkError::Collection { path, source });
                }
            }
        }
        VtkSummary { files: self.files_written, error: self.error, frames_lost: self.frames_lost }
    }
}
