//! Keeping cytosol particles inside the membrane.
//!
//! * [`is_inside`] / [`count_outside`]: ray-parity inside test over a closed triangle mesh,
//!   checked against the winding number (sum of signed solid angles, Van Oosterom &
//!   Strackee 1983, [`is_inside_by_winding`]).
//! * [`bounce_back`]: continuous collision detection of particles moving linearly during a
//!   step against triangles whose vertices move linearly, with bounce-back reflection
//!   relative to the local wall velocity and the opposite momentum given to the vertices.

use crate::geometry::Vec3;
use rayon::prelude::*;

/// Signed solid angle subtended at `p` by triangle (x1, x2, x3) (Van Oosterom–Strackee):
/// positive when `p` is on the inner side of an outward-oriented triangle.
#[inline]
pub fn solid_angle(p: &Vec3, x1: &Vec3, x2: &Vec3, x3: &Vec3) -> f64 {
    let (a, b, c) = (x1 - p, x2 - p, x3 - p);
    let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
    let num = a.dot(&b.cross(&c));
    let den = la * lb * lc + a.dot(&b) * lc + a.dot(&c) * lb + b.dot(&c) * la;
    2.0 * num.atan2(den)
}

/// Winding number of the closed mesh around `p`: Σ Ω / 4π (≈ 1 inside, ≈ 0 outside for an
/// outward-oriented mesh).
pub fn winding_number(p: &Vec3, x: &[Vec3], triangles: &[[usize; 3]]) -> f64 {
    let s: f64 = triangles.iter().map(|t| solid_angle(p, &x[t[0]], &x[t[1]], &x[t[2]])).sum();
    s / (4.0 * std::f64::consts::PI)
}

/// Winding-number (solid-angle) inside test: true if `p` is inside the closed
/// outward-oriented triangle mesh (`x` vertices, `triangles` index triples), i.e. the sum
/// of signed solid angles exceeds 2π (it is ≈ 4π inside and ≈ 0 outside). Robust for any
/// closed mesh, but one atan2 per triangle: the reference for [`is_inside`].
pub fn is_inside_by_winding(p: &Vec3, x: &[Vec3], triangles: &[[usize; 3]]) -> bool {
    winding_number(p, x, triangles) > 0.5
}

/// A fixed ray direction with irrational-looking components, so that a ray through an
/// edge or a vertex of the mesh has probability zero for particles placed by dynamics.
const RAY: Vec3 = Vec3::new(0.267_261_241_912_424_4, 0.534_522_483_824_848_8, 0.801_783_725_737_273_2);

/// Inside test by ray parity: `p` is inside a closed mesh when the ray from `p` along a
/// fixed generic direction crosses an odd number of triangles (Möller–Trumbore). About
/// ten times cheaper than the winding number (no trigonometry) and equal to it on every
/// point tested (`containment` tests); the solver runs it on every particle at every check.
pub fn is_inside(p: &Vec3, x: &[Vec3], triangles: &[[usize; 3]]) -> bool {
    let mut crossings = 0usize;
    for t in triangles {
        let (a, b, c) = (&x[t[0]], &x[t[1]], &x[t[2]]);
        let (e1, e2) = (b - a, c - a);
        let q = RAY.cross(&e2);
        let det = e1.dot(&q);
        if det.abs() < 1e-300 {
            continue; // ray parallel to the triangle's plane
        }
        let inv = 1.0 / det;
        let s = p - a;
        let u = s.dot(&q) * inv;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let r = s.cross(&e1);
        let v = RAY.dot(&r) * inv;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        if e2.dot(&r) * inv > 0.0 {
            crossings += 1;
        }
    }
    crossings % 2 == 1
}

/// Number of `points` not inside the mesh (parallel over points).
pub fn count_outside(points: &[Vec3], x: &[Vec3], triangles: &[[usize; 3]]) -> usize {
    points.par_iter().filter(|p| !is_inside(p, x, triangles)).count()
}

/// Indices of the `points` not inside the mesh, in order (parallel over points).
pub fn outside_indices(points: &[Vec3], x: &[Vec3], triangles: &[[usize; 3]]) -> Vec<usize> {
    points.par_iter().enumerate().filter(|(_, p)| !is_inside(p, x, triangles)).map(|(i, _)| i).collect()
}

/// Statistics of one [`bounce_back`] call.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BounceStats {
    /// Number of particles reflected.
    pub collisions: usize,
    /// Particle–triangle pairs that passed the bounding-box prefilter and were solved.
    pub candidates: usize,
    /// Total momentum given to the membrane vertices (= −momentum change of the particles).
    pub impulse_on_membrane: Vec3,
}

/// A uniform grid over the triangles' swept boxes of a motion x_old → x_new: what
/// [`bounce_back`] searches for the triangles a particle may cross. Built once for a coupled
/// step, it serves every sub-step of that step ([`bounce_back_on_grid`]): the markers move on
/// straight lines, so a sub-step's swept box lies inside the step's, and a particle's query
/// returns every triangle whose sub-step box it overlaps (plus a few the sub-step's own
/// boxes then filter out, so the result is the same bit for bit). That holds for positions
/// computed as x_old + V t with 0 ≤ t ≤ the grid's T, as the coupled cytosol moves its
/// markers (rounded products and sums are monotone in t, so they stay inside the step's box);
/// another interpolation could step outside it by an ulp.
pub struct TriangleGrid {
    lo: Vec3,
    /// The upper corner of the triangles' boxes: a query box beyond it meets none.
    hi: Vec3,
    /// The number of triangles gridded (a search with another mesh is refused).
    triangles: usize,
    inv_h: f64,
    n: [usize; 3],
    start: Vec<usize>,
    items: Vec<usize>,
}

