//! The geometric engine (`axode::kennedy`) on every thesis fixture: its axes must agree
//! with the velocity analysis (`report::axes_report`) and with the fixture within 1e-9
//! relative, its classes with the fixture's ("secondary" = direct), and every fixture
//! must resolve completely without the velocity analysis.

mod common;

use axode::fixture::{link_name, Fixture, FixturePitch};
use axode::generate::{Family, Generated};
use axode::kennedy::{
    locate_axes, locate_axes_with, report::KennedyReport, AxisClass, KennedyAxis, KennedyTable,
    Options,
};
use axode::position::PositionSolver;
use axode::report::{axes_report, AxesReport};
use axode::{Isa, Mechanism, MotionKind};
use nalgebra::Vector3;

const REL: f64 = 1e-9;

struct Case {
    name: String,
    fx: Fixture,
    mech: Mechanism,
    table: KennedyTable,
    axes: AxesReport,
}

fn load(path: &std::path::Path) -> Case {
    let fx = Fixture::load(path).unwrap();
    let inst = fx.instantiate().unwrap();
    // The engine sees only the joint screws: run it on a workspace no analysis touched.
    let table = locate_axes(&inst.mechanism, &inst.workspace).unwrap();
    let mut ws = inst.workspace.clone();
    let axes = axes_report(
        &inst.mechanism,
        &mut ws,
        inst.driver.map(|d| d.0),
        inst.nominal_mobility,
    )
    .unwrap();
    Case {
        name: fx.name.clone(),
        fx,
        mech: inst.mechanism,
        table,
        axes,
    }
}

/// Compares an engine axis with a line (point, unit direction, pitch); returns a
/// description of the mismatch.
fn compare(
    got: &KennedyAxis,
    want_dir: Vector3<f64>,
    want_point: Option<Vector3<f64>>,
    want_pitch: Option<f64>,
    length: f64,
) -> Option<String> {
    compare_within(got, want_dir, want_point, want_pitch, length, REL)
}

/// [`compare`] within the relative tolerance `rel`.
fn compare_within(
    got: &KennedyAxis,
    want_dir: Vector3<f64>,
    want_point: Option<Vector3<f64>>,
    want_pitch: Option<f64>,
    length: f64,
    rel: f64,
) -> Option<String> {
    let d = got.direction();
    let err = d.cross(&want_dir.normalize()).norm();
    if err > rel || (d.norm() - 1.0).abs() > rel {
        return Some(format!("direction {d:?} vs {want_dir:?} (err {err:.2e})"));
    }
    match (got, want_point) {
        (KennedyAxis::Screw { point, pitch, .. }, Some(wp)) => {
            let r = wp - point;
            let dist = (r - d * r.dot(&d)).norm();
            let scale = length.max(wp.norm());
            if dist > rel * scale {
                return Some(format!("axis {dist:.3e} away (rel {:.2e})", dist / scale));
            }
            if point.dot(&d).abs() > rel * scale {
                return Some("point is not the foot of the perpendicular".into());
            }
            if let (Some(h), Some(wh)) = (pitch, want_pitch) {
                if (h - wh).abs() > rel * length.max(wh.abs()) {
                    return Some(format!("pitch {h} vs {wh}"));
                }
            }
            None
        }
        (KennedyAxis::Translation { .. }, None) => None,
        (g, w) => Some(format!("kind differs: {g:?} vs point {w:?}")),
    }
}

fn check_against_velocity(c: &Case) -> Vec<String> {
    let mut fails = Vec::new();
    let length = c.axes.analysis.length;
    for p in &c.table.pairs {
        let (a, b) = (&c.mech.link(p.a).name, &c.mech.link(p.b).name);
        let v = c
            .axes
            .pairs
            .iter()
            .find(|q| &q.a == a && &q.b == b)
            .expect("the velocity report has every pair");
        let tag = format!("{} {a}-{b}", c.name);
        if p.at_rest != (v.motion == MotionKind::Rest) {
            fails.push(format!(
                "{tag}: engine at rest {} vs {:?}",
                p.at_rest, v.motion
            ));
        }
        let Some(axis) = &p.axis else {
            if !p.at_rest {
                fails.push(format!("{tag}: no axis ({:?})", p.class));
            }
            continue;
        };
        if v.motion == MotionKind::Rest && p.joint.is_none() {
            continue;
        }
        let want_point = v.point.map(Vector3::from);
        if let Some(e) = compare(
            axis,
            Vector3::from(v.direction),
            want_point,
            v.pitch,
            length,
        ) {
            fails.push(format!("{tag}: {e}"));
        }
    }
    fails
}

