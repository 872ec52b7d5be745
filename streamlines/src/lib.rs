//! Streamlines of a velocity field sampled on a uniform lattice (the fluid frames' flow
//! window), in the cell's co-moving frame as the paper's figures draw them: the cell's
//! velocity is subtracted before integrating.
//!
//! A streamline is integrated in arc length, dx/ds = w/|w| with w = u − u_cell
//! (trilinear in the lattice), by classical RK4 with a step of a quarter lattice spacing,
//! both ways from its seed. It stops on leaving the window, where |w| falls below
//! [`STAGNATION_FRACTION`] of the window's largest |w| (a stagnation point), or after
//! [`MAX_STEPS`] steps each way. In a mid-plane the normal component of w is removed,
//! so the line stays in the plane.

/// Largest number of RK4 steps each way from a seed.
pub const MAX_STEPS: usize = 400;

/// |w| below this fraction of the window's largest |w| ends a streamline.
pub const STAGNATION_FRACTION: f64 = 1e-3;

/// A velocity field on a uniform lattice: `dims` points from `origin_m` with `spacing_m`,
/// `[u, v, w]` per point, x fastest (the fluid frame's payload).
#[derive(Debug, Clone)]
pub struct LatticeField<'a> {
    /// Position of the first point (m).
    pub origin_m: [f64; 3],
    /// Spacing per axis (m).
    pub spacing_m: [f64; 3],
    /// Points per axis.
    pub dims: [usize; 3],
    /// Velocities, `3 dims[0] dims[1] dims[2]` values.
    pub data: &'a [f64],
}

impl LatticeField<'_> {
    /// The trilinear velocity at `x`, `None` outside the lattice's box.
    pub fn at(&self, x: [f64; 3]) -> Option<[f64; 3]> {
        let mut i0 = [0usize; 3];
        let mut f = [0.0; 3];
        for a in 0..3 {
            let s = (x[a] - self.origin_m[a]) / self.spacing_m[a];
            let last = self.dims[a] as f64 - 1.0;
            if !(s >= 0.0 && s <= last) {
                // A flat axis (one point) accepts its own plane only.
                if !(self.dims[a] == 1 && s.abs() < 1e-9) {
                    return None;
                }
            }
            let base = (s.floor() as usize).min(self.dims[a].saturating_sub(2));
            i0[a] = base;
            f[a] = if self.dims[a] == 1 { 0.0 } else { s - base as f64 };
        }
        let idx = |i: usize, j: usize, k: usize| 3 * (i + self.dims[0] * (j + self.dims[1] * k));
        let mut out = [0.0; 3];
        for (dk, wk) in [(0, 1.0 - f[2]), (1, f[2])] {
            for (dj, wj) in [(0, 1.0 - f[1]), (1, f[1])] {
                for (di, wi) in [(0, 1.0 - f[0]), (1, f[0])] {
                    let w = wi * wj * wk;
                    if w == 0.0 {
                        continue;
                    }
                    let p = idx((i0[0] + di).min(self.dims[0] - 1), (i0[1] + dj).min(self.dims[1] - 1), (i0[2] + dk).min(self.dims[2] - 1));
                    for c in 0..3 {
                        out[c] += w * self.data[p + c];
                    }
                }
            }
        }
        Some(out)
    }

    /// The largest |u − offset| over the lattice points.
    pub fn max_speed(&self, offset: [f64; 3]) -> f64 {
        self.data.chunks_exact(3).map(|u| ((u[0] - offset[0]).powi(2) + (u[1] - offset[1]).powi(2) + (u[2] - offset[2]).powi(2)).sqrt()).fold(0.0, f64::max)
    }
}

/// How a streamline is traced.
#[derive(Debug, Clone, Copy)]
pub struct Tracing {
    /// Velocity subtracted from the field (the cell's, m/s).
    pub frame_velocity_m_s: [f64; 3],
    /// Unit normal of the plane the lines must stay in (`None`: 3-D).
    pub plane_normal: Option<[f64; 3]>,
}

