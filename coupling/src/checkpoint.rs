//! What each side of a coupled run keeps in its checkpoint (the file format, the layout and
//! the compatibility rules are [`scene::checkpoint`]'s): the cell side its membrane's
//! dynamic state, its observer's accumulators and the length of its series file; the fluid
//! side its solver's state, its measured figures and the length of its series file.
//! Everything else is derived from the scene again. A run continued from a checkpoint is
//! bit-identical to the run that was not interrupted (tested in `tests/continuation.rs`
//! and end to end across the processes).

use cell_proc::coupled::MembraneSnapshot;
use fluid_proc::ns::NsSnapshot;
use serde::{Deserialize, Serialize};

use crate::observe::ObserverState;
use crate::step::{FluidSide, FluidStats};

/// The cell side's checkpoint payload.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellCheckpoint {
    /// The membrane (and cytosol) state.
    pub membrane: MembraneSnapshot,
    /// The observer's accumulators (tank-treading tracks, axis angle, extreme strains).
    pub observer: ObserverState,
    /// Bytes of `cell_series.csv` at the checkpoint.
    pub series_bytes: u64,
}

/// The fluid side's checkpoint payload.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FluidCheckpoint {
    /// The Navier–Stokes state.
    pub ns: NsSnapshot,
    /// What the steps measured so far.
    pub stats: FluidStats,
    /// Bytes of `fluid_series.csv` at the checkpoint.
    pub series_bytes: u64,
}

impl FluidSide {
    /// The fluid side's state for a checkpoint (its series length given by the caller).
    pub fn checkpoint(&self, series_bytes: u64) -> FluidCheckpoint {
        FluidCheckpoint { ns: self.ns.snapshot(), stats: self.stats, series_bytes }
    }

    /// Continues from a checkpoint of a fluid side of the same scene.
    pub fn restore(&mut self, c: FluidCheckpoint) -> Result<(), String> {
        self.ns.restore(c.ns).map_err(|e| e.to_string())?;
        self.stats = c.stats;
        Ok(())
    }
}
