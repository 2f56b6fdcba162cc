//! The MuJoCo MJCF loader: every model of models/mjcf/ loads through `urdf::load_file`,
//! is closed at its reference pose and has the mobility its header comment states; the
//! MJCF knee leg has the same axes as its URDF twin (urdf/knee_leg.urdf) at several poses.

use axode::kinematics::KinematicModel;
use axode::position::PositionSolver;
use axode::report::{axes_report_with_inputs, AxesReport};
use axode::urdf::{PosedModel, UrdfError};
use axode::JointKind;
use axode::{velocity, Input, Workspace};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn load(rel: &str) -> KinematicModel {
    axode::urdf::load_file(&root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn stated_mobility(path: &Path) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    let i = text
        .find("mobility: ")
        .unwrap_or_else(|| panic!("{} states no mobility", path.display()));
    text[i + 10..]
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

/// (mobility, closure residual at the reference pose)
fn mobility(model: &KinematicModel) -> (usize, f64) {
    let mut solver = PositionSolver::new(model);
    let residual = solver.residual(model);
    let mut ws = Workspace::new(model.mechanism());
    solver.write_screws(model, &mut ws).unwrap();
    let a = velocity::analyse(model.mechanism(), &mut ws, None).unwrap();
    (a.mobility, residual)
}

/// The axes report with `set` joint positions solved and unit rates of `drivers`.
fn report(model: &KinematicModel, set: &[(&str, f64)], drivers: &[&str]) -> AxesReport {
    let mut posed = PosedModel::new(model.clone());
    if !set.is_empty() {
        let names: Vec<&str> = set.iter().map(|s| s.0).collect();
        let values: Vec<f64> = set.iter().map(|s| s.1).collect();
        posed
            .solver
            .solve_named(&posed.model, &names, &values)
            .unwrap();
    }
    let mut inst = posed.freeze(None).unwrap();
    let inputs: Vec<Input> = drivers
        .iter()
        .map(|d| Input::unit(inst.mechanism.joint_id(d).unwrap()))
        .collect();
    axes_report_with_inputs(&inst.mechanism, &mut inst.workspace, &inputs, None).unwrap()
}

/// Every pair of `a` is in `b` (by link names, either order) with the same twist, axis
/// direction, point and pitch to `tol`.
fn same_axes(a: &AxesReport, b: &AxesReport, tol: f64) {
    assert_eq!(a.mobility, b.mobility);
    assert_eq!(a.pairs.len(), b.pairs.len());
    for pa in &a.pairs {
        let (pb, sign) = b
            .pairs
            .iter()
            .find_map(|pb| {
                if (pb.a == pa.a) && (pb.b == pa.b) {
                    Some((pb, 1.0))
                } else if (pb.a == pa.b) && (pb.b == pa.a) {
                    Some((pb, -1.0))
                } else {
                    None
                }
            })
            .unwrap_or_else(|| panic!("pair {}-{} missing", pa.a, pa.b));
        let label = format!("{}-{}", pa.a, pa.b);
        assert_eq!(pa.motion, pb.motion, "{label}");
        for k in 0..6 {
            assert!(
                (pa.twist[k] - sign * pb.twist[k]).abs() < tol,
                "{label}: twist {:?} vs {:?}",
                pa.twist,
                pb.twist
            );
        }
        let dot: f64 = (0..3).map(|k| pa.direction[k] * pb.direction[k]).sum();
        assert!(
            (dot.abs() - 1.0).abs() < tol || pa.direction == [0.0; 3],
            "{label}"
        );
        match (pa.point, pb.point) {
            (Some(p), Some(q)) => {
                for k in 0..3 {
                    assert!((p[k] - q[k]).abs() < tol, "{label}: point {p:?} vs {q:?}");
                }
            }
            (None, None) => {}
            other => panic!("{label}: {other:?}"),
        }
        match (pa.pitch, pb.pitch) {
            (Some(p), Some(q)) => assert!((p - q).abs() < tol, "{label}: pitch {p} vs {q}"),
            (None, None) => {}
            other => panic!("{label}: {other:?}"),
        }
    }
}

#[test]
fn every_mjcf_model_loads_with_its_stated_mobility() {
    let dir = root().join("models/mjcf");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "xml"))
        .collect();
    files.sort();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "delta",
            "delta_ss",
            "knee_leg",
            "parallel_gripper",
            "rssr",
            "spherical_3rrr",
            "stewart",
            "stewart_sps"
        ]
    );
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    for f in &files {
        let model = axode::urdf::load_file(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let (m, residual) = mobility(&model);
        assert!(residual < 1e-12, "{}: {residual:e}", f.display());
        assert_eq!(m, stated_mobility(f), "{}", f.display());
        let file = f.file_name().unwrap().to_string_lossy().into_owned();
        assert!(readme.contains(&file), "{file} missing from README.md");
    }
}