fn check_against_fixture(c: &Case) -> Vec<String> {
    let mut fails = Vec::new();
    let length = c.axes.analysis.length;
    for e in &c.fx.expected {
        let i = link_name(&e.pair[0], "pair").unwrap();
        let k = link_name(&e.pair[1], "pair").unwrap();
        let (li, lk) = (c.mech.link_id(&i).unwrap(), c.mech.link_id(&k).unwrap());
        let p = c.table.pair(li, lk);
        let tag = format!("{} {i}-{k}", c.name);
        let want_class = match e.class.as_str() {
            "primary" => AxisClass::Primary,
            "secondary" => AxisClass::Direct,
            "indeterminate" => AxisClass::Indeterminate,
            other => panic!("{tag}: unknown class {other}"),
        };
        if p.class != want_class {
            fails.push(format!("{tag}: class {:?}, fixture {:?}", p.class, e.class));
        }
        if e.at_rest != p.at_rest {
            fails.push(format!(
                "{tag}: at rest {} vs fixture {}",
                p.at_rest, e.at_rest
            ));
        }
        let Some(axis) = &p.axis else {
            fails.push(format!("{tag}: no axis"));
            continue;
        };
        let (point, pitch) = match e.pitch {
            FixturePitch::Infinite => (None, None),
            FixturePitch::Finite(h) => (e.point.map(Vector3::from), Some(h)),
            FixturePitch::Unknown => (e.point.map(Vector3::from), None),
        };
        if let Some(m) = compare(axis, Vector3::from(e.direction), point, pitch, length) {
            fails.push(format!("{tag}: {m}"));
        }
    }
    fails
}

#[test]
fn every_fixture_agrees_with_the_velocity_analysis_and_the_thesis() {
    let mut fails = Vec::new();
    for f in common::fixture_files() {
        let c = load(&f);
        fails.extend(check_against_velocity(&c));
        fails.extend(check_against_fixture(&c));
    }
    assert!(
        fails.is_empty(),
        "{} problems:\n{}",
        fails.len(),
        fails.join("\n")
    );
}

#[test]
fn every_fixture_resolves_completely_from_the_joints_alone() {
    for f in common::fixture_files() {
        let c = load(&f);
        assert!(
            c.table.is_complete(),
            "{}: unresolved {:?}",
            c.name,
            c.table.unresolved()
        );
        // Every contradicting triangle belongs to a pair the analysis finds at rest.
        let rest = c.table.pairs.iter().filter(|p| p.at_rest).count();
        assert_eq!(c.table.violations > 0, rest > 0, "{}", c.name);
    }
}

/// The indeterminate linkages (single flyer, spherical eight-bar) go through a
/// parameter process whose certificate is self-consistent: the kept root is a root of
/// the printed polynomial, every other root is rejected with a reason, and the seed is
/// marked 0.
#[test]
fn parameter_processes_carry_a_consistent_certificate() {
    let mut seen = 0;
    for f in common::fixture_files() {
        let c = load(&f);
        let indeterminate = c.fx.expected.iter().any(|e| e.class == "indeterminate");
        if c.table.subalgebra_dim != 3 {
            assert!(c.table.processes.is_empty(), "{}", c.name);
            continue;
        }
        assert_eq!(indeterminate, !c.table.processes.is_empty(), "{}", c.name);
        for pr in &c.table.processes {
            seen += 1;
            let eval = |l: f64| {
                pr.coefficients
                    .iter()
                    .rev()
                    .fold(0.0, |acc, &x| acc * l + x)
            };
            assert!(
                pr.coefficients.len() >= 2,
                "{}: {:?}",
                c.name,
                pr.coefficients
            );
            assert!(
                eval(pr.kept).abs() < 1e-12,
                "{}: P(kept) = {}",
                c.name,
                eval(pr.kept)
            );
            assert!(pr.roots.contains(&pr.kept));
            assert_eq!(pr.rejected.len() + 1, pr.roots.len(), "{}", c.name);
            for r in &pr.rejected {
                assert!(eval(r.lambda).abs() < 1e-10);
                assert_ne!(r.lambda, pr.kept);
            }
            let seed = c.table.pair(pr.seed.0, pr.seed.1);
            assert_eq!(seed.mark, Some(0));
            assert_eq!(seed.class, AxisClass::Indeterminate);
            let over = c.table.pair(pr.overdetermined.0, pr.overdetermined.1);
            assert_eq!(over.class, AxisClass::Indeterminate);
            assert!(pr
                .lines
                .iter()
                .all(|l| *l != pr.overdetermined.0 && *l != pr.overdetermined.1));
        }
    }
    assert!(
        seen >= 2,
        "the single flyer and the spherical eight-bar need a process"
    );
}

