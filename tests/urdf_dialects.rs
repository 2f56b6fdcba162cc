//! The URDF closure dialects: SDF joints inside `<gazebo>`, onshape-to-robot's
//! `closing_*` frames and a plain extra `<joint>` whose frame is not its child's frame
//! all give the four-bar of urdf/fourbar.urdf, with its axes.

use axode::kinematics::{Declared, KinematicModel};
use axode::position::PositionSolver;
use axode::report::{axes_report, AxesReport};
use axode::urdf::{load_str, PosedModel, UrdfError};
use axode::JointKind;
use axode::{velocity, Workspace};
use std::path::PathBuf;

fn load(name: &str) -> KinematicModel {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("urdf")
        .join(name);
    axode::urdf::load_file(&p).unwrap_or_else(|e| panic!("{name}: {e}"))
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

fn report(model: &KinematicModel, crank: f64) -> AxesReport {
    let mut posed = PosedModel::new(model.clone());
    posed
        .solver
        .solve_named(&posed.model, &["crank_joint"], &[crank])
        .unwrap();
    let d = posed.model.mechanism().joint_id("crank_joint").unwrap();
    let mut inst = posed.freeze(Some(d)).unwrap();
    axes_report(&inst.mechanism, &mut inst.workspace, Some(d), None).unwrap()
}

/// The same pairs (in the same order) with the same twists and axes.
fn same_axes(a: &AxesReport, b: &AxesReport) {
    assert_eq!(a.mobility, b.mobility);
    assert_eq!(a.pairs.len(), b.pairs.len());
    for (pa, pb) in a.pairs.iter().zip(&b.pairs) {
        assert_eq!((&pa.a, &pa.b), (&pb.a, &pb.b));
        for k in 0..6 {
            assert!(
                (pa.twist[k] - pb.twist[k]).abs() < 1e-9,
                "{}-{}: {:?} vs {:?}",
                pa.a,
                pa.b,
                pa.twist,
                pb.twist
            );
        }
        assert_eq!(pa.point.is_some(), pb.point.is_some());
        if let (Some(p), Some(q)) = (pa.point, pb.point) {
            assert!((0..3).all(|k| (p[k] - q[k]).abs() < 1e-9), "{p:?} vs {q:?}");
        }
    }
}

fn like_fourbar(model: &KinematicModel) {
    let (m, residual) = mobility(model);
    assert_eq!(m, 1);
    assert!(residual < 1e-12, "{residual:e}");
    assert_eq!(model.mechanism().links().len(), 4);
    assert_eq!(
        model.default_links(),
        ["ground", "crank", "coupler", "rocker"]
    );
    let fb = load("fourbar.urdf");
    for crank in [0.0, 0.4, -1.2, 2.5] {
        same_axes(&report(model, crank), &report(&fb, crank));
    }
}

#[test]
fn a_gazebo_joint_closes_the_fourbar() {
    let g = load("fourbar_gazebo.urdf");
    assert_eq!(g.closures().len(), 1);
    let pin = &g.joints()[g.closures()[0]];
    assert_eq!(pin.name, "rocker_pin");
    assert_eq!(pin.jtype, JointKind::Revolute);
    assert_eq!(pin.declared, Declared::LoopJoint);
    // The joint frame is turned 90 deg about x: its axis (0, -1, 0) is the world's -z.
    assert!((pin.origin.rotation * pin.axis + nalgebra::Vector3::z()).norm() < 1e-12);
    like_fourbar(&g);
}

/// The four-bar's open tree with `closure` appended.
fn fourbar_with(closure: &str) -> String {
    let text = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("urdf/fourbar_gazebo.urdf"),
    )
    .unwrap();
    let start = text.rfind("<gazebo>").unwrap();
    let end = text.find("</gazebo>").unwrap() + "</gazebo>".len();
    format!("{}{closure}{}", &text[..start], &text[end..])
}

#[test]
fn gazebo_poses_and_axes_in_other_frames() {
    // The pose relative to the parent link, the axis in the model frame (SDF 1.4-1.6).
    let a = fourbar_with(
        r#"<gazebo><joint name="rocker_pin" type="revolute"><parent>coupler</parent><child>rocker</child>
           <pose relative_to="coupler">0.298721895053173 0.182387580212692 0 0.3 0.2 0.1</pose>
           <axis><xyz>0 0 1</xyz><use_parent_model_frame>true</use_parent_model_frame></axis></joint></gazebo>"#,
    );
    like_fourbar(&load_str(&a, "a", None).unwrap());
    // The pose in the model frame, the axis expressed in the rocker's frame (SDF 1.7).
    let b = fourbar_with(
        r#"<gazebo><joint name="rocker_pin" type="continuous"><parent>coupler</parent><child>rocker</child>
           <pose relative_to="__model__">0.298721895053173 0.282387580212692 0 0 1 0</pose>
           <axis><xyz expressed_in="rocker">0 0 -2</xyz></axis></joint></gazebo>"#,
    );
    like_fourbar(&load_str(&b, "b", None).unwrap());
    // A ball: the same axes.
    let c = fourbar_with(
        r#"<gazebo><joint name="rocker_pin" type="ball"><parent>coupler</parent><child>rocker</child>
           <pose>-0.101278104946827 0.282387580212692 0 0 0 0</pose></joint></gazebo>"#,
    );
    like_fourbar(&load_str(&c, "c", None).unwrap());
}

