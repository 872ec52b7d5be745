//! Reading a `.rrd` back with rerun's own decoder (`re_log_encoding`, `re_chunk`): the
//! components this project logs, per entity, with their `step` and `sim_time` indices.
//! For the tests (content, not bytes: chunk boundaries and row ids are timing-dependent)
//! and for `rbc-recorder --inspect`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use re_chunk::external::re_log_types::LogMsg;
use re_chunk::{Chunk, TimelineName};

/// Why a recording cannot be read. Each names the file.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file cannot be opened.
    #[error("cannot open {}: {source}", path.display())]
    Open {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A message of the file cannot be decoded.
    #[error("{}: not a readable rerun recording: {source}", path.display())]
    Decode {
        /// The file.
        path: PathBuf,
        /// rerun's decoder error.
        source: re_log_encoding::DecodeError,
    },
    /// A chunk of the file cannot be read.
    #[error("{}: bad chunk: {source}", path.display())]
    Chunk {
        /// The file.
        path: PathBuf,
        /// rerun's chunk error.
        source: re_chunk::ChunkError,
    },
}

/// The values of one component in one row.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// `Scalars:scalars`.
    F64(Vec<f64>),
    /// Positions (`Mesh3D:vertex_positions`, `Points3D:positions`).
    Vec3(Vec<[f32; 3]>),
    /// `Mesh3D:triangle_indices`.
    Triangles(Vec<[u32; 3]>),
    /// Colours (`…:vertex_colors`, `…:colors`) as 0xRRGGBBAA.
    Colors(Vec<u32>),
    /// `LineStrips3D:strips`: one list of points per strip.
    Strips(Vec<Vec<[f32; 3]>>),
    /// Text (`TextLog:text`, `TextLog:level`, `Points3D:labels`).
    Text(Vec<String>),
}

/// One logged row of a component.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The `step` timeline's value (`None` for static data).
    pub step: Option<i64>,
    /// The `sim_time` timeline's value in seconds (`None` for static data).
    pub sim_time_s: Option<f64>,
    /// The values.
    pub values: Values,
}

/// What a recording holds: entity path → component → rows in (step, sim_time) order.
#[derive(Debug, Default)]
pub struct Recording {
    /// Rows per entity and component.
    pub entities: BTreeMap<String, BTreeMap<String, Vec<Row>>>,
    /// Recording ids (store ids) seen.
    pub recording_ids: Vec<String>,
}

