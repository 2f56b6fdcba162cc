//! Generated mechanisms at many configurations: the ISAs of the velocity analysis are
//! checked against finite differences of closed-form positions; plus overconstrained
//! (Bennett), toggle and singular instants.

mod common;

use axode::axis_table::compute_axis_table;
use axode::math::{vec3, Iso3, Real, Rot3, Vec3};
use axode::velocity::{analyse, solve_rates};
use axode::{
    Input, Isa, JointId, JointKind, Mechanism, MechanismBuilder, MotionKind, Twist, VelocityError,
    Workspace,
};

/// Planar pose of a link: angle and the position of a reference point of it.
#[derive(Clone, Copy)]
struct Pose2 {
    angle: Real,
    point: Vec3,
}

/// Twist (relative to the ground) of a planar body from central differences of its pose:
/// `w = dangle/dt`, `v_O = v_P - w x P`.
fn fd_twist(before: Pose2, after: Pose2, dt: Real, at: Pose2) -> Twist {
    let w = vec3(0.0, 0.0, (after.angle - before.angle) / dt);
    let vp = (after.point - before.point) / dt;
    Twist::new(w, vp - w.cross(&at.point))
}

fn circle_intersection(c1: Vec3, r1: Real, c2: Vec3, r2: Real, upper: bool) -> Option<Vec3> {
    let d = c2 - c1;
    let dist = d.norm();
    let l = (r1 * r1 - r2 * r2 + dist * dist) / (2.0 * dist);
    let h2 = r1 * r1 - l * l;
    if h2 < 0.0 {
        return None;
    }
    let h = h2.sqrt();
    let base = c1 + d * (l / dist);
    let perp = vec3(-d.y, d.x, 0.0) / dist;
    Some(if upper {
        base + perp * h
    } else {
        base - perp * h
    })
}

fn planar_r(p: Vec3) -> Twist {
    Twist::rotation_about(Vec3::z(), p)
}

fn four_bar() -> Mechanism {
    common::four_bar()
}

/// Crank-rocker: ground pivots (0,0) and (d,0), crank a, coupler b, rocker c (metres).
const A: Real = 0.10;
const B: Real = 0.25;
const C: Real = 0.20;
const D: Real = 0.30;

/// Poses of crank, coupler, rocker at crank angle `th` (closed form).
fn four_bar_poses(th: Real) -> [Pose2; 3] {
    let pa = vec3(A * th.cos(), A * th.sin(), 0.0);
    let o4 = vec3(D, 0.0, 0.0);
    let pb = circle_intersection(pa, B, o4, C, true).expect("crank-rocker assembles");
    let ab = pb - pa;
    let rb = pb - o4;
    [
        Pose2 {
            angle: th,
            point: Vec3::zeros(),
        },
        Pose2 {
            angle: ab.y.atan2(ab.x),
            point: pa,
        },
        Pose2 {
            angle: rb.y.atan2(rb.x),
            point: o4,
        },
    ]
}

fn assert_same_axis(got: &Isa, want: &Isa, length: Real, tol: Real, what: &str) {
    match (got, want) {
        (
            Isa::Screw {
                direction: d1,
                point: p1,
                pitch: h1,
                ..
            },
            Isa::Screw {
                direction: d2,
                point: p2,
                pitch: h2,
                ..
            },
        ) => {
            assert!(
                d1.cross(d2).norm() < tol,
                "{what}: directions {d1:?} {d2:?}"
            );
            let dist = axode::isa::line_distance(*p1, *d1, *p2, *d2);
            assert!(
                dist < tol * length.max(p2.norm()),
                "{what}: axes {dist:e} apart ({p1:?} vs {p2:?})"
            );
            assert!((h1 - h2).abs() < tol * length, "{what}: pitch {h1} vs {h2}");
        }
        (Isa::Rest, Isa::Rest) => {}
        (Isa::Translation { direction: d1, .. }, Isa::Translation { direction: d2, .. }) => {
            assert!(
                d1.cross(d2).norm() < tol,
                "{what}: directions {d1:?} {d2:?}"
            );
        }
        _ => panic!("{what}: {got:?} vs {want:?}"),
    }
}

