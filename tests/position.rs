//! Position analysis: full crank revolutions against closed forms, branch continuity,
//! velocities against finite differences of positions, the thesis's instants, projection
//! of over-given input and failure that keeps the last good state.

use axode::fixture::{link_name, Fixture, FixturePitch};
use axode::isa::line_distance;
use axode::kinematics::{log_se3, KinematicModel};
use axode::math::{vec3, Iso3, Vec3};
use axode::position::{PositionError, PositionSolver};
use axode::report::axes_report;
use axode::{velocity, Input, Workspace};
use std::f64::consts::PI;
use std::path::PathBuf;

fn load(name: &str) -> KinematicModel {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("urdf")
        .join(name);
    axode::urdf::load_file(&p).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn coord(model: &KinematicModel, joint: &str) -> usize {
    model.joints()[model.joint_id(joint).unwrap()].first_coord
}

fn link(model: &KinematicModel, name: &str) -> usize {
    model.link_id(name).unwrap()
}

/// Intersection of circles (p1, r1), (p2, r2) in the plane, to the left of p1 -> p2.
fn circles(p1: Vec3, r1: f64, p2: Vec3, r2: f64) -> Vec3 {
    let d = p2 - p1;
    let dd = d.norm();
    let a = (r1 * r1 - r2 * r2 + dd * dd) / (2.0 * dd);
    let h = (r1 * r1 - a * a).sqrt();
    let ex = d / dd;
    p1 + ex * a + vec3(-ex.y, ex.x, 0.0) * h
}

#[test]
fn four_bar_full_revolution_matches_the_closed_form() {
    let model = load("fourbar.urdf");
    let mut s = PositionSolver::new(&model);
    let (o4, a0) = (vec3(0.4, 0.0, 0.0), vec3(0.0, 0.1, 0.0));
    let b0 = circles(a0, 0.35, o4, 0.3);
    let rocker = link(&model, "rocker");
    let coupler = link(&model, "coupler");
    let mut worst: f64 = 0.0;
    let mut iterations = 0;
    for step in 1..=360 {
        let q = (step as f64).to_radians();
        let rep = s.solve_named(&model, &["crank_joint"], &[q]).unwrap();
        assert!(rep.converged && rep.residual < 1e-10);
        iterations += rep.iterations;
        let th = PI / 2.0 + q;
        let a = vec3(0.1 * th.cos(), 0.1 * th.sin(), 0.0);
        let b = circles(a, 0.35, o4, 0.3);
        // B carried by the rocker and by the coupler.
        let b_rocker = s.poses()[rocker] * nalgebra::Point3::from(b0 - o4);
        let b_coupler = s.poses()[coupler] * nalgebra::Point3::from(b0 - a0);
        worst = worst
            .max((b_rocker.coords - b).norm())
            .max((b_coupler.coords - b).norm());
        // The rocker angle of the closed form.
        let phi = (b - o4).y.atan2((b - o4).x) - (b0 - o4).y.atan2((b0 - o4).x);
        let qr = s.q()[coord(&model, "rocker_joint")];
        let dphi = (qr - phi + PI).rem_euclid(2.0 * PI) - PI;
        assert!(dphi.abs() < 1e-9, "step {step}: rocker {qr} vs {phi}");
    }
    assert!(worst < 1e-10, "worst point error {worst:e}");
    // Warm-started 1-degree steps converge in a few Gauss-Newton iterations.
    assert!(iterations <= 360 * 5, "{iterations} iterations");
    // Back at the start after a full turn: the crank angle is 2 pi, the rest periodic.
    let q = s.q();
    assert!((q[coord(&model, "crank_joint")] - 2.0 * PI).abs() < 1e-12);
    assert!(q[coord(&model, "rocker_joint")].abs() < 1e-9);
}

#[test]
fn slider_crank_full_revolution_matches_the_closed_form() {
    let model = load("slider_crank.urdf");
    let mut s = PositionSolver::new(&model);
    let (r, l, e, th0) = (0.1_f64, 0.3_f64, 0.02_f64, 60f64.to_radians());
    let x = |th: f64| r * th.cos() + (l * l - (r * th.sin() - e).powi(2)).sqrt();
    let cs = coord(&model, "slider_joint");
    for step in 1..=720 {
        let q = (step as f64 * 0.5).to_radians();
        s.solve_named(&model, &["crank_joint"], &[q]).unwrap();
        let expected = x(th0 + q) - x(th0);
        assert!(
            (s.q()[cs] - expected).abs() < 1e-11,
            "step {step}: slider {} vs {expected}",
            s.q()[cs]
        );
    }
}

#[test]
fn jansen_leg_follows_a_full_revolution_without_branch_jumps() {
    let model = load("jansen_leg.urdf");
    let mut s = PositionSolver::new(&model);
    let crank = coord(&model, "crank_joint");
    let start = s.q().to_vec();
    let mut prev = start.clone();
    let dth = 1f64.to_radians();
    let mut biggest_ratio: f64 = 0.0;
    // The foot point, carried by the foot triangle (Holy numbers, as in tools/gen_urdf.py;
    // `circles` takes the left intersection, so the generator's right-hand ones swap).
    let h = |x: f64| x / 100.0;
    let (pv, c0) = (vec3(h(-38.0), h(-7.8), 0.0), vec3(h(15.0), 0.0, 0.0));
    let u0 = circles(pv, h(41.5), c0, h(50.0));
    let l0 = circles(c0, h(61.9), pv, h(39.3));
    let x0 = circles(pv, h(40.1), u0, h(55.8));
    let y0 = circles(l0, h(36.7), x0, h(39.4));
    let f0 = circles(l0, h(49.0), y0, h(65.7));
    let foot = link(&model, "foot");
    assert!((s.poses()[foot].translation.vector - l0).norm() < 1e-12);
    let tip = |s: &PositionSolver| (s.poses()[foot] * nalgebra::Point3::from(f0 - l0)).coords;
    let mut path = Vec::new();
    for step in 1..=360 {
        let q = step as f64 * dth;
        let rep = s.solve_named(&model, &["crank_joint"], &[q]).unwrap();
        assert!(rep.converged, "step {step}");
        for (c, (&now, &before)) in s.q().iter().zip(&prev).enumerate() {
            if c != crank {
                biggest_ratio = biggest_ratio.max((now - before).abs() / dth);
            }
        }
        prev.copy_from_slice(s.q());
        path.push(tip(&s));
    }
    // Every passive joint moves continuously (no jump to the other assembly branch)...
    assert!(
        biggest_ratio < 3.0,
        "a joint moved {biggest_ratio} x the crank step"
    );
    // ...and after one turn the leg is back where it started.
    for (c, (&now, &before)) in s.q().iter().zip(&start).enumerate() {
        let want = if c == crank {
            before + 2.0 * PI
        } else {
            before
        };
        // (A joint between the crank and a bar turns through -2 pi: modulo 2 pi.)
        let d = (now - want + PI).rem_euclid(2.0 * PI) - PI;
        assert!(d.abs() < 1e-8, "coordinate {c}: {now} vs {want}");
    }
    let lowest = path.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    let highest = path.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max);
    let flat = path.iter().filter(|p| p.y < lowest + 0.01).count();
    let (xmin, xmax) = path
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.x), b.max(p.x))
        });
    // Jansen's gait: a nearly straight ground contact for a large part of the turn
    // (here within 1 cm for over a third of it), then a lifted return stroke.
    assert!(flat >= 120, "flat for {flat}/360 steps");
    assert!(highest - lowest > 0.15, "foot lift {}", highest - lowest);
    assert!(xmax - xmin > 0.5, "stride {}", xmax - xmin);
}

