//! The input rule of the pipeline (issue 16 items 1, 2, 3, 4, 6; issue 18 item 2) on the
//! Analyzer that the CLI and the node share: every joint given (as simulators and
//! joint_state_broadcaster publish them), over-given and inconsistent joints, idle
//! freedoms, a written pose whose loop does not close, CAD-rounded geometry and mimic
//! joints. Closed forms and finite differences are the independent references.

use axode::analyzer::{Analyzer, ComputeError, PairSelection, Snapshot, Tolerances};
use axode::isa::{Isa, MotionKind};
use axode::position::PositionError;
use std::path::PathBuf;

fn urdf(name: &str) -> String {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("urdf")
        .join(name);
    std::fs::read_to_string(p).unwrap()
}

fn analyzer(text: &str) -> Analyzer {
    let model = axode::urdf::load_str(text, "test.urdf", None).unwrap();
    Analyzer::new(model, "", &PairSelection::All).unwrap()
}

fn pair<'a>(snap: &'a Snapshot, a: &str, b: &str) -> &'a axode::analyzer::PairSnapshot {
    snap.pairs
        .iter()
        .find(|p| p.pair.a_name == a && p.pair.b_name == b)
        .unwrap_or_else(|| panic!("pair {a}/{b}"))
}

/// The four-bar of `urdf/fourbar.urdf` in closed form: ground pivots O2 = 0 and
/// O4 = (0.4, 0); the crank carries B = R(t) (0, 0.1); the rocker pin C is where the
/// circles about B and O4 meet (the branch of the written pose). Returns the tree joint
/// angles (crank, coupler_joint, rocker_joint), the loop joint's angle and C.
fn fourbar_closed_form(t: f64) -> ([f64; 3], f64, [f64; 2]) {
    let rot = |a: f64, v: [f64; 2]| {
        [
            a.cos() * v[0] - a.sin() * v[1],
            a.sin() * v[0] + a.cos() * v[1],
        ]
    };
    let b0 = [0.0, 0.1];
    let c0 = [0.4 - 0.101278104946827, 0.282387580212692];
    let o4 = [0.4, 0.0];
    let dist = |p: [f64; 2], q: [f64; 2]| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
    let (l3, l4) = (dist(b0, c0), dist(o4, c0));
    let b = rot(t, b0);
    // Circle intersection of |C - B| = l3 and |C - O4| = l4.
    let d = dist(b, o4);
    let a = (l3 * l3 - l4 * l4 + d * d) / (2.0 * d);
    let h = (l3 * l3 - a * a).sqrt();
    let e = [(o4[0] - b[0]) / d, (o4[1] - b[1]) / d];
    let m = [b[0] + a * e[0], b[1] + a * e[1]];
    let c = [m[0] - h * e[1], m[1] + h * e[0]];
    let c_alt = [m[0] + h * e[1], m[1] - h * e[0]];
    let c = if dist(c, c0) < dist(c_alt, c0) {
        c
    } else {
        c_alt
    };
    let ang = |v: [f64; 2]| v[1].atan2(v[0]);
    let coupler_abs = ang([c[0] - b[0], c[1] - b[1]]) - ang([c0[0] - b0[0], c0[1] - b0[1]]);
    let rocker = ang([c[0] - o4[0], c[1] - o4[1]]) - ang([c0[0] - o4[0], c0[1] - o4[1]]);
    let q_coupler = coupler_abs - t;
    let q_pin = rocker - coupler_abs;
    ([t, q_coupler, rocker], q_pin, c)
}

/// The instant centre of the coupler relative to the ground: where the crank line O2 B
/// meets the rocker line O4 C (Kennedy).
fn coupler_centre(t: f64) -> [f64; 2] {
    let (_, _, c) = fourbar_closed_form(t);
    let b = [-0.1 * t.sin(), 0.1 * t.cos()];
    let o4 = [0.4, 0.0];
    // O2 + s B = O4 + u (C - O4).
    let (dx, dy) = (c[0] - o4[0], c[1] - o4[1]);
    let det = b[0] * (-dy) - b[1] * (-dx);
    let s = (o4[0] * (-dy) - o4[1] * (-dx)) / det;
    [s * b[0], s * b[1]]
}

fn point_of(snap: &Snapshot, a: &str, b: &str) -> [f64; 3] {
    match pair(snap, a, b).axis.axis() {
        Some(Isa::Screw { point, .. }) => [point.x, point.y, point.z],
        other => panic!("{a}/{b}: {other:?}"),
    }
}