#[test]
fn four_bar_axes_match_finite_differences_over_a_revolution() {
    let mech = four_bar();
    let mut ws = Workspace::new(&mech);
    let o4 = vec3(D, 0.0, 0.0);
    let h = 1e-5;
    let steps = 72;
    for s in 0..steps {
        let th = (s as Real) * std::f64::consts::TAU / steps as Real;
        let [crank, coupler, rocker] = four_bar_poses(th);
        let pb = circle_intersection(coupler.point, B, o4, C, true).unwrap();
        let pts = [Vec3::zeros(), coupler.point, pb, o4];
        for (j, p) in pts.iter().enumerate() {
            ws.set_joint_screws(&mech, JointId(j), &[planar_r(*p)])
                .unwrap();
        }
        let an = analyse(&mech, &mut ws, Some(1)).unwrap();
        assert_eq!(an.mobility, 1, "theta {th}");
        assert!(!an.singular);
        solve_rates(&mech, &mut ws, &[Input::unit(JointId(0))]).unwrap();
        let scale = *ws.motion_scale();
        let table = compute_axis_table(&mech, &mut ws);

        // Finite differences of the closed-form poses, unit crank rate.
        let before = four_bar_poses(th - h);
        let after = four_bar_poses(th + h);
        let fd: Vec<Twist> = std::iter::once(Twist::ZERO)
            .chain(
                (0..3).map(|i| fd_twist(before[i], after[i], 2.0 * h, [crank, coupler, rocker][i])),
            )
            .collect();
        for p in table.pairs() {
            let want = fd[p.b.0] - fd[p.a.0];
            let err = (p.twist - want).magnitude(D);
            assert!(
                err < 1e-7,
                "theta {th}: pair {:?}-{:?} twist {:?} vs {want:?}",
                p.a,
                p.b,
                p.twist
            );
            let want_isa = Isa::of(&want, &scale);
            assert_same_axis(
                &p.isa,
                &want_isa,
                D,
                1e-6,
                &format!("theta {th} pair {:?}-{:?}", p.a, p.b),
            );
        }
    }
}

fn slider_crank() -> Mechanism {
    let mut b = MechanismBuilder::new("slider_crank");
    for l in ["ground", "crank", "rod", "slider"] {
        b.link(l);
    }
    b.joint("crank", JointKind::Revolute, "ground", "crank")
        .joint("pin", JointKind::Revolute, "crank", "rod")
        .joint("wrist", JointKind::Revolute, "rod", "slider")
        .joint("slide", JointKind::Prismatic, "slider", "ground");
    b.build().unwrap()
}

#[test]
fn slider_crank_axes_match_finite_differences() {
    // Crank r = 0.05 m, rod l = 0.18 m, offset e = 0.02 m; slider along x.
    let (r, l, e) = (0.05, 0.18, 0.02);
    let poses = |th: Real| {
        let pa = vec3(r * th.cos(), r * th.sin(), 0.0);
        let x = pa.x + (l * l - (e - pa.y).powi(2)).sqrt();
        let pb = vec3(x, e, 0.0);
        let ab = pb - pa;
        [
            Pose2 {
                angle: th,
                point: Vec3::zeros(),
            },
            Pose2 {
                angle: ab.y.atan2(ab.x),
                point: pa,
            },
            Pose2 {
                angle: 0.0,
                point: pb,
            },
        ]
    };
    let mech = slider_crank();
    let mut ws = Workspace::new(&mech);
    let h = 1e-5;
    for s in 0..36 {
        let th = 0.05 + s as Real * std::f64::consts::TAU / 36.0;
        let p = poses(th);
        ws.set_joint_screws(&mech, JointId(0), &[planar_r(Vec3::zeros())])
            .unwrap();
        ws.set_joint_screws(&mech, JointId(1), &[planar_r(p[1].point)])
            .unwrap();
        ws.set_joint_screws(&mech, JointId(2), &[planar_r(p[2].point)])
            .unwrap();
        ws.set_joint_screws(&mech, JointId(3), &[Twist::translation_along(-Vec3::x())])
            .unwrap();
        assert_eq!(analyse(&mech, &mut ws, Some(1)).unwrap().mobility, 1);
        solve_rates(&mech, &mut ws, &[Input::unit(JointId(0))]).unwrap();
        let scale = *ws.motion_scale();
        let table = compute_axis_table(&mech, &mut ws);
        let (b, a) = (poses(th - h), poses(th + h));
        let fd: Vec<Twist> = std::iter::once(Twist::ZERO)
            .chain((0..3).map(|i| fd_twist(b[i], a[i], 2.0 * h, p[i])))
            .collect();
        let slider = mech.link_id("slider").unwrap();
        let ground = mech.ground();
        let gs = table.axis_between(ground, slider);
        assert_eq!(
            gs.motion(),
            MotionKind::Translation,
            "the slider translates"
        );
        for pair in table.pairs() {
            let want = fd[pair.b.0] - fd[pair.a.0];
            assert!(
                (pair.twist - want).magnitude(l) < 1e-7,
                "theta {th}: {pair:?} vs {want:?}"
            );
            let want_isa = Isa::of(&want, &scale);
            assert_same_axis(
                &pair.isa,
                &want_isa,
                l,
                1e-6,
                &format!("theta {th} {:?}-{:?}", pair.a, pair.b),
            );
        }
        // Kennedy: the crank-slider centre lies on the perpendicular to the slide at the crank pivot.
        let cs = table.axis_between(mech.link_id("crank").unwrap(), slider);
        if let Isa::Screw { point, .. } = cs.isa {
            assert!(point.x.abs() < 1e-12, "theta {th}: centre 24 at {point:?}");
        }
    }
}