#[test]
fn direct_pairs_name_two_intermediates_and_primaries_their_joint() {
    for f in common::fixture_files() {
        let c = load(&f);
        for p in &c.table.pairs {
            match p.class {
                AxisClass::Primary => assert!(p.joint.is_some() && p.mark == Some(-1)),
                AxisClass::Direct => {
                    assert_eq!(p.mark, Some(-2));
                    assert!(p.via.len() >= 2, "{}: {:?}", c.name, p);
                    assert!(p.via.iter().all(|&l| l != p.a && l != p.b));
                }
                AxisClass::Indeterminate => assert!(p.mark.is_some_and(|m| m >= 0)),
                AxisClass::Unresolved => assert!(p.mark.is_none() && p.axis.is_none()),
            }
        }
    }
}

#[test]
fn json_report_extends_the_axes_report() {
    let c = load(&common::fixtures_dir().join("planar_sixbar.json"));
    let report = KennedyReport::new(&c.mech, &c.table, Some(&c.axes));
    let v: serde_json::Value = serde_json::from_str(&report.to_json()).unwrap();
    assert_eq!(v["mechanism"], "planar_sixbar");
    assert_eq!(v["mobility"], 1);
    let pairs = v["pairs"].as_array().unwrap();
    assert_eq!(pairs.len(), 15);
    for (p, q) in pairs.iter().zip(&c.axes.pairs) {
        assert_eq!(p["a"], q.a.as_str());
        assert_eq!(p["b"], q.b.as_str());
        for key in [
            "motion",
            "direction",
            "point",
            "pitch",
            "twist",
            "class",
            "via",
        ] {
            assert!(p.get(key).is_some(), "missing {key}");
        }
        let tw: Vec<f64> = serde_json::from_value(p["twist"].clone()).unwrap();
        for (x, y) in tw.iter().zip(&q.twist) {
            assert!(
                (x - y).abs() <= 1e-12 * y.abs().max(1.0),
                "{tw:?} vs {:?}",
                q.twist
            );
        }
    }
    let p16 = pairs
        .iter()
        .find(|p| p["a"] == "1" && p["b"] == "6")
        .unwrap();
    assert_eq!(p16["class"], "direct");
    assert_eq!(p16["via"].as_array().unwrap().len(), 2);
    let table = report.to_table(&c.mech);
    assert!(table.lines().nth(3).unwrap().contains("-1"), "{table}");
}

#[test]
fn the_engine_never_reads_the_velocity_analysis() {
    // Same table whether or not the workspace has been analysed.
    let f = common::fixtures_dir().join("spherical_eightbar_a.json");
    let inst = Fixture::load(&f).unwrap().instantiate().unwrap();
    let before = locate_axes(&inst.mechanism, &inst.workspace).unwrap();
    let mut ws = inst.workspace.clone();
    axes_report(&inst.mechanism, &mut ws, None, Some(1)).unwrap();
    let after = locate_axes(&inst.mechanism, &ws).unwrap();
    assert_eq!(before, after);
    let _ = Isa::Rest;
}

#[test]
fn pictures_of_planar_and_spherical_fixtures_label_every_centre() {
    for f in common::fixture_files() {
        let fx = Fixture::load(&f).unwrap();
        let inst = fx.instantiate().unwrap();
        let table = locate_axes(&inst.mechanism, &inst.workspace).unwrap();
        let svg = axode::draw::svg(&inst.mechanism, &inst.workspace, &table);
        match fx.subalgebra.as_str() {
            // y_u and Schönflies linkages have parallel axes too: drawn as their projection.
            "planar" | "spherical" | "y_u" | "schoenflies" => {
                let svg = svg.unwrap();
                assert!(svg.starts_with("<svg ") && svg.trim_end().ends_with("</svg>"));
                assert!(
                    !svg.contains("NaN") && !svg.contains("\"inf") && !svg.contains("\"-inf"),
                    "{}",
                    fx.name
                );
                assert_eq!(svg.matches("<text").count(), svg.matches("</text>").count());
                for p in &table.pairs {
                    let (a, b) = (
                        &inst.mechanism.link(p.a).name,
                        &inst.mechanism.link(p.b).name,
                    );
                    assert!(
                        svg.contains(&format!(">{a}{b}<"))
                            || svg.contains(&format!(">{a}{b} (at rest)<"))
                            || svg.contains(&format!("O{a}{b} ")),
                        "{}: centre {a}{b} is not labelled",
                        fx.name
                    );
                }
                // One Kennedy line (or plane arc) per triangle used, at least.
                let secondary = table
                    .pairs
                    .iter()
                    .filter(|p| p.class != AxisClass::Primary)
                    .count();
                assert!(
                    svg.matches("stroke-dasharray").count() + svg.matches("<line").count()
                        >= secondary
                );
            }
            _ => assert!(
                svg.is_err(),
                "{}: axes neither parallel nor concurrent",
                fx.name
            ),
        }
    }
}

