//! Immersed-boundary kernels, spreading and interpolation (NUMERICS §3): kernel
//! identities, force conservation, exactness on uniform/linear fields, adjointness,
//! periodic wrapping, and the exact weight-dropping rule at bounded ends.

use crate::common;

use common::Rng;
use fluid_proc::ib::{interpolate, interpolate_vector, spread, spread_vector, wall_clearance, Boundary, FieldLayout, Kernel, Staggering};
use fluid_proc::Grid;

use Boundary::{Bounded, Periodic, Wall};

/// Anisotropic cells, SI metres, not a multiple of anything in particular.
fn grid() -> Grid {
    Grid::new([12, 10, 8], [2.0e-7, 1.5e-7, 1.8e-7]).unwrap()
}

/// All-periodic, the periodic MAC channel, inflow/outflow + walls, all bounded faces.
const CONFIGS: [[Boundary; 3]; 4] = [[Periodic, Periodic, Periodic], [Periodic, Wall, Wall], [Bounded, Wall, Wall], [Bounded, Bounded, Bounded]];

/// `m` random markers at least `clear` cells from every non-periodic end; on periodic
/// axes anywhere in [−L, 2L) (so wrapping is exercised).
fn markers(rng: &mut Rng, g: &Grid, bc: [Boundary; 3], clear: f64, m: usize) -> Vec<[f64; 3]> {
    let ext = g.extent();
    (0..m)
        .map(|_| {
            let mut x = [0.0; 3];
            for a in 0..3 {
                let u = 0.5 * (rng.next_f64() + 1.0); // [0, 1)
                x[a] = match bc[a] {
                    Periodic => -ext[a] + 3.0 * ext[a] * u,
                    _ => clear * g.h[a] + u * (ext[a] - 2.0 * clear * g.h[a]),
                };
            }
            x
        })
        .collect()
}

#[test]
fn ib_kernel_identities() {
    let mut worst = [0.0f64; 5];
    for kernel in Kernel::ALL {
        let s = kernel.support();
        assert_eq!(kernel.weight(s), 0.0);
        assert_eq!(kernel.weight(-s), 0.0);
        assert_eq!(kernel.weight(s + 0.3), 0.0);
        for step in 0..=2000 {
            let r = step as f64 / 2000.0; // [0, 1], covers a period of the node lattice
            let (mut pu, mut m1, mut even, mut odd, mut sq) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for j in -4i64..=4 {
                let d = r - j as f64;
                let w = kernel.weight(d);
                assert_eq!(w, kernel.weight(-d), "φ must be even");
                assert!(w >= 0.0);
                pu += w;
                m1 += d * w;
                sq += w * w;
                if j.rem_euclid(2) == 0 {
                    even += w;
                } else {
                    odd += w;
                }
            }
            worst[0] = worst[0].max((pu - 1.0).abs());
            worst[1] = worst[1].max(m1.abs());
            let sq_exact = match kernel {
                Kernel::Peskin4 => {
                    worst[2] = worst[2].max((even - 0.5).abs()).max((odd - 0.5).abs());
                    0.375
                }
                Kernel::Roma3 => 0.5,
            };
            worst[3] = worst[3].max((sq - sq_exact).abs());
        }
    }
    // Values at the nodes and continuity at the branch points.
    let p = Kernel::Peskin4;
    let r3 = Kernel::Roma3;
    let pts = [
        (p.weight(0.0), 0.5),
        (p.weight(1.0), 0.25),
        (p.weight(1.0 - 1e-12), 0.25),
        (p.weight(1.0 + 1e-12), 0.25),
        (r3.weight(0.0), 2.0 / 3.0),
        (r3.weight(1.0), 1.0 / 6.0),
        (r3.weight(0.5 - 1e-12), 0.5),
        (r3.weight(0.5 + 1e-12), 0.5),
    ];
    for (got, want) in pts {
        worst[4] = worst[4].max((got - want).abs());
    }
    println!(
        "kernel identities: partition {:.2e}, first moment {:.2e}, even-odd {:.2e}, Σφ² {:.2e}, node values {:.2e}",
        worst[0], worst[1], worst[2], worst[3], worst[4]
    );
    assert!(worst[0] < 1e-14, "partition of unity {:e}", worst[0]);
    assert!(worst[1] < 1e-14, "first moment {:e}", worst[1]);
    assert!(worst[2] < 1e-14, "even-odd {:e}", worst[2]);
    assert!(worst[3] < 1e-14, "Σφ² {:e}", worst[3]);
    assert!(worst[4] < 1e-11, "node values / continuity {:e}", worst[4]);
    assert_eq!(Kernel::Peskin4.support(), 2.0);
    assert_eq!(Kernel::Roma3.support(), 1.5);
}

