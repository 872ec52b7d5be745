//! What a coupled run observes of its membrane for the summary: two marked vertices
//! followed for tank-treading, and the shape descriptors at the start and the end.

use cell_proc::coupled::CoupledMembrane;
use cell_proc::geometry::Vec3;
use cell_proc::shape::{extents, marked_vertices, mirror_asymmetry, section_deformation, TankTreading};
use scene::Scene;

/// Start of the window in which a run's terminal behaviour is measured (s): the end of a
/// constant inflow's relaxation and ramp when the run lasts beyond it, else 0.
pub fn terminal_window_start_s(scene: &Scene) -> f64 {
    let Some(f) = &scene.fluid else { return 0.0 };
    let Some(inflow) = f.inflow.as_ref().filter(|i| i.kind == scene::InflowKind::Constant) else { return 0.0 };
    let start = inflow.relax_time.map_or(0.0, |t| t.si()) + inflow.ramp_time.map_or(0.0, |t| t.si());
    if start < f.duration.si() {
        start
    } else {
        0.0
    }
}

/// Two marked membrane vertices ([`marked_vertices`]) followed about the centroid in the
/// plane of the flow direction x and the radial direction (the radial shift's, or z on
/// the axis): their tank-treading frequencies, fitted over the terminal window
/// ([`terminal_window_start_s`]; the whole run if it ends before).
pub struct Observer {
    vertices: [usize; 2],
    plane: [Vec3; 2],
    tracks: [TankTreading; 2],
    /// Start of the fitting window (s).
    pub from_s: f64,
    mid: Vec3,
    /// The shape at t = 0 ([`Observer::shape`]).
    pub initial_shape: serde_json::Value,
}

impl Observer {
    /// The observer of `membrane` at t = 0 in `scene`'s channel.
    pub fn new(scene: &Scene, membrane: &CoupledMembrane) -> Self {
        let r = scene.coupling.as_ref().and_then(|cp| cp.radial_shift).map_or(0.0, |r| r.si());
        let radial = if r > 0.0 { Vec3::new(0.0, 1.0, 1.0).normalize() } else { Vec3::z() };
        let (ly, lz) = scene.fluid.as_ref().map_or((0.0, 0.0), |f| (f.width.si(), f.height.si()));
        let mut o = Observer {
            vertices: marked_vertices(membrane.marker_count()),
            plane: [Vec3::x(), radial],
            tracks: Default::default(),
            from_s: terminal_window_start_s(scene),
            mid: Vec3::new(0.0, 0.5 * ly, 0.5 * lz),
            initial_shape: serde_json::Value::Null,
        };
        o.initial_shape = o.shape(membrane);
        o
    }

    /// Samples the marked vertices at time `t` (s), inside the window only.
    pub fn sample(&mut self, t: f64, m: &CoupledMembrane) {
        if t < self.from_s {
            return;
        }
        let x = m.positions_m();
        let c = Vec3::from(m.summary().centroid_m);
        for (track, &v) in self.tracks.iter_mut().zip(&self.vertices) {
            track.add(t, Vec3::from(x[v]), c, self.plane[0], self.plane[1]);
        }
    }

    /// The two tank-treading frequencies (Hz).
    pub fn frequencies(&self) -> serde_json::Value {
        serde_json::json!(self.tracks.iter().map(|t| t.frequency_hz()).collect::<Vec<_>>())
    }

    /// The angles the two marked vertices turned (rad).
    pub fn turned(&self) -> serde_json::Value {
        serde_json::json!(self.tracks.iter().map(|t| t.turned_rad()).collect::<Vec<_>>())
    }

    /// Principal lengths and deformation index (gyration tensor), the deformation of the
    /// section in the plane of x and the radial direction (R0 + R2 cos 2θ fit), and the
    /// mirror asymmetry about the channel's mid-planes y = L_y/2 and z = L_z/2 (0 for a
    /// shape symmetric about the axis).
    pub fn shape(&self, m: &CoupledMembrane) -> serde_json::Value {
        let x: Vec<Vec3> = m.positions_m().into_iter().map(Vec3::from).collect();
        let e = extents(&x);
        serde_json::json!({
            "lengths_m": e.lengths,
            "deformation_index": e.deformation_index(),
            "section_deformation": section_deformation(&x, self.plane[0], self.plane[1], 0.15 * e.lengths[2]),
            "mirror_asymmetry_y": mirror_asymmetry(&x, self.mid, Vec3::y()),
            "mirror_asymmetry_z": mirror_asymmetry(&x, self.mid, Vec3::z()),
        })
    }
}