#[test]
fn knee_leg_has_the_axes_of_its_urdf_twin() {
    let mj = load("models/mjcf/knee_leg.xml");
    let ur = load("urdf/knee_leg.urdf");
    assert_eq!(mj.name(), "knee_leg");
    let links: Vec<&str> = mj.links().iter().map(|l| l.name.as_str()).collect();
    assert_eq!(
        links,
        ["world", "thigh", "front_link", "shank", "foot", "rear_link"]
    );
    let joints: Vec<&str> = mj.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        joints,
        [
            "thigh.fixed",
            "front_hinge",
            "shank_hinge",
            "foot.fixed",
            "rear_hinge",
            "knee_pin"
        ]
    );
    assert_eq!(mj.closures().len(), 1);
    assert_eq!(mj.joints()[mj.closures()[0]].jtype, JointKind::Spherical);
    let bodies: Vec<&str> = mj
        .mechanism()
        .links()
        .iter()
        .map(|l| l.name.as_str())
        .collect();
    assert_eq!(bodies, ["world", "front_link", "shank", "rear_link"]);
    assert_eq!(mj.mechanism().loops().len(), 1);
    assert_eq!(mj.default_links(), ur.default_links());
    // The knee locks just past full extension (q > 0.05): flexion is negative.
    for q in [0.0, 0.03, -0.3, -0.8] {
        let set = [("front_hinge", q)];
        let (a, b) = (
            report(&mj, &set, &["front_hinge"]),
            report(&ur, &set, &["front_hinge"]),
        );
        assert_eq!(a.mobility, 1);
        assert_eq!(a.pairs.len(), 6);
        same_axes(&a, &b, 1e-9);
    }
}

#[test]
fn the_rssr_has_the_crank_rocker_axes_of_urdf_rssr() {
    // The ball at the crank tip is a MJCF ball joint here, three revolutes there: the
    // axes of the ground, crank and rocker pairs do not depend on the coupler's spin.
    let mj = load("models/mjcf/rssr.xml");
    let ur = load("urdf/rssr.urdf");
    assert_eq!(mj.closures().len(), 1);
    let mut pm = PosedModel::new(mj);
    let mut pu = PosedModel::new(ur);
    pm.solver
        .solve_named(&pm.model, &["crank_joint"], &[0.7])
        .unwrap();
    pu.solver
        .solve_named(&pu.model, &["crank_joint"], &[0.7])
        .unwrap();
    let rocker = |p: &PosedModel| p.solver.position(&p.model, "rocker_joint").unwrap();
    assert!((rocker(&pm) - rocker(&pu)).abs() < 1e-9);
    assert!(rocker(&pm).abs() > 1e-3);
}

#[test]
fn gripper_fingers_are_coupled_by_the_joint_equality() {
    let g = load("models/mjcf/parallel_gripper.xml");
    assert_eq!(g.closures().len(), 2);
    assert_eq!(g.mechanism().loops().len(), 2);
    assert_eq!(g.mechanism().couplings().len(), 1);
    let right = &g.joints()[g.joint_id("right_drive").unwrap()];
    assert_eq!(
        right.mimic,
        Some((g.joint_id("left_drive").unwrap(), -1.0, 0.0))
    );
    let r = report(&g, &[("left_drive", 0.2)], &["left_drive"]);
    assert_eq!(r.mobility, 1);
    // Parallelogram fingers: the tips translate relative to the palm, mirrored.
    let pair = |b: &str| r.pairs.iter().find(|p| p.a == "world" && p.b == b).unwrap();
    let (l, rt) = (pair("left_tip"), pair("right_tip"));
    assert_eq!(format!("{:?}", l.motion), "Translation");
    assert_eq!(format!("{:?}", rt.motion), "Translation");
    assert!((l.twist[3] + rt.twist[3]).abs() < 1e-12 && (l.twist[5] - rt.twist[5]).abs() < 1e-12);
}

