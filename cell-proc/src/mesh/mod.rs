//! Triangulated membrane meshes: topology (edges, dihedrals), validation, quality report,
//! and the generators for the Evans–Fung red blood cell and a sphere.
//!
//! Generators build a near-uniform point set on a unit "parameter" sphere, relax it so that
//! edges are near-uniform *on the target surface*, and map the spherical Delaunay
//! triangulation onto the surface (see [`generate`]).

mod generate;
#[cfg(test)]
mod tests;

use crate::geometry::{area_and_volume, Vec3};
use std::collections::{BTreeMap, HashMap};

pub use generate::{evans_fung_height, fibonacci_sphere, EVANS_FUNG_A0, EVANS_FUNG_A1, EVANS_FUNG_A2};

/// Fewest vertices accepted by [`Mesh::evans_fung`]: coarser meshes cannot resolve the dimple.
pub const EVANS_FUNG_MIN_VERTICES: usize = 100;
/// Fewest vertices accepted by [`Mesh::sphere`] (an icosahedron).
pub const SPHERE_MIN_VERTICES: usize = 12;

/// A closed, outward-oriented triangulated surface with the topology the force terms need.
#[derive(Debug, Clone)]
pub struct Mesh {
    /// Vertex positions (same length unit as the generator's size argument).
    pub vertices: Vec<Vec3>,
    /// Triangles, counter-clockwise seen from outside (outward normals).
    pub triangles: Vec<[usize; 3]>,
    /// Unique edges `[i, j]` with `i < j`, sorted lexicographically.
    pub edges: Vec<[usize; 2]>,
    /// One dihedral `(v1, v2, v3, v4)` per edge, in the order of [`Mesh::edges`]:
    /// shared edge v2–v3, `(v1, v2, v3)` and `(v4, v3, v2)` are both triangles of
    /// [`Mesh::triangles`] in these cyclic orders (so v1, v4 are the opposite vertices).
    pub dihedrals: Vec<[usize; 4]>,
}

/// Why a triangle list is not a valid membrane (closed, oriented 2-sphere) or a generator failed.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The requested or given vertex count is below what the construction supports.
    #[error("too few vertices: {nv} (minimum {min})")]
    TooFewVertices { nv: usize, min: usize },
    /// A size argument is not a positive finite number.
    #[error("invalid parameter {name} = {value} (must be positive and finite)")]
    InvalidParameter { name: &'static str, value: f64 },
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {index}, but there are only {nv} vertices")]
    IndexOutOfRange { triangle: usize, index: usize, nv: usize },
    /// A triangle repeats a vertex.
    #[error("triangle {triangle} is degenerate (repeated vertex)")]
    DegenerateTriangle { triangle: usize },
    /// The directed edge occurs in two triangles: the edge is shared by more than two
    /// triangles, or its two triangles are inconsistently oriented.
    #[error("edge {edge:?} is non-manifold or inconsistently oriented (directed edge used twice)")]
    NonManifold { edge: [usize; 2] },
    /// The edge belongs to only one triangle: the surface has a hole.
    #[error("surface is not closed: edge {edge:?} belongs to a single triangle")]
    NotClosed { edge: [usize; 2] },
    /// The vertex is unused, or its triangles do not form a single fan (pinched surface).
    #[error("vertex {vertex} is not a manifold vertex (unused or pinched)")]
    NonManifoldVertex { vertex: usize },
    /// Euler characteristic V − E + F differs from 2: not a single sphere-like surface.
    #[error("Euler characteristic is {euler}, expected 2 (not a topological sphere)")]
    NotSphere { euler: i64 },
    /// The enclosed volume is not positive: the triangles point inward.
    #[error("mesh is inverted: enclosed volume {volume} is not positive")]
    Inverted { volume: f64 },
    /// The planar Delaunay triangulation used by a generator failed (degenerate points).
    #[error("triangulation failed: {0}")]
    Triangulation(String),
}