#[test]
fn ib_layout_sizes() {
    let g = grid();
    let [nx, ny, nz] = g.n;
    let dims = |s, bc| FieldLayout::new(g, s, bc).dims();
    assert_eq!(dims(Staggering::XFace, [Periodic; 3]), [nx, ny, nz]);
    assert_eq!(dims(Staggering::XFace, [Bounded; 3]), [nx + 1, ny, nz]);
    assert_eq!(dims(Staggering::YFace, [Bounded; 3]), [nx, ny + 1, nz]);
    assert_eq!(dims(Staggering::ZFace, [Bounded; 3]), [nx, ny, nz + 1]);
    assert_eq!(dims(Staggering::Centre, [Bounded; 3]), [nx, ny, nz]);
    assert_eq!(dims(Staggering::YFace, [Periodic, Wall, Wall]), [nx, ny - 1, nz]);
    assert_eq!(dims(Staggering::ZFace, [Periodic, Wall, Wall]), [nx, ny, nz - 1]);
    assert_eq!(dims(Staggering::XFace, [Periodic, Wall, Wall]), [nx, ny, nz]);
    // Wall face node 0 is face 1.
    let l = FieldLayout::new(g, Staggering::YFace, [Periodic, Wall, Wall]);
    let x = l.node_position(2, 0, 3);
    assert!((x[0] - 2.5 * g.h[0]).abs() < 1e-20);
    assert!((x[1] - g.h[1]).abs() < 1e-20);
    assert!((x[2] - 3.5 * g.h[2]).abs() < 1e-20);
    // The periodic channel of `mac` stores exactly these arrays.
    use fluid_proc::mac::{AxisKind, MacLayout};
    let ch = MacLayout::new(g, [AxisKind::Periodic, AxisKind::Walls, AxisKind::Walls]).unwrap();
    let bc = [Periodic, Wall, Wall];
    assert_eq!(FieldLayout::new(g, Staggering::XFace, bc).len(), ch.component[0].len());
    assert_eq!(FieldLayout::new(g, Staggering::YFace, bc).len(), ch.component[1].len());
    assert_eq!(FieldLayout::new(g, Staggering::ZFace, bc).len(), ch.component[2].len());
    assert_eq!(FieldLayout::new(g, Staggering::Centre, bc).len(), ch.cells.len());
}

#[test]
fn ib_spreading_conserves_total_force() {
    let g = grid();
    let mut rng = Rng(11);
    let mut worst = 0.0f64;
    for bc in CONFIGS {
        for kernel in Kernel::ALL {
            let xs = markers(&mut rng, &g, bc, kernel.support(), 60);
            let fs: Vec<f64> = (0..xs.len()).map(|_| 1e-12 * rng.next_f64()).collect();
            for stagger in Staggering::ALL {
                let l = FieldLayout::new(g, stagger, bc);
                for x in &xs {
                    assert!(wall_clearance(&g, bc, *x) >= kernel.support());
                    assert!(l.fully_supported(kernel, *x));
                }
                let mut field = vec![0.0; l.len()];
                spread(kernel, &l, &xs, &fs, &mut field);
                let total: f64 = field.iter().sum::<f64>() * l.cell_volume();
                let want: f64 = fs.iter().sum();
                let scale: f64 = fs.iter().map(|f| f.abs()).sum();
                let rel = (total - want).abs() / scale;
                worst = worst.max(rel);
                assert!(rel < 1e-13, "{bc:?} {kernel:?} {stagger:?}: rel {rel:e}");
            }
        }
    }
    println!("conservation: worst |Σ f dV − Σ F| / Σ|F| = {worst:.2e}");
}

