//! Mesh generation by relaxing points on a unit parameter sphere.
//!
//! The target surface is the image of the unit sphere under a smooth bijection. Points are
//! relaxed in parameter space with distmesh-style repulsive springs measured on the *mapped*
//! surface, so that the final spherical Delaunay triangulation, once mapped, has
//! near-uniform edges on the target surface.

use super::{Mesh, MeshError};
use crate::geometry::Vec3;
use delaunator::{triangulate, Point};
use nalgebra::{Matrix2, Matrix3, Vector2};

/// Evans–Fung coefficient a0 (dimensionless).
pub const EVANS_FUNG_A0: f64 = 0.0518;
/// Evans–Fung coefficient a1 (dimensionless).
pub const EVANS_FUNG_A1: f64 = 2.0026;
/// Evans–Fung coefficient a2 (dimensionless).
pub const EVANS_FUNG_A2: f64 = -4.491;

/// Upper half-thickness `z(r) ≥ 0` of the Evans–Fung cell of diameter `diameter` at radius
/// `r` from the axis (same length unit as `diameter`; `r` is clamped to the rim).
pub fn evans_fung_height(r: f64, diameter: f64) -> f64 {
    let s = (2.0 * r / diameter).powi(2).min(1.0);
    diameter * (1.0 - s).sqrt() * ef_poly(s)
}

/// a0 + a1 s/4 + a2 s²/16 with s = ρ²; positive on [0, 1], so the map preserves orientation.
fn ef_poly(s: f64) -> f64 {
    EVANS_FUNG_A0 + EVANS_FUNG_A1 * s / 4.0 + EVANS_FUNG_A2 * s * s / 16.0
}

fn ef_poly_derivative(s: f64) -> f64 {
    EVANS_FUNG_A1 / 4.0 + EVANS_FUNG_A2 * s / 8.0
}

/// Smooth bijection from the unit sphere onto the target surface.
#[derive(Debug, Clone, Copy)]
pub(super) enum SurfaceMap {
    Sphere { radius: f64 },
    EvansFung { diameter: f64 },
}

impl SurfaceMap {
    fn map(&self, p: &Vec3) -> Vec3 {
        match *self {
            SurfaceMap::Sphere { radius } => radius * p,
            SurfaceMap::EvansFung { diameter } => {
                // |w| = sqrt(1 − ρ²) on the unit sphere, so this lands exactly on the surface.
                let s = p.x * p.x + p.y * p.y;
                Vec3::new(0.5 * diameter * p.x, 0.5 * diameter * p.y, diameter * p.z * ef_poly(s))
            }
        }
    }

    /// Jacobian of the map extended to R³ (only its action on tangent vectors matters).
    fn jacobian(&self, p: &Vec3) -> Matrix3<f64> {
        match *self {
            SurfaceMap::Sphere { radius } => Matrix3::identity() * radius,
            SurfaceMap::EvansFung { diameter } => {
                let s = p.x * p.x + p.y * p.y;
                let dz_ds = diameter * p.z * ef_poly_derivative(s);
                let r = 0.5 * diameter;
                #[rustfmt::skip]
                let jac = Matrix3::new(
                    r, 0.0, 0.0,
                    0.0, r, 0.0,
                    2.0 * p.x * dz_ds, 2.0 * p.y * dz_ds, diameter * ef_poly(s),
                );
                jac
            }
        }
    }
}

/// Spring rest length relative to the current RMS edge: >1 keeps every spring in compression,
/// which is what makes the points spread uniformly (Persson–Strang distmesh).
const FSCALE: f64 = 1.2;
/// Pseudo-time step of the relaxation (fraction of the spring force applied per iteration).
const DT: f64 = 0.2;
/// Stop when no vertex moves more than this fraction of the RMS edge in one iteration.
const DPTOL: f64 = 1e-3;
/// Retriangulate when some vertex moved more than this fraction of the RMS edge.
const TTOL: f64 = 0.1;
/// Safety cap only: convergence (DPTOL) was measured at ~190 iterations for nv = 200,
/// ~410 for 1000, ~880 for 3000 and ~1420 for 10⁴.
const MAX_ITERATIONS: usize = 4000;

