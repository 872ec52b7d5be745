//! Groot–Warren DPD cytosol (to be filled).