/// `urdf/fourbar.urdf` with its closing joint written as a `<loop_joint>` whose pin on
/// the rocker side is `dx` (m) off: the written pose leaves the loop open by `dx`.
fn open_fourbar(dx: f64) -> String {
    let text = urdf("fourbar.urdf");
    let start = text.find("<joint name=\"rocker_pin\"").unwrap();
    let end = start + text[start..].find("</joint>").unwrap() + "</joint>".len();
    let lj = format!(
        "<loop_joint name=\"rocker_pin\" type=\"revolute\">\n\
         <link1 link=\"coupler\" xyz=\"0.298721895053173 0.182387580212692 0\" rpy=\"0 0 0\"/>\n\
         <link2 link=\"rocker_rocker_pin_frame\" xyz=\"{dx} 0 0\" rpy=\"0 0 0\"/>\n\
         <axis xyz=\"0 0 1\"/>\n</loop_joint>"
    );
    format!("{}{}{}", &text[..start], lj, &text[end..])
}

const TREE: [&str; 3] = ["crank_joint", "coupler_joint", "rocker_joint"];

#[test]
fn every_joint_given_as_a_simulator_publishes_it() {
    let text = urdf("fourbar.urdf");
    for t in [0.3, 1.7, -2.4] {
        let (q, q_pin, _) = fourbar_closed_form(t);
        let mut an = analyzer(&text);
        let names = ["crank_joint", "coupler_joint", "rocker_joint", "rocker_pin"];
        an.ingest(&names, &[q[0], q[1], q[2], q_pin], &[]).unwrap();
        let snap = an.compute().unwrap().clone();
        assert!(
            snap.projection < 1e-9,
            "t {t}: projection {}",
            snap.projection
        );
        assert_eq!(snap.drivers, ["crank_joint"]);
        let p = point_of(&snap, "ground", "coupler");
        let want = coupler_centre(t);
        assert!(
            (p[0] - want[0]).abs() < 1e-9 && (p[1] - want[1]).abs() < 1e-9,
            "t {t}: {p:?} vs {want:?}"
        );
        // The same instant as from the crank alone.
        let mut crank_only = analyzer(&text);
        crank_only.ingest(&["crank_joint"], &[t], &[]).unwrap();
        let c = crank_only.compute().unwrap();
        let pc = point_of(c, "ground", "coupler");
        assert!((pc[0] - p[0]).abs() < 1e-12 && (pc[1] - p[1]).abs() < 1e-12);
    }
}

#[test]
fn any_two_of_the_three_tree_joints_drive_the_four_bar() {
    let text = urdf("fourbar.urdf");
    let t = 0.8;
    let (q, _, _) = fourbar_closed_form(t);
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        let mut an = analyzer(&text);
        an.ingest(&[TREE[i], TREE[j]], &[q[i], q[j]], &[]).unwrap();
        let snap = an.compute().unwrap();
        assert!(snap.projection < 1e-9, "{i},{j}: {}", snap.projection);
        let p = point_of(snap, "ground", "coupler");
        let want = coupler_centre(t);
        assert!(
            (p[0] - want[0]).abs() < 1e-9 && (p[1] - want[1]).abs() < 1e-9,
            "{i},{j}: {p:?} vs {want:?}"
        );
    }
}

#[test]
fn small_disagreements_are_projected_and_large_ones_refused_without_poisoning_later_inputs() {
    let text = urdf("fourbar.urdf");
    let t = 0.5;
    let (q, _, _) = fourbar_closed_form(t);
    // A rounded keyframe: 1e-4 rad off on the rocker. Projected, no warning.
    let mut an = analyzer(&text);
    an.ingest(&TREE, &[q[0], q[1], q[2] + 1e-4], &[]).unwrap();
    let snap = an.compute().unwrap();
    assert!(
        snap.projection > 1e-6 && snap.projection < 1e-4,
        "projection {}",
        snap.projection
    );
    assert!(!snap.projection_joint.is_empty());
    assert!(an.take_warning().is_none());
    // 1e-2 rad off: projected with a warning.
    an.ingest(&TREE, &[q[0], q[1], q[2] + 1e-2], &[]).unwrap();
    let snap = an.compute().unwrap();
    assert!(snap.projection > 1e-3, "projection {}", snap.projection);
    let w = an.take_warning().expect("a warning above 1e-3");
    assert!(w.contains("projected"), "{w}");
    // 0.5 rad off: refused, naming the joints.
    an.ingest(&TREE, &[q[0], q[1], q[2] + 0.5], &[]).unwrap();
    match an.compute() {
        Err(ComputeError::InconsistentInput {
            joints, distance, ..
        }) => {
            assert!(distance > 0.05, "{distance}");
            assert!(!joints.is_empty());
        }
        other => panic!("{other:?}"),
    }
    // The next valid input is answered as a fresh analyzer answers it.
    an.ingest(&["crank_joint"], &[1.1], &[]).unwrap();
    let p = point_of(an.compute().unwrap(), "ground", "coupler");
    let want = coupler_centre(1.1);
    assert!((p[0] - want[0]).abs() < 1e-9 && (p[1] - want[1]).abs() < 1e-9);
}