/// Marker scanned towards each end of each non-periodic axis: the spread total equals
/// F × (sum of the 1-D weights at the nodes that exist), computed here from the node
/// positions independently, and `fully_supported` says exactly when that is F.
#[test]
fn ib_weights_beyond_the_array_are_dropped_exactly() {
    let g = grid();
    let mut worst = 0.0f64;
    let mut checked_loss = 0usize;
    for bc in [[Bounded, Wall, Wall], [Bounded, Bounded, Bounded]] {
        for kernel in Kernel::ALL {
            for stagger in Staggering::ALL {
                let l = FieldLayout::new(g, stagger, bc);
                let off = stagger.offset();
                for a in 0..3 {
                    // Existing nodes along axis a, in cells.
                    let n = g.n[a] as i64;
                    let nodes: Vec<f64> = if off[a] == 0.5 {
                        (0..n).map(|j| j as f64 + 0.5).collect()
                    } else if bc[a] == Bounded {
                        (0..=n).map(|j| j as f64).collect()
                    } else {
                        (1..n).map(|j| j as f64).collect()
                    };
                    for step in 0..=60 {
                        let d = -0.5 + 3.0 * step as f64 / 60.0; // distance in cells
                        for low_end in [true, false] {
                            let mut x = g.extent().map(|e| 0.5 * e);
                            let xi = if low_end { d } else { g.n[a] as f64 - d };
                            x[a] = xi * g.h[a];
                            let expect: f64 = nodes.iter().map(|p| kernel.weight(xi - p)).sum();
                            let mut field = vec![0.0; l.len()];
                            spread(kernel, &l, &[x], &[1.0], &mut field);
                            let total = field.iter().sum::<f64>() * l.cell_volume();
                            worst = worst.max((total - expect).abs());
                            assert!((total - expect).abs() < 1e-13, "{bc:?} {kernel:?} {stagger:?} axis {a} d {d}: {total} vs {expect}");
                            let full = (expect - 1.0).abs() < 1e-13;
                            assert_eq!(l.fully_supported(kernel, x), full, "{bc:?} {kernel:?} {stagger:?} axis {a} d {d}");
                            if !full {
                                checked_loss += 1;
                            }
                        }
                    }
                }
            }
        }
    }
    // The documented thresholds, spot-checked: Peskin on a Bounded face axis keeps
    // everything just beyond d = h, a Wall face axis needs d ≥ 2h.
    let l = FieldLayout::new(g, Staggering::YFace, [Bounded, Bounded, Bounded]);
    let mid = g.extent().map(|e| 0.5 * e);
    assert!(l.fully_supported(Kernel::Peskin4, [mid[0], 1.01 * g.h[1], mid[2]]));
    assert!(!l.fully_supported(Kernel::Peskin4, [mid[0], 0.99 * g.h[1], mid[2]]));
    let l = FieldLayout::new(g, Staggering::YFace, [Bounded, Wall, Wall]);
    assert!(l.fully_supported(Kernel::Peskin4, [mid[0], 2.0 * g.h[1], mid[2]]));
    assert!(!l.fully_supported(Kernel::Peskin4, [mid[0], 1.99 * g.h[1], mid[2]]));
    let l = FieldLayout::new(g, Staggering::Centre, [Bounded, Wall, Wall]);
    assert!(l.fully_supported(Kernel::Roma3, [mid[0], 1.01 * g.h[1], mid[2]]));
    assert!(!l.fully_supported(Kernel::Roma3, [mid[0], 0.99 * g.h[1], mid[2]]));
    assert!(checked_loss > 100);
    println!("dropping rule: worst |total − kept weight| = {worst:.2e} ({checked_loss} lossy cases)");
}

