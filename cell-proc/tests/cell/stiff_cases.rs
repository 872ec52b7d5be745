//! Stiff and extreme inputs: each run either completes and stays physical, or stops as
//! `unstable` naming the check, with the last good state written. Never a panic.

use crate::common;

use cell_proc::report::{run_cell_scene, ParticipantReport};
use scene::Status;

const SHORT: [&str; 3] = ["stretch.relax_time=1 s", "stretch.average_time=0.5 s", "stretch.levels=3"];

fn run(name: &str, extra: &[&str]) -> (ParticipantReport, std::path::PathBuf) {
    let mut o: Vec<&str> = SHORT.to_vec();
    o.extend_from_slice(extra);
    let s = common::scene("stretch/nv500.toml", &o);
    let out = common::out_dir(name);
    let r = run_cell_scene(&s, &out).expect("the scene builds");
    println!("{name}: {:?} after {} steps: {}", r.status, r.steps, r.message);
    (r, out)
}

/// A completed run must be physical: constraints held, nothing escaped, springs below l_max.
fn assert_physical(r: &ParticipantReport) {
    let res = &r.results;
    let f = |k: &str| res[k].as_f64().unwrap();
    assert!(f("area_error") < 0.05, "area error {}", f("area_error"));
    assert!(f("volume_error") < 0.05, "volume error {}", f("volume_error"));
    assert_eq!(res["counters"]["escaped"].as_u64(), Some(0));
    assert!(res["counters"]["max_extension"].as_f64().unwrap() < 0.99);
}

/// The names of the solver's checks as they appear in messages.
const CHECKS: [&str; 6] = ["time step too large", "reached l/l_max", "inverted triangle", "non-finite", "volume drift", "escaped the membrane"];

/// An unstable run names the check (`check`, or any known one for `"any"`) with its step,
/// and keeps the last good state.
fn assert_diagnosed(r: &ParticipantReport, out: &std::path::Path, check: &str) {
    assert_eq!(r.status, Status::Unstable, "{}", r.message);
    let named = if check == "any" { CHECKS.iter().any(|c| r.message.contains(c)) } else { r.message.contains(check) };
    assert!(named, "message does not name the check `{check}`: {}", r.message);
    assert!(r.message.contains("step"), "{}", r.message);
    let state = std::fs::read(out.join("last_good_state.bin")).expect("last good state kept");
    let s: cell_proc::solver::CellState = bincode::deserialize(&state).unwrap();
    assert!(s.x.iter().all(|p| p.iter().all(|c| c.is_finite())), "the kept state is not good");
}

#[test]
fn forces_up_to_400_pn_complete_physically() {
    // The paper's 16 levels, now up to 400 pN (26.7 pN per level), with short relaxation.
    let s = common::scene("stretch/nv500.toml", &["stretch.max_force=400 pN", "stretch.relax_time=0.5 s", "stretch.average_time=0.25 s"]);
    let out = common::out_dir("f400");
    let r = run_cell_scene(&s, &out).unwrap();
    assert_eq!(r.status, Status::Ok, "{}", r.message);
    assert_physical(&r);
    let csv = std::fs::read_to_string(out.join("stretch.csv")).unwrap();
    let last: Vec<f64> = csv.lines().last().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    assert!((last[0] - 400.0).abs() < 1e-6 && last[1] > 17.0, "400 pN row {last:?}");
}

#[test]
fn an_abrupt_200_pn_load_is_stable_or_diagnosed() {
    // 0 → 200 → 400 pN in two jumps: the WLC springs at the loaded vertices overshoot.
    let (r, out) = run("jump", &["stretch.max_force=400 pN"]);
    match r.status {
        Status::Ok => assert_physical(&r),
        _ => assert_diagnosed(&r, &out, "any"),
    }
}

#[test]
fn constraint_stiffness_times_100_is_stable_or_diagnosed() {
    let (r, out) = run("k100", &["cell.global_area_modulus=2.36e-2 N/m", "cell.local_area_modulus=4.8e-4 N/m", "cell.volume_modulus=24850 Pa"]);
    match r.status {
        Status::Ok => assert_physical(&r),
        _ => assert_diagnosed(&r, &out, "any"),
    }
}