impl Recording {
    /// Decodes `path`.
    pub fn open(path: &Path) -> Result<Recording, ReadError> {
        let file = std::fs::File::open(path).map_err(|source| ReadError::Open { path: path.into(), source })?;
        let mut rec = Recording::default();
        for msg in re_log_encoding::DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
            let msg = msg.map_err(|source| ReadError::Decode { path: path.into(), source })?;
            if let LogMsg::ArrowMsg(store, arrow) = &msg {
                let id = format!("{}", store.recording_id());
                if !rec.recording_ids.contains(&id) {
                    rec.recording_ids.push(id);
                }
                let chunk = Chunk::from_arrow_msg(arrow).map_err(|source| ReadError::Chunk { path: path.into(), source })?;
                rec.add(&chunk);
            }
        }
        for comps in rec.entities.values_mut() {
            for rows in comps.values_mut() {
                rows.sort_by(|a, b| (a.step, a.sim_time_s.map(f64::to_bits)).cmp(&(b.step, b.sim_time_s.map(f64::to_bits))));
            }
        }
        Ok(rec)
    }

    fn add(&mut self, chunk: &Chunk) {
        let entity = chunk.entity_path().to_string();
        let entity = entity.trim_start_matches('/').to_string();
        let descriptors: Vec<_> = chunk.component_descriptors().cloned().collect();
        for d in descriptors {
            let id = d.component;
            let name = id.as_str().to_string();
            let step_t = TimelineName::from_static_str("step");
            let sim_t = TimelineName::from_static_str("sim_time");
            let steps: Vec<Option<i64>> = chunk.iter_component_indices(step_t, id).map(|(t, _)| (!t.is_static()).then(|| t.as_i64())).collect();
            let times: Vec<Option<f64>> = chunk.iter_component_indices(sim_t, id).map(|(t, _)| (!t.is_static()).then(|| t.as_i64() as f64 * 1e-9)).collect();
            let values: Vec<Values> = if name.ends_with(":scalars") {
                chunk.iter_slices::<f64>(id).map(|s| Values::F64(s.to_vec())).collect()
            } else if name.ends_with(":vertex_positions") || name.ends_with(":positions") {
                chunk.iter_slices::<[f32; 3]>(id).map(|s| Values::Vec3(s.to_vec())).collect()
            } else if name.ends_with(":triangle_indices") {
                chunk.iter_slices::<[u32; 3]>(id).map(|s| Values::Triangles(s.to_vec())).collect()
            } else if name.ends_with("colors") {
                chunk.iter_slices::<u32>(id).map(|s| Values::Colors(s.to_vec())).collect()
            } else if name.ends_with(":strips") {
                chunk.iter_slices::<&[[f32; 3]]>(id).map(|s| Values::Strips(s.into_iter().map(|p| p.to_vec()).collect())).collect()
            } else if name.ends_with(":text") || name.ends_with(":level") || name.ends_with(":labels") {
                chunk.iter_slices::<String>(id).map(|s| Values::Text(s.into_iter().map(|t| t.to_string()).collect())).collect()
            } else {
                continue;
            };
            let rows = self.entities.entry(entity.clone()).or_default().entry(name).or_default();
            let n = values.len();
            for (i, v) in values.into_iter().enumerate() {
                // Static rows have no time on either timeline; temporal rows have both.
                let step = if steps.len() == n { steps[i] } else { None };
                let sim_time_s = if times.len() == n { times[i] } else { None };
                rows.push(Row { step, sim_time_s, values: v });
            }
        }
    }

    /// The rows of `entity`'s `component` (empty if absent).
    pub fn rows(&self, entity: &str, component: &str) -> &[Row] {
        self.entities.get(entity).and_then(|c| c.get(component)).map_or(&[], |r| r.as_slice())
    }

    /// A scalar series: (step, sim_time s, value) per row.
    pub fn scalars(&self, entity: &str) -> Vec<(i64, f64, f64)> {
        self.rows(entity, "Scalars:scalars")
            .iter()
            .filter_map(|r| match &r.values {
                Values::F64(v) if !v.is_empty() => Some((r.step.unwrap_or(-1), r.sim_time_s.unwrap_or(f64::NAN), v[0])),
                _ => None,
            })
            .collect()
    }

    /// The text events: (sim_time s, level, text).
    pub fn events(&self, entity: &str) -> Vec<(f64, String, String)> {
        let texts = self.rows(entity, "TextLog:text");
        let levels = self.rows(entity, "TextLog:level");
        texts
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let text = match &r.values {
                    Values::Text(t) => t.first().cloned().unwrap_or_default(),
                    _ => String::new(),
                };
                let level = match levels.get(i).map(|l| &l.values) {
                    Some(Values::Text(t)) => t.first().cloned().unwrap_or_default(),
                    _ => String::new(),
                };
                (r.sim_time_s.unwrap_or(f64::NAN), level, text)
            })
            .collect()
    }

    /// A text summary: every entity and component with its rows and timeline ranges.
    pub fn describe(&self) -> String {
        let mut out = format!("recording ids: {}\n", self.recording_ids.join(", "));
        for (entity, comps) in &self.entities {
            for (comp, rows) in comps {
                let steps: Vec<i64> = rows.iter().filter_map(|r| r.step).collect();
                let times: Vec<f64> = rows.iter().filter_map(|r| r.sim_time_s).collect();
                let range = if steps.is_empty() {
                    "static".to_string()
                } else {
                    format!(
                        "step {}..{}, sim_time {:.6e}..{:.6e} s",
                        steps.iter().min().unwrap_or(&0),
                        steps.iter().max().unwrap_or(&0),
                        times.iter().cloned().fold(f64::INFINITY, f64::min),
                        times.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                    )
                };
                out.push_str(&format!("{entity}  {comp}  {} rows  {range}\n", rows.len()));
            }
        }
        out
    }
}