fn planar_loop(points: &[(f64, f64)]) -> (Mechanism, axode::Workspace) {
    let n = points.len();
    let mut b = axode::MechanismBuilder::new("loop");
    for l in 0..n {
        b.link(format!("{}", l + 1));
    }
    for j in 0..n {
        b.joint(
            format!("J{j}"),
            axode::JointKind::Revolute,
            format!("{}", j + 1),
            format!("{}", (j + 1) % n + 1),
        );
    }
    let mech = b.build().unwrap();
    let ws = axode::Workspace::new(&mech);
    (mech, ws)
}

#[test]
fn a_two_dof_five_bar_is_reported_unresolved_pair_by_pair() {
    // Mobility 2: every relative motion of two non-adjacent links has a free ratio, so
    // no triangle or parameter process can fix those axes.
    let pts = [(0.0, 0.0), (1.0, 3.0), (4.0, 4.0), (6.0, 1.0), (3.0, -1.0)];
    let (mech, mut ws) = planar_loop(&pts);
    for (j, p) in pts.iter().enumerate() {
        let s = axode::Twist::rotation_about(
            axode::math::vec3(0.0, 0.0, 1.0),
            axode::math::vec3(p.0, p.1, 0.0),
        );
        ws.set_joint_screws(&mech, axode::JointId(j), &[s]).unwrap();
    }
    let mut w2 = ws.clone();
    assert_eq!(
        axode::velocity::analyse(&mech, &mut w2, None)
            .unwrap()
            .mobility,
        2
    );
    let table = locate_axes(&mech, &ws).unwrap();
    let unresolved = table.unresolved();
    assert_eq!(unresolved.len(), 5, "{unresolved:?}");
    for (a, b) in unresolved {
        let p = table.pair(a, b);
        assert!(mech.joint_between(a, b).is_none());
        assert_eq!(p.class, AxisClass::Unresolved);
        assert!(p.axis.is_none() && p.mark.is_none());
        // The (i, i+2) pairs still know their Kennedy line.
        assert!(p.container_dim <= 3);
    }
    assert!(!table.is_complete());
    let report = KennedyReport::new(&mech, &table, None);
    assert_eq!(report.unresolved.len(), 5);
    assert!(report.to_table(&mech).contains('?'));
}

#[test]
fn missing_screws_are_an_error_not_a_panic() {
    let (mech, ws) = planar_loop(&[(0.0, 0.0), (0.0, 1.0), (2.0, 1.5), (2.0, 0.0)]);
    let err = locate_axes(&mech, &ws).unwrap_err();
    assert_eq!(
        err,
        axode::kennedy::KennedyError::ScrewsNotSet { joint: "J0".into() }
    );
}

fn thesis_process(file: &str, pair: (&str, &str), via: &str) -> axode::kennedy::ParameterProcess {
    let fx = Fixture::load(&common::fixtures_dir().join(file)).unwrap();
    let inst = fx.instantiate().unwrap();
    let id = |n: &str| inst.mechanism.link_id(n).unwrap();
    let options = axode::kennedy::Options {
        seeds: vec![axode::kennedy::Seed {
            pair: (id(pair.0), id(pair.1)),
            via: id(via),
        }],
        ..Default::default()
    };
    let table =
        axode::kennedy::locate_axes_with(&inst.mechanism, &inst.workspace, &options).unwrap();
    assert!(table.is_complete());
    let pr = table.processes[0].clone();
    assert_eq!(
        pr.seed,
        (id(pair.0), id(pair.1)),
        "the requested seed is used"
    );
    pr
}