#[test]
fn onshape_closing_frames_are_a_ball() {
    let o = load("fourbar_onshape.urdf");
    assert_eq!(o.closures().len(), 1);
    let pin = &o.joints()[o.closures()[0]];
    assert_eq!(pin.name, "closing_pin");
    assert_eq!(pin.jtype, JointKind::Spherical);
    assert_eq!(
        (
            o.links()[pin.parent].name.as_str(),
            o.links()[pin.child].name.as_str()
        ),
        ("closing_pin_1", "closing_pin_2")
    );
    like_fourbar(&o);
    // The same frames as robot-level <frame>s.
    let f = fourbar_with(
        r#"<frame name="closing_pin_2" link="rocker" xyz="-0.101278104946827 0.282387580212692 0" rpy="0 0.5 0"/>
           <frame name="closing_pin_1" link="coupler"><origin xyz="0.298721895053173 0.182387580212692 0"/></frame>"#,
    );
    like_fourbar(&load_str(&f, "f", None).unwrap());
    let lonely = fourbar_with(r#"<frame name="closing_pin_1" link="coupler"/>"#);
    assert_eq!(
        load_str(&lonely, "lonely", None).unwrap_err(),
        UrdfError::Missing {
            item: "closing frame `closing_pin_1`".into(),
            what: "its partner frame `closing_pin_2`".into()
        }
    );
}

#[test]
fn a_plain_closing_joint_needs_no_pin_frame() {
    // The rocker's frame is at its ground pivot, not at the pin: the closing <joint>'s
    // frame is placed in the rocker at the reference pose.
    let p = fourbar_with(
        r#"<joint name="rocker_pin" type="continuous"><parent link="coupler"/><child link="rocker"/>
           <origin xyz="0.298721895053173 0.182387580212692 0"/><axis xyz="0 0 1"/></joint>"#,
    );
    let m = load_str(&p, "plain", None).unwrap();
    let pin = &m.joints()[m.closures()[0]];
    assert_eq!(pin.declared, Declared::Joint);
    let t = pin.child_origin.translation.vector;
    assert!(
        (t - nalgebra::Vector3::new(-0.101278104946827, 0.282387580212692, 0.0)).norm() < 1e-12
    );
    like_fourbar(&m);
    // With a pin frame on the rocker (urdf/fourbar.urdf) the frame is the child's.
    let fb = load("fourbar.urdf");
    let pin = &fb.joints()[fb.closures()[0]];
    assert!(pin.child_origin.translation.vector.norm() < 1e-12);
    assert!(pin.child_origin.rotation.angle() < 1e-12);
}

#[test]
fn gazebo_joint_errors_are_named() {
    let err = |j: &str| load_str(&fourbar_with(j), "e", None).unwrap_err();
    assert_eq!(
        err(
            r#"<gazebo><joint name="g" type="revolute2"><parent>coupler</parent><child>rocker</child></joint></gazebo>"#
        ),
        UrdfError::UnsupportedJointType {
            joint: "g".into(),
            kind: "revolute2".into()
        }
    );
    assert_eq!(
        err(
            r#"<gazebo><joint name="g" type="revolute"><parent>coupler</parent><child>nope</child></joint></gazebo>"#
        ),
        UrdfError::MissingLink {
            joint: "g".into(),
            link: "nope".into()
        }
    );
    assert!(matches!(
        err(r#"<gazebo><joint name="g" type="screw"><parent>coupler</parent><child>rocker</child><thread_pitch>3</thread_pitch></joint></gazebo>"#),
        UrdfError::Missing { ref what, .. } if what.contains("screw_thread_pitch")
    ));
    assert!(matches!(
        err(r#"<gazebo><joint name="g" type="revolute"><parent>coupler</parent></joint></gazebo>"#),
        UrdfError::Missing { ref what, .. } if what == "<child>LINK</child>"
    ));
    assert!(matches!(
        err(
            r#"<gazebo><joint name="g" type="revolute"><parent>coupler</parent><child>rocker</child><pose>1 2 3</pose></joint></gazebo>"#
        ),
        UrdfError::BadNumber { .. }
    ));
}