#[test]
fn ib_interpolation_is_exact_for_uniform_and_linear_fields() {
    let g = grid();
    let ext = g.extent();
    let mut rng = Rng(23);
    let mut worst = [0.0f64; 2];
    for bc in CONFIGS {
        for kernel in Kernel::ALL {
            let xs = markers(&mut rng, &g, bc, kernel.support(), 80);
            for stagger in Staggering::ALL {
                let l = FieldLayout::new(g, stagger, bc);
                let d = l.dims();
                // Linear only along non-periodic axes (a linear field is not periodic).
                let coef = [1.7, -0.9, 2.3];
                let lin = |p: [f64; 3]| {
                    let mut v = 0.3;
                    for a in 0..3 {
                        if bc[a] != Periodic {
                            v += coef[a] * p[a] / ext[a];
                        }
                    }
                    v
                };
                let mut uniform = vec![0.0; l.len()];
                let mut linear = vec![0.0; l.len()];
                for k in 0..d[2] {
                    for j in 0..d[1] {
                        for i in 0..d[0] {
                            uniform[l.idx(i, j, k)] = -4.25;
                            linear[l.idx(i, j, k)] = lin(l.node_position(i, j, k));
                        }
                    }
                }
                let mut out = vec![0.0; xs.len()];
                interpolate(kernel, &l, &uniform, &xs, &mut out);
                for o in &out {
                    worst[0] = worst[0].max((o + 4.25).abs());
                }
                interpolate(kernel, &l, &linear, &xs, &mut out);
                for (o, x) in out.iter().zip(&xs) {
                    worst[1] = worst[1].max((o - lin(*x)).abs());
                }
                assert!(worst[0] < 1e-12 && worst[1] < 1e-12, "{bc:?} {kernel:?} {stagger:?}: {worst:?}");
            }
        }
    }
    println!("interpolation: uniform {:.2e}, linear {:.2e} (field values O(1))", worst[0], worst[1]);
}

#[test]
fn ib_spreading_and_interpolation_are_adjoint() {
    let g = grid();
    let mut rng = Rng(37);
    let mut worst = 0.0f64;
    for bc in CONFIGS {
        for kernel in Kernel::ALL {
            // Markers anywhere, including within the kernel width of the ends (and up to
            // half a cell outside on bounded axes), where weights are dropped.
            let xs = markers(&mut rng, &g, bc, -0.5, 70);
            let fs: Vec<f64> = (0..xs.len()).map(|_| rng.next_f64()).collect();
            for stagger in Staggering::ALL {
                let l = FieldLayout::new(g, stagger, bc);
                let u = rng.vec(l.len());
                let mut field = vec![0.0; l.len()];
                spread(kernel, &l, &xs, &fs, &mut field);
                let mut ui = vec![0.0; xs.len()];
                interpolate(kernel, &l, &u, &xs, &mut ui);
                let lhs: f64 = fs.iter().zip(&ui).map(|(f, v)| f * v).sum();
                let rhs: f64 = field.iter().zip(&u).map(|(f, v)| f * v).sum::<f64>() * l.cell_volume();
                let scale: f64 = fs.iter().zip(&ui).map(|(f, v)| (f * v).abs()).sum();
                let rel = (lhs - rhs).abs() / scale;
                worst = worst.max(rel);
                assert!(rel < 1e-13, "{bc:?} {kernel:?} {stagger:?}: rel {rel:e}");
            }
        }
    }
    println!("adjointness: worst |Σ F·Iu − ⟨SF, u⟩| / Σ|F·Iu| = {worst:.2e}");
}

