//! Triangulated membrane meshes (to be filled: Evans–Fung generator, topology, quality).