#[test]
fn time_step_ten_times_too_large_is_diagnosed() {
    let (r, out) = run("dt10", &["run.time_step=20 ms"]);
    assert_diagnosed(&r, &out, "time step too large");
    assert_eq!(r.results["levels_done"].as_u64(), Some(0));
}

#[test]
fn coarsest_mesh_nv200_completes_physically() {
    let (r, _) = run("nv200", &["cell.vertices=200"]);
    assert_eq!(r.status, Status::Ok, "{}", r.message);
    assert_physical(&r);
}

/// The fold check stops at `run.max_fold_angle` (150° when absent) at the first hinge
/// beyond it and reports the largest fold either way: one vertex turned half a turn about a
/// hinge's edge folds that hinge and its neighbours; the angles are measured here from the
/// geometry (the normals' angle, written out again), not taken from the solver.
#[test]
fn the_fold_check_stops_at_its_limit_and_reports_the_largest_fold() {
    use cell_proc::solver::Instability;
    let folded = |limit: Option<&str>| {
        // Long springs, so that the turned vertex's stretched edges stay below l_max.
        let mut set = vec!["cell.max_extension_ratio=5".to_string()];
        set.extend(limit.map(|l| format!("run.max_fold_angle={l}")));
        let s = common::scene("stretch/nv500.toml", &set.iter().map(String::as_str).collect::<Vec<_>>());
        let model = cell_proc::model::CellModel::from_scene(&s).unwrap();
        let mut solver = cell_proc::solver::CellSolver::new(model, 1, 1.0).unwrap();
        let d = solver.model.mesh.dihedrals[0];
        let x = &mut solver.state.x;
        let axis = (x[d[2]] - x[d[1]]).normalize();
        let r = x[d[3]] - x[d[1]];
        x[d[3]] = x[d[1]] + 2.0 * axis.dot(&r) * axis - r;
        let angles: Vec<f64> = solver
            .model
            .mesh
            .dihedrals
            .iter()
            .map(|h| {
                let x = &solver.state.x;
                let n1 = (x[h[1]] - x[h[0]]).cross(&(x[h[2]] - x[h[0]]));
                let n2 = (x[h[2]] - x[h[3]]).cross(&(x[h[1]] - x[h[3]]));
                (n1.dot(&n2) / (n1.norm() * n2.norm())).clamp(-1.0, 1.0).acos().to_degrees()
            })
            .collect();
        (solver.check(), solver.counters.max_fold_angle_deg, angles)
    };
    let (default, reported, angles) = folded(None);
    let largest = angles.iter().cloned().fold(0.0, f64::max);
    assert!(angles[0] > 160.0 && largest < 179.0, "the turned hinge is at {:.1} deg, the sharpest at {largest:.1}", angles[0]);
    assert!((reported - largest).abs() < 1e-9, "reported {reported} against {largest}");
    let first = angles.iter().position(|&a| a > 150.0).unwrap();
    match default {
        Err(Instability::InvertedTriangle { dihedral, angle_deg, limit_deg, .. }) => {
            assert_eq!((dihedral, limit_deg), (first, 150.0));
            assert!((angle_deg - angles[first]).abs() < 1e-9);
        }
        other => panic!("150 deg by default: {other:?}"),
    }
    let (above, reported, _) = folded(Some("179 deg"));
    assert!(above.is_ok(), "{above:?}");
    assert!((reported - largest).abs() < 1e-9, "reported {reported} against {largest}");
    let just_below = format!("{} deg", largest - 0.01);
    let sharpest = angles.iter().position(|&a| a == largest).unwrap();
    let only = angles.iter().filter(|&&a| a > largest - 0.01).count() == 1;
    match folded(Some(&just_below)).0 {
        Err(Instability::InvertedTriangle { dihedral, .. }) if only => assert_eq!(dihedral, sharpest),
        Err(Instability::InvertedTriangle { .. }) => {}
        other => panic!("just below the sharpest fold: {other:?}"),
    }
}