#[test]
fn ib_periodic_boundary_wraps() {
    let g = grid();
    let h = g.h;
    let n = g.n;
    let mid = g.extent().map(|e| 0.5 * e);
    // Peskin, x-faces, marker 0.1 cells right of the x = 0 face: the x-slabs
    // n−1, 0, 1, 2 carry φ(1.1), φ(0.1), φ(0.9), φ(1.9) of the force.
    let l = FieldLayout::new(g, Staggering::XFace, [Periodic; 3]);
    let k = Kernel::Peskin4;
    let slabs = |x: [f64; 3]| {
        let mut field = vec![0.0; l.len()];
        spread(k, &l, &[x], &[2.0], &mut field);
        let mut s = vec![0.0; n[0]];
        for (p, f) in field.iter().enumerate() {
            s[p % n[0]] += f * l.cell_volume();
        }
        (field, s)
    };
    let (f_a, s) = slabs([0.1 * h[0], mid[1], mid[2]]);
    let want = [(n[0] - 1, 1.1), (0, 0.1), (1, 0.9), (2, 1.9)];
    let mut worst = 0.0f64;
    for (i, r) in want {
        worst = worst.max((s[i] - 2.0 * k.weight(r)).abs());
    }
    let others: f64 = (3..n[0] - 1).map(|i| s[i].abs()).sum();
    assert!(worst < 1e-14 && others == 0.0, "slab weights {worst:e}, elsewhere {others:e}");
    // The same marker given one period away (or negative) spreads the same field.
    let (f_b, _) = slabs([(0.1 + n[0] as f64) * h[0], mid[1] - 3.0 * g.extent()[1], mid[2]]);
    let diff = f_a.iter().zip(&f_b).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let fmax = f_a.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    assert!(diff / fmax < 1e-12, "period shift {:e}", diff / fmax);

    // Conservation for markers within one cell of the periodic seam (either side) on
    // every axis, all staggerings and kernels; interpolation of a uniform field there.
    let mut rng = Rng(5);
    let ext = g.extent();
    let mut worst_c = 0.0f64;
    let mut worst_u = 0.0f64;
    for kernel in Kernel::ALL {
        let xs: Vec<[f64; 3]> = (0..50)
            .map(|_| {
                let mut x = [0.0; 3];
                for a in 0..3 {
                    let t = rng.next_f64() * h[a]; // (−h, h)
                    x[a] = if rng.next_f64() < 0.0 { t } else { ext[a] + t };
                }
                x
            })
            .collect();
        let fs = rng.vec(xs.len());
        for stagger in Staggering::ALL {
            let l = FieldLayout::new(g, stagger, [Periodic; 3]);
            let mut field = vec![0.0; l.len()];
            spread(kernel, &l, &xs, &fs, &mut field);
            let total = field.iter().sum::<f64>() * l.cell_volume();
            let scale: f64 = fs.iter().map(|f| f.abs()).sum();
            worst_c = worst_c.max((total - fs.iter().sum::<f64>()).abs() / scale);
            let ones = vec![1.0; l.len()];
            let mut out = vec![0.0; xs.len()];
            interpolate(kernel, &l, &ones, &xs, &mut out);
            worst_u = out.iter().fold(worst_u, |m, o| m.max((o - 1.0).abs()));
        }
    }
    println!("periodic wrap: slab weights {worst:.2e}, period shift {:.2e}, seam conservation {worst_c:.2e}, seam uniform {worst_u:.2e}", diff / fmax);
    assert!(worst_c < 1e-13, "seam conservation {worst_c:e}");
    assert!(worst_u < 1e-13, "seam uniform interpolation {worst_u:e}");
}