#[test]
fn delta_platform_translates() {
    let d = load("models/mjcf/delta.xml");
    assert_eq!(d.closures().len(), 6);
    // World, 3 arms, 6 rods with an intermediate link each, the platform and the three
    // links of its free joint's translations.
    assert_eq!(d.mechanism().links().len(), 1 + 3 + 12 + 1 + 3);
    assert_eq!(
        d.joints()
            .iter()
            .filter(|j| j.name.starts_with("platform_free"))
            .count(),
        4
    );
    assert_eq!(
        d.default_links().len(),
        1 + 3 + 6 + 1,
        "{:?}",
        d.default_links()
    );
    let r = report(
        &d,
        &[
            ("arm1_hinge", 0.2),
            ("arm2_hinge", -0.1),
            ("arm3_hinge", 0.3),
        ],
        &["arm1_hinge", "arm2_hinge", "arm3_hinge"],
    );
    assert_eq!(r.mobility, 3);
    let p = r
        .pairs
        .iter()
        .find(|p| p.a == "world" && p.b == "platform")
        .unwrap();
    assert_eq!(format!("{:?}", p.motion), "Translation");
    assert!(p.twist[..3].iter().all(|w| w.abs() < 1e-9), "{:?}", p.twist);
}

#[test]
fn spherical_3rrr_platform_turns_about_the_centre() {
    let s = load("models/mjcf/spherical_3rrr.xml");
    assert_eq!(s.closures().len(), 2);
    // The pins welded to the platform are frames of its body.
    assert_eq!(s.mechanism().links().len(), 8);
    let r = report(
        &s,
        &[("leg1_base", 0.1), ("leg2_base", 0.2), ("leg3_base", -0.1)],
        &["leg1_base", "leg2_base", "leg3_base"],
    );
    assert_eq!(r.mobility, 3);
    for p in &r.pairs {
        // Every pair turns about an axis through the centre (0, 0, 0.3), pitch 0.
        let (Some(pt), Some(h)) = (p.point, p.pitch) else {
            panic!("{}-{}: {:?}", p.a, p.b, p.motion)
        };
        let c = [-pt[0], -pt[1], 0.3 - pt[2]];
        let d = p.direction;
        let along: f64 = (0..3).map(|k| c[k] * d[k]).sum();
        let off: f64 = (0..3)
            .map(|k| (c[k] - along * d[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(off < 1e-9 && h.abs() < 1e-9, "{}-{}: {off} {h}", p.a, p.b);
    }
}

#[test]
fn an_mjcf_sidecar_closes_an_open_mjcf() {
    // The knee leg without its equality, closed by a sidecar in MJCF body frames.
    let text = std::fs::read_to_string(root().join("models/mjcf/knee_leg.xml")).unwrap();
    let open = text.replace(
        r#"<equality><connect name="knee_pin" body1="shank" body2="rear_link" anchor="0.045 0 -0.02"/></equality>"#,
        "",
    );
    assert_ne!(open, text);
    let sidecar = axode::urdf::Sidecar::parse(
        "closures:\n  - name: knee_pin\n    type: spherical\n    link1: {link: shank, xyz: [0.045, 0, -0.02]}\n    link2: {link: rear_link, xyz: [0.065, 0, -0.05]}\n",
        "inline",
    )
    .unwrap();
    let closed = axode::urdf::load_str(&open, "open", Some(&sidecar)).unwrap();
    let (m, residual) = mobility(&closed);
    assert_eq!(m, 1);
    assert!(residual < 1e-12);
    same_axes(
        &report(&closed, &[("front_hinge", -0.3)], &["front_hinge"]),
        &report(
            &load("models/mjcf/knee_leg.xml"),
            &[("front_hinge", -0.3)],
            &["front_hinge"],
        ),
        1e-9,
    );
}

#[test]
fn mjcf_errors_name_the_element() {
    let err = |t: &str| axode::urdf::load_str(t, "t", None).unwrap_err();
    let e = err(
        r#"<mujoco><worldbody><body name="a"><joint name="j"/><geom size="1"/></body>
        <body name="b"><joint name="k"/></body></worldbody>
        <equality><joint joint1="j" joint2="k" polycoef="0 1 0.5 0 0"/></equality></mujoco>"#,
    );
    assert_eq!(
        e,
        UrdfError::MjcfNonlinearCoupling {
            element: "<joint> (line 3)".into(),
            polycoef: "0 1 0.5 0 0".into()
        }
    );
    let e = err(r#"<mujoco><worldbody/><equality><weld name="w" body1="a"/></equality></mujoco>"#);
    assert_eq!(
        e.to_string(),
        "MJCF <weld name=\"w\"> (line 1): `body1` names unknown body `a`"
    );
    let e = err(
        r#"<mujoco><worldbody><body><joint type="ball"/></body><body><joint/></body></worldbody>
        <equality><joint joint1="joint1" joint2="joint0"/></equality></mujoco>"#,
    );
    assert!(
        matches!(e, UrdfError::MjcfUnsupported { ref what, .. } if what.contains("ball joint `joint0`")),
        "{e}"
    );
    let e = err(r#"<mujoco><worldbody><body><frame><joint/></frame></body></worldbody></mujoco>"#);
    assert!(matches!(e, UrdfError::MjcfUnsupported { .. }), "{e}");
}

#[test]
fn the_cli_reads_mjcf() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_axode"))
        .args([
            "axes",
            "models/mjcf/knee_leg.xml",
            "--set",
            "front_hinge=-0.3",
        ])
        .args(["--format", "json"])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["mechanism"], "knee_leg");
    assert_eq!(json["mobility"], 1);
    assert_eq!(json["pairs"].as_array().unwrap().len(), 6);
    let expected = report(
        &load("models/mjcf/knee_leg.xml"),
        &[("front_hinge", -0.3)],
        &["front_hinge"],
    );
    for (p, e) in json["pairs"]
        .as_array()
        .unwrap()
        .iter()
        .zip(&expected.pairs)
    {
        assert_eq!(
            (p["a"].as_str().unwrap(), p["b"].as_str().unwrap()),
            (e.a.as_str(), e.b.as_str())
        );
        for k in 0..6 {
            assert!((p["twist"][k].as_f64().unwrap() - e.twist[k]).abs() < 1e-12);
        }
    }
    // A sweep drives the knee through its flexion.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_axode"))
        .args([
            "sweep",
            "models/mjcf/knee_leg.xml",
            "--joint",
            "front_hinge",
        ])
        .args(["--from", "0", "--to", "-0.6", "--steps", "3"])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).lines().count(),
        1 + 4 * 6
    );
}

/// The anchors of tools/gen_mjcf.py's Stewart platforms, computed here again from the
/// stated dimensions: (base anchor, platform anchor) of each leg at the written pose.
fn stewart_anchors() -> Vec<([f64; 3], [f64; 3])> {
    let (rb, db, rp, dp, h) = (0.5f64, 15.0f64, 0.3f64, 10.0f64, 0.8f64);
    let at = |r: f64, deg: f64, z: f64| {
        let a = deg.to_radians();
        [r * a.cos(), r * a.sin(), z]
    };
    (0..6)
        .map(|i| {
            let (k, s) = ((i / 2) as f64, if i % 2 == 1 { 1.0 } else { -1.0 });
            (
                at(rb, 120.0 * k + s * db, 0.0),
                at(rp, 120.0 * k + 60.0 * s - s * dp, h),
            )
        })
        .collect()
}

/// The platform's twist [w; v_O] from the leg rates, independently of the loader and the
/// closure solver: a leg's rate is the platform's twist read along the leg's line, the
/// zero-pitch screw (u; p x u) of unit direction u through the platform anchor p, so
/// `rate_i = u_i . v_O + (p_i x u_i) . w`; six legs give six equations.
fn stewart_platform_twist(rates: &[f64; 6]) -> [f64; 6] {
    use axode::math::Real;
    let mut j = nalgebra::SMatrix::<Real, 6, 6>::zeros();
    for (i, (b, p)) in stewart_anchors().iter().enumerate() {
        let d = nalgebra::Vector3::new(p[0] - b[0], p[1] - b[1], p[2] - b[2]);
        let u = d / d.norm();
        let p = nalgebra::Vector3::new(p[0], p[1], p[2]);
        let m = p.cross(&u);
        for k in 0..3 {
            j[(i, k)] = m[k];
            j[(i, 3 + k)] = u[k];
        }
    }
    let t = j
        .lu()
        .solve(&nalgebra::SVector::<Real, 6>::from_column_slice(rates))
        .unwrap();
    [t[0], t[1], t[2], t[3], t[4], t[5]]
}

fn world_platform_twist(model: KinematicModel, rates: &[f64; 6]) -> (usize, Vec<String>, [f64; 6]) {
    use axode::analyzer::{Analyzer, PairSelection};
    let mut an = Analyzer::new(model, "", &PairSelection::All).unwrap();
    let names: Vec<String> = (1..=6).map(|i| format!("leg{i}_slide")).collect();
    an.ingest(&names, &[0.0; 6], rates).unwrap();
    let snap = an.compute().unwrap();
    let p = snap
        .pairs
        .iter()
        .find(|p| {
            (p.pair.a_name == "world" && p.pair.b_name == "platform")
                || (p.pair.a_name == "platform" && p.pair.b_name == "world")
        })
        .expect("the world/platform pair");
    assert!(p.axis.determined);
    let sign = if p.pair.a_name == "world" { 1.0 } else { -1.0 };
    let (w, v) = (p.axis.twist.w * sign, p.axis.twist.v * sign);
    (
        snap.mobility,
        snap.idle_spins.clone(),
        [w.x, w.y, w.z, v.x, v.y, v.z],
    )
}

#[test]
fn stewart_platform_moves_as_its_leg_lengths_say() {
    // Every leg rate alone and a mixed one: the platform's twist is the leg Jacobian's
    // solution (6-UPS); the S-P-S variant has six more, idle, freedoms (each leg's spin
    // about its line), named, and the same platform twist.
    let ups = load("models/mjcf/stewart.xml");
    let sps = load("models/mjcf/stewart_sps.xml");
    let mut cases: Vec<[f64; 6]> = (0..6)
        .map(|i| {
            let mut r = [0.0; 6];
            r[i] = 1.0;
            r
        })
        .collect();
    cases.push([0.3, -0.2, 0.5, 0.1, -0.4, 0.25]);
    for rates in &cases {
        let want = stewart_platform_twist(rates);
        let (m, spins, got) = world_platform_twist(ups.clone(), rates);
        assert_eq!(m, 6);
        assert!(spins.is_empty(), "{spins:?}");
        let (m2, spins2, got2) = world_platform_twist(sps.clone(), rates);
        assert_eq!(m2, 12);
        assert_eq!(spins2.len(), 6, "{spins2:?}");
        let scale = want.iter().fold(1.0f64, |s, x| s.max(x.abs()));
        for k in 0..6 {
            assert!(
                (got[k] - want[k]).abs() < 1e-9 * scale,
                "UPS {rates:?}: {got:?} vs {want:?}"
            );
            assert!(
                (got2[k] - want[k]).abs() < 1e-9 * scale,
                "SPS {rates:?}: {got2:?} vs {want:?}"
            );
        }
    }
}

#[test]
fn a_cad_rounded_spherical_3rrr_keeps_mobility_three() {
    // Leg 2 of the 3-RRR moved 0.3 um off the centre, as a CAD export rounds it: in exact
    // arithmetic the platform could then only turn about the line through both centres,
    // but the default tolerances see the spherical manipulator it is (three tiny singular
    // values against O(1) ones) and its axes agree with the exact model's to the rounding.
    let path = root().join("models/mjcf/spherical_3rrr.xml");
    let exact_text = std::fs::read_to_string(&path).unwrap();
    let rounded_text = exact_text.replace(
        r#"<body name="proximal2" pos="0 0 0.3">"#,
        r#"<body name="proximal2" pos="0.0000003 0 0.3">"#,
    );
    assert_ne!(rounded_text, exact_text);
    use axode::analyzer::{Analyzer, PairSelection, Tolerances};
    let set = (
        ["leg1_base", "leg2_base", "leg3_base"],
        [0.1, 0.2, -0.1],
        [1.0, 0.3, -0.7],
    );
    let run = |text: &str, tol: Tolerances| {
        let model = axode::urdf::load_str(text, "spm.xml", None).unwrap();
        let mut an = Analyzer::new(model, "", &PairSelection::All).unwrap();
        an.set_tolerances(tol);
        an.ingest(&set.0, &set.1, &set.2).unwrap();
        an.compute().cloned()
    };
    let exact = run(&exact_text, Tolerances::default()).unwrap();
    let rounded = run(&rounded_text, Tolerances::default()).unwrap();
    assert_eq!((exact.mobility, rounded.mobility), (3, 3));
    assert!(
        rounded.rank_margin > 100.0,
        "margin {}",
        rounded.rank_margin
    );
    assert_eq!(exact.pairs.len(), rounded.pairs.len());
    for (e, r) in exact.pairs.iter().zip(&rounded.pairs) {
        let (te, tr) = (e.axis.twist, r.axis.twist);
        let d = (te.w - tr.w).norm() + (te.v - tr.v).norm();
        let scale = te.w.norm() + te.v.norm();
        assert!(
            d < 1e-4 * scale.max(1.0),
            "{}-{}: {te:?} vs {tr:?}",
            e.pair.a_name,
            e.pair.b_name
        );
    }
    // The rank rule of exact arithmetic calls the rounded model (nearly) rigid.
    let strict = Tolerances {
        rank: 1e-12,
        closure: 1e-12,
        ..Tolerances::default()
    };
    match run(&rounded_text, strict) {
        Err(_) => {}
        Ok(s) => assert!(s.mobility < 3, "strict tolerance: mobility {}", s.mobility),
    }
}
