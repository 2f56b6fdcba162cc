//! Every bad input gives its own named error.

use axode::urdf::{load_str, Sidecar, UrdfError};

const GEO: &str = "<visual><geometry><box size=\"0.1 0.1 0.1\"/></geometry></visual>";

fn robot(body: &str) -> String {
    format!("<robot name=\"bad\">{body}</robot>")
}

fn links(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("<link name=\"{n}\">{GEO}</link>"))
        .collect()
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, axis: &str) -> String {
    format!(
        "<joint name=\"{name}\" type=\"{kind}\"><parent link=\"{parent}\"/><child link=\"{child}\"/>\
         <origin xyz=\"0.1 0 0\"/><axis xyz=\"{axis}\"/></joint>"
    )
}

fn loop_joint(name: &str, kind: &str, l1: &str, l2: &str, extra: &str) -> String {
    format!(
        "<loop_joint name=\"{name}\" type=\"{kind}\"><link1 link=\"{l1}\" xyz=\"0.1 0 0\"/>\
         <link2 link=\"{l2}\" xyz=\"0 0.1 0\"/>{extra}</loop_joint>"
    )
}

fn err(text: &str) -> UrdfError {
    load_str(text, "inline", None).expect_err("must be rejected")
}

/// A valid chain a-b-c to break in one place at a time.
fn chain(extra: &str) -> String {
    robot(&format!(
        "{}{}{}{extra}",
        links(&["a", "b", "c"]),
        joint("ab", "continuous", "a", "b", "0 0 1"),
        joint("bc", "continuous", "b", "c", "0 0 1"),
    ))
}

#[test]
fn the_valid_base_case_loads() {
    let m = load_str(&chain(""), "inline", None).unwrap();
    assert_eq!(m.mechanism().links().len(), 3);
    let m = load_str(
        &chain(&loop_joint(
            "ca",
            "revolute",
            "c",
            "a",
            "<axis xyz=\"0 0 1\"/>",
        )),
        "inline",
        None,
    )
    .unwrap();
    assert_eq!(m.closures().len(), 1);
}

#[test]
fn missing_link() {
    let e = err(&chain(&joint("cd", "continuous", "c", "d", "0 0 1")));
    assert_eq!(
        e,
        UrdfError::MissingLink {
            joint: "cd".into(),
            link: "d".into()
        }
    );
    let e = err(&chain(&loop_joint("lx", "revolute", "c", "zz", "")));
    assert_eq!(
        e,
        UrdfError::MissingLink {
            joint: "lx".into(),
            link: "zz".into()
        }
    );
}

#[test]
fn duplicate_names() {
    let e = err(&chain(&links(&["b"])));
    assert_eq!(e, UrdfError::DuplicateLink { name: "b".into() });
    let e = err(&chain(&joint("ab", "continuous", "a", "c", "0 0 1")));
    assert_eq!(e, UrdfError::DuplicateJoint { name: "ab".into() });
    // A loop joint may not reuse a tree joint's name either.
    let e = err(&chain(&loop_joint("bc", "revolute", "c", "a", "")));
    assert_eq!(e, UrdfError::DuplicateJoint { name: "bc".into() });
}

#[test]
fn links_not_connected_to_the_root() {
    let e = err(&chain(&links(&["island", "reef"])));
    assert_eq!(
        e,
        UrdfError::NotConnected {
            root: "a".into(),
            links: vec!["island".into(), "reef".into()]
        }
    );
    // Connected only through a loop joint is still a second tree.
    let e = err(&chain(&format!(
        "{}{}",
        links(&["island"]),
        loop_joint("li", "revolute", "c", "island", "")
    )));
    assert!(matches!(e, UrdfError::NotConnected { ref links, .. } if links == &["island"]));
    // Every link a child: no root.
    let e = err(&robot(&format!(
        "{}{}{}",
        links(&["a", "b"]),
        joint("ab", "continuous", "a", "b", "0 0 1"),
        joint("ba", "continuous", "b", "a", "0 0 1")
    )));
    assert_eq!(e, UrdfError::NoRoot);
}

#[test]
fn zero_axes() {
    let e = err(&chain(&format!(
        "{}{}",
        links(&["d"]),
        joint("cd", "revolute", "c", "d", "0 0 0")
    )));
    assert_eq!(e, UrdfError::ZeroAxis { joint: "cd".into() });
    let e = err(&chain(&loop_joint(
        "ca",
        "revolute",
        "c",
        "a",
        "<axis xyz=\"0 0 0\"/>",
    )));
    assert_eq!(e, UrdfError::ZeroAxis { joint: "ca".into() });
    let e = err(&chain(&loop_joint(
        "ca",
        "universal",
        "c",
        "a",
        "<axis xyz=\"0 0 1\"/><axis2 xyz=\"0 0 0\"/>",
    )));
    assert_eq!(e, UrdfError::ZeroAxis { joint: "ca".into() });
    let e = err(&chain(&loop_joint(
        "ca",
        "universal",
        "c",
        "a",
        "<axis xyz=\"0 0 1\"/><axis2 xyz=\"0 0 2\"/>",
    )));
    assert_eq!(e, UrdfError::ParallelAxes { joint: "ca".into() });
}

