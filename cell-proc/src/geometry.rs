//! Small geometric helpers shared by the mesh, the force terms and the containment.

/// 3-vector of `f64` used for every position, velocity and force in the solver.
pub type Vec3 = nalgebra::Vector3<f64>;

/// Area-weighted normal `n = (x2 − x1) × (x3 − x1) = 2 A n̂` of triangle (x1, x2, x3).
#[inline]
pub fn triangle_area_vector(x1: &Vec3, x2: &Vec3, x3: &Vec3) -> Vec3 {
    (x2 - x1).cross(&(x3 - x1))
}

/// Area of triangle (x1, x2, x3).
#[inline]
pub fn triangle_area(x1: &Vec3, x2: &Vec3, x3: &Vec3) -> f64 {
    0.5 * triangle_area_vector(x1, x2, x3).norm()
}

/// Total area and enclosed volume of a closed, outward-oriented triangulated surface.
/// The volume is the divergence-theorem sum Σ x1·(x2 × x3)/6 (positive when outward).
pub fn area_and_volume(x: &[Vec3], triangles: &[[usize; 3]]) -> (f64, f64) {
    let mut area = 0.0;
    let mut volume = 0.0;
    for t in triangles {
        let (a, b, c) = (&x[t[0]], &x[t[1]], &x[t[2]]);
        area += triangle_area(a, b, c);
        volume += a.dot(&b.cross(c)) / 6.0;
    }
    (area, volume)
}

/// Centroid (mean position) of a set of points.
pub fn centroid(x: &[Vec3]) -> Vec3 {
    let mut c = Vec3::zeros();
    for p in x {
        c += p;
    }
    c / x.len().max(1) as f64
}