/// Every triangle's bounding box over a linear motion of its vertices from `x_old` to
/// `x_new`, padded by 10⁻⁹ of its extent (a particle grazing a face is not lost to rounding).
fn swept_boxes(x_old: &[Vec3], x_new: &[Vec3], triangles: &[[usize; 3]]) -> Vec<(Vec3, Vec3)> {
    triangles
        .iter()
        .map(|t| {
            let mut lo = x_old[t[0]];
            let mut hi = lo;
            for &k in t {
                for p in [&x_old[k], &x_new[k]] {
                    lo = lo.inf(p);
                    hi = hi.sup(p);
                }
            }
            let pad = 1e-9 * (hi - lo).max() + 1e-300;
            (lo - Vec3::repeat(pad), hi + Vec3::repeat(pad))
        })
        .collect()
}

impl TriangleGrid {
    /// The grid of `triangles` over the motion of their vertices from `x_old` to `x_new`.
    pub fn swept(x_old: &[Vec3], x_new: &[Vec3], triangles: &[[usize; 3]]) -> Self {
        assert_eq!(x_old.len(), x_new.len());
        Self::new(&swept_boxes(x_old, x_new, triangles))
    }

    fn new(boxes: &[(Vec3, Vec3)]) -> Self {
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        let mut mean_ext = 0.0;
        for (a, b) in boxes {
            lo = lo.inf(a);
            hi = hi.sup(b);
            mean_ext += (b - a).max();
        }
        mean_ext /= boxes.len().max(1) as f64;
        let ext = hi - lo;
        let mut h = mean_ext.max(1e-12 * ext.max()).max(f64::MIN_POSITIVE);
        // Cap the number of cells at a few per triangle. A non-finite extent (a vertex at
        // infinity or NaN, which the callers' checks stop first) gets one cell, not a loop.
        let cap = (4 * boxes.len()).max(64) as f64;
        if !ext.iter().all(|e| e.is_finite()) {
            h = f64::INFINITY;
        }
        while h.is_finite() {
            let cells: f64 = (0..3).map(|a| (ext[a] / h).floor() + 1.0).product();
            if cells <= cap {
                break;
            }
            h *= 1.25;
        }
        let n = [0, 1, 2].map(|a| ((ext[a] / h).floor() as usize + 1).max(1));
        let mut g = TriangleGrid { lo, hi, triangles: boxes.len(), inv_h: 1.0 / h, n, start: vec![0; n[0] * n[1] * n[2] + 1], items: Vec::new() };
        // Each triangle's cell range once; a counting pass, then the fill.
        let ranges: Vec<([usize; 3], [usize; 3])> = boxes.iter().map(|(a, b)| (g.cell(a), g.cell(b))).collect();
        let each_cell = |(c0, c1): &([usize; 3], [usize; 3]), f: &mut dyn FnMut(usize)| {
            for z in c0[2]..=c1[2] {
                for y in c0[1]..=c1[1] {
                    for x in c0[0]..=c1[0] {
                        f((z * n[1] + y) * n[0] + x);
                    }
                }
            }
        };
        for r in &ranges {
            each_cell(r, &mut |c| g.start[c + 1] += 1);
        }
        for c in 0..g.start.len() - 1 {
            g.start[c + 1] += g.start[c];
        }
        g.items = vec![0; g.start[g.start.len() - 1]];
        let mut fill = g.start.clone();
        for (t, r) in ranges.iter().enumerate() {
            each_cell(r, &mut |c| {
                g.items[fill[c]] = t;
                fill[c] += 1;
            });
        }
        g
    }

    /// The cell of `p`, clamped to the grid (NaN to cell 0). For s ≥ 0 the saturating cast
    /// truncates, which is the floor: no call of libm's `floor`, which the baseline x86-64
    /// target does not inline (it was most of the grid's cost).
    #[inline]
    fn cell(&self, p: &Vec3) -> [usize; 3] {
        let mut c = [0; 3];
        for a in 0..3 {
            let s = (p[a] - self.lo[a]) * self.inv_h;
            c[a] = if s >= 0.0 { (s as usize).min(self.n[a] - 1) } else { 0 };
        }
        c
    }