fn names(file: &str, ids: &[axode::LinkId]) -> Vec<String> {
    let fx = Fixture::load(&common::fixtures_dir().join(file)).unwrap();
    let inst = fx.instantiate().unwrap();
    ids.iter()
        .map(|&l| inst.mechanism.link(l).name.clone())
        .collect()
}

/// Checks one process against the thesis: the over-determined pair, the kept root,
/// and the rejected root with the two coinciding lines.
fn check_thesis_process(
    file: &str,
    pr: &axode::kennedy::ParameterProcess,
    over: [&str; 2],
    kept: f64,
    spurious: f64,
    coinciding: [&str; 2],
) {
    let o = names(file, &[pr.overdetermined.0, pr.overdetermined.1]);
    let mut o_sorted = o.clone();
    o_sorted.sort();
    let mut want = over.map(String::from).to_vec();
    want.sort();
    assert_eq!(o_sorted, want, "over-determined pair");
    assert!(
        (pr.kept - kept).abs() < 1e-10,
        "kept {} roots {:?}",
        pr.kept,
        pr.roots
    );
    let r = pr
        .rejected
        .iter()
        .find(|r| (r.lambda - spurious).abs() < 1e-10)
        .unwrap_or_else(|| panic!("{spurious} not rejected: {:?}", pr.rejected));
    match r.why {
        axode::kennedy::Rejection::CoincidentLines { via } => {
            let mut v = names(file, &via);
            v.sort();
            let mut w = coinciding.map(String::from).to_vec();
            w.sort();
            assert_eq!(v, w, "coinciding lines");
        }
        ref other => panic!("rejected for {other:?}"),
    }
}

#[test]
fn the_single_flyer_with_the_thesis_seeds_reproduces_both_quadratics() {
    // Sec. 3.3, process 1: r62 = lambda r32 + (1 - lambda) r63; O84 over-determined;
    // eq. 3.90 roots 711865/816796 (kept) and 36400/49073 (rejected: the lines
    // O82-O42 (via 2) and O86-O64 (via 6) coincide).
    let f = "planar_single_flyer.json";
    let pr = thesis_process(f, ("6", "2"), "3");
    check_thesis_process(
        f,
        &pr,
        ["8", "4"],
        711865.0 / 816796.0,
        36400.0 / 49073.0,
        ["2", "6"],
    );
    // Process 2: r72 = l* r42 + (1 - l*) r74; O83 over-determined; eq. 3.120 roots
    // -1138984/1599991 (kept) and -44072/29873 (rejected: O82-O32 (via 2) and O87-O73
    // (via 7) coincide).
    let pr = thesis_process(f, ("7", "2"), "4");
    check_thesis_process(
        f,
        &pr,
        ["8", "3"],
        -1138984.0 / 1599991.0,
        -44072.0 / 29873.0,
        ["2", "7"],
    );
}

#[test]
fn the_spherical_eight_bar_with_the_thesis_seeds_reproduces_both_quadratics() {
    // Sec. 4.4: 3u5 = lambda 4u5 + (1 - lambda) 3u4 (eq. 4.54); eq. 4.81 has the roots
    // lambda_b (kept, eq. 4.83) and lambda_a (rejected, eq. 4.82).
    let f = "spherical_eightbar_a.json";
    let pr = thesis_process(f, ("3", "5"), "4");
    let s3 = 3f64.sqrt();
    let den = 42020.0 * s3 + 106219.0;
    let kept = -(949.0 / 5.0) * (148.0 * s3 + 169.0) / den;
    let spurious = -13.0 * (14567.0 * s3 - 19764.0) / den;
    // 2u6 over-determined [8; 3; 5]; at lambda_a the planes (2u3, 3u6) and (2u5, 5u6) coincide.
    check_thesis_process(f, &pr, ["2", "6"], kept, spurious, ["3", "5"]);
    // Second process: 2u7 = l* 3u7 + (1 - l*) 2u3 (eq. 4.88); 4u6 over-determined
    // [2; 5; 7]; eq. 4.114 roots l*_b (kept, eq. 4.116) and l*_a (rejected, eq. 4.115:
    // the planes (4u2, 2u6) and (4u7, 7u6) coincide).
    let pr = thesis_process(f, ("2", "7"), "3");
    let den = 365.0 * s3 - 186.0;
    let kept = (27.0 * s3 - 212.0) / den;
    let spurious = -0.25 * (97.0 * s3 + 678.0) / den;
    check_thesis_process(f, &pr, ["4", "6"], kept, spurious, ["2", "7"]);
}

