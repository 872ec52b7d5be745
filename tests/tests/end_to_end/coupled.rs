//! The IB coupling of the two participants on a small case: a red blood cell (Nv = 500,
//! no cytosol) on the axis of Channel-1's periodic cross-section (24 × 12 × 10 µm,
//! h = 0.5 µm) in developed flow at 2 mm/s.
//! - By direct calls ([`coupling::step::InProcess`]): force is conserved to
//!   round-off, the cell is carried downstream between the mean and the centreline
//!   velocity, stays on the axis, keeps its area and volume.
//! - Over the iceoryx2 transport, each side on its own thread with its own endpoint: the
//!   same run, bit for bit.

use std::time::{Duration, Instant};

use cell_proc::coupled::CoupledMembrane;
use cell_proc::model::CellModel;
use coupling::step::{run_cell_side, serve, FluidSide, FluidStats, InProcess, SteadyDrive};
use fluid_proc::ib::Kernel;
use fluid_proc::indicator::ViscosityContrast;
use fluid_proc::mac::{AxisKind, BoundaryValues, MacLayout};
use fluid_proc::markers::MarkerGrid;
use fluid_proc::ns::{developed_profile, NavierStokes, TimeScheme};
use fluid_proc::Grid;
use ipc::transport::{shm, Endpoint, Options};
use participants::link::IpcLink;
use scene::Participant;

const MU: f64 = 1.2e-3;
const RHO: f64 = 1000.0;
const EXTENT: [f64; 3] = [24e-6, 12e-6, 10e-6];
const U_MEAN: f64 = 2e-3;
const CENTRE: [f64; 3] = [12e-6, 6e-6, 5e-6];