/// Edge-length and valence statistics, to judge whether a mesh is fit for the spring model
/// (which assumes near-uniform edges and mostly 6-valent vertices).
#[derive(Debug, Clone, PartialEq)]
pub struct MeshQuality {
    /// Shortest edge (same length unit as the vertices).
    pub edge_min: f64,
    /// Mean edge length.
    pub edge_mean: f64,
    /// Longest edge.
    pub edge_max: f64,
    /// Standard deviation of the edge lengths (absolute, not relative).
    pub edge_std: f64,
    /// Vertex valence (number of edges at a vertex) → number of such vertices.
    pub valence_histogram: BTreeMap<usize, usize>,
}

impl MeshQuality {
    /// Relative standard deviation `edge_std / edge_mean` (dimensionless).
    pub fn edge_relative_std(&self) -> f64 {
        self.edge_std / self.edge_mean
    }
}

impl std::fmt::Display for MeshQuality {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "edge length min/mean/max = {:.4}/{:.4}/{:.4} (std {:.1} %, max/min {:.2}); valence",
            self.edge_min,
            self.edge_mean,
            self.edge_max,
            100.0 * self.edge_relative_std(),
            self.edge_max / self.edge_min
        )?;
        for (v, n) in &self.valence_histogram {
            write!(f, " {v}:{n}")?;
        }
        Ok(())
    }
}