#[test]
fn a_passive_or_unreachable_joint_does_not_stick() {
    let text = urdf("fourbar.urdf");
    for bad in [
        ("coupler_joint", 2.0),
        ("rocker_joint", 2.0),
        ("rocker_pin", 2.5),
    ] {
        let mut an = analyzer(&text);
        an.ingest(&[bad.0], &[bad.1], &[]).unwrap();
        let _ = an.compute();
        an.ingest(&["crank_joint"], &[0.3], &[]).unwrap();
        let snap = an.compute().unwrap();
        let p = point_of(snap, "ground", "coupler");
        let want = coupler_centre(0.3);
        assert!(
            (p[0] - want[0]).abs() < 1e-9 && (p[1] - want[1]).abs() < 1e-9,
            "after {bad:?}: {p:?} vs {want:?}"
        );
        assert_eq!(snap.drivers, ["crank_joint"]);
    }
}

#[test]
fn an_rssr_driven_by_its_crank_reports_the_coupler_spin_as_idle() {
    let text = urdf("rssr.urdf");
    let mut an = analyzer(&text);
    let t = 0.4;
    an.ingest(&["crank_joint"], &[t], &[2.0]).unwrap();
    let snap = an.compute().unwrap().clone();
    assert_eq!(snap.mobility, 2);
    assert_eq!(snap.free_directions, 1);
    assert_eq!(snap.idle_spins, ["coupler"]);
    // Determined: the crank and the rocker; undetermined: the coupler's pairs.
    let rocker = pair(&snap, "ground", "rocker");
    assert!(rocker.axis.determined);
    assert_eq!(rocker.axis.motion(), MotionKind::Screw);
    for (a, b) in [
        ("ground", "coupler"),
        ("crank", "coupler"),
        ("coupler", "rocker"),
    ] {
        let p = pair(&snap, a, b);
        assert_eq!(p.axis.motion(), MotionKind::Undetermined, "{a}/{b}");
        assert!(p.axis.axis().is_none());
    }
    // The rocker's rate against a finite difference of the position solve.
    let rocker_angle = |an: &Analyzer| {
        let mech = an.mechanism();
        let j = mech.joint_id("rocker_joint").unwrap();
        an.snapshot().unwrap().joint_positions[mech.joint(j).first_freedom]
    };
    let h = 1e-6;
    let mut fd = analyzer(&text);
    fd.ingest(&["crank_joint"], &[t - h], &[]).unwrap();
    fd.compute().unwrap();
    let r0 = rocker_angle(&fd);
    fd.ingest(&["crank_joint"], &[t + h], &[]).unwrap();
    fd.compute().unwrap();
    let r1 = rocker_angle(&fd);
    let rate_fd = 2.0 * (r1 - r0) / (2.0 * h);
    let w = rocker.axis.twist.w.norm();
    assert!(
        (w - rate_fd.abs()).abs() < 1e-6 * w.max(1.0),
        "rocker rate {w} vs finite difference {rate_fd}"
    );
}