/// A geared five-bar (two cranks on the frame meshing, q3 = k q2, closed by a dyad):
/// mobility 2 without the gears, 1 with them. The coupling fixes the cranks' relative
/// centre (the pitch point) as a primary axis; direct Kennedy then resolves every other
/// pair, in agreement with the velocity analysis, which knows the coupling as a rate row.
#[test]
fn a_gear_coupling_gives_a_primary_axis_and_resolves_the_geared_five_bar() {
    // Links 1 frame, 2 and 3 the geared cranks, 4 and 5 the dyad.
    let (o2, o3) = ((0.0, 0.0), (3.0, 0.0));
    let (a, c, d) = ((0.4, 1.2), (3.5, 1.4), (1.8, 2.6));
    let k = -0.5;
    let mut b = axode::MechanismBuilder::new("geared five-bar");
    for l in ["1", "2", "3", "4", "5"] {
        b.link(l);
    }
    let joints = [
        ("J12", "1", "2", o2),
        ("J13", "1", "3", o3),
        ("J24", "2", "4", a),
        ("J35", "3", "5", c),
        ("J45", "4", "5", d),
    ];
    for (n, x, y, _) in joints {
        b.joint(n, axode::JointKind::Revolute, x, y);
    }
    b.coupling("J13", "J12", k);
    let mech = b.build().unwrap();
    let mut ws = axode::Workspace::new(&mech);
    for (j, (_, _, _, p)) in joints.iter().enumerate() {
        let s = axode::Twist::rotation_about(
            axode::math::vec3(0.0, 0.0, 1.0),
            axode::math::vec3(p.0, p.1, 0.0),
        );
        ws.set_joint_screws(&mech, axode::JointId(j), &[s]).unwrap();
    }
    let table = locate_axes(&mech, &ws).unwrap();
    assert!(table.is_complete(), "{:?}", table.unresolved());
    let id = |n: &str| mech.link_id(n).unwrap();
    // The pitch point: on the line of centres where the two gears' velocities agree,
    // w2 (p - o2) = w3 (p - o3) with w3 = k w2: p = (o2 - k o3) / (1 - k).
    let gear = table.pair(id("2"), id("3"));
    assert_eq!(gear.class, AxisClass::Primary);
    assert_eq!((gear.joint, gear.coupling), (None, Some(0)));
    let px = (o2.0 - k * o3.0) / (1.0 - k);
    let Some(KennedyAxis::Screw { point, .. }) = gear.axis else {
        panic!("{gear:?}")
    };
    assert!(
        (point - Vector3::new(px, 0.0, 0.0)).norm() < 1e-12,
        "{point}"
    );
    for (x, y) in [("1", "4"), ("1", "5"), ("2", "5"), ("3", "4")] {
        assert_eq!(table.pair(id(x), id(y)).class, AxisClass::Direct, "{x}{y}");
    }
    // Every axis is the velocity analysis's.
    let mut w2 = ws.clone();
    let an = axode::velocity::analyse(&mech, &mut w2, None).unwrap();
    assert_eq!(an.mobility, 1);
    axode::velocity::solve_rates(&mech, &mut w2, &[axode::Input::unit(axode::JointId(0))]).unwrap();
    axode::axis_table::compute_axis_table(&mech, &mut w2);
    let vel = axode::axis_table::axis_table(&mech, &w2);
    for p in &table.pairs {
        let Some(Isa::Screw { point: q, .. }) = vel.axis_between(p.a, p.b).axis() else {
            panic!("pair {:?} {:?} not a rotation", p.a, p.b)
        };
        let Some(KennedyAxis::Screw { point, .. }) = p.axis else {
            panic!("{p:?}")
        };
        assert!((point - q).norm() < 1e-9 * (1.0 + q.norm()), "{p:?} vs {q}");
    }
    // The report names the coupling.
    let report = KennedyReport::new(&mech, &table, None);
    let g = report
        .pairs
        .iter()
        .find(|p| p.a == "2" && p.b == "3")
        .unwrap();
    assert_eq!(g.coupling.as_deref(), Some("J13 = -0.5 * J12"));
    assert!(report.to_table(&mech).contains("coupling J13 = -0.5 * J12"));
    // Without the coupling the same linkage has mobility 2 and stays open.
    let mut b = axode::MechanismBuilder::new("five-bar");
    for l in ["1", "2", "3", "4", "5"] {
        b.link(l);
    }
    for (n, x, y, _) in joints {
        b.joint(n, axode::JointKind::Revolute, x, y);
    }
    let free = b.build().unwrap();
    let mut ws = axode::Workspace::new(&free);
    for (j, (_, _, _, p)) in joints.iter().enumerate() {
        let s = axode::Twist::rotation_about(
            axode::math::vec3(0.0, 0.0, 1.0),
            axode::math::vec3(p.0, p.1, 0.0),
        );
        ws.set_joint_screws(&free, axode::JointId(j), &[s]).unwrap();
    }
    assert!(!locate_axes(&free, &ws).unwrap().is_complete());
}