#[test]
fn toggle_position_reports_a_locked_input_and_finite_axes() {
    // Crank-rocker at its limit position: crank and coupler aligned, so the rocker's rate is
    // zero; driving the rocker cannot move the mechanism at this instant.
    let mech = four_bar();
    let mut ws = Workspace::new(&mech);
    let o4 = vec3(D, 0.0, 0.0);
    // Extended limit: |O2 B| = A + B; B on the circle of radius C about O4.
    let pb = circle_intersection(Vec3::zeros(), A + B, o4, C, true).unwrap();
    let pa = pb * (A / (A + B));
    for (j, p) in [Vec3::zeros(), pa, pb, o4].iter().enumerate() {
        ws.set_joint_screws(&mech, JointId(j), &[planar_r(*p)])
            .unwrap();
    }
    assert_eq!(analyse(&mech, &mut ws, Some(1)).unwrap().mobility, 1);
    match solve_rates(&mech, &mut ws, &[Input::unit(JointId(3))]) {
        Err(VelocityError::Underdetermined {
            locked,
            mobility: 1,
            fixed: 0,
        }) => assert_eq!(locked, vec!["J41".to_string()]),
        other => panic!("{other:?}"),
    }
    // Driving the crank works; the rocker is at rest relative to the ground but its
    // primary axis is still its joint.
    solve_rates(&mech, &mut ws, &[Input::unit(JointId(0))]).unwrap();
    assert!(ws.rate_of(&mech, JointId(3), 0).abs() < 1e-12);
    let table = compute_axis_table(&mech, &mut ws);
    let gr = table.axis_between(mech.ground(), mech.link_id("rocker").unwrap());
    assert_eq!(gr.motion(), MotionKind::Rest);
    assert_eq!(gr.axis().unwrap().point(), Some(o4));
    // The report (CLI path) falls back to the null-space motion with a note.
    let report = axode::report::axes_report(&mech, &mut ws, Some(JointId(3)), Some(1)).unwrap();
    assert!(
        report.notes.iter().any(|n| n.contains("J41")),
        "{:?}",
        report.notes
    );
    assert!(report
        .pairs
        .iter()
        .all(|p| p.twist.iter().all(|x| x.is_finite())));
}