/// Joint rates from the velocity analysis vs central differences of positions.
fn check_rates_against_positions(file: &str, driver: &str, at: f64) {
    let model = load(file);
    let mech = model.mechanism();
    let mut s = PositionSolver::new(&model);
    s.solve_named(&model, &[driver], &[at]).unwrap();
    let mut ws = Workspace::new(mech);
    s.write_screws(&model, &mut ws).unwrap();
    velocity::analyse(mech, &mut ws, None).unwrap();
    let dj = model.joints()[model.joint_id(driver).unwrap()]
        .mech_joint
        .unwrap();
    velocity::solve_rates(mech, &mut ws, &[Input::unit(dj)]).unwrap();
    let h = 1e-6;
    let mut s2 = s.clone();
    s2.solve_named(&model, &[driver], &[at + h]).unwrap();
    let (qp, pp) = (s2.q().to_vec(), s2.poses().to_vec());
    s2.solve_named(&model, &[driver], &[at - h]).unwrap();
    let (qm, pm) = (s2.q().to_vec(), s2.poses().to_vec());
    let mut checked = 0;
    for jt in model.joints() {
        let Some(mj) = jt.mech_joint else { continue };
        for k in 0..jt.jtype.coords() {
            let c = jt.first_coord + k;
            let fd = (qp[c] - qm[c]) / (2.0 * h);
            let rate = ws.rate_of(mech, mj, k);
            assert!(
                (fd - rate).abs() < 1e-6 * (1.0 + rate.abs()),
                "{file} {} freedom {k}: rate {rate} vs finite difference {fd}",
                jt.name
            );
            checked += 1;
        }
    }
    assert!(checked >= 3);
    // Link twists vs the finite-difference twist of each link's pose.
    let length = model.length();
    for l in 0..model.links().len() {
        let fd: axode::Twist = log_se3(&(pp[l] * pm[l].inverse())) * (1.0 / (2.0 * h));
        let tw = ws.twist_of(model.body_of(l));
        assert!(
            (fd - tw).magnitude(length) < 1e-6 * (1.0 + tw.magnitude(length)),
            "{file} link {}: twist {tw:?} vs {fd:?}",
            model.links()[l].name
        );
    }
}