impl Mesh {
    /// Builds edges and dihedrals from a triangle list after checking that it is a closed,
    /// consistently oriented 2-manifold of sphere topology (every edge in exactly two
    /// triangles, single fan at every vertex, V − E + F = 2) with outward orientation
    /// (positive enclosed volume).
    pub fn from_triangles(vertices: Vec<Vec3>, triangles: Vec<[usize; 3]>) -> Result<Mesh, MeshError> {
        let nv = vertices.len();
        if nv < 4 {
            return Err(MeshError::TooFewVertices { nv, min: 4 });
        }
        for (t, tri) in triangles.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&i| i >= nv) {
                return Err(MeshError::IndexOutOfRange { triangle: t, index, nv });
            }
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0] {
                return Err(MeshError::DegenerateTriangle { triangle: t });
            }
        }

        // Directed edge (a → b) → opposite vertex of the one triangle that owns it.
        // A directed edge seen twice means >2 triangles or flipped orientation.
        let mut opposite: HashMap<(usize, usize), usize> = HashMap::with_capacity(3 * triangles.len());
        for tri in &triangles {
            for k in 0..3 {
                let (a, b, c) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
                if opposite.insert((a, b), c).is_some() {
                    return Err(MeshError::NonManifold { edge: [a.min(b), a.max(b)] });
                }
            }
        }

        let mut edges = Vec::with_capacity(opposite.len() / 2);
        for &(a, b) in opposite.keys() {
            if !opposite.contains_key(&(b, a)) {
                return Err(MeshError::NotClosed { edge: [a.min(b), a.max(b)] });
            }
            if a < b {
                edges.push([a, b]);
            }
        }
        edges.sort_unstable();

        // Each vertex's triangles must form one closed fan; walking it from any neighbour
        // must visit all of them (catches unused and pinched vertices).
        let mut incident = vec![0usize; nv];
        let mut some_neighbour = vec![usize::MAX; nv];
        for tri in &triangles {
            for k in 0..3 {
                incident[tri[k]] += 1;
                some_neighbour[tri[k]] = tri[(k + 1) % 3];
            }
        }
        for v in 0..nv {
            if incident[v] == 0 {
                return Err(MeshError::NonManifoldVertex { vertex: v });
            }
            let start = some_neighbour[v];
            let mut cur = start;
            let mut steps = 0;
            loop {
                cur = opposite[&(v, cur)];
                steps += 1;
                if cur == start || steps > incident[v] {
                    break;
                }
            }
            if steps != incident[v] {
                return Err(MeshError::NonManifoldVertex { vertex: v });
            }
        }

        let euler = nv as i64 - edges.len() as i64 + triangles.len() as i64;
        if euler != 2 {
            return Err(MeshError::NotSphere { euler });
        }

        let (_, volume) = area_and_volume(&vertices, &triangles);
        if volume.is_nan() || volume <= 0.0 {
            return Err(MeshError::Inverted { volume });
        }

        // T_a owns v2 → v3 (cyclic (v1, v2, v3)); T_b owns v3 → v2 (cyclic (v4, v3, v2)).
        let dihedrals = edges.iter().map(|&[v2, v3]| [opposite[&(v2, v3)], v2, v3, opposite[&(v3, v2)]]).collect();

        Ok(Mesh { vertices, triangles, edges, dihedrals })
    }

    /// Sphere of radius `radius` with `nv` near-uniform vertices (Fibonacci points relaxed on
    /// the sphere, spherical Delaunay triangulation). Used e.g. for a spherical capsule.
    /// Vertices are in the same length unit as `radius`; at least 12 vertices.
    pub fn sphere(nv: usize, radius: f64) -> Result<Mesh, MeshError> {
        if nv < SPHERE_MIN_VERTICES {
            return Err(MeshError::TooFewVertices { nv, min: SPHERE_MIN_VERTICES });
        }
        if !(radius.is_finite() && radius > 0.0) {
            return Err(MeshError::InvalidParameter { name: "radius", value: radius });
        }
        generate::generate(nv, &generate::SurfaceMap::Sphere { radius })
    }

    /// Red blood cell at rest: Evans–Fung (1972) biconcave surface
    /// `z = ± D0 √(1 − ρ²) (a0 + a1 ρ²/4 + a2 ρ⁴/16)`, `ρ = 2r/D0`, with `D0 = diameter`,
    /// axis of symmetry along z, centred at the origin, `nv` vertices (at least 100) with
    /// near-uniform edge lengths on the surface. Vertices lie exactly on the surface, in the
    /// same length unit as `diameter`.
    pub fn evans_fung(nv: usize, diameter: f64) -> Result<Mesh, MeshError> {
        if nv < EVANS_FUNG_MIN_VERTICES {
            return Err(MeshError::TooFewVertices { nv, min: EVANS_FUNG_MIN_VERTICES });
        }
        if !(diameter.is_finite() && diameter > 0.0) {
            return Err(MeshError::InvalidParameter { name: "diameter", value: diameter });
        }
        generate::generate(nv, &generate::SurfaceMap::EvansFung { diameter })
    }

    /// Edge-length statistics and valence histogram (see [`MeshQuality`]).
    pub fn quality(&self) -> MeshQuality {
        let lengths: Vec<f64> = self.edges.iter().map(|&[i, j]| (self.vertices[i] - self.vertices[j]).norm()).collect();
        let n = lengths.len().max(1) as f64;
        let mean = lengths.iter().sum::<f64>() / n;
        let var = lengths.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / n;
        let mut valence = vec![0usize; self.vertices.len()];
        for &[i, j] in &self.edges {
            valence[i] += 1;
            valence[j] += 1;
        }
        let mut valence_histogram = BTreeMap::new();
        for v in valence {
            *valence_histogram.entry(v).or_insert(0) += 1;
        }
        MeshQuality {
            edge_min: lengths.iter().copied().fold(f64::INFINITY, f64::min),
            edge_mean: mean,
            edge_max: lengths.iter().copied().fold(0.0, f64::max),
            edge_std: var.sqrt(),
            valence_histogram,
        }
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.vertices.len()
    }

    /// Turns the mesh rigidly about its vertex centroid so that its z axis (the generators'
    /// axis of symmetry) points along `axis`: the smallest rotation taking ẑ onto `axis`
    /// (about ẑ × `axis`), a half turn about x for −ẑ. Lengths, areas, the dihedral
    /// angles and the orientation of the triangles are kept (a proper rotation), so the
    /// rest quantities of a model built from the mesh stay valid. `axis` need not be a
    /// unit vector; it must be finite and non-zero (else an error, the mesh unchanged).
    pub fn orient_axis(&mut self, axis: Vec3) -> Result<(), MeshError> {
        let n = axis.norm();
        if !(n.is_finite() && n > 0.0) {
            return Err(MeshError::InvalidParameter { name: "axis length", value: n });
        }
        let a = axis / n;
        let z = Vec3::z();
        // rotation_between is undefined for antiparallel vectors: take the half turn about x.
        let r = nalgebra::Rotation3::rotation_between(&z, &a)
            .unwrap_or_else(|| nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), std::f64::consts::PI));
        let c = crate::geometry::centroid(&self.vertices);
        for x in &mut self.vertices {
            *x = c + r * (*x - c);
        }
        Ok(())
    }
}
