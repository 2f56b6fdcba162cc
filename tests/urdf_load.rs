//! Every URDF in urdf/ loads, is closed at its reference pose and has the mobility its
//! header comment states (`<!-- mobility: N -->`); the sidecar closes the open four-bar.

use axode::kinematics::KinematicModel;
use axode::position::PositionSolver;
use axode::{velocity, Workspace};
use std::path::{Path, PathBuf};

fn urdf_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("urdf")
}

fn stated_mobility(path: &Path) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    let i = text
        .find("<!-- mobility: ")
        .unwrap_or_else(|| panic!("{} states no mobility", path.display()));
    text[i + 15..]
        .split_whitespace()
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

#[test]
fn every_urdf_loads_with_its_stated_mobility() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(urdf_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "urdf"))
        .collect();
    files.sort();
    assert!(files.len() >= 15, "expected the mechanisms in urdf/");
    let mut seen = Vec::new();
    for f in &files {
        let model = axode::urdf::load_file(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let (m, residual) = mobility(&model);
        assert!(
            residual < 1e-12,
            "{}: not closed at the reference pose ({residual:e})",
            f.display()
        );
        assert_eq!(m, stated_mobility(f), "{}", f.display());
        seen.push(model.name().to_string());
    }
    for name in [
        "fourbar",
        "slider_crank",
        "watt_sixbar",
        "stephenson_sixbar",
        "planar_single_flyer",
        "jansen_leg",
        "spherical_fourbar",
        "bennett",
        "rssr",
        "spatial_rccc",
        "screw_slider",
        "screw_slider_mimic",
        "planar_3rrr",
        "rsur",
    ] {
        assert!(seen.iter().any(|s| s == name), "{name} missing from urdf/");
    }
}

#[test]
fn closure_forms_are_recognised() {
    let load = |n: &str| axode::urdf::load_file(&urdf_dir().join(n)).unwrap();
    // Plain extra <joint>: the rocker pin closes the four-bar's loop.
    let fb = load("fourbar.urdf");
    assert_eq!(fb.closures().len(), 1);
    assert_eq!(fb.joints()[fb.closures()[0]].name, "rocker_pin");
    // Its pin frame is fixed to the rocker: one rigid body, four Mechanism links.
    assert_eq!(fb.links().len(), 5);
    assert_eq!(fb.mechanism().links().len(), 4);
    // <loop_joint>s.
    let sf = load("planar_single_flyer.urdf");
    let names: Vec<&str> = sf
        .closures()
        .iter()
        .map(|&c| sf.joints()[c].name.as_str())
        .collect();
    assert_eq!(names, ["J34", "J68", "J78"]);
    assert_eq!(sf.mechanism().loops().len(), 3);
    // Bennett: Grübler says -2, the rank says 1.
    let b = load("bennett.urdf");
    assert_eq!(b.mechanism().gruebler_count(), -2);
}

#[test]
fn sidecar_closes_an_untouched_urdf() {
    let open = axode::urdf::load_file(&urdf_dir().join("fourbar_open.urdf")).unwrap();
    assert_eq!(open.closures().len(), 0);
    assert_eq!(mobility(&open).0, 3);
    let cfg = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/fourbar_open.yaml");
    let closed = axode::urdf::load_file(&cfg).unwrap();
    assert_eq!(closed.closures().len(), 1);
    let (m, residual) = mobility(&closed);
    assert_eq!(m, 1);
    assert!(residual < 1e-12);
    // The same mechanism as fourbar.urdf: same screws at the reference pose.
    let fb = axode::urdf::load_file(&urdf_dir().join("fourbar.urdf")).unwrap();
    let (mut wa, mut wb) = (
        Workspace::new(closed.mechanism()),
        Workspace::new(fb.mechanism()),
    );
    PositionSolver::new(&closed)
        .write_screws(&closed, &mut wa)
        .unwrap();
    PositionSolver::new(&fb).write_screws(&fb, &mut wb).unwrap();
    for name in ["crank_joint", "coupler_joint", "rocker_joint", "rocker_pin"] {
        let (ja, jb) = (
            closed.mechanism().joint_id(name).unwrap(),
            fb.mechanism().joint_id(name).unwrap(),
        );
        let (sa, sb) = (
            wa.joint_screws(closed.mechanism(), ja)[0],
            wb.joint_screws(fb.mechanism(), jb)[0],
        );
        assert!((sa - sb).magnitude(1.0) < 1e-12, "{name}: {sa:?} vs {sb:?}");
    }
}

#[test]
fn dummy_frames_are_left_out_of_the_default_links() {
    let rssr = axode::urdf::load_file(&urdf_dir().join("rssr.urdf")).unwrap();
    let links = rssr.default_links();
    assert_eq!(links, ["ground", "crank", "coupler", "rocker"]);
    assert_eq!(rssr.mechanism().links().len(), 6);
    let mimic = axode::urdf::load_file(&urdf_dir().join("screw_slider_mimic.urdf")).unwrap();
    assert_eq!(mimic.default_links(), ["ground", "screw", "nut"]);
    // The helical pair made of the mimic: one extra Mechanism joint, pitch = multiplier.
    let h = mimic.virtual_helical();
    assert_eq!(h.len(), 1);
    let j = mimic.mechanism().joint(h[0].mech_joint);
    match j.kind {
        axode::JointKind::Helical { pitch } => {
            assert!((pitch - 0.005 / (2.0 * std::f64::consts::PI)).abs() < 1e-15)
        }
        k => panic!("{k:?}"),
    }
}