#[test]
fn velocities_equal_finite_differences_of_positions() {
    check_rates_against_positions("fourbar.urdf", "crank_joint", 0.7);
    check_rates_against_positions("slider_crank.urdf", "crank_joint", 2.0);
    check_rates_against_positions("jansen_leg.urdf", "crank_joint", 1.3);
    check_rates_against_positions("planar_single_flyer.urdf", "J12", 0.05);
    check_rates_against_positions("spherical_fourbar.urdf", "crank_joint", 1.0);
    check_rates_against_positions("bennett.urdf", "J1", 0.2);
    check_rates_against_positions("spatial_rccc.urdf", "J12", 0.1);
    check_rates_against_positions("screw_slider.urdf", "screw_joint", 3.0);
    check_rates_against_positions("screw_slider_mimic.urdf", "screw_joint", 3.0);
}

#[test]
fn lead_screw_advances_by_its_pitch() {
    let p = 0.005 / (2.0 * PI);
    for (file, nut) in [
        ("screw_slider.urdf", "nut_guide"),
        ("screw_slider_mimic.urdf", "nut_guide"),
    ] {
        let model = load(file);
        let mut s = PositionSolver::new(&model);
        for turn in 1..=8 {
            let th = turn as f64 * PI / 2.0;
            s.solve_named(&model, &["screw_joint"], &[th]).unwrap();
            let x = s.poses()[link(&model, "nut")].translation.vector.x - 0.1;
            assert!((x + p * th).abs() < 1e-12, "{file}: nut at {x}");
            assert!((s.position(&model, nut).unwrap() + p * th).abs() < 1e-12);
        }
    }
}

/// The axes of a URDF posed at the thesis's instant vs the fixture (mm there, m here).
fn check_fixture_instant(urdf: &str, fixture: &str, driver: &str) -> usize {
    let model = load(urdf);
    let mut s = PositionSolver::new(&model);
    // The reference pose is the instant: driving to 0 changes nothing.
    let rep = s.solve_named(&model, &[driver], &[0.0]).unwrap();
    assert!(rep.residual < 1e-12);
    let mech = model.mechanism();
    let mut ws = Workspace::new(mech);
    s.write_screws(&model, &mut ws).unwrap();
    let dj = mech.joint_id(driver).unwrap();
    let report = axes_report(mech, &mut ws, Some(dj), None).unwrap();
    // The thesis fixtures of the repository.
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let fx = Fixture::load(&dir.join(fixture)).unwrap();
    assert_eq!(Some(report.mobility), fx.mobility);
    let mm = 1000.0;
    let tol = 1e-9 * model.length();
    let mut checked = 0;
    for e in &fx.expected {
        let i = format!("l{}", link_name(&e.pair[0], "").unwrap());
        let k = format!("l{}", link_name(&e.pair[1], "").unwrap());
        let p = report
            .pairs
            .iter()
            .find(|p| (p.a == i && p.b == k) || (p.a == k && p.b == i))
            .unwrap_or_else(|| panic!("pair {i}-{k}"));
        let d = Vec3::from(p.direction);
        let de = Vec3::from(e.direction).normalize();
        assert!(d.cross(&de).norm() < 1e-9, "{urdf} {i}-{k}: direction");
        let (Some(pt), Some(pe)) = (p.point, e.point) else {
            panic!("{urdf} {i}-{k}: expected a finite axis")
        };
        let dist = line_distance(Vec3::from(pt), d, Vec3::from(pe) / mm, de);
        assert!(dist < tol, "{urdf} {i}-{k}: axis {dist:e} m off");
        if let FixturePitch::Finite(h) = e.pitch {
            let got = p.pitch.unwrap() * mm;
            assert!(
                (got - h).abs() < 1e-9 * (1.0 + h.abs()) * mm,
                "{urdf} {i}-{k}: pitch {got} mm vs {h}"
            );
        }
        checked += 1;
    }
    checked
}