/// Boxes of an SVG's labels (every `<text>` but the grey legend), by the drawing's own
/// size rule for its text: 0.62 em per character, 0.8 em high above the baseline.
fn label_boxes(svg: &str) -> Vec<(String, [f64; 4])> {
    let attr = |tag: &str, name: &str| -> f64 {
        let i = tag.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
        tag[i..i + tag[i..].find('"').unwrap()].parse().unwrap()
    };
    svg.split("<text ")
        .skip(1)
        .filter(|t| !t.contains("fill=\"#333\""))
        .map(|t| {
            let tag = format!(" {}", &t[..t.find('>').unwrap()]);
            let tag = tag.as_str();
            let text = &t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()];
            let (x, y, font) = (attr(tag, "x"), attr(tag, "y"), attr(tag, "font-size"));
            let w = 0.62 * font * text.chars().count() as f64;
            (text.to_string(), [x, y - 0.8 * font, x + w, y])
        })
        .collect()
}

#[test]
fn planar_and_spherical_pictures_do_not_overlap_their_labels() {
    // The six-bar's centres crowd (23, 26 and 36 within a label's width): before labels
    // could move off their point, 23/26, 35/56 and 34/46 were drawn over each other.
    for f in common::fixture_files() {
        let fx = Fixture::load(&f).unwrap();
        if !matches!(fx.subalgebra.as_str(), "planar" | "spherical") {
            continue;
        }
        let inst = fx.instantiate().unwrap();
        let table = locate_axes(&inst.mechanism, &inst.workspace).unwrap();
        let svg = axode::draw::svg(&inst.mechanism, &inst.workspace, &table).unwrap();
        let boxes = label_boxes(&svg);
        assert!(boxes.len() >= table.pairs.len(), "{}", fx.name);
        for (i, (ta, a)) in boxes.iter().enumerate() {
            for (tb, b) in &boxes[i + 1..] {
                let dx = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
                let dy = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
                let smaller = ((a[2] - a[0]) * (a[3] - a[1])).min((b[2] - b[0]) * (b[3] - b[1]));
                assert!(
                    dx * dy <= 0.02 * smaller,
                    "{}: labels {ta:?} and {tb:?} overlap ({:.0}% of the smaller)",
                    fx.name,
                    100.0 * dx * dy / smaller
                );
            }
        }
    }
}

/// The engine on generated mechanisms big enough for its threaded passes (more than
/// 2,000 pairs): the table is the same on one thread and on two and every pair is
/// resolved.
#[test]
fn big_generated_mechanisms_give_the_same_table_on_any_thread_count() {
    for (family, links) in [(Family::ScissorLift, 70), (Family::SpatialChain, 68)] {
        let (g, model, ws) = generated(family, links);
        let mech = model.mechanism();
        let n = mech.links().len();
        assert!(
            n * (n - 1) / 2 > 2_000,
            "{n} links: too few for the threaded passes"
        );
        let (one, two) = (engine(&model, &ws, 1), engine(&model, &ws, 2));
        assert!(
            one == two,
            "{}: the table depends on the threads",
            g.family.name()
        );
        assert!(
            one.is_complete(),
            "{}: not every pair resolved",
            g.family.name()
        );
    }
}

/// Every axis of the generated mechanisms agrees with the velocity analysis within 1e-9
/// relative, as on the fixtures, up to the depth where the Kennedy construction keeps
/// that accuracy: 26 links (12 cells) of the scissor lift, 68 of the spatial chain.
#[test]
fn generated_mechanisms_agree_with_the_velocity_analysis() {
    for (family, links) in [(Family::ScissorLift, 26), (Family::SpatialChain, 68)] {
        let (g, model, ws) = generated(family, links);
        let mech = model.mechanism();
        let table = engine(&model, &ws, 0);
        let axes = velocity_axes(&g, &model, &ws);
        let mut fails = Vec::new();
        for p in &table.pairs {
            let (a, b) = (&mech.link(p.a).name, &mech.link(p.b).name);
            let v = axes.pairs.iter().find(|q| &q.a == a && &q.b == b).unwrap();
            let Some(axis) = &p.axis else {
                fails.push(format!("{a}-{b}: no axis ({:?})", p.class));
                continue;
            };
            let (dir, point) = (Vector3::from(v.direction), v.point.map(Vector3::from));
            if let Some(e) = compare(axis, dir, point, v.pitch, axes.analysis.length) {
                fails.push(format!("{a}-{b}: {e}"));
            }
        }
        assert!(
            fails.is_empty(),
            "{}: {} of {} pairs differ: {:?}",
            family.name(),
            fails.len(),
            table.pairs.len(),
            &fails[..fails.len().min(5)]
        );
    }
}