/// Traces one streamline through `seed` both ways; the points run from the backward end
/// to the forward end (at least the seed itself when it is inside the lattice). `scale`
/// is the window's largest |u − u_cell| ([`LatticeField::max_speed`], computed once per
/// frame), against which stagnation is judged.
pub fn trace(field: &LatticeField, seed: [f64; 3], how: Tracing, scale: f64) -> Vec<[f64; 3]> {
    if field.at(seed).is_none() {
        return Vec::new();
    }
    if scale <= 0.0 {
        return vec![seed];
    }
    let h = 0.5 * field.spacing_m.iter().cloned().fold(f64::INFINITY, f64::min);
    let direction = |x: [f64; 3], sign: f64| -> Option<[f64; 3]> {
        let u = field.at(x)?;
        let mut w = [0, 1, 2].map(|c| u[c] - how.frame_velocity_m_s[c]);
        if let Some(n) = how.plane_normal {
            let d = w[0] * n[0] + w[1] * n[1] + w[2] * n[2];
            w = [0, 1, 2].map(|c| w[c] - d * n[c]);
        }
        let speed = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        (speed > STAGNATION_FRACTION * scale).then(|| w.map(|c| sign * c / speed))
    };
    let walk = |sign: f64| -> Vec<[f64; 3]> {
        let mut pts = Vec::new();
        let mut x = seed;
        for _ in 0..MAX_STEPS {
            let step = |x: [f64; 3], k: [f64; 3], a: f64| [0, 1, 2].map(|c| x[c] + a * h * k[c]);
            let Some(k1) = direction(x, sign) else { break };
            let Some(k2) = direction(step(x, k1, 0.5), sign) else { break };
            let Some(k3) = direction(step(x, k2, 0.5), sign) else { break };
            let Some(k4) = direction(step(x, k3, 1.0), sign) else { break };
            let next = [0, 1, 2].map(|c| x[c] + h / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c]));
            if field.at(next).is_none() {
                break;
            }
            x = next;
            pts.push(x);
        }
        pts
    };
    let mut line: Vec<[f64; 3]> = walk(-1.0).into_iter().rev().collect();
    line.push(seed);
    line.extend(walk(1.0));
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lattice(dims: [usize; 3], h: f64, f: impl Fn([f64; 3]) -> [f64; 3]) -> Vec<f64> {
        let mut data = Vec::new();
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    data.extend(f([i as f64 * h, j as f64 * h, k as f64 * h]));
                }
            }
        }
        data
    }

    /// Trilinear interpolation is exact for a linear field.
    #[test]
    fn interpolation_is_exact_for_linear_fields() {
        let dims = [5, 4, 3];
        let data = lattice(dims, 0.5, |x| [x[0] + 2.0 * x[1], -x[2], 3.0]);
        let f = LatticeField { origin_m: [0.0; 3], spacing_m: [0.5; 3], dims, data: &data };
        let u = f.at([1.3, 0.7, 0.9]).unwrap();
        assert!((u[0] - (1.3 + 1.4)).abs() < 1e-12 && (u[1] + 0.9).abs() < 1e-12 && (u[2] - 3.0).abs() < 1e-12);
        assert!(f.at([2.1, 0.0, 0.0]).is_none());
        assert!(f.at([-0.1, 0.0, 0.0]).is_none());
    }

    /// A rigid rotation about the lattice's centre (in the co-moving frame of a translating
    /// cell: the translation is subtracted) has circular streamlines: the traced radius
    /// stays within 0.5 % of the seed's.
    #[test]
    fn rotation_gives_circles_in_the_comoving_frame() {
        let dims = [41, 41, 3];
        let h = 0.1;
        let c = [2.0, 2.0, 0.1];
        let drift = [0.3, -0.2, 0.0];
        let data = lattice(dims, h, |x| [-(x[1] - c[1]) + drift[0], (x[0] - c[0]) + drift[1], 0.0]);
        let f = LatticeField { origin_m: [0.0; 3], spacing_m: [h; 3], dims, data: &data };
        let how = Tracing { frame_velocity_m_s: drift, plane_normal: Some([0.0, 0.0, 1.0]) };
        let line = trace(&f, [2.0 + 1.2, 2.0, 0.1], how, f.max_speed(drift));
        assert!(line.len() > 100, "{} points", line.len());
        for p in &line {
            let r = ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).sqrt();
            assert!((r - 1.2).abs() < 0.006, "radius {r}");
            assert!((p[2] - 0.1).abs() < 1e-12);
        }
    }

    /// A uniform stream gives a straight line through the whole window, ending at its
    /// faces, and a seed outside the window gives no line.
    #[test]
    fn uniform_flow_gives_straight_lines_that_end_at_the_window() {
        let dims = [11, 5, 5];
        let data = lattice(dims, 1.0, |_| [2.0, 0.0, 0.0]);
        let f = LatticeField { origin_m: [0.0; 3], spacing_m: [1.0; 3], dims, data: &data };
        let still = Tracing { frame_velocity_m_s: [0.0; 3], plane_normal: None };
        let line = trace(&f, [5.0, 2.0, 2.0], still, f.max_speed([0.0; 3]));
        assert!((line.first().unwrap()[0] - 0.0).abs() < 0.26 && (line.last().unwrap()[0] - 10.0).abs() < 0.26);
        assert!(line.iter().all(|p| (p[1] - 2.0).abs() < 1e-12 && (p[2] - 2.0).abs() < 1e-12));
        assert!(trace(&f, [12.0, 2.0, 2.0], still, 2.0).is_empty());
        // In the frame moving with the stream nothing moves: the line is the seed.
        let moving = Tracing { frame_velocity_m_s: [2.0, 0.0, 0.0], plane_normal: None };
        assert_eq!(trace(&f, [5.0, 2.0, 2.0], moving, f.max_speed([2.0, 0.0, 0.0])).len(), 1);
    }
}