#[test]
fn single_flyer_at_the_thesis_instant_gives_the_fixture_axes() {
    let n = check_fixture_instant(
        "planar_single_flyer.urdf",
        "planar_single_flyer.json",
        "J12",
    );
    assert!(n >= 17, "{n} axes checked");
}

#[test]
fn rccc_at_the_thesis_instant_gives_the_fixture_axes() {
    let n = check_fixture_instant("spatial_rccc.urdf", "spatial_rccc.json", "J12");
    assert_eq!(n, 6);
}

#[test]
fn all_given_positions_are_checked_and_projected() {
    let model = load("fourbar.urdf");
    let mut s = PositionSolver::new(&model);
    s.solve_named(&model, &["crank_joint"], &[0.5]).unwrap();
    let names = ["crank_joint", "coupler_joint", "rocker_joint", "rocker_pin"];
    let exact: Vec<f64> = names
        .iter()
        .map(|n| s.position(&model, n).unwrap())
        .collect();
    // Consistent values: nothing to project.
    let rep = s.solve_named(&model, &names, &exact).unwrap();
    assert!(!rep.projected && rep.initial_residual < 1e-10);
    // A measured rocker 0.01 rad off: the closure error is reported, then projected.
    let mut off = exact.clone();
    off[2] += 0.01;
    let rep = s.solve_named(&model, &names, &off).unwrap();
    assert!(rep.projected);
    assert!(rep.initial_residual > 1e-3, "{rep:?}");
    assert!(rep.residual < 1e-10);
    assert!(s.residual(&model) < 1e-10);
    // The projection is a nearby closed configuration.
    for (n, e) in names.iter().zip(&exact) {
        assert!((s.position(&model, n).unwrap() - e).abs() < 0.01, "{n}");
    }
}

#[test]
fn out_of_range_input_is_an_error_and_keeps_the_last_good_state() {
    let model = load("fourbar.urdf");
    let mut s = PositionSolver::new(&model);
    s.solve_named(&model, &["crank_joint"], &[1.0]).unwrap();
    let good = s.q().to_vec();
    // The rocker of a crank-rocker swings through less than 90 degrees.
    let e = s
        .solve_named(&model, &["rocker_joint"], &[2.0])
        .unwrap_err();
    assert!(
        matches!(&e, PositionError::NotConverged { iterations, residual, loop_joint, gap_m, .. }
            if *iterations > 0 && *residual > 1e-6 && loop_joint == "rocker_pin" && *gap_m > 1e-4),
        "{e:?}"
    );
    // The message names the loop and its gap.
    let text = e.to_string();
    assert!(
        text.contains("loop joint `rocker_pin`") && text.contains(" m and "),
        "{text}"
    );
    assert_eq!(s.q(), &good[..]);
    // Unknown names and non-finite values are named errors too.
    assert_eq!(
        s.solve_named(&model, &["nope"], &[0.0]).unwrap_err(),
        PositionError::UnknownJoint {
            name: "nope".into()
        }
    );
    assert_eq!(
        s.solve_named(&model, &["crank_joint"], &[f64::NAN])
            .unwrap_err(),
        PositionError::NonFinite {
            name: "crank_joint".into()
        }
    );
    // And the solver goes on from the last good state.
    s.solve_named(&model, &["crank_joint"], &[1.1]).unwrap();
}

#[test]
fn a_parallel_robot_is_solved_from_its_three_actuators() {
    let model = load("planar_3rrr.urdf");
    let mut s = PositionSolver::new(&model);
    let names = ["base1", "base2", "base3"];
    let reference = s.poses()[link(&model, "platform")];
    let rep = s.solve_named(&model, &names, &[0.05, -0.04, 0.03]).unwrap();
    assert!(rep.converged);
    assert!(s.residual(&model) < 1e-10);
    let platform = reference.inverse() * s.poses()[link(&model, "platform")];
    // The platform moved (rotation and translation), staying in the plane.
    assert!(platform.translation.vector.norm() > 1e-3);
    assert!(platform.translation.vector.z.abs() < 1e-12);
    let axis = platform.rotation.axis().map(|a| a.into_inner());
    assert!(axis.is_none_or(|a| a.cross(&Vec3::z()).norm() < 1e-9));
    // An isometry sanity check: solving back to zero returns to the reference pose.
    s.solve_named(&model, &names, &[0.0, 0.0, 0.0]).unwrap();
    let back: Iso3 = reference.inverse() * s.poses()[link(&model, "platform")];
    assert!(back.translation.vector.norm() < 1e-9 && back.rotation.angle() < 1e-9);
}

