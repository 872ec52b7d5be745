//! What a recording frame holds of the cell (the payload layout is documented once, in
//! `ipc::frames`): the membrane block — positions (m), the local area strain of each
//! vertex's ring, each vertex's speed relative to the centroid's velocity (m/s) — and the
//! cytosol particles' positions (m).

use crate::geometry::{vertex_area_strain, Vec3};
use crate::solver::CellSolver;

/// Appends the membrane block of `solver`'s state to `out`, positions shifted by
/// `origin_m` (the coupled membrane's place in the channel; zero for a cell alone):
/// `3 Nv` positions, `Nv` area strains, `Nv` relative speeds.
pub fn append_membrane_block(solver: &CellSolver, origin_m: Vec3, out: &mut Vec<f64>) {
    let u = solver.model.units;
    let nv = solver.state.n_membrane;
    let x = &solver.state.x[..nv];
    let v = &solver.state.v[..nv];
    for p in x {
        let p = p * u.length_m + origin_m;
        out.extend_from_slice(&[p.x, p.y, p.z]);
    }
    out.extend(vertex_area_strain(x, &solver.model.mesh.triangles, &solver.model.triangle_areas));
    let mean: Vec3 = v.iter().sum::<Vec3>() / nv.max(1) as f64;
    let speed_unit = u.length_m / u.time_s;
    out.extend(v.iter().map(|vi| (vi - mean).norm() * speed_unit));
}

/// Values of the membrane block of `nv` vertices.
pub fn membrane_block_len(nv: usize) -> usize {
    5 * nv
}