#[test]
fn a_written_pose_that_does_not_close_is_closed_holding_the_crank_or_named() {
    // The loop joint's origin 2 cm off: the written pose leaves the loop open.
    let text = open_fourbar(0.02);
    let mut an = analyzer(&text);
    let gap = an
        .ingest_written_pose()
        .unwrap()
        .expect("an open written pose");
    assert_eq!(gap.loop_joint, "rocker_pin");
    assert!((gap.distance - 0.02).abs() < 1e-9, "{gap:?}");
    let snap = an.compute().unwrap().clone();
    assert!(snap.residual < 1e-10, "{}", snap.residual);
    assert_eq!(snap.drivers, ["crank_joint"]);
    let mech = an.mechanism();
    let crank = mech
        .joint(mech.joint_id("crank_joint").unwrap())
        .first_freedom;
    assert_eq!(snap.joint_positions[crank], 0.0);
    // A loop that no motion can close (its pin 1 m away) is an error naming it.
    let text = open_fourbar(1.0);
    let mut an = analyzer(&text);
    an.ingest_written_pose().unwrap();
    match an.compute() {
        Err(ComputeError::Position(PositionError::NotConverged {
            loop_joint, gap_m, ..
        })) => {
            assert_eq!(loop_joint, "rocker_pin");
            assert!(gap_m > 0.1, "{gap_m}");
        }
        other => panic!("{other:?}"),
    }
    assert!(an.snapshot().is_none());
}

#[test]
fn cad_rounded_axes_keep_their_mobility_under_the_default_tolerance() {
    // The spherical four-bar with one axis moved 0.3 um off the centre.
    let text = urdf("spherical_fourbar.urdf").replace(
        "<origin xyz=\"-0.0267949192431123 0 0.1\"",
        "<origin xyz=\"-0.0267946192431123 0 0.1\"",
    );
    let mut an = analyzer(&text);
    an.ingest(&["crank_joint"], &[0.2], &[]).unwrap();
    let snap = an.compute().unwrap();
    assert_eq!(snap.mobility, 1);
    assert!(snap.rank_margin > 100.0, "margin {}", snap.rank_margin);
    // The strict rank rule of exact arithmetic calls it rigid.
    let mut strict = analyzer(&text);
    strict.set_tolerances(Tolerances {
        rank: 1e-12,
        closure: 1e-12,
        ..Tolerances::default()
    });
    strict.ingest(&["crank_joint"], &[0.2], &[]).unwrap();
    match strict.compute() {
        Err(_) => {}
        Ok(s) => assert_eq!(s.mobility, 0, "strict tolerance: mobility {}", s.mobility),
    }
}

#[test]
fn a_mimic_joint_drives_its_master() {
    let text = urdf("screw_slider_mimic.urdf");
    let mut an = analyzer(&text);
    // nut_advance = 0.000795774715459477 * nut_turn.
    an.ingest(&["nut_advance"], &[0.001], &[]).unwrap();
    let snap = an.compute().unwrap().clone();
    let mech = an.mechanism();
    let turn = mech.joint(mech.joint_id("nut_turn").unwrap()).first_freedom;
    let want = 0.001 / 0.000795774715459477;
    assert!(
        (snap.joint_positions[turn] - want).abs() < 1e-9,
        "{} vs {want}",
        snap.joint_positions[turn]
    );
}