#[test]
fn closure_between_two_frames_of_one_body() {
    // c and its frame d are one rigid body (fixed joint); a loop joint between them closes nothing.
    let e = err(&chain(&format!(
        "<link name=\"d\"/>{}{}",
        joint("cd", "fixed", "c", "d", "1 0 0"),
        loop_joint("dc", "revolute", "d", "c", "<axis xyz=\"0 0 1\"/>")
    )));
    assert_eq!(
        e,
        UrdfError::ClosureWithinBody {
            joint: "dc".into(),
            link1: "d".into(),
            link2: "c".into()
        }
    );
    // A loop joint from a link to itself.
    let e = err(&chain(&loop_joint("cc", "spherical", "c", "c", "")));
    assert!(matches!(e, UrdfError::ClosureWithinBody { ref joint, .. } if joint == "cc"));
    // An extra plain joint between two links already welded.
    let e = err(&chain(&format!(
        "<link name=\"d\"/>{}{}",
        joint("cd", "fixed", "c", "d", "1 0 0"),
        joint("cd2", "continuous", "c", "d", "0 0 1")
    )));
    assert!(matches!(e, UrdfError::ClosureWithinBody { ref joint, .. } if joint == "cd2"));
}

#[test]
fn a_plain_extra_joint_closes_a_loop() {
    // urdf-rs accepts a second parent for c (it does no validation); the loader makes it a closure.
    let text = chain(&joint("ac", "continuous", "a", "c", "0 0 1"));
    let robot = urdf_rs::read_from_string(&text).unwrap();
    assert_eq!(robot.joints.len(), 3);
    let m = load_str(&text, "inline", None).unwrap();
    assert_eq!(m.closures().len(), 1);
    assert_eq!(m.joints()[m.closures()[0]].name, "ac");
}

#[test]
fn entity_expansion_and_oversized_input() {
    let laughs = "<?xml version=\"1.0\"?><!DOCTYPE robot [<!ENTITY a \"aaaaaaaa\">\
        <!ENTITY b \"&a;&a;&a;&a;&a;&a;&a;&a;\">]><robot name=\"&b;\"><link name=\"a\"/></robot>";
    assert_eq!(
        err(laughs),
        UrdfError::EntityExpansion {
            origin: "inline".into()
        }
    );
    // Even an empty DTD is refused.
    assert!(matches!(
        err("<!DOCTYPE robot><robot name=\"r\"><link name=\"a\"/></robot>"),
        UrdfError::EntityExpansion { .. }
    ));
    let big = robot(&format!(
        "<link name=\"a\"/><!-- {} -->",
        "x".repeat(axode::urdf::MAX_INPUT_BYTES)
    ));
    assert!(matches!(err(&big), UrdfError::TooLarge { size, limit, .. }
        if size > limit && limit == axode::urdf::MAX_INPUT_BYTES));
    let many: String = (0..axode::urdf::MAX_XML_NODES + 1)
        .map(|i| format!("<x{}/>", i % 10))
        .collect();
    assert!(matches!(
        err(&robot(&format!("<link name=\"a\"/>{many}"))),
        UrdfError::TooManyNodes { .. }
    ));
    assert!(matches!(
        err("<robot name=\"r\"><link"),
        UrdfError::Xml { .. }
    ));
}

#[test]
fn bad_elements_of_loop_joints() {
    let e = err(&chain(&loop_joint("h", "helical", "c", "a", "")));
    assert!(matches!(e, UrdfError::Missing { ref what, .. } if what.contains("pitch")));
    let e = err(&chain(&loop_joint("w", "wobbly", "c", "a", "")));
    assert_eq!(
        e,
        UrdfError::UnsupportedJointType {
            joint: "w".into(),
            kind: "wobbly".into()
        }
    );
    let e = err(&chain(
        "<loop_joint name=\"n\" type=\"revolute\"><link1 link=\"c\"/></loop_joint>",
    ));
    assert!(matches!(e, UrdfError::Missing { ref what, .. } if what.contains("link2")));
    let e = err(&chain(&loop_joint(
        "n",
        "revolute",
        "c",
        "a",
        "<axis xyz=\"0 one 1\"/>",
    )));
    assert!(matches!(e, UrdfError::BadNumber { ref value, .. } if value == "0 one 1"));
    let e = err(&chain(&format!(
        "{}{}",
        links(&["d"]),
        joint("cd", "floating", "c", "d", "1 0 0")
    )));
    assert!(matches!(e, UrdfError::UnsupportedJointType { ref kind, .. } if kind == "floating"));
}