pub(super) fn generate(nv: usize, map: &SurfaceMap) -> Result<Mesh, MeshError> {
    let mut p = fibonacci_sphere(nv);
    relax(&mut p, map)?;
    let vertices: Vec<Vec3> = p.iter().map(|q| map.map(q)).collect();
    let triangles = surface_delaunay(&p, &vertices)?;
    Mesh::from_triangles(vertices, triangles)
}

/// `n` near-uniform points on the unit sphere (golden-angle spiral): the mesh generator's
/// starting points, and the tests' sphere and ellipsoid samples.
pub fn fibonacci_sphere(n: usize) -> Vec<Vec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

/// Unique undirected edges of a triangle list.
fn edge_list(triangles: &[[usize; 3]]) -> Vec<[usize; 2]> {
    let mut e: Vec<[usize; 2]> = triangles.iter().flat_map(|t| (0..3).map(move |k| [t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3])])).collect();
    e.sort_unstable();
    e.dedup();
    e
}

/// Delaunay triangulation of unit-sphere points (= their convex hull), outward oriented.
/// Stereographic projection from point 0 maps circles on the sphere to circles in the plane,
/// so the planar Delaunay triangles are spherical Delaunay triangles; the planar convex hull
/// is the ring of neighbours of point 0.
fn sphere_delaunay(p: &[Vec3]) -> Result<Vec<[usize; 3]>, MeshError> {
    let pole = p[0];
    let helper = if pole.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
    let e1 = pole.cross(&helper).normalize();
    let e2 = pole.cross(&e1);
    let planar: Vec<Point> = p[1..]
        .iter()
        .map(|q| {
            let d = 1.0 - q.dot(&pole);
            Point { x: q.dot(&e1) / d, y: q.dot(&e2) / d }
        })
        .collect();
    let tri = triangulate(&planar);
    let n = p.len();
    if tri.hull.len() < 3 || tri.len() + tri.hull.len() != 2 * n - 4 {
        return Err(MeshError::Triangulation(format!(
            "planar Delaunay of {} projected points gave {} triangles and a hull of {}",
            n - 1,
            tri.len(),
            tri.hull.len()
        )));
    }
    let mut triangles: Vec<[usize; 3]> = tri.triangles.chunks_exact(3).map(|t| [t[0] + 1, t[1] + 1, t[2] + 1]).collect();
    for k in 0..tri.hull.len() {
        let a = tri.hull[k] + 1;
        let b = tri.hull[(k + 1) % tri.hull.len()] + 1;
        triangles.push([0, a, b]);
    }
    for t in &mut triangles {
        let (a, b, c) = (p[t[0]], p[t[1]], p[t[2]]);
        if (b - a).cross(&(c - a)).dot(&(a + b + c)) < 0.0 {
            t.swap(1, 2);
        }
    }
    Ok(triangles)
}

/// Triangulation of the parameter points that is Delaunay on the *mapped* surface: the
/// parameter-sphere Delaunay triangulation, then edge flips with the mapped positions `x`
/// until every edge has opposite angles summing to at most π. The map is anisotropic
/// (near the rim of the cell it stretches the azimuth ~2× more than the meridian), so
/// parameter-space Delaunay alone leaves many 4- and 8-valent vertices.
fn surface_delaunay(p: &[Vec3], x: &[Vec3]) -> Result<Vec<[usize; 3]>, MeshError> {
    let mut triangles = sphere_delaunay(p)?;
    flip_to_delaunay(&mut triangles, p, x);
    Ok(triangles)
}

fn angle_at(apex: &Vec3, a: &Vec3, b: &Vec3) -> f64 {
    let (u, v) = (a - apex, b - apex);
    u.cross(&v).norm().atan2(u.dot(&v))
}