/// Rocker angle of the RSSR/RSUR of tools/gen_urdf.py for crank angle `th`: the rocker
/// tip `B = O4 + 0.2 (0, sin psi, -cos psi)`, `psi = 60 deg + phi`, stays at the coupler
/// length from the crank tip `A = 0.08 (cos th, sin th, 0)`:
/// `dy sin psi - dz cos psi = K`, `d = O4 - A`.
fn rssr_rocker(th: f64, phi_near: f64) -> f64 {
    let o4 = vec3(0.3, 0.2, 0.15);
    let p0 = 60f64.to_radians();
    let (a0, b0) = (
        vec3(0.08, 0.0, 0.0),
        o4 + vec3(0.0, p0.sin(), -p0.cos()) * 0.2,
    );
    let l2 = (b0 - a0).norm_squared();
    let d = o4 - vec3(0.08 * th.cos(), 0.08 * th.sin(), 0.0);
    let k = (l2 - d.norm_squared() - 0.04) / 0.4;
    // dy s - dz c = R sin(phi - alpha), alpha = atan2(dz, dy).
    let (r, alpha) = (d.y.hypot(d.z), d.z.atan2(d.y));
    let base = (k / r).asin();
    // The two branches: alpha + base and alpha + pi - base; the one nearest phi_near.
    // The tip is at p0 + phi: phi = psi - p0.
    [alpha + base - p0, alpha + PI - base - p0]
        .into_iter()
        .map(|p| p - 2.0 * PI * ((p - phi_near) / (2.0 * PI)).round())
        .min_by(|x, y| (x - phi_near).abs().total_cmp(&(y - phi_near).abs()))
        .unwrap()
}

#[test]
fn spatial_rssr_and_rsur_follow_the_closed_form() {
    for file in ["rssr.urdf", "rsur.urdf"] {
        let model = load(file);
        let mut s = PositionSolver::new(&model);
        let cr = coord(&model, "rocker_joint");
        let mut phi = 0.0;
        // A full crank turn.
        for step in 1..=120 {
            let th = step as f64 * 3f64.to_radians();
            let rep = s.solve_named(&model, &["crank_joint"], &[th]).unwrap();
            assert!(rep.converged && s.residual(&model) < 1e-10, "{file} {step}");
            phi = rssr_rocker(th, phi);
            assert!(
                (s.q()[cr] - phi).abs() < 1e-9,
                "{file} step {step}: rocker {} vs {phi}",
                s.q()[cr]
            );
        }
    }
}

#[test]
fn universal_joint_rates_equal_finite_differences() {
    check_rates_against_positions("rsur.urdf", "crank_joint", 1.0);
}

/// Drives `crank` through a full turn in 2-degree steps: every coordinate moves
/// continuously and all come back (modulo 2 pi) after the turn.
fn full_turn(file: &str, crank: &str) {
    let model = load(file);
    let mut s = PositionSolver::new(&model);
    let c = coord(&model, crank);
    let start = s.q().to_vec();
    let mut prev = start.clone();
    let dth = 2f64.to_radians();
    for step in 1..=180 {
        let rep = s
            .solve_named(&model, &[crank], &[step as f64 * dth])
            .unwrap_or_else(|e| panic!("{file} step {step}: {e}"));
        assert!(rep.residual < 1e-10);
        for (k, (&now, &before)) in s.q().iter().zip(&prev).enumerate() {
            assert!(
                k == c || (now - before).abs() < 4.0 * dth,
                "{file} step {step}: coordinate {k} jumped from {before} to {now}"
            );
        }
        prev.copy_from_slice(s.q());
    }
    for (k, (&now, &before)) in s.q().iter().zip(&start).enumerate() {
        let d = (now - before + PI).rem_euclid(2.0 * PI) - PI;
        assert!(
            k == c || d.abs() < 1e-8,
            "{file}: coordinate {k} not periodic"
        );
    }
}

#[test]
fn six_bars_spherical_and_bennett_linkages_turn_fully_on_one_branch() {
    full_turn("watt_sixbar.urdf", "J12");
    full_turn("stephenson_sixbar.urdf", "J12");
    full_turn("spherical_fourbar.urdf", "crank_joint");
    full_turn("bennett.urdf", "J1");
    full_turn("rsur.urdf", "crank_joint");
}