#[test]
fn mimic_relations() {
    let mimic = |master: &str, kind: &str, axis: &str| {
        chain(&format!(
            "{}<joint name=\"cd\" type=\"{kind}\"><parent link=\"c\"/><child link=\"d\"/>\
             <axis xyz=\"{axis}\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>\
             <mimic joint=\"{master}\" multiplier=\"0.01\"/></joint>",
            links(&["d"])
        ))
    };
    // Prismatic mimicking the adjacent coaxial revolute bc (axis z through b's frame origin
    // offset (0.1, 0, 0) in b; cd's origin defaults to c's frame): a helical pair.
    let ok = chain(&format!(
        "{}<joint name=\"cd\" type=\"prismatic\"><parent link=\"c\"/><child link=\"d\"/>\
         <axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>\
         <mimic joint=\"bc\" multiplier=\"0.01\"/></joint>",
        links(&["d"])
    ));
    let m = load_str(&ok, "inline", None).unwrap();
    assert_eq!(m.virtual_helical().len(), 1);
    assert_eq!(
        err(&mimic("nope", "prismatic", "0 0 1")),
        UrdfError::BadMimic {
            joint: "cd".into(),
            master: "nope".into()
        }
    );
    // Not coaxial, and a revolute mimicking a revolute (a gear pair): rate couplings.
    for (master, kind, axis) in [("bc", "prismatic", "1 0 0"), ("ab", "revolute", "0 0 1")] {
        let m = load_str(&mimic(master, kind, axis), "inline", None).unwrap();
        let mech = m.mechanism();
        assert_eq!(mech.couplings().len(), 1, "{master} {kind}");
        let c = mech.couplings()[0];
        assert_eq!(mech.joint(c.slave).name, "cd");
        assert_eq!(mech.joint(c.master).name, master);
        assert_eq!(c.multiplier, 0.01);
        assert!(m.virtual_helical().is_empty());
    }
}

#[test]
fn sidecar_errors() {
    let e = Sidecar::parse("closures: [{name: x}]", "side.yaml").unwrap_err();
    assert!(matches!(e, UrdfError::Sidecar { ref origin, .. } if origin == "side.yaml"));
    let s = Sidecar::parse(
        "closures:\n  - {name: ca, type: revolute, link1: {link: c}, link2: {link: nowhere}, axis: [0, 0, 1]}\n",
        "side.yaml",
    )
    .unwrap();
    let e = load_str(&chain(""), "inline", Some(&s)).unwrap_err();
    assert_eq!(
        e,
        UrdfError::MissingLink {
            joint: "ca".into(),
            link: "nowhere".into()
        }
    );
}

#[test]
fn a_gear_mimic_is_solved_and_constrains_the_rates() {
    // cd (revolute about z) mimics ab: q_cd = -2 q_ab + 0.1, a gear pair.
    let text = chain(&format!(
        "{}<joint name=\"cd\" type=\"continuous\"><parent link=\"c\"/><child link=\"d\"/>\
         <origin xyz=\"0.1 0 0\"/><axis xyz=\"0 0 1\"/>\
         <mimic joint=\"ab\" multiplier=\"-2\" offset=\"0.1\"/></joint>",
        links(&["d"])
    ));
    let model = load_str(&text, "inline", None).unwrap();
    let mut solver = axode::position::PositionSolver::new(&model);
    let rep = solver
        .solve_named(&model, &["ab", "bc"], &[0.3, -0.2])
        .unwrap();
    assert!(rep.converged);
    let q = |name: &str| solver.q()[model.joints()[model.joint_id(name).unwrap()].first_coord];
    assert!((q("cd") - (-2.0 * 0.3 + 0.1)).abs() < 1e-12, "{}", q("cd"));
    let mech = model.mechanism();
    let mut ws = axode::Workspace::new(mech);
    solver.write_screws(&model, &mut ws).unwrap();
    let an = axode::velocity::analyse(mech, &mut ws, None).unwrap();
    assert_eq!(an.mobility, 2, "3 revolutes, 1 coupling, no loop");
    let ab = mech.joint_id("ab").unwrap();
    let bc = mech.joint_id("bc").unwrap();
    let inputs = [
        axode::Input::unit(ab),
        axode::Input {
            joint: bc,
            freedom: 0,
            rate: 0.0,
        },
    ];
    axode::velocity::solve_rates(mech, &mut ws, &inputs).unwrap();
    let cd = mech.joint_id("cd").unwrap();
    assert!((ws.rate_of(mech, cd, 0) + 2.0).abs() < 1e-12);
}