#[test]
fn ib_vector_spread_and_interpolation_on_the_mac_channel() {
    let g = grid();
    let bc = [Periodic, Wall, Wall];
    let mut rng = Rng(71);
    let k = Kernel::Peskin4;
    let xs = markers(&mut rng, &g, bc, k.support(), 40);
    let fs: Vec<[f64; 3]> = (0..xs.len()).map(|_| [rng.next_f64(), rng.next_f64(), rng.next_f64()]).collect();
    let lay: Vec<FieldLayout> = (0..3).map(|a| FieldLayout::new(g, Staggering::face(a), bc)).collect();
    let (mut fu, mut fv, mut fw) = (vec![0.0; lay[0].len()], vec![0.0; lay[1].len()], vec![0.0; lay[2].len()]);
    spread_vector(k, &g, bc, &xs, &fs, [&mut fu, &mut fv, &mut fw]);
    let dv = g.h[0] * g.h[1] * g.h[2];
    let mut worst = 0.0f64;
    for (a, f) in [&fu, &fv, &fw].into_iter().enumerate() {
        let want: f64 = fs.iter().map(|v| v[a]).sum();
        let scale: f64 = fs.iter().map(|v| v[a].abs()).sum();
        worst = worst.max((f.iter().sum::<f64>() * dv - want).abs() / scale);
    }
    let (u, v, w) = (rng.vec(lay[0].len()), rng.vec(lay[1].len()), rng.vec(lay[2].len()));
    let mut ui = vec![[0.0; 3]; xs.len()];
    interpolate_vector(k, &g, bc, [&u, &v, &w], &xs, &mut ui);
    let lhs: f64 = fs.iter().zip(&ui).map(|(f, q)| f[0] * q[0] + f[1] * q[1] + f[2] * q[2]).sum();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let rhs = (dot(&fu, &u) + dot(&fv, &v) + dot(&fw, &w)) * dv;
    let scale: f64 = fs.iter().zip(&ui).map(|(f, q)| (f[0] * q[0]).abs() + (f[1] * q[1]).abs() + (f[2] * q[2]).abs()).sum();
    let adj = (lhs - rhs).abs() / scale;
    // Component 1 of the vector interpolation is the scalar one on v.
    let mut vi = vec![0.0; xs.len()];
    interpolate(k, &lay[1], &v, &xs, &mut vi);
    let same = vi.iter().zip(&ui).all(|(s, q)| *s == q[1]);
    println!("vector: conservation {worst:.2e}, adjointness {adj:.2e}");
    assert!(worst < 1e-13 && adj < 1e-13 && same, "{worst:e} {adj:e} {same}");
}

/// Spreading many markers at once (parallel over the field's z-planes) is, bit for bit, the
/// serial loop: the markers spread one at a time in index order into the same field, on
/// one thread and on two, for every staggering and end type, with a periodic z axis of 3
/// cells (fewer than the kernel's 4 points: two weights wrap onto one plane).
#[test]
fn ib_spreading_in_parallel_is_the_serial_loop_bit_for_bit() {
    let mut rng = Rng(23);
    let short = Grid::new([12, 10, 3], [2.0e-7, 1.5e-7, 1.8e-7]).unwrap();
    for (g, bc) in CONFIGS.iter().map(|&bc| (grid(), bc)).chain([(short, [Bounded, Wall, Periodic])]) {
        for stagger in [Staggering::XFace, Staggering::YFace, Staggering::ZFace, Staggering::Centre] {
            for kernel in [Kernel::Peskin4, Kernel::Roma3] {
                let l = FieldLayout::new(g, stagger, bc);
                let x = markers(&mut rng, &g, bc, 2.5, 60);
                let f: Vec<f64> = (0..x.len()).map(|_| rng.next_f64()).collect();
                let mut serial = vec![0.0; l.len()];
                for (xk, fk) in x.iter().zip(&f) {
                    spread(kernel, &l, std::slice::from_ref(xk), std::slice::from_ref(fk), &mut serial);
                }
                for threads in [1, 2] {
                    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                    let mut all = vec![0.0; l.len()];
                    pool.install(|| spread(kernel, &l, &x, &f, &mut all));
                    assert!(all.iter().any(|v| *v != 0.0));
                    assert_eq!(all, serial, "{bc:?} {stagger:?} {kernel:?} on {threads} thread(s)");
                }
            }
        }
    }
}