/// Deeper in the scissor lift (70 links, 34 cells) the rounding grows with the number of
/// cells between a pair and the ground: the far centres drift to 2e-7 in position, one of
/// them (where the Kennedy lines are nearly parallel) 1.4e-4. As unit screws (moment over
/// the model's length, sign free), every axis still agrees with the velocity analysis
/// within 1e-7 (measured: 2.1e-8), and no moving pair is marked at rest: the contradiction test scales its
/// tolerance with the angle of the two axes it spans (it had marked two adjacent pairs at
/// rest from a far triangle).
#[test]
fn a_deep_scissor_lift_agrees_as_screws_and_keeps_every_pair_moving() {
    let (g, model, ws) = generated(Family::ScissorLift, 70);
    let mech = model.mechanism();
    let table = engine(&model, &ws, 0);
    let axes = velocity_axes(&g, &model, &ws);
    let length = axes.analysis.length;
    let unit = |w: Vector3<f64>, v: Vector3<f64>| {
        let x = nalgebra::Vector6::new(w.x, w.y, w.z, v.x / length, v.y / length, v.z / length);
        x / x.norm()
    };
    let (mut worst, mut fails) = (0.0f64, Vec::new());
    for p in &table.pairs {
        let (a, b) = (&mech.link(p.a).name, &mech.link(p.b).name);
        let v = axes.pairs.iter().find(|q| &q.a == a && &q.b == b).unwrap();
        if p.at_rest || p.axis.is_none() {
            fails.push(format!(
                "{a}-{b}: at rest ({:?}), velocity {:?}",
                p.class, v.motion
            ));
            continue;
        }
        let s = p.axis.unwrap().unit_screw();
        let d = Vector3::from(v.direction);
        let want = match (v.point, v.pitch) {
            (Some(r), h) => unit(d, Vector3::from(r).cross(&d) + d * h.unwrap_or(0.0)),
            (None, _) => unit(Vector3::zeros(), d),
        };
        let got = unit(s.w, s.v);
        let err = (got - want).norm().min((got + want).norm());
        worst = worst.max(err);
        if err > 1e-7 {
            fails.push(format!("{a}-{b}: unit screws {err:.2e} apart"));
        }
    }
    assert!(
        fails.is_empty(),
        "{} pairs: {:?}",
        fails.len(),
        &fails[..fails.len().min(5)]
    );
    eprintln!("70-link scissor lift: unit screws at most {worst:.2e} apart");
}

/// The velocity analysis's axes of a generated mechanism, driven by its driver.
fn velocity_axes(
    g: &Generated,
    model: &axode::kinematics::KinematicModel,
    ws: &axode::Workspace,
) -> AxesReport {
    let driver = model.joints()[model.joint_id(&g.driver).unwrap()].mech_joint;
    axes_report(model.mechanism(), &mut ws.clone(), driver, Some(1)).unwrap()
}

/// A generated mechanism at its reference pose: the generator's output, the model and a
/// workspace with the joint screws set.
fn generated(
    family: Family,
    links: usize,
) -> (
    Generated,
    axode::kinematics::KinematicModel,
    axode::Workspace,
) {
    let g = Generated::with_links(family, links, 3);
    let model = axode::urdf::load_str(&g.urdf, "generated.urdf", None).unwrap();
    let mut ws = axode::Workspace::new(model.mechanism());
    PositionSolver::new(&model)
        .write_screws(&model, &mut ws)
        .unwrap();
    (g, model, ws)
}

fn engine(
    model: &axode::kinematics::KinematicModel,
    ws: &axode::Workspace,
    threads: usize,
) -> KennedyTable {
    let options = Options {
        threads,
        ..Options::default()
    };
    locate_axes_with(model.mechanism(), ws, &options).unwrap()
}