fn membrane() -> CoupledMembrane {
    let path = std::path::Path::new(&std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR when it runs tests and benches"))
        .join("../configs/stretch/nv500.toml");
    let mut s = scene::load_scene(&path, &["cell.cytosol.enabled=false".to_string()]).unwrap();
    s.stretch = None;
    CoupledMembrane::new(CellModel::from_scene(&s).unwrap(), CENTRE, 0.05).unwrap()
}

/// The plasma at the developed flow, with step `dt`, its IB view and drive.
fn plasma(dt: f64) -> FluidSide {
    let h = 0.5e-6;
    let grid = Grid::new([48, 24, 20], [h, h, h]).unwrap();
    let layout = MacLayout::new(grid, [AxisKind::Periodic, AxisKind::Walls, AxisKind::Walls]).unwrap();
    let mut ns = NavierStokes::new(layout.clone(), MU / RHO, dt, TimeScheme::Bdf2).unwrap();
    let profile = developed_profile(&grid).unwrap();
    let g = layout.component[0];
    for (m, u) in ns.vel[0].iter_mut().enumerate() {
        let [_, j, k] = g.ijk(m);
        *u = U_MEAN * profile[j + 24 * k];
    }
    let drive = SteadyDrive { boundary: BoundaryValues::at_rest(&layout), flow_rate: Some(U_MEAN * EXTENT[1] * EXTENT[2]), bulk_velocity: U_MEAN };
    FluidSide::new(ns, MarkerGrid::new(layout, Kernel::Peskin4), RHO, Box::new(drive), None)
}

/// `steps` coupled steps of `cell` in `fluid` by direct calls.
fn run_in_process(cell: &mut CoupledMembrane, fluid: &mut FluidSide, steps: u64) -> FluidStats {
    let dt = fluid.ns.dt();
    run_cell_side(&mut InProcess { fluid }, cell, dt, 0..steps, |_, _, _| {}).unwrap();
    fluid.stats
}

fn triangles(cell: &CoupledMembrane) -> Vec<[u32; 3]> {
    cell.triangles().iter().map(|t| t.map(|i| i as u32)).collect()
}

fn coupled_step(cell: &CoupledMembrane) -> f64 {
    cell.stable_step_s(MU, 1.0, 0.5).step_s
}

#[test]
fn a_cell_on_the_axis_of_a_periodic_channel_is_carried_downstream_on_the_axis() {
    let mut cell = membrane();
    let dt = coupled_step(&cell);
    let mut fluid = plasma(dt);
    let u_centre = fluid.ns.vel[0].iter().cloned().fold(0.0, f64::max);
    let steps = scene::steps_for(1e-3, dt);
    let stats = run_in_process(&mut cell, &mut fluid, steps);
    let t = steps as f64 * dt;
    let sm = cell.summary();
    let speed = (sm.centroid_m[0] - CENTRE[0]) / t;
    println!(
        "dt = {dt:.3e} s, {steps} steps: cell speed {:.4} mm/s (mean {:.1}, centreline {:.3} mm/s), off-axis ({:.1e}, {:.1e}) m, area error {:.2e}, volume error {:.2e}, worst force residual {:.1e}",
        speed * 1e3,
        U_MEAN * 1e3,
        u_centre * 1e3,
        sm.centroid_m[1] - CENTRE[1],
        sm.centroid_m[2] - CENTRE[2],
        sm.area_rel_err,
        sm.volume_rel_err,
        stats.max_force_residual
    );
    assert_eq!(stats.steps, steps);
    assert!(stats.max_force_residual < 1e-12, "action = reaction: {:e}", stats.max_force_residual);
    assert!(speed > U_MEAN && speed < u_centre, "cell speed {speed:e} m/s");
    assert!((sm.centroid_m[1] - CENTRE[1]).abs() < 2e-8 && (sm.centroid_m[2] - CENTRE[2]).abs() < 2e-8, "the cell left the axis");
    assert!(sm.area_rel_err.abs() < 0.01 && sm.volume_rel_err.abs() < 0.01);
}

#[test]
fn the_run_over_the_transport_equals_the_run_by_direct_calls_bit_for_bit() {
    transport_against_direct_calls(membrane, 40, "coupled");
}

/// The membrane of [`membrane`] with its membrane viscosity implicit through the plasma:
/// up to four exchanges per step, to a tolerance few steps reach (so that steps iterate).
fn iterating_membrane() -> CoupledMembrane {
    let mut m = membrane();
    m.enable_local_implicit(1.0 / (6.0 * std::f64::consts::PI * MU * 0.5e-6), 0.0, true);
    m.set_viscous_exchanges(cell_proc::coupled::ViscousExchanges { max: 4, tolerance: 1e-6 });
    m
}

/// Iterated exchanges (a step made again for each further attempt, reported once
/// accepted) give the same bits over the transport as by direct calls.
#[test]
fn iterated_exchanges_over_the_transport_equal_the_direct_calls_bit_for_bit() {
    let cell = transport_against_direct_calls(iterating_membrane, 12, "iterated");
    let taken = cell.exchange_stats();
    assert_eq!(taken.steps, 12);
    assert!(taken.exchanges > 12 && taken.max_in_a_step == 4, "the steps iterated: {taken:?}");
}

/// `steps` steps of the membrane `make()` by direct calls and over iceoryx2 (the fluid side
/// on its own thread with its own endpoint, run id prefix `tag`): the same bits. Returns
/// the membrane of the transported run.
fn transport_against_direct_calls(make: fn() -> CoupledMembrane, steps: u64, tag: &str) -> CoupledMembrane {
    // By direct calls.
    let mut reference = make();
    let dt = coupled_step(&reference);
    let t0 = Instant::now();
    let mut reference_fluid = plasma(dt);
    let reference_stats = run_in_process(&mut reference, &mut reference_fluid, steps);
    let direct = t0.elapsed();

    // Over iceoryx2: the fluid side on its own thread with its own endpoint.
    let id = format!("{tag}-{}", std::process::id());
    let options = || Options { connect_timeout: Duration::from_secs(20), ..Options::default() };
    let t0 = Instant::now();
    let fid = id.clone();
    let fluid = std::thread::spawn(move || {
        let mut ep = Endpoint::<shm::Service>::open(&fid, Participant::Fluid, options()).map_err(|e| e.to_string())?;
        let cell = make();
        let iterate = cell.viscous_exchanges().max > 1;
        let mut link = IpcLink::handshake_with(&mut ep, &triangles(&cell), cell.marker_count(), dt, Duration::from_secs(20)).map_err(|e| e.to_string())?;
        let mut fluid = plasma(dt);
        let stats = serve(&mut link, &mut fluid, cell.marker_count(), 0..steps, iterate, |_, _, _| {}).map_err(|e| e.to_string())?;
        Ok::<_, String>((stats, fluid.ns.vel.clone()))
    });
    let mut cell = make();
    let mut ep = Endpoint::<shm::Service>::open(&id, Participant::Cell, options()).unwrap();
    let mut link = IpcLink::handshake_with(&mut ep, &triangles(&cell), cell.marker_count(), dt, Duration::from_secs(20)).unwrap();
    let agreed = link.endpoint.agreement().unwrap().dt_s;
    run_cell_side(&mut link, &mut cell, agreed, 0..steps, |_, _, _| {}).unwrap();
    let (stats, vel) = fluid.join().unwrap().unwrap();
    let leftovers = ep.close();
    let transported = t0.elapsed();
    println!(
        "{steps} coupled steps: direct calls {:.3} s, over iceoryx2 on two threads {:.3} s (incl. set-up and handshake)",
        direct.as_secs_f64(),
        transported.as_secs_f64()
    );
    assert_eq!(agreed, dt);
    assert_eq!(stats, reference_stats);
    assert_eq!(cell.positions_m(), reference.positions_m(), "membrane positions differ");
    assert_eq!(vel, reference_fluid.ns.vel, "plasma velocities differ");
    assert!(leftovers.is_empty(), "run resources left: {leftovers:?}");
    cell
}

/// A spherical capsule (radius a = 2 µm, the cell's WLC–POW network with the area penalties
/// off, so K = 2G_s) in the middle of a 16 µm shear box at Ca = μγ̇a/G_s, λ = 1, after 30
/// membrane relaxation times: its steady Taylor deformation in the shear plane.
struct Capsule {
    /// D at the end of the run.
    d: f64,
    /// D at three quarters of the run (steadiness).
    d_before: f64,
    /// The small-deformation theory's D/Ca for this capsule's K/G_s (Barthès-Biesel &
    /// Rallison 1981, `shared/reference/CELL-IN-FLOW.md` §4): (5/4)(2 + ν_s)/(1 + ν_s)
    /// with ν_s = (K − G_s)/(K + G_s); 35/16 for K = 2G_s, 25/12 for K = 3G_s.
    theory: f64,
}

impl Capsule {
    /// (D/Ca) / theory − 1.
    fn error(&self, ca: f64) -> f64 {
        self.d / (self.theory * ca) - 1.0
    }
}

/// The small-deformation D/Ca of a capsule with area modulus `k` and shear modulus `g`.
fn taylor_per_ca(k: f64, g: f64) -> f64 {
    let nu = (k - g) / (k + g);
    1.25 * (2.0 + nu) / (1.0 + nu)
}

fn capsule_deformation(cells: usize, ca: f64, extra: &[&str]) -> Capsule {
    capsule_deformation_at(cells, ca, 1.0, extra)
}

/// The capsule of [`Capsule`] in its 16 µm shear box, ready to run: the shear rate that
/// gives `ca` (its amplitude when `period_s` is set), λ, the step, the relaxation time.
struct CapsuleBox {
    cell: CoupledMembrane,
    fluid: FluidSide,
    dt: f64,
    /// The membrane relaxation time (1 + λ)/2 × μa/G_s (s).
    relax: f64,
    /// The capsule's radius (m).
    a: f64,
    /// The small-deformation D/Ca ([`taylor_per_ca`]).
    theory: f64,
}

/// The walls of the shear box moving at ±γ̇(t) L/2 with γ̇(t) = γ̇0 sin(2πt/T): oscillating
/// shear from rest.
struct OscillatingShear {
    layout: MacLayout,
    rate: f64,
    period: f64,
    length: f64,
}

impl OscillatingShear {
    fn rate_at(&self, t: f64) -> f64 {
        self.rate * (2.0 * std::f64::consts::PI * t / self.period).sin()
    }
}

impl coupling::step::Drive for OscillatingShear {
    fn at(&self, t: f64) -> (BoundaryValues, Option<f64>) {
        let mut b = BoundaryValues::at_rest(&self.layout);
        let wall = 0.5 * self.rate_at(t) * self.length;
        b.wall[2][0][0] = -wall;
        b.wall[2][1][0] = wall;
        (b, None)
    }
    fn bulk_velocity(&self, t: f64) -> f64 {
        0.5 * self.rate_at(t) * self.length
    }
}

/// Builds the [`CapsuleBox`] on `cells`³ with `extra` scene overrides: steady shear from the
/// developed profile, or (`period_s`) oscillating shear from rest.
fn capsule_box(cells: usize, ca: f64, lambda: f64, extra: &[&str], period_s: Option<f64>) -> CapsuleBox {
    let a = 2e-6;
    let l = 16e-6;
    let path = std::path::Path::new(&std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR when it runs tests and benches"))
        .join("../configs/stretch/nv500.toml");
    let mut overrides: Vec<String> =
        ["cell.cytosol.enabled=false", "cell.shape=sphere", "cell.diameter=4 um", "cell.global_area_modulus=0 N/m", "cell.local_area_modulus=0 N/m"]
            .map(String::from)
            .to_vec();
    overrides.extend(extra.iter().map(|s| s.to_string()));
    let mut s = scene::load_scene(&path, &overrides).unwrap();
    s.stretch = None;
    let centre = [0.5 * l; 3];
    let model = CellModel::from_scene(&s).unwrap();
    // G_s is the scene's μ0 (the lattice formula; the measured network is 1–2 % stiffer:
    // `rbc check`), and the shear rate is the one that gives this Ca.
    let g = model.mu0_si();
    let rate = ca * g / (MU * a);
    let theory = taylor_per_ca(model.membrane.area_compression_modulus, model.membrane.mu0);
    let cell = CoupledMembrane::new(model, centre, 0.05).unwrap();
    let dt = cell.stable_step_s(MU, lambda, 0.5).step_s;
    let h = l / cells as f64;
    let grid = Grid::new([cells; 3], [h; 3]).unwrap();
    let layout = MacLayout::new(grid, [AxisKind::Periodic, AxisKind::Periodic, AxisKind::Walls]).unwrap();
    let mut ns = NavierStokes::new(layout.clone(), MU / RHO, dt, TimeScheme::Bdf2).unwrap();
    let markers = MarkerGrid::new(layout.clone(), Kernel::Peskin4);
    let drive: Box<dyn coupling::step::Drive> = match period_s {
        Some(period) => Box::new(OscillatingShear { layout: layout.clone(), rate, period, length: l }),
        None => {
            // Start from the developed linear shear.
            let (ux, pos) = (ns.layout.component[0], ns.layout.clone());
            for (m, u) in ns.vel[0].iter_mut().enumerate() {
                *u = rate * (pos.position(0, ux.ijk(m))[2] - 0.5 * l);
            }
            let wall = 0.5 * rate * l;
            let mut boundary = BoundaryValues::at_rest(&layout);
            boundary.wall[2][0][0] = -wall;
            boundary.wall[2][1][0] = wall;
            Box::new(SteadyDrive { boundary, flow_rate: None, bulk_velocity: wall })
        }
    };
    let relax = 0.5 * (1.0 + lambda) * MU * a / g; // membrane relaxation time, 0.8 ms at λ = 1
    let contrast = (lambda != 1.0).then(|| {
        let triangles = cell.triangles().iter().map(|t| t.map(|i| i as u32)).collect();
        ViscosityContrast::new(&layout, triangles, MU / RHO, lambda * MU / RHO).unwrap()
    });
    let fluid = FluidSide::new(ns, markers, RHO, drive, contrast);
    CapsuleBox { cell, fluid, dt, relax, a, theory }
}

/// D of the shear-plane cross-section (radii fitted with R0 + R2 cos 2θ): the
/// gyration-tensor estimate weighs the vertices by where they crowd and reads 20–30 % low
/// on a tank-treading capsule.
fn section_d(m: &CoupledMembrane, a: f64) -> f64 {
    let x: Vec<_> = m.positions_m().into_iter().map(cell_proc::geometry::Vec3::from).collect();
    cell_proc::shape::section_deformation(&x, cell_proc::geometry::Vec3::x(), cell_proc::geometry::Vec3::z(), 0.15 * a)
}

/// [`capsule_deformation`] with an interior of viscosity λμ on the grid (the interior
/// indicator, as the coupled runs' `coupling.interior_viscosity`), run for 30 relaxation
/// times of the slower capsule, (1 + λ)/2 × μa/G_s.
fn capsule_deformation_at(cells: usize, ca: f64, lambda: f64, extra: &[&str]) -> Capsule {
    let CapsuleBox { mut cell, mut fluid, dt, relax, a, theory } = capsule_box(cells, ca, lambda, extra, None);
    let steps = scene::steps_for(30.0 * relax, dt);
    run_in_process(&mut cell, &mut fluid, 3 * steps / 4);
    let d_before = section_d(&cell, a);
    let stats = run_in_process(&mut cell, &mut fluid, steps / 4);
    assert!(stats.max_force_residual < 1e-12);
    let d_end = section_d(&cell, a);
    println!(
        "capsule, {cells}^3 cells (h = {:.3} um), dt = {dt:.3e} s, {steps} steps: D = {d_end:.4} (at 3/4 of the run {d_before:.4}; theory {theory:.4} Ca = {:.4})",
        16.0 / cells as f64,
        theory * ca
    );
    Capsule { d: d_end, d_before, theory }
}

/// OSCILLATORY.md §4 (Zhu, Rabault & Brandt, arXiv:1507.05221): a capsule in oscillating
/// shear γ̇0 sin ωt deforms at twice the shear frequency, since D depends on |γ̇| and
/// not on its sign. The capsule of the steady check (a/h = 4, Ca0 = 0.05, λ = 1) over two
/// periods of T = 10 membrane times: over the second period, D(t)'s Fourier amplitude at
/// 2ω is more than ten times its amplitude at ω (by the symmetry, ω's vanishes up to the
/// start-up's transient and the grid's asymmetry); the peak D stays below the steady value
/// of the same Ca0 (35/16 Ca0, the check's +11 % grid excess allowed: the capsule lags the
/// flow) and above half of it; and D peaks after |γ̇| does (the viscoelastic lag), less
/// than a quarter of D's own period (half the shear's) later. Measured: ratio 49.7, peak
/// 0.59 of the steady value, lag 0.31 of a half period (1.2 ms, 1.55 μa/G_s).
#[test]
fn a_capsule_in_oscillating_shear_deforms_at_twice_the_shear_frequency() {
    let ca = 0.05;
    let relax = MU * 2e-6 / 3e-6; // μa/G_s at λ = 1, 0.8 ms
    let period = 10.0 * relax;
    let CapsuleBox { mut cell, mut fluid, dt, a, theory, .. } = capsule_box(32, ca, 1.0, &["cell.bending_modulus=0 J"], Some(period));
    let steps = scene::steps_for(2.0 * period, dt);
    let every = 5;
    let (mut t, mut d) = (Vec::new(), Vec::new());
    let mut done = 0;
    while done < steps {
        // The step indices carry the time the drive sees, so they go on from chunk to chunk.
        let n = every.min(steps - done);
        run_cell_side(&mut InProcess { fluid: &mut fluid }, &mut cell, dt, done..done + n, |_, _, _| {}).unwrap();
        done += n;
        t.push(done as f64 * dt);
        d.push(section_d(&cell, a));
    }
    // The second period's samples.
    let (t2, d2): (Vec<f64>, Vec<f64>) = t.iter().zip(&d).filter(|(t, _)| **t > period).map(|(t, d)| (*t, *d)).unzip();
    let mean = d2.iter().sum::<f64>() / d2.len() as f64;
    let amplitude = |k: f64| {
        let w = 2.0 * std::f64::consts::PI * k / period;
        let (c, s) = t2.iter().zip(&d2).fold((0.0, 0.0), |(c, s), (t, d)| (c + (d - mean) * (w * t).cos(), s + (d - mean) * (w * t).sin()));
        2.0 * c.hypot(s) / d2.len() as f64
    };
    let (a1, a2) = (amplitude(1.0), amplitude(2.0));
    let peak = d2.iter().cloned().fold(0.0, f64::max);
    let steady = theory * ca;
    // When D peaks in the second period's first half, against |γ̇|'s peak at 5T/4.
    let first_half: Vec<(f64, f64)> = t2.iter().zip(&d2).filter(|(t, _)| **t <= 1.5 * period).map(|(t, d)| (*t, *d)).collect();
    let t_peak = first_half.iter().cloned().fold((0.0, 0.0), |m, p| if p.1 > m.1 { p } else { m }).0;
    let lag = (t_peak - 1.25 * period) / (0.5 * period);
    println!(
        "oscillating shear, Ca0 = {ca}, T = {:.2} ms ({} steps of {dt:.3e} s): mean D {mean:.4}, amplitude at ω {a1:.2e}, at 2ω {a2:.2e} (ratio {:.1}), peak D {peak:.4} against the steady {steady:.4}, D peaks {:.3} of a half period after |γ̇|",
        period * 1e3,
        steps,
        a2 / a1,
        lag
    );
    // The figure of docs/oscillatory-report (OSCILLATORY.md §4) when asked for:
    // RBC_TEST_FIGURES=DIR draws D/D_steady and γ̇/γ̇0 against t/T into DIR.
    if let Some(out) = std::env::var_os("RBC_TEST_FIGURES") {
        let x: Vec<f64> = t.iter().map(|t| t / period).collect();
        let shear: Vec<f64> = x.iter().map(|x| (2.0 * std::f64::consts::PI * x).sin()).collect();
        let lines = [("D / (35/16 Ca0)".to_string(), x.clone(), d.iter().map(|d| d / steady).collect()), ("shear rate / its amplitude".to_string(), x, shear)];
        plot::xy_figure(
            std::path::Path::new(&out),
            "capsule-oscillating-shear",
            "A capsule in oscillating shear: D at twice the shear frequency",
            "t / T",
            "",
            &lines,
        )
        .unwrap();
    }
    assert!(a2 > 10.0 * a1, "D at ω {a1:.3e} and 2ω {a2:.3e}");
    assert!(peak < 1.11 * steady && peak > 0.5 * steady, "peak D {peak} against the steady {steady}");
    assert!(lag > 0.0 && lag < 0.5, "D peaks at {t_peak} s, |γ̇| at {} s", 1.25 * period);
}

#[test]
fn a_capsule_in_shear_approaches_the_small_deformation_value_as_the_grid_is_refined() {
    // Bending off (the theory has none), Ca = 0.025 (linear regime), K = 2G_s: theory
    // D/Ca = 35/16. Membrane and grid refined together (Δs/h about constant): a/h = 4
    // (Nv = 500, 32³) and a/h = 5.5 (Nv = 1000, 44³).
    let ca = 0.025;
    assert!((taylor_per_ca(2.0, 1.0) - 35.0 / 16.0).abs() < 1e-15 && (taylor_per_ca(3.0, 1.0) - 25.0 / 12.0).abs() < 1e-15);
    let coarse = capsule_deformation(32, ca, &["cell.bending_modulus=0 J"]);
    let fine = capsule_deformation(44, ca, &["cell.bending_modulus=0 J", "cell.vertices=1000"]);
    for (name, c) in [("a/h = 4", &coarse), ("a/h = 5.5", &fine)] {
        assert!((c.d - c.d_before).abs() < 0.02 * c.d, "{name}: not steady: {} -> {}", c.d_before, c.d);
        assert!((c.theory - 35.0 / 16.0).abs() < 1e-9, "{name}: the model's K = 2μ0 + k_a + k_d is not 2μ0 (k_a = k_d = 0): theory {}", c.theory);
        println!("{name}: D/Ca = {:.4} against 35/16 = {:.4}: {:+.1} %", c.d / ca, c.theory, 100.0 * c.error(ca));
    }
    // The diffuse interface makes the capsule look larger by O(h) (docs/notes/2026-12-13-
    // capsule-check.md): the error is positive and falls with h. Guards from the measured
    // run: +11.3 % and +8.5 % (the ignored study: +4.3 % at a/h = 8).
    assert!(coarse.error(ca) > 0.0 && fine.error(ca) > 0.0, "errors {} {}", coarse.error(ca), fine.error(ca));
    assert!(fine.error(ca) < coarse.error(ca), "the error does not fall with refinement: {} -> {}", coarse.error(ca), fine.error(ca));
    assert!(coarse.error(ca) < 0.15 && fine.error(ca) < 0.12, "errors {} {}", coarse.error(ca), fine.error(ca));
}

/// The viscosity contrast coupled: the same capsule with an interior 5× as viscous (the
/// paper's λ, on the grid through the interior indicator) on both grids of the λ = 1
/// check. Small-deformation theory (Barthès-Biesel & Rallison 1981) gives the same steady
/// D = 35/16 Ca at leading order for any λ (λ sets the approach time, (1 + λ)/2 × μa/G_s
/// here, and enters the inclination at higher order): D must be steady and within 3 % of
/// 35/16 Ca (O(Ca²) and the grid). Measured: −1.0 % (a/h = 4) and +1.9 % (a/h = 5.5),
/// where λ = 1 reads +11.3 % and +8.5 %: the viscous interior takes away most of the
/// diffuse interface's excess.
#[test]
fn a_capsule_with_the_papers_viscosity_contrast_keeps_the_small_deformation_value() {
    let ca = 0.025;
    let coarse = capsule_deformation_at(32, ca, 5.0, &["cell.bending_modulus=0 J"]);
    let fine = capsule_deformation_at(44, ca, 5.0, &["cell.bending_modulus=0 J", "cell.vertices=1000"]);
    for (name, c) in [("a/h = 4", &coarse), ("a/h = 5.5", &fine)] {
        println!("λ = 5, {name}: D/Ca = {:.4} against 35/16 = {:.4}: {:+.1} %", c.d / ca, c.theory, 100.0 * c.error(ca));
        assert!((c.d - c.d_before).abs() < 0.02 * c.d, "λ = 5, {name}: not steady: {} -> {}", c.d_before, c.d);
        assert!(c.error(ca).abs() < 0.03, "λ = 5, {name}: D/Ca {} against {}", c.d / ca, c.theory);
    }
}

#[test]
#[ignore = "refinement and parameter study of the capsule check (minutes): cargo test --release -p workspace-tests --test end_to_end capsule_refinement -- --ignored --nocapture"]
fn capsule_refinement_and_parameter_study() {
    let ca = 0.025;
    // Membrane and grid refined together (Δs/h about constant): the error falls.
    let mut errors = Vec::new();
    for (nv, cells) in [(500usize, 32usize), (1000, 44), (2000, 64)] {
        let nv_set = format!("cell.vertices={nv}");
        let c = capsule_deformation(cells, ca, &["cell.bending_modulus=0 J", nv_set.as_str()]);
        println!("Nv = {nv}, {cells}^3: D/Ca = {:.4} ({:+.1} % from {:.4})", c.d / ca, 100.0 * c.error(ca), c.theory);
        errors.push(c.error(ca).abs());
    }
    assert!(errors.windows(2).all(|w| w[1] < w[0]), "errors {errors:?}");
    for (name, ca, extra) in [
        ("with bending k_b = 3e-19 J, Ca 0.05", 0.05, vec![]),
        ("Ca 0.05, no bending", 0.05, vec!["cell.bending_modulus=0 J"]),
        ("K = 3G (k_a = G), no bending", ca, vec!["cell.bending_modulus=0 J", "cell.global_area_modulus=3 uN/m"]),
        ("K = 22G (k_a = 20 G), no bending", ca, vec!["cell.bending_modulus=0 J", "cell.global_area_modulus=60 uN/m"]),
    ] {
        let c = capsule_deformation(32, ca, &extra);
        println!("{name}: D/Ca = {:.4} (theory for its K/G_s: {:.4})", c.d / ca, c.theory);
    }
}
