//! Keeping cytosol particles inside the membrane (to be filled).