#[test]
fn collinear_four_bar_is_a_singular_instant_with_extra_mobility() {
    let mech = four_bar();
    let mut ws = Workspace::new(&mech);
    for (j, x) in [0.0, 0.1, 0.35, 0.3].iter().enumerate() {
        ws.set_joint_screws(&mech, JointId(j), &[planar_r(vec3(*x, 0.0, 0.0))])
            .unwrap();
    }
    let an = analyse(&mech, &mut ws, Some(1)).unwrap();
    assert_eq!(an.mobility, 2);
    assert!(an.singular);
    match solve_rates(&mech, &mut ws, &[Input::unit(JointId(0))]) {
        Err(VelocityError::Underdetermined {
            mobility: 2,
            fixed: 1,
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    // Two inputs pick one motion.
    solve_rates(
        &mech,
        &mut ws,
        &[
            Input::unit(JointId(0)),
            Input {
                joint: JointId(3),
                freedom: 0,
                rate: 0.5,
            },
        ],
    )
    .unwrap();
    assert!((ws.rate_of(&mech, JointId(3), 0) - 0.5).abs() < 1e-12);
}

/// Denavit–Hartenberg transform: rotate theta about z, translate d along z, translate a
/// along x, rotate alpha about x.
fn dh(theta: Real, d: Real, a: Real, alpha: Real) -> Iso3 {
    Iso3::from_parts(
        vec3(0.0, 0.0, d).into(),
        Rot3::from_axis_angle(&Vec3::z_axis(), theta),
    ) * Iso3::from_parts(
        vec3(a, 0.0, 0.0).into(),
        Rot3::from_axis_angle(&Vec3::x_axis(), alpha),
    )
}

#[test]
fn bennett_linkage_is_overconstrained_with_mobility_one() {
    // Bennett: a1 = a3 = a, a2 = a4 = b, alpha1 = alpha3 = al, alpha2 = alpha4 = be,
    // a / sin(al) = b / sin(be); tan(t1/2) tan(t2/2) = sin((be+al)/2) / sin((be-al)/2).
    let (al, be): (Real, Real) = (0.5, 1.1);
    let a = 0.2;
    let b = a * be.sin() / al.sin();
    let k = ((be + al) / 2.0).sin() / ((be - al) / 2.0).sin();
    let mut mech_b = MechanismBuilder::new("bennett");
    for l in ["1", "2", "3", "4"] {
        mech_b.link(l);
    }
    mech_b
        .joint("J12", JointKind::Revolute, "1", "2")
        .joint("J23", JointKind::Revolute, "2", "3")
        .joint("J34", JointKind::Revolute, "3", "4")
        .joint("J41", JointKind::Revolute, "4", "1");
    let mech = mech_b.build().unwrap();
    assert_eq!(mech.gruebler_count(), -2, "Grübler says it cannot move");
    let mut ws = Workspace::new(&mech);
    for &t1 in &[0.3, 1.0, 2.0] {
        let t2 = 2.0 * (k / (t1 / 2.0 as Real).tan()).atan();
        // With x along the common normals the loop closes for (t1, t2, -t1, -t2).
        let frames = [
            Iso3::identity(),
            dh(t1, 0.0, a, al),
            dh(t1, 0.0, a, al) * dh(t2, 0.0, b, be),
            dh(t1, 0.0, a, al) * dh(t2, 0.0, b, be) * dh(-t1, 0.0, a, al),
        ];
        let end = frames[3] * dh(-t2, 0.0, b, be);
        assert!(
            end.translation.vector.norm() + end.rotation.angle() < 1e-12,
            "the loop closes"
        );
        for (j, f) in frames.iter().enumerate() {
            let axis = f.rotation * Vec3::z();
            ws.set_joint_screws(
                &mech,
                JointId(j),
                &[Twist::rotation_about(axis, f.translation.vector)],
            )
            .unwrap();
        }
        let an = analyse(&mech, &mut ws, Some(1)).unwrap();
        assert_eq!(an.mobility, 1, "t1 {t1}");
        assert_eq!(an.rank, 3);
        assert_eq!(an.redundant(), 3);
        assert!(!an.singular);
        solve_rates(&mech, &mut ws, &[Input::unit(JointId(0))]).unwrap();
        // Loop closure holds for the solved rates: the twists around the loop add to zero.
        let rates: Vec<Real> = ws.rates().to_vec();
        let table = compute_axis_table(&mech, &mut ws);
        let l = |n: &str| mech.link_id(n).unwrap();
        let sum = table.twist_between(l("1"), l("2"))
            + table.twist_between(l("2"), l("3"))
            + table.twist_between(l("3"), l("4"))
            + table.twist_between(l("4"), l("1"));
        assert!(sum.magnitude(a) < 1e-12);
        // Opposite joints of a Bennett linkage turn at opposite rates (t3 = -t1, t4 = -t2).
        let rate = |j: usize| rates[j];
        assert!((rate(2) + rate(0)).abs() < 1e-9 && (rate(3) + rate(1)).abs() < 1e-9);
        assert!(matches!(
            table.axis_between(l("1"), l("3")).isa,
            Isa::Screw { .. }
        ));
    }
}

#[test]
fn a_rigid_structure_has_mobility_zero_and_says_so() {
    // A triangle of three R joints is a rigid structure.
    let mut b = MechanismBuilder::new("triangle");
    for l in ["1", "2", "3"] {
        b.link(l);
    }
    b.joint("J12", JointKind::Revolute, "1", "2")
        .joint("J23", JointKind::Revolute, "2", "3")
        .joint("J31", JointKind::Revolute, "3", "1");
    let mech = b.build().unwrap();
    let mut ws = Workspace::new(&mech);
    for (j, p) in [
        vec3(0.0, 0.0, 0.0),
        vec3(1.0, 0.0, 0.0),
        vec3(0.0, 1.0, 0.0),
    ]
    .iter()
    .enumerate()
    {
        ws.set_joint_screws(&mech, JointId(j), &[planar_r(*p)])
            .unwrap();
    }
    assert_eq!(analyse(&mech, &mut ws, Some(0)).unwrap().mobility, 0);
    assert!(matches!(
        solve_rates(&mech, &mut ws, &[Input::unit(JointId(0))]),
        Err(VelocityError::Rigid { rank: 3 })
    ));
}

#[test]
fn bad_inputs_are_errors_that_name_the_joint() {
    let mech = four_bar();
    let mut ws = Workspace::new(&mech);
    for (j, x) in [0.0, 0.1, 0.35, 0.3].iter().enumerate() {
        ws.set_joint_screws(
            &mech,
            JointId(j),
            &[planar_r(vec3(*x, 0.1 * j as Real, 0.0))],
        )
        .unwrap();
    }
    analyse(&mech, &mut ws, Some(1)).unwrap();
    let nan = Input {
        joint: JointId(1),
        freedom: 0,
        rate: Real::NAN,
    };
    let msg = solve_rates(&mech, &mut ws, &[nan]).unwrap_err().to_string();
    assert_eq!(msg, "input rate of joint `J23` is not finite");
    let bad_freedom = Input {
        joint: JointId(0),
        freedom: 1,
        rate: 1.0,
    };
    assert!(matches!(
        solve_rates(&mech, &mut ws, &[bad_freedom]),
        Err(VelocityError::UnknownFreedom {
            dof: 1,
            freedom: 1,
            ..
        })
    ));
    assert!(matches!(
        solve_rates(&mech, &mut ws, &[Input::unit(JointId(7))]),
        Err(VelocityError::UnknownJoint {
            index: 7,
            joints: 4
        })
    ));
    assert!(matches!(
        solve_rates(&mech, &mut ws, &[Input::unit(JointId(0)); 5]),
        Err(VelocityError::TooManyInputs {
            given: 5,
            freedoms: 4
        })
    ));
    // Two inputs that agree are fine; two that contradict the loop closure are not.
    solve_rates(&mech, &mut ws, &[Input::unit(JointId(0))]).unwrap();
    let r23 = ws.rate_of(&mech, JointId(1), 0);
    let agree = Input {
        joint: JointId(1),
        freedom: 0,
        rate: r23,
    };
    solve_rates(&mech, &mut ws, &[Input::unit(JointId(0)), agree]).unwrap();
    let conflict = Input {
        joint: JointId(1),
        freedom: 0,
        rate: r23 + 1.0,
    };
    assert!(matches!(
        solve_rates(&mech, &mut ws, &[Input::unit(JointId(0)), conflict]),
        Err(VelocityError::InconsistentInputs { .. })
    ));
    // A zero or non-finite screw is refused when set.
    let e = ws.set_joint_screws(
        &mech,
        JointId(2),
        &[Twist::new(vec3(0.0, 0.0, Real::INFINITY), Vec3::zeros())],
    );
    assert_eq!(
        e.unwrap_err().to_string(),
        "joint `J34` screw 0 has a non-finite component"
    );
}

#[test]
fn a_gear_coupling_removes_one_freedom_and_fixes_the_rate_ratio() {
    // Two gears on a frame: 1-2 and 1-3 revolutes, qdot_3 = -0.5 qdot_2 (meshing).
    let mut b = MechanismBuilder::new("gears");
    for l in ["frame", "g2", "g3"] {
        b.link(l);
    }
    b.joint("J2", JointKind::Revolute, "frame", "g2")
        .joint("J3", JointKind::Revolute, "frame", "g3")
        .coupling("J3", "J2", -0.5);
    let mech = b.build().unwrap();
    assert_eq!(mech.gruebler_count(), 1);
    let mut ws = Workspace::new(&mech);
    ws.set_joint_screws(&mech, JointId(0), &[planar_r(vec3(0.0, 0.0, 0.0))])
        .unwrap();
    ws.set_joint_screws(&mech, JointId(1), &[planar_r(vec3(0.3, 0.0, 0.0))])
        .unwrap();
    let an = analyse(&mech, &mut ws, Some(1)).unwrap();
    assert_eq!((an.mobility, an.equations, an.rank), (1, 1, 1));
    solve_rates(&mech, &mut ws, &[Input::unit(JointId(0))]).unwrap();
    assert!((ws.rate_of(&mech, JointId(1), 0) + 0.5).abs() < 1e-15);
    // The relative centre of the two gears is their pitch point: it divides the centre
    // distance 0.3 in the ratio of the rates (at x = 0.1 for ratio -1/2).
    compute_axis_table(&mech, &mut ws);
    let t = ws.twist_between(mech.link_id("g2").unwrap(), mech.link_id("g3").unwrap());
    let Isa::Screw { point, .. } = Isa::of(&t, ws.motion_scale()) else {
        panic!("{t:?}")
    };
    assert!((point - vec3(0.1, 0.0, 0.0)).norm() < 1e-12, "{point:?}");
    // Bad couplings are named.
    let mut bad = MechanismBuilder::new("bad");
    bad.link("a")
        .link("b")
        .joint("J", JointKind::Spherical, "a", "b")
        .joint("K", JointKind::Revolute, "a", "b");
    assert_eq!(
        bad.clone()
            .coupling("J", "K", 1.0)
            .build()
            .unwrap_err()
            .to_string(),
        "joint `J` cannot be coupled to `K`: both must be distinct one-freedom joints"
    );
    assert_eq!(
        bad.coupling("K", "Z", 1.0).build().unwrap_err().to_string(),
        "coupling of `K` names unknown joint `Z`"
    );
}

/// The scalable families of `axode::generate`: the stated links, joints, loops and
/// mobility, as loaded from their URDF and as the velocity analysis finds them.
#[test]
fn scalable_families_have_the_stated_loops_and_mobility_one() {
    use axode::generate::{Family, Generated};
    for family in Family::ALL {
        for links in [10, 25, 50] {
            let g = Generated::with_links(family, links, 11);
            assert!(
                g.links >= links && g.links <= links + 2,
                "{family:?} {links}"
            );
            let model = axode::urdf::load_str(&g.urdf, "generated.urdf", None).unwrap();
            let mech = model.mechanism();
            assert_eq!(mech.links().len(), g.links, "{family:?} {links}");
            assert_eq!(mech.joints().len(), g.joints);
            assert_eq!(model.closures().len(), g.loops);
            assert_eq!(mech.loops().len(), g.loops);
            assert_eq!(g.loops, g.cells);
            // Every link has geometry, so the default selection is every pair.
            assert_eq!(model.default_links().len(), g.links);
            let solver = axode::position::PositionSolver::new(&model);
            let mut ws = Workspace::new(mech);
            solver.write_screws(&model, &mut ws).unwrap();
            let an = analyse(mech, &mut ws, None).unwrap();
            assert_eq!(an.mobility, g.mobility, "{family:?} {links}: {an:?}");
            assert!(!an.singular);
            let driver = model.joints()[model.joint_id(&g.driver).unwrap()]
                .mech_joint
                .unwrap();
            solve_rates(mech, &mut ws, &[Input::unit(driver)]).unwrap();
            let table = compute_axis_table(mech, &mut ws);
            assert_eq!(table.pairs().len(), g.links * (g.links - 1) / 2);
        }
    }
}

/// Driven by 0.01 rad steps, the generated mechanisms stay closed and the warm-started
/// solver needs only a few iterations per step.
#[test]
fn scalable_families_follow_small_steps_in_a_few_iterations() {
    use axode::generate::{Family, Generated};
    for family in Family::ALL {
        let g = Generated::with_links(family, 100, 3);
        let model = axode::urdf::load_str(&g.urdf, "generated.urdf", None).unwrap();
        let mut solver = axode::position::PositionSolver::new(&model);
        let mut most = 0;
        for step in 1..=10 {
            let q = 0.01 * step as Real;
            let rep = solver
                .solve_named(&model, &[g.driver.as_str()], &[q])
                .unwrap();
            assert!(
                rep.converged && rep.residual < 1e-10,
                "{family:?} {step}: {rep:?}"
            );
            most = most.max(rep.iterations);
        }
        assert!(most <= 6, "{family:?}: {most} iterations in one step");
        assert!(solver.residual(&model) < 1e-10);
        // A big step is split into substeps and still converges.
        let rep = solver
            .solve_named(&model, &[g.driver.as_str()], &[-0.1])
            .unwrap();
        assert!(
            rep.substeps >= 2 && rep.residual < 1e-10,
            "{family:?}: {rep:?}"
        );
    }
}

/// The crank-rocker of [`four_bar`] at crank angle `t` on the assembly branch nearest
/// `near`: (A, B) joint points.
fn crank_rocker_at(t: Real, near: Vec3) -> (Vec3, Vec3) {
    let pa = vec3(A * t.cos(), A * t.sin(), 0.0);
    let o4 = vec3(D, 0.0, 0.0);
    let up = circle_intersection(pa, B, o4, C, true).unwrap();
    let down = circle_intersection(pa, B, o4, C, false).unwrap();
    let pb = if (up - near).norm() < (down - near).norm() {
        up
    } else {
        down
    };
    (pa, pb)
}

#[test]
fn the_default_tolerances_still_find_the_toggle_and_the_flattened_four_bar() {
    // The rank rule that accepts CAD-rounded models (issue 16 item 4: 1e-5 relative) must
    // still see the true singularities: a crank-rocker at its toggle (the rocker cannot
    // drive) and a four-bar flattened onto one line (mobility 2); a milliradian away from
    // either, the mechanism is regular and the rates are the closed form's.
    let tol = axode::analyzer::Tolerances::default().rank;
    let mech = four_bar();
    let o4 = vec3(D, 0.0, 0.0);
    let toggle_b = circle_intersection(Vec3::zeros(), A + B, o4, C, true).unwrap();
    let t_star = toggle_b.y.atan2(toggle_b.x);
    for delta in [0.0, 1e-3, -1e-3, 1e-2] {
        let (pa, pb) = crank_rocker_at(t_star + delta, toggle_b);
        let mut ws = common::planar_four_bar_at(&mech, [Vec3::zeros(), pa, pb, o4], tol);
        let an = analyse(&mech, &mut ws, Some(1)).unwrap();
        assert_eq!(an.mobility, 1, "delta {delta}");
        assert!(!an.singular, "delta {delta}");
        let driven = solve_rates(&mech, &mut ws, &[Input::unit(JointId(3))]);
        if delta == 0.0 {
            match driven {
                Err(VelocityError::Underdetermined { locked, .. }) => {
                    assert_eq!(locked, vec!["J41".to_string()])
                }
                other => panic!("toggle: {other:?}"),
            }
            continue;
        }
        driven.unwrap_or_else(|e| panic!("delta {delta}: {e}"));
        // Kennedy: I24 is where the coupler line meets the ground line (y = 0); there
        // crank and rocker move alike, so w4 / w2 = x24 / (x24 - D). The rocker's rate
        // is 1 and the joint J41 (rocker to ground) turns at -w4.
        let x24 = pa.x - pa.y * (pb.x - pa.x) / (pb.y - pa.y);
        let ratio = x24 / (x24 - D);
        let w2 = ws.rate_of(&mech, JointId(0), 0);
        let w4 = -ws.rate_of(&mech, JointId(3), 0);
        assert!(
            (w4 / w2 - ratio).abs() < 1e-9 * ratio.abs().max(1.0),
            "delta {delta}: w4/w2 {} vs closed form {ratio}",
            w4 / w2
        );
    }

    // Flattened: the change-point four-bar 0.1 + 0.25 = 0.3 + 0.05 lies on one line.
    let (a, b, c, d) = (0.1, 0.25, 0.05, 0.3);
    for eps in [0.0, 1e-3, 1e-2] {
        let pa = vec3(a * Real::cos(eps), a * Real::sin(eps), 0.0);
        let q = vec3(d, 0.0, 0.0);
        let pb = if eps == 0.0 {
            vec3(a + b, 0.0, 0.0)
        } else {
            circle_intersection(pa, b, q, c, false).unwrap()
        };
        assert!(((pb - pa).norm() - b).abs() < 1e-12 && ((pb - q).norm() - c).abs() < 1e-12);
        let mut ws = common::planar_four_bar_at(&mech, [Vec3::zeros(), pa, pb, q], tol);
        let an = analyse(&mech, &mut ws, Some(1)).unwrap();
        let want = if eps == 0.0 { 2 } else { 1 };
        assert_eq!(an.mobility, want, "flattened, eps {eps}");
        assert_eq!(an.singular, eps == 0.0, "flattened, eps {eps}");
    }
}