fn flip_to_delaunay(triangles: &mut [[usize; 3]], p: &[Vec3], x: &[Vec3]) {
    use std::collections::HashMap;
    // Directed edge a → b → (triangle index, opposite vertex).
    let mut owner: HashMap<(usize, usize), usize> = HashMap::with_capacity(3 * triangles.len());
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            owner.insert((tri[k], tri[(k + 1) % 3]), t);
        }
    }
    let third = |tri: &[usize; 3], a: usize, b: usize| tri.iter().copied().find(|&v| v != a && v != b).unwrap();
    let positive_on_sphere = |a: usize, b: usize, c: usize| {
        let (pa, pb, pc) = (p[a], p[b], p[c]);
        (pb - pa).cross(&(pc - pa)).dot(&(pa + pb + pc)) > 0.0
    };
    let mut stack: Vec<(usize, usize)> = owner.keys().copied().filter(|&(a, b)| a < b).collect();
    // A cap guards against flip cycles, which the 3-D angle criterion does not strictly exclude.
    let mut budget = 20 * triangles.len();
    while let Some((a, b)) = stack.pop() {
        let (Some(&t1), Some(&t2)) = (owner.get(&(a, b)), owner.get(&(b, a))) else {
            continue;
        };
        let c = third(&triangles[t1], a, b);
        let d = third(&triangles[t2], a, b);
        if owner.contains_key(&(c, d)) || owner.contains_key(&(d, c)) {
            continue;
        }
        let opposite_sum = angle_at(&x[c], &x[a], &x[b]) + angle_at(&x[d], &x[a], &x[b]);
        if opposite_sum <= std::f64::consts::PI + 1e-12 {
            continue;
        }
        // Only flip where the quad is convex on the parameter sphere, so the mesh stays an
        // embedding (and hence its image stays a bijective triangulation of the surface).
        if !positive_on_sphere(a, d, c) || !positive_on_sphere(d, b, c) {
            continue;
        }
        if budget == 0 {
            break;
        }
        budget -= 1;
        // (a, b, c) + (b, a, d)  →  (a, d, c) + (d, b, c)
        triangles[t1] = [a, d, c];
        triangles[t2] = [d, b, c];
        owner.remove(&(a, b));
        owner.remove(&(b, a));
        for (e, t) in [((a, d), t1), ((d, c), t1), ((c, a), t1), ((d, b), t2), ((b, c), t2), ((c, d), t2)] {
            owner.insert(e, t);
        }
        stack.extend([(a, d), (d, b), (b, c), (c, a)]);
    }
}

/// Distmesh relaxation on the parameter sphere with edge lengths measured on the surface.
fn relax(p: &mut [Vec3], map: &SurfaceMap) -> Result<(), MeshError> {
    let n = p.len();
    let mut x: Vec<Vec3> = p.iter().map(|q| map.map(q)).collect();
    let mut edges = edge_list(&surface_delaunay(p, &x)?);
    let mut x_at_triangulation = x.clone();
    let mut force = vec![Vec3::zeros(); n];
    for _ in 0..MAX_ITERATIONS {
        let sum_l2: f64 = edges.iter().map(|&[i, j]| (x[i] - x[j]).norm_squared()).sum();
        let l0 = FSCALE * (sum_l2 / edges.len() as f64).sqrt();
        let h = l0 / FSCALE;
        force.iter_mut().for_each(|f| *f = Vec3::zeros());
        for &[i, j] in &edges {
            let d = x[i] - x[j];
            let l = d.norm();
            let f = (l0 - l).max(0.0) / l * d;
            force[i] += f;
            force[j] -= f;
        }

        // Move each parameter point so that its image moves by the tangential part of the
        // force: least-squares pull-back through the Jacobian restricted to the tangent plane.
        let mut max_step = 0.0f64;
        for k in 0..n {
            let q = p[k];
            let helper = if q.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
            let t1 = q.cross(&helper).normalize();
            let t2 = q.cross(&t1);
            let jac = map.jacobian(&q);
            let (a1, a2) = (jac * t1, jac * t2);
            let g = Matrix2::new(a1.dot(&a1), a1.dot(&a2), a1.dot(&a2), a2.dot(&a2));
            let rhs = Vector2::new(a1.dot(&force[k]), a2.dot(&force[k]));
            let c = g.try_inverse().map(|gi| gi * rhs).unwrap_or_else(Vector2::zeros);
            p[k] = (q + DT * (c[0] * t1 + c[1] * t2)).normalize();
            let xn = map.map(&p[k]);
            max_step = max_step.max((xn - x[k]).norm());
            x[k] = xn;
        }
        if max_step < DPTOL * h {
            break;
        }
        let drift = x.iter().zip(&x_at_triangulation).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        if drift > TTOL * h {
            edges = edge_list(&surface_delaunay(p, &x)?);
            x_at_triangulation.copy_from_slice(&x);
        }
    }
    Ok(())
}