    /// Triangles whose cells overlap box [a, b] (deduplicated, sorted) into `out`.
    fn query(&self, a: &Vec3, b: &Vec3, out: &mut Vec<usize>) {
        out.clear();
        for ax in 0..3 {
            if b[ax] < self.lo[ax] || a[ax] > self.hi[ax] {
                return;
            }
        }
        let (c0, c1) = (self.cell(a), self.cell(b));
        for z in c0[2]..=c1[2] {
            for y in c0[1]..=c1[1] {
                for x in c0[0]..=c1[0] {
                    let c = (z * self.n[1] + y) * self.n[0] + x;
                    out.extend_from_slice(&self.items[self.start[c]..self.start[c + 1]]);
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}

/// Coplanarity polynomial of a point moving p0 → p1 and a triangle (a, b, c) moving
/// linearly: f(t) = ((b−a) × (c−a))·(p − a) at time t ∈ [0, 1], as coefficients c0..c3.
/// f > 0 means p is on the side the (right-handed) normal points to.
fn coplanarity_cubic(p0: &Vec3, p1: &Vec3, t0: [&Vec3; 3], t1: [&Vec3; 3]) -> [f64; 4] {
    let e1 = t0[1] - t0[0];
    let e2 = t0[2] - t0[0];
    let q = p0 - t0[0];
    let de1 = (t1[1] - t1[0]) - e1;
    let de2 = (t1[2] - t1[0]) - e2;
    let dq = (p1 - t1[0]) - q;
    let n0 = e1.cross(&e2);
    let n1 = e1.cross(&de2) + de1.cross(&e2);
    let n2 = de1.cross(&de2);
    [n0.dot(&q), n0.dot(&dq) + n1.dot(&q), n1.dot(&dq) + n2.dot(&q), n2.dot(&dq)]
}

#[inline]
fn horner(c: &[f64; 4], t: f64) -> f64 {
    ((c[3] * t + c[2]) * t + c[1]) * t + c[0]
}

/// Roots of f in [0, 1] where f changes sign (or reaches zero), in increasing order, each
/// with the sign of f just before it (the side the point comes from). Monotone pieces are
/// separated at the critical points (roots of f', solved stably; degenerate lower-order
/// cases fall out naturally) and each sign change is bisected to full precision.
/// A start exactly on the plane (f(0) = 0) counts as a crossing only if f then becomes
/// positive (leaving to the normal side), with origin side −1.
fn crossings(c: &[f64; 4], out: &mut Vec<(f64, f64)>) {
    out.clear();
    let mut ts = [0.0f64; 4];
    let mut m = 0;
    ts[m] = 0.0;
    m += 1;
    // f'(t) = 3 c3 t² + 2 c2 t + c1.
    let (qa, qb, qc) = (3.0 * c[3], 2.0 * c[2], c[1]);
    let mut crit = [f64::NAN; 2];
    if qa == 0.0 {
        if qb != 0.0 {
            crit[0] = -qc / qb;
        }
    } else {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let s = disc.sqrt();
            let qq = -0.5 * (qb + if qb >= 0.0 { s } else { -s });
            if qq != 0.0 {
                crit = [qq / qa, qc / qq];
            } else {
                crit = [0.0, 0.0];
            }
        }
    }
    if crit[0] > crit[1] {
        crit.swap(0, 1);
    }
    for &t in &crit {
        if t > 0.0 && t < 1.0 {
            ts[m] = t;
            m += 1;
        }
    }
    ts[m] = 1.0;
    m += 1;
    if c.iter().all(|&v| v == 0.0) {
        return; // moving within the plane: no crossing
    }
    for w in 0..m - 1 {
        let (mut ta, mut tb) = (ts[w], ts[w + 1]);
        if tb <= ta {
            continue;
        }
        let (fa, fb) = (horner(c, ta), horner(c, tb));
        if fa == 0.0 {
            if ta == 0.0 && fb > 0.0 {
                out.push((0.0, -1.0));
            }
            continue;
        }
        if fb == 0.0 {
            out.push((tb, fa.signum()));
            continue;
        }
        if (fa > 0.0) == (fb > 0.0) {
            continue;
        }
        let sa = fa.signum();
        for _ in 0..200 {
            let tm = 0.5 * (ta + tb);
            if tm <= ta || tm >= tb {
                break;
            }
            let fm = horner(c, tm);
            if fm == 0.0 {
                tb = tm;
                break;
            }
            if fm.signum() == sa {
                ta = tm;
            } else {
                tb = tm;
            }
        }
        out.push((tb, sa));
    }
}

/// Barycentric weights of q in triangle (a, b, c) projected on its plane.
#[inline]
fn barycentric(q: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> Option<[f64; 3]> {
    let e1 = b - a;
    let e2 = c - a;
    let n = e1.cross(&e2);
    let n2 = n.norm_squared();
    if n2 == 0.0 {
        return None;
    }
    let d = q - a;
    let w1 = d.cross(&e2).dot(&n) / n2;
    let w2 = e1.cross(&d).dot(&n) / n2;
    Some([1.0 - w1 - w2, w1, w2])
}

/// A detected collision of one particle.
struct Hit {
    t: f64,
    tri: usize,
    w: [f64; 3],
    side: f64,
}

/// Tolerance on barycentric weights so that hits on shared edges are not lost.
const EDGE_TOL: f64 = 1e-9;

/// How the membrane answers a bounce-back.
pub enum Wall<'a> {
    /// Vertices of mass `vertex_mass` that recoil: a two-body collision.
    Recoiling {
        /// The vertices' velocities, changed by the recoil.
        velocities: &'a mut [Vec3],
        /// Mass of a vertex.
        vertex_mass: f64,
    },
    /// Vertices whose motion is prescribed (infinitely heavy: the particle's velocity
    /// relative to the wall point is reversed, u_new = 2 u_wall − u_old); the momentum
    /// the wall takes, −Δp w_k on vertex k, is added to `impulses` (the coupled membrane
    /// passes it on to the plasma as a force).
    Prescribed {
        /// Momentum received by each vertex, accumulated.
        impulses: &'a mut [Vec3],
    },
}

/// Continuous collision and bounce-back of particles on a moving triangle mesh.
///
/// Particles move linearly from `p_old` to `p_new` during the step; triangle vertices move
/// linearly from `x_old` to `x_new`. For each particle the earliest time t ∈ [0, 1] at which
/// it lies in the plane of a moving triangle and inside it (roots of the cubic coplanarity
/// condition) is found. The particle's velocity `vel` is reflected relative to the local
/// wall velocity u_wall = Σ w_k (x_new − x_old)_k / dt (barycentric weights w at the hit) as
/// a two-body collision with the wall point of effective mass 1/Σ(w_k²/M): the relative
/// velocity is reversed, momentum and energy are conserved (an infinitely heavy wall,
/// u_new = 2 u_wall − u_old, is the limit M → ∞). The particle is placed on its original side
/// of the triangle's end position, a small fraction (1 %) of the relative displacement off
/// the hit point, and the vertices of a [`Wall::Recoiling`] receive the opposite momentum
/// change weighted by w in their velocities (masses `particle_mass`, `vertex_mass`), so total
/// momentum is conserved; a [`Wall::Prescribed`] one (the limit M → ∞) records it as impulses.
/// A uniform grid over the swept triangle boxes keeps the cost ~linear. The result does not
/// depend on the thread count (impulses are applied in particle order).
#[allow(clippy::too_many_arguments)]
pub fn bounce_back(
    p_old: &[Vec3],
    p_new: &mut [Vec3],
    vel: &mut [Vec3],
    particle_mass: f64,
    x_old: &[Vec3],
    x_new: &[Vec3],
    wall: Wall<'_>,
    triangles: &[[usize; 3]],
    dt: f64,
) -> BounceStats {
    if triangles.is_empty() || p_old.is_empty() {
        return BounceStats::default();
    }
    assert_eq!(x_old.len(), x_new.len());
    // The motion's boxes serve both the grid and the per-triangle filter.
    let boxes = swept_boxes(x_old, x_new, triangles);
    bounce_back_in(&TriangleGrid::new(&boxes), &boxes, p_old, p_new, vel, particle_mass, x_old, x_new, wall, triangles, dt)
}

/// [`bounce_back`] with a grid built beforehand over a motion that contains this one
/// ([`TriangleGrid::swept`] of the coupled step, searched by each sub-step): the same
/// result, bit for bit, as with the grid of this motion alone.
#[allow(clippy::too_many_arguments)]
pub fn bounce_back_on_grid(
    grid: &TriangleGrid,
    p_old: &[Vec3],
    p_new: &mut [Vec3],
    vel: &mut [Vec3],
    particle_mass: f64,
    x_old: &[Vec3],
    x_new: &[Vec3],
    wall: Wall<'_>,
    triangles: &[[usize; 3]],
    dt: f64,
) -> BounceStats {
    assert_eq!(x_old.len(), x_new.len());
    bounce_back_in(grid, &swept_boxes(x_old, x_new, triangles), p_old, p_new, vel, particle_mass, x_old, x_new, wall, triangles, dt)
}

/// The search and reflection of [`bounce_back`] on `grid`, filtering by this motion's
/// `boxes` (one per triangle).
#[allow(clippy::too_many_arguments)]
fn bounce_back_in(
    grid: &TriangleGrid,
    boxes: &[(Vec3, Vec3)],
    p_old: &[Vec3],
    p_new: &mut [Vec3],
    vel: &mut [Vec3],
    particle_mass: f64,
    x_old: &[Vec3],
    x_new: &[Vec3],
    mut wall: Wall<'_>,
    triangles: &[[usize; 3]],
    dt: f64,
) -> BounceStats {
    assert_eq!(p_old.len(), p_new.len());
    assert_eq!(p_old.len(), vel.len());
    assert_eq!(grid.triangles, triangles.len(), "the grid was built for another mesh");
    let mut stats = BounceStats::default();
    if triangles.is_empty() || p_old.is_empty() {
        return stats;
    }
    let p_new_ro: &[Vec3] = p_new;
    let results: Vec<(Option<Hit>, usize)> = (0..p_old.len())
        .into_par_iter()
        .with_min_len(32)
        .map_init(
            || (Vec::new(), Vec::new()),
            |(cand, roots), i| {
                let (p0, p1) = (&p_old[i], &p_new_ro[i]);
                let (blo, bhi) = (p0.inf(p1), p0.sup(p1));
                grid.query(&blo, &bhi, cand);
                let mut best: Option<Hit> = None;
                let mut tested = 0;
                for &ti in cand.iter() {
                    let (tlo, thi) = &boxes[ti];
                    if (0..3).any(|a| bhi[a] < tlo[a] || blo[a] > thi[a]) {
                        continue;
                    }
                    tested += 1;
                    let t = &triangles[ti];
                    let t0 = [&x_old[t[0]], &x_old[t[1]], &x_old[t[2]]];
                    let t1 = [&x_new[t[0]], &x_new[t[1]], &x_new[t[2]]];
                    let c = coplanarity_cubic(p0, p1, t0, t1);
                    crossings(&c, roots);
                    for &(tr, side) in roots.iter() {
                        if best.as_ref().is_some_and(|b| tr >= b.t) {
                            break;
                        }
                        let at = |a: &Vec3, b: &Vec3| a + (b - a) * tr;
                        let q = at(p0, p1);
                        let Some(w) = barycentric(&q, &at(t0[0], t1[0]), &at(t0[1], t1[1]), &at(t0[2], t1[2])) else {
                            continue;
                        };
                        if w.iter().all(|&wk| wk >= -EDGE_TOL) {
                            best = Some(Hit { t: tr, tri: ti, w, side });
                            break;
                        }
                    }
                }
                (best, tested)
            },
        )
        .collect();
    for (i, (hit, tested)) in results.into_iter().enumerate() {
        stats.candidates += tested;
        let Some(h) = hit else { continue };
        let tri = triangles[h.tri];
        let mut w = h.w.map(|x| x.max(0.0));
        let ws: f64 = w.iter().sum();
        w = w.map(|x| x / ws);
        let interp = |x: &[Vec3]| tri.iter().zip(&w).fold(Vec3::zeros(), |s, (&k, &wk)| s + x[k] * wk);
        let (xw0, xw1) = (interp(x_old), interp(x_new));
        let u_wall = (xw1 - xw0) / dt;
        let u_old = vel[i];
        // Two-body bounce-back: the relative velocity u − u_wall is reversed in the frame of
        // the particle and the wall point, whose effective mass is 1/Σ(w_k²/M). The impulse
        // J = −2μ(u − u_wall) with the reduced mass μ conserves momentum and kinetic energy.
        // Treating free vertices as infinitely heavy (u_new = 2u_wall − u) would not, and
        // heated the cytosol of the stretching test until a particle ran away; a prescribed
        // wall is that limit by construction (its work is the plasma's, the thermostat
        // takes the heat).
        let inv_wall_mass: f64 = match &wall {
            Wall::Recoiling { vertex_mass, .. } => w.iter().map(|wk| wk * wk).sum::<f64>() / vertex_mass,
            Wall::Prescribed { .. } => 0.0,
        };
        let mu = 1.0 / (1.0 / particle_mass + inv_wall_mass);
        let dp = -2.0 * mu * (u_old - u_wall);
        vel[i] = u_old + dp / particle_mass;
        for (&k, &wk) in tri.iter().zip(&w) {
            match &mut wall {
                Wall::Recoiling { velocities, vertex_mass } => velocities[k] -= dp * (wk / *vertex_mass),
                Wall::Prescribed { impulses } => impulses[k] -= dp * wk,
            }
        }
        stats.impulse_on_membrane -= dp;
        stats.collisions += 1;
        // Place the particle on its original side of the triangle's end position.
        let (a1, b1, c1) = (&x_new[tri[0]], &x_new[tri[1]], &x_new[tri[2]]);
        let n1 = (b1 - a1).cross(&(c1 - a1));
        let nn = n1.norm();
        let d_rel = (p_new[i] - p_old[i]) - (xw1 - xw0);
        let mut delta = (0.01 * d_rel.norm()).max(1e-7 * nn.sqrt()).max(1e-300);
        let nhat = if nn > 0.0 { n1 / nn } else { Vec3::zeros() };
        let mut p = xw1 + nhat * (h.side * delta);
        for _ in 0..20 {
            if (p - a1).dot(&n1) * h.side > 0.0 {
                break;
            }
            delta *= 4.0;
            p = xw1 + nhat * (h.side * delta);
        }
        p_new[i] = p;
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::{gaussian, key, uniform};

    /// Unit cube [0,1]³, 12 outward-oriented triangles.
    fn cube() -> (Vec<Vec3>, Vec<[usize; 3]>) {
        let x: Vec<Vec3> = (0..8).map(|i| Vec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64)).collect();
        // Faces as quads (counter-clockwise seen from outside).
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let mut t = Vec::new();
        for q in quads {
            t.push([q[0], q[1], q[2]]);
            t.push([q[0], q[2], q[3]]);
        }
        (x, t)
    }

    fn octahedron() -> (Vec<Vec3>, Vec<[usize; 3]>) {
        let x = vec![Vec3::x(), -Vec3::x(), Vec3::y(), -Vec3::y(), Vec3::z(), -Vec3::z()];
        let t = vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
        (x, t)
    }

    /// Icosphere of radius 1 with `levels` subdivisions.
    fn icosphere(levels: usize) -> (Vec<Vec3>, Vec<[usize; 3]>) {
        let p = (1.0 + 5f64.sqrt()) / 2.0;
        let mut x: Vec<Vec3> = [
            [-1.0, p, 0.0],
            [1.0, p, 0.0],
            [-1.0, -p, 0.0],
            [1.0, -p, 0.0],
            [0.0, -1.0, p],
            [0.0, 1.0, p],
            [0.0, -1.0, -p],
            [0.0, 1.0, -p],
            [p, 0.0, -1.0],
            [p, 0.0, 1.0],
            [-p, 0.0, -1.0],
            [-p, 0.0, 1.0],
        ]
        .iter()
        .map(|v| Vec3::new(v[0], v[1], v[2]).normalize())
        .collect();
        let mut t: Vec<[usize; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..levels {
            let mut mid = std::collections::HashMap::new();
            let mut nt = Vec::new();
            for tr in &t {
                let mut m = [0; 3];
                for e in 0..3 {
                    let (a, b) = (tr[e], tr[(e + 1) % 3]);
                    let k = (a.min(b), a.max(b));
                    m[e] = *mid.entry(k).or_insert_with(|| {
                        x.push(((x[a] + x[b]) / 2.0).normalize());
                        x.len() - 1
                    });
                }
                nt.push([tr[0], m[0], m[2]]);
                nt.push([tr[1], m[1], m[0]]);
                nt.push([tr[2], m[2], m[1]]);
                nt.push([m[0], m[1], m[2]]);
            }
            t = nt;
        }
        (x, t)
    }

    fn momentum(vp: &[Vec3], mp: f64, vm: &[Vec3], mv: f64) -> Vec3 {
        vp.iter().fold(Vec3::zeros(), |s, v| s + v * mp) + vm.iter().fold(Vec3::zeros(), |s, v| s + v * mv)
    }

    #[test]
    fn ray_parity_agrees_with_the_winding_number_on_an_rbc_mesh() {
        let mesh = crate::mesh::Mesh::evans_fung(500, 8.0).unwrap();
        let (x, t) = (&mesh.vertices, &mesh.triangles);
        let (mut inside, mut n) = (0, 0);
        for i in 0..4000 {
            let k = key(11, 0, i, i, 3);
            let p = Vec3::new(uniform(k, 0) * 9.0 - 4.5, uniform(k, 1) * 9.0 - 4.5, uniform(k, 2) * 3.0 - 1.5);
            let a = is_inside(&p, x, t);
            assert_eq!(a, is_inside_by_winding(&p, x, t), "disagree at {p}");
            inside += a as usize;
            n += 1;
        }
        // A real mix: the cell fills roughly a third of this box.
        assert!(inside > n / 10 && inside < n / 2, "{inside} of {n} inside");
    }

    #[test]
    fn inside_outside_on_cube_octahedron_and_sphere() {
        let (x, t) = cube();
        let (_, vol) = crate::geometry::area_and_volume(&x, &t);
        assert!((vol - 1.0).abs() < 1e-12, "cube must be outward oriented");
        for p in [[0.5, 0.5, 0.5], [0.01, 0.99, 0.5], [0.999, 0.001, 0.999], [0.2, 0.7, 0.1]] {
            let p = Vec3::new(p[0], p[1], p[2]);
            assert!(is_inside(&p, &x, &t), "{p} should be inside");
            assert!((winding_number(&p, &x, &t) - 1.0).abs() < 1e-9);
        }
        for p in [[1.5, 0.5, 0.5], [-0.01, 0.5, 0.5], [0.5, 0.5, 1.001], [3.0, -2.0, 7.0], [1.01, 1.01, 1.01]] {
            let p = Vec3::new(p[0], p[1], p[2]);
            assert!(!is_inside(&p, &x, &t), "{p} should be outside");
            assert!(winding_number(&p, &x, &t).abs() < 1e-9);
        }
        let (x, t) = octahedron();
        assert!(crate::geometry::area_and_volume(&x, &t).1 > 0.0);
        assert!(is_inside(&Vec3::new(0.3, 0.3, 0.3), &x, &t));
        assert!(!is_inside(&Vec3::new(0.4, 0.4, 0.4), &x, &t)); // |x|+|y|+|z| = 1.2 > 1
        assert!(is_inside(&Vec3::new(-0.1, 0.2, -0.6), &x, &t));
        assert!(!is_inside(&Vec3::new(0.0, 0.0, 1.2), &x, &t));
        let (x, t) = icosphere(2);
        let pts: Vec<Vec3> = (0..500)
            .map(|i| {
                let k = key(5, 0, i, i, 1);
                Vec3::new(uniform(k, 0), uniform(k, 1), uniform(k, 2)) * 2.4 - Vec3::repeat(1.2)
            })
            .collect();
        // Inradius of the level-2 icosphere is > 0.98; it is inscribed in the unit sphere.
        let far = pts.iter().filter(|p| p.norm() > 1.0).count();
        let band = pts.iter().filter(|p| p.norm() >= 0.98 && p.norm() <= 1.0).count();
        let outside = count_outside(&pts, &x, &t);
        assert!(outside >= far && outside <= far + band, "{outside} vs {far} + {band}");
        assert!(far > 100 && far < 450, "{far}");
        assert!(pts.iter().filter(|p| p.norm() > 1.0).all(|p| !is_inside(p, &x, &t)));
        assert!(pts.iter().filter(|p| p.norm() < 0.98).all(|p| is_inside(p, &x, &t)));
    }

    #[test]
    fn particle_through_static_face_is_reflected_and_momentum_conserved() {
        let (x, t) = cube();
        let (mp, mv, dt) = (1.0, 3.0, 0.2);
        let p_old = vec![Vec3::new(0.3, 0.6, 0.9)];
        let mut vel = vec![Vec3::new(0.2, -0.1, 1.0)];
        let mut p_new = vec![p_old[0] + vel[0] * dt];
        assert!(!is_inside(&p_new[0], &x, &t));
        // Vertices at rest, consistent with the static positions (u_wall = 0).
        let mut vm = vec![Vec3::zeros(); 8];
        let before = momentum(&vel, mp, &vm, mv);
        let s = bounce_back(&p_old, &mut p_new, &mut vel, mp, &x, &x, Wall::Recoiling { velocities: &mut vm, vertex_mass: mv }, &t, dt);
        assert_eq!(s.collisions, 1);
        assert!(is_inside(&p_new[0], &x, &t), "ended at {}", p_new[0]);
        assert!(p_new[0].z < 1.0 && p_new[0].z > 0.99);
        // A static wall of finite mass: the velocity is reversed and scaled by 2μ/m − 1.
        let u0 = Vec3::new(0.2, -0.1, 1.0);
        let scale = -vel[0].dot(&u0) / u0.norm_squared();
        assert!((vel[0] + scale * u0).norm() < 1e-14 && scale > 0.0 && scale < 1.0, "reversed: {}", vel[0]);
        let after = momentum(&vel, mp, &vm, mv);
        assert!((after - before).norm() < 1e-12, "momentum {before} -> {after}");
        assert!((s.impulse_on_membrane - (u0 - vel[0]) * mp).norm() < 1e-12);
        let energy =
            |v: &[Vec3], vm: &[Vec3]| 0.5 * mp * v.iter().map(|u| u.norm_squared()).sum::<f64>() + 0.5 * mv * vm.iter().map(|u| u.norm_squared()).sum::<f64>();
        let e0 = energy(&[u0], &[Vec3::zeros(); 8]);
        assert!((energy(&vel, &vm) - e0).abs() < 1e-12 * e0, "kinetic energy not conserved");
        // Only the vertices of the top face received momentum.
        for (k, v) in vm.iter().enumerate() {
            if k < 4 {
                assert_eq!(*v, Vec3::zeros());
            }
        }
    }

    #[test]
    fn particle_moving_parallel_to_a_face_is_not_reflected() {
        let (xc, tc) = cube();
        let (xo, to) = octahedron();
        let cases = [
            // (mesh, from, to, must reach the solver): cube faces, offset and in-plane;
            // octahedron face x+y+z = 1, moving along (−1, 1, 0) in the plane x+y+z = 0.9.
            (&xc, &tc, [0.3, 0.5, 0.95], [0.6, 0.5, 0.95], false),
            (&xc, &tc, [0.3, 0.5, 1.05], [0.8, 0.2, 1.05], false),
            (&xc, &tc, [0.3, 0.5, 1.0], [0.6, 0.5, 1.0], true),
            (&xo, &to, [0.5, 0.2, 0.2], [0.2, 0.5, 0.2], true),
        ];
        for (x, t, a, b, solved) in cases {
            let p_old = vec![Vec3::new(a[0], a[1], a[2])];
            let mut p_new = vec![Vec3::new(b[0], b[1], b[2])];
            let mut vel = vec![(p_new[0] - p_old[0]) / 0.1];
            let v0 = vel[0];
            let mut vm = vec![Vec3::zeros(); x.len()];
            let s = bounce_back(&p_old, &mut p_new, &mut vel, 1.0, x, x, Wall::Recoiling { velocities: &mut vm, vertex_mass: 1.0 }, t, 0.1);
            assert_eq!(s.collisions, 0, "{a:?} -> {b:?}");
            if solved {
                assert!(s.candidates > 0, "prefilter must have offered the face");
            }
            assert_eq!(vel[0], v0);
            assert_eq!(p_new[0], Vec3::new(b[0], b[1], b[2]));
            assert!(vm.iter().all(|v| *v == Vec3::zeros()));
        }
    }

    #[test]
    fn moving_triangles_hit_static_particles() {
        // Translating triangle sweeping through a resting particle.
        let x0 = vec![Vec3::zeros(), Vec3::x(), Vec3::y()];
        let x1: Vec<Vec3> = x0.iter().map(|p| p + Vec3::new(0.0, 0.0, 0.5)).collect();
        let t = vec![[0, 1, 2]];
        let dt = 0.1;
        let p_old = vec![Vec3::new(0.25, 0.25, 0.3)];
        let mut p_new = p_old.clone();
        let mut vel = vec![Vec3::zeros()];
        let mut vm = vec![Vec3::zeros(); 3];
        let s = bounce_back(&p_old, &mut p_new, &mut vel, 1.0, &x0, &x1, Wall::Recoiling { velocities: &mut vm, vertex_mass: 2.0 }, &t, dt);
        assert_eq!(s.collisions, 1);
        // Wall point of effective mass 1/Σ(w²/M) = 2/0.375 hit at u_wall = 5 ẑ: the particle
        // leaves with 2μ u_wall, μ = 1/(1 + 0.375/2) (→ 2 u_wall for an infinitely heavy wall).
        let mu = 1.0 / (1.0 + 0.375 / 2.0);
        assert!((vel[0] - Vec3::new(0.0, 0.0, 10.0 * mu)).norm() < 1e-12, "2 μ u_wall: {}", vel[0]);
        assert!(p_new[0].z > 0.5 && p_new[0].z < 0.51, "placed ahead of the wall: {}", p_new[0]);
        assert!((momentum(&vel, 1.0, &vm, 2.0)).norm() < 1e-12);
        // Weights: the particle hit at (0.25, 0.25): w = (0.5, 0.25, 0.25).
        assert!((vm[0] - Vec3::new(0.0, 0.0, -10.0 * mu * 0.5 / 2.0)).norm() < 1e-12);

        // Expanding cube (scaled about its centre by 1 → 1.3) against resting particles
        // just outside two faces; one far particle is untouched.
        let (c0, tc) = cube();
        let centre = Vec3::repeat(0.5);
        let c1: Vec<Vec3> = c0.iter().map(|p| centre + (p - centre) * 1.3).collect();
        let p_old = vec![Vec3::new(0.4, 0.6, 1.05), Vec3::new(-0.1, 0.3, 0.7), Vec3::new(0.5, 0.5, 2.0)];
        let mut p_new = p_old.clone();
        let mut vel = vec![Vec3::zeros(); 3];
        let mut vm = vec![Vec3::zeros(); 8];
        let s = bounce_back(&p_old, &mut p_new, &mut vel, 1.0, &c0, &c1, Wall::Recoiling { velocities: &mut vm, vertex_mass: 1.0 }, &tc, dt);
        assert_eq!(s.collisions, 2);
        assert!(!is_inside(&p_new[0], &c1, &tc) && !is_inside(&p_new[1], &c1, &tc));
        assert!(p_new[0].z > 1.15 && p_new[1].x < -0.15);
        assert_eq!(p_new[2], p_old[2]);
        assert!(vel[0].z > 0.0 && vel[1].x < 0.0);
        assert!(momentum(&vel, 1.0, &vm, 1.0).norm() < 1e-12);

        // A triangle that rotates into a moving particle (genuinely cubic condition).
        let ang: f64 = 0.6;
        let rot = |p: &Vec3| Vec3::new(p.x, p.y * ang.cos() - p.z * ang.sin(), p.y * ang.sin() + p.z * ang.cos());
        let x0 = vec![Vec3::new(-1.0, -0.1, 0.0), Vec3::new(1.0, -0.1, 0.0), Vec3::new(0.0, 1.0, 0.0)];
        let x1: Vec<Vec3> = x0.iter().map(|p| rot(p) + Vec3::new(0.1, 0.0, 0.0)).collect();
        let p_old = vec![Vec3::new(0.05, 0.5, 0.2)];
        let mut p_new = vec![Vec3::new(0.15, 0.5, 0.21)];
        let mut vel = vec![(p_new[0] - p_old[0]) / dt];
        let mut vm = vec![Vec3::zeros(); 3];
        let c = coplanarity_cubic(&p_old[0], &p_new[0], [&x0[0], &x0[1], &x0[2]], [&x1[0], &x1[1], &x1[2]]);
        assert!(c[2] != 0.0 && c[0] * horner(&c, 1.0) < 0.0);
        let s = bounce_back(&p_old, &mut p_new, &mut vel, 1.0, &x0, &x1, Wall::Recoiling { velocities: &mut vm, vertex_mass: 1.0 }, &[[0, 1, 2]], dt);
        assert_eq!(s.collisions, 1);
        let n1 = (x1[1] - x1[0]).cross(&(x1[2] - x1[0]));
        assert!((p_new[0] - x1[0]).dot(&n1) > 0.0, "stays on its original (+) side");
    }

    #[test]
    fn random_cloud_stays_inside_a_breathing_translating_sphere() {
        let (xs, t) = icosphere(2);
        let n = 1000;
        let (dt, mp, mv) = (0.04, 1.0, 50.0);
        let shape = |time: f64| {
            let r = 1.0 + 0.15 * (2.0 * time).sin();
            let c = Vec3::new(0.2 * (1.3 * time).sin(), 0.1 * (0.7 * time).cos(), 0.0);
            xs.iter().map(|p| c + p * r).collect::<Vec<Vec3>>()
        };
        let mut xm = shape(0.0);
        let mut p: Vec<Vec3> = Vec::new();
        let mut i = 0;
        while p.len() < n {
            let k = key(8, 0, i, i, 2);
            i += 1;
            let q = Vec3::new(uniform(k, 0), uniform(k, 1), uniform(k, 2)) * 1.6 - Vec3::repeat(0.8);
            if q.norm() < 0.8 {
                p.push(q + Vec3::new(0.0, 0.1, 0.0));
            }
        }
        assert_eq!(count_outside(&p, &xm, &t), 0);
        let mut vel: Vec<Vec3> = (0..n)
            .map(|i| {
                let k = key(8, 1, i, i, 3);
                Vec3::new(gaussian(k, 0), gaussian(k, 1), gaussian(k, 2))
            })
            .collect();
        let mut vm = vec![Vec3::zeros(); xs.len()];
        let p_start = momentum(&vel, mp, &vm, mv);
        let mut collisions = 0;
        let steps = 2000;
        for s in 0..steps {
            let xm_new = shape((s + 1) as f64 * dt);
            let mut p_new: Vec<Vec3> = p.iter().zip(&vel).map(|(q, v)| q + v * dt).collect();
            let st = bounce_back(&p, &mut p_new, &mut vel, mp, &xm, &xm_new, Wall::Recoiling { velocities: &mut vm, vertex_mass: mv }, &t, dt);
            collisions += st.collisions;
            p = p_new;
            xm = xm_new;
            if s % 25 == 24 {
                assert_eq!(count_outside(&p, &xm, &t), 0, "escaped at step {s}");
            }
        }
        assert_eq!(count_outside(&p, &xm, &t), 0);
        let p_end = momentum(&vel, mp, &vm, mv);
        eprintln!("cloud: {collisions} collisions in {steps} steps; momentum change {:e}", (p_end - p_start).norm());
        assert!(collisions > 5000, "only {collisions} collisions");
        assert!((p_end - p_start).norm() < 1e-9);
    }

    #[test]
    fn a_grid_of_the_whole_step_gives_every_sub_step_the_result_of_its_own_grid() {
        // The markers sweep a breathing, translating sphere on straight lines over a step
        // of 8 sub-steps; particles just inside hit it. The sub-steps searched on one grid
        // of the step (and on one of a motion three times as long) must reflect the same
        // particles in the same way as sub-steps that build their own grids.
        let (xs, t) = icosphere(2);
        let velocity: Vec<Vec3> = xs.iter().map(|p| Vec3::new(0.3, -0.1, 0.05) + p * 0.4).collect();
        let (n_sub, h) = (8, 0.05);
        let at = |time: f64| -> Vec<Vec3> { xs.iter().zip(&velocity).map(|(x, v)| x + v * time).collect() };
        let p0: Vec<Vec3> = (0..600)
            .map(|i| {
                let k = key(13, 0, i, i, 4);
                let d = Vec3::new(gaussian(k, 0), gaussian(k, 1), gaussian(k, 2)).normalize();
                d * (0.93 + 0.04 * uniform(k, 6))
            })
            .collect();
        let v0: Vec<Vec3> = (0..600)
            .map(|i| {
                let k = key(13, 1, i, i, 5);
                Vec3::new(gaussian(k, 0), gaussian(k, 1), gaussian(k, 2)) * 0.8
            })
            .collect();
        let run = |grid: Option<&TriangleGrid>| {
            let (mut p, mut v, mut impulses) = (p0.clone(), v0.clone(), vec![Vec3::zeros(); xs.len()]);
            let mut stats = Vec::new();
            for k in 0..n_sub {
                let (x_old, x_new) = (at(k as f64 * h), at((k + 1) as f64 * h));
                let mut p_new: Vec<Vec3> = p.iter().zip(&v).map(|(q, u)| q + u * h).collect();
                let wall = Wall::Prescribed { impulses: &mut impulses };
                let st = match grid {
                    Some(g) => bounce_back_on_grid(g, &p, &mut p_new, &mut v, 1.0, &x_old, &x_new, wall, &t, h),
                    None => bounce_back(&p, &mut p_new, &mut v, 1.0, &x_old, &x_new, wall, &t, h),
                };
                stats.push((st.collisions, st.candidates));
                p = p_new;
            }
            (p, v, impulses, stats)
        };
        let own = run(None);
        let collisions: usize = own.3.iter().map(|s| s.0).sum();
        assert!(collisions > 50, "only {collisions} collisions: the test would not see a difference");
        for end in [n_sub as f64 * h, 3.0 * n_sub as f64 * h] {
            let grid = TriangleGrid::swept(&at(0.0), &at(end), &t);
            let shared = run(Some(&grid));
            assert_eq!(own, shared, "the grid over [0, {end}] changed a sub-step's result");
        }
    }

    #[test]
    fn a_grid_cell_is_the_floor_of_the_scaled_coordinate_for_every_value() {
        // The cast that replaced libm's floor gives floor() clamped to the grid for negative,
        // -0.0, NaN, infinite and huge coordinates; a non-finite mesh gets one cell.
        let (x, t) = icosphere(1);
        let g = TriangleGrid::swept(&x, &x, &t);
        let reference = |s: f64| {
            let c = ((s - g.lo[0]) * g.inv_h).floor();
            if c.is_nan() || c < 0.0 {
                0
            } else {
                (c.min(1e15) as usize).min(g.n[0] - 1)
            }
        };
        for s in [-5.0, -1.0, -0.0, 0.0, 1e-300, 0.3, 0.999_999_999, 1.0, 2.0, 1e300, f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            assert_eq!(g.cell(&Vec3::new(s, 0.0, 0.0))[0], reference(s), "coordinate {s}");
        }
        assert!(g.n[0] > 1);
        let mut bad = x.clone();
        bad[0].x = f64::INFINITY;
        assert_eq!(TriangleGrid::swept(&x, &bad, &t).n, [1, 1, 1]);
    }
}