#[test]
fn links_without_geometry_are_kept_and_only_composed_joint_frames_left_out() {
    // A kinematics-only four-bar (every visual removed): every body is still a link.
    let bare: String = urdf("fourbar.urdf")
        .lines()
        .filter(|l| {
            !l.contains("<visual")
                && !l.contains("</visual")
                && !l.contains("<geometry")
                && !l.contains("<material")
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(!bare.contains("<visual"));
    let model = axode::urdf::load_str(&bare, "bare.urdf", None).unwrap();
    assert_eq!(
        model.default_links(),
        ["ground", "crank", "coupler", "rocker"]
    );
    assert!(model.frame_only_links().is_empty());
    let an = Analyzer::new(model, "", &PairSelection::Ground).unwrap();
    assert_eq!(an.pairs().len(), 3);
    // The RSSR's ball is three revolutes through one point: its two inner frames are
    // left out, and named.
    let rssr = axode::urdf::load_str(&urdf("rssr.urdf"), "rssr.urdf", None).unwrap();
    assert_eq!(
        rssr.default_links(),
        ["ground", "crank", "coupler", "rocker"]
    );
    assert_eq!(rssr.frame_only_links().len(), 2);
}

#[test]
fn a_huge_joint_state_is_handled_in_one_pass() {
    // 10^6 names, none of the model's but one: accepted, the unknown list bounded, the
    // crank taken (the duplicate check is O(n), issue 18 item 3).
    let mut an = analyzer(&urdf("fourbar.urdf"));
    let mut names: Vec<String> = (0..1_000_000).map(|i| format!("j{i}")).collect();
    names.push("crank_joint".into());
    let mut pos = vec![0.0; names.len()];
    *pos.last_mut().unwrap() = 0.3;
    let got = an.ingest(&names, &pos, &[]).unwrap();
    assert_eq!(got.used, 1);
    assert_eq!(got.unknown.len(), 32);
    let p = point_of(an.compute().unwrap(), "ground", "coupler");
    let want = coupler_centre(0.3);
    assert!((p[0] - want[0]).abs() < 1e-9 && (p[1] - want[1]).abs() < 1e-9);
    // A model joint named twice is refused.
    let e = an
        .ingest(
            &["crank_joint", "rocker_joint", "crank_joint"],
            &[0.1, 0.2, 0.3],
            &[],
        )
        .unwrap_err();
    assert_eq!(e.to_string(), "joint `crank_joint` appears twice");
}

/// The class of every pair of the instant `joint = q`, computed now.
fn classes_at(an: &mut Analyzer, joint: &str, q: f64) -> Vec<axode::kennedy::AxisClass> {
    an.ingest(&[joint], &[q], &[]).unwrap();
    an.compute()
        .unwrap()
        .pairs
        .iter()
        .map(|p| p.class)
        .collect()
}

/// Computes `joint = q` until the worker's classes are in (bounded: 30 s); how many
/// computes that took.
fn until_classes_ready(an: &mut Analyzer, joint: &str, q: f64) -> usize {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    let mut k = 0;
    while !an.classes_ready() {
        assert!(
            std::time::Instant::now() < deadline,
            "the worker did not finish"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
        classes_at(an, joint, q);
        k += 1;
    }
    k
}

#[test]
fn the_geometric_engine_can_run_on_a_worker_thread() {
    // The Watt six-bar: classes by the engine (not only the joints') once the worker is
    // done; until then the joints' classes; the same classes either way in the end.
    let text = urdf("watt_sixbar.urdf");
    let mut sync = analyzer(&text);
    let joint = sync.actuated_joints()[0].clone();
    let want = classes_at(&mut sync, &joint, 0.2);
    let mut bg = analyzer(&text);
    bg.set_background_classes(true);
    classes_at(&mut bg, &joint, 0.2);
    // The first compute starts the worker; its classes come with a later one.
    assert!(!bg.classes_ready());
    until_classes_ready(&mut bg, &joint, 0.2);
    assert_eq!(classes_at(&mut bg, &joint, 0.2), want);
    assert!(want.contains(&axode::kennedy::AxisClass::Direct));
}

#[test]
fn held_classes_wait_for_the_caller() {
    // A node answering a stamp it answered before holds the worker's classes, so one
    // input never gets two sets of classes: while held, none is taken up, however long
    // the worker has been done; the first compute without hold takes them.
    let text = urdf("watt_sixbar.urdf");
    let mut bg = analyzer(&text);
    let joint = bg.actuated_joints()[0].clone();
    bg.set_background_classes(true);
    let before = classes_at(&mut bg, &joint, 0.2);
    bg.hold_classes(true);
    for _ in 0..40 {
        std::thread::sleep(std::time::Duration::from_millis(10));
        assert_eq!(classes_at(&mut bg, &joint, 0.2), before);
        assert!(!bg.classes_ready());
    }
    bg.hold_classes(false);
    until_classes_ready(&mut bg, &joint, 0.2);
    assert!(classes_at(&mut bg, &joint, 0.2).contains(&axode::kennedy::AxisClass::Direct));
}

#[test]
fn a_model_beyond_the_size_limit_is_refused_by_name() {
    // 1,001 bodies: refused before any table of pairs is allocated (a 10,000-link model
    // took 12 GB and minutes before the limit).
    use axode::generate::{Family, Generated};
    let g = Generated::new(Family::ScissorLift, 500, 1);
    let model = axode::urdf::load_str(&g.urdf, "lift.urdf", None).unwrap();
    let links = model.mechanism().links().len();
    assert!(links > axode::analyzer::MAX_LINKS, "{links}");
    match Analyzer::new(model, "", &PairSelection::All) {
        Err(axode::analyzer::SetupError::TooBig { links: l, max }) => {
            assert_eq!((l, max), (links, 1000))
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("accepted {links} links"),
    }
}
