//! Every thesis fixture goes through the CLI's code path (`report::axes_report`) and
//! every axis, mobility, rest state and printed velocity it states must match.

mod common;

use axode::fixture::{link_name, Fixture, FixturePitch};
use axode::report::{axes_report, AxesReport, PairReport};
use axode::MotionKind;
use nalgebra::Vector3;

const REL: f64 = 1e-9;

fn pair<'r>(report: &'r AxesReport, i: &str, k: &str) -> (&'r PairReport, f64) {
    report
        .pairs
        .iter()
        .find_map(|p| {
            if p.a == i && p.b == k {
                Some((p, 1.0))
            } else if p.a == k && p.b == i {
                Some((p, -1.0))
            } else {
                None
            }
        })
        .unwrap_or_else(|| panic!("pair {i}-{k} missing from the report"))
}

fn check_fixture(path: &std::path::Path) -> Vec<String> {
    let fx = Fixture::load(path).unwrap();
    let mut inst = fx.instantiate().unwrap();
    let report = axes_report(
        &inst.mechanism,
        &mut inst.workspace,
        inst.driver.map(|d| d.0),
        inst.nominal_mobility,
    )
    .unwrap();
    let length = report.analysis.length;
    let mut fails = Vec::new();
    let n = inst.mechanism.links().len();
    assert_eq!(report.pairs.len(), n * (n - 1) / 2, "{}", fx.name);
    if Some(report.mobility) != fx.mobility {
        fails.push(format!("mobility {} != {:?}", report.mobility, fx.mobility));
    }
    assert!(!fx.expected.is_empty(), "{} states no axes", fx.name);
    for e in &fx.expected {
        let i = link_name(&e.pair[0], "pair").unwrap();
        let k = link_name(&e.pair[1], "pair").unwrap();
        let (p, _) = pair(&report, &i, &k);
        let tag = format!("{} {i}-{k}", fx.name);
        if e.at_rest {
            if p.motion != MotionKind::Rest {
                fails.push(format!("{tag}: expected at rest, got {:?}", p.motion));
            }
        } else if p.motion == MotionKind::Rest {
            fails.push(format!("{tag}: at rest, expected motion"));
            continue;
        }
        let d = Vector3::from(p.direction);
        let de = Vector3::from(e.direction).normalize();
        let dir_err = d.cross(&de).norm();
        if dir_err > REL || (d.norm() - 1.0).abs() > REL {
            fails.push(format!(
                "{tag}: direction {d:?} vs {de:?} (err {dir_err:.2e})"
            ));
        }
        match e.pitch {
            FixturePitch::Infinite => {
                if p.motion != MotionKind::Translation || p.point.is_some() || p.pitch.is_some() {
                    fails.push(format!("{tag}: expected a pure translation, got {p:?}"));
                }
            }
            pitch => {
                let Some(got_point) = p.point else {
                    fails.push(format!("{tag}: expected a finite axis, got {p:?}"));
                    continue;
                };
                if let Some(ep) = e.point {
                    let r = Vector3::from(ep) - Vector3::from(got_point);
                    let dist = (r - d * r.dot(&d)).norm();
                    let scale = length.max(Vector3::from(ep).norm());
                    if dist > REL * scale {
                        fails.push(format!(
                            "{tag}: axis {:.3e} away (rel {:.2e})",
                            dist,
                            dist / scale
                        ));
                    }
                    // The reported point is the foot of the perpendicular from the origin.
                    if Vector3::from(got_point).dot(&d).abs() > REL * scale {
                        fails.push(format!("{tag}: point is not the foot of the perpendicular"));
                    }
                }
                if let FixturePitch::Finite(h) = pitch {
                    let got = p.pitch.unwrap();
                    if (got - h).abs() > REL * length.max(h.abs()) {
                        fails.push(format!("{tag}: pitch {got} vs {h}"));
                    }
                }
            }
        }
    }
    if !fx.velocities.is_empty() {
        let rate = fx.driver.as_ref().expect("velocities need a driver").rate;
        let tol = fx.tolerance.unwrap_or(REL);
        for v in &fx.velocities {
            let i = link_name(&v.pair[0], "pair").unwrap();
            let k = link_name(&v.pair[1], "pair").unwrap();
            let (p, sign) = pair(&report, &i, &k);
            let got: Vec<f64> = p.twist.iter().map(|x| x * rate * sign).collect();
            let want: Vec<f64> = v.omega.iter().chain(v.v_o.iter()).copied().collect();
            let big = want.iter().fold(1.0f64, |m, x| m.max(x.abs()));
            let err = got
                .iter()
                .zip(&want)
                .map(|(g, w)| (g - w).abs())
                .fold(0.0, f64::max)
                / big;
            if err > tol {
                fails.push(format!(
                    "{} V{i}-{k}: {got:?} vs {want:?} (rel {err:.2e})",
                    fx.name
                ));
            }
        }
    }
    fails
}

#[test]
fn every_fixture_matches_the_velocity_analysis() {
    let mut all = Vec::new();
    let files = common::fixture_files();
    for f in &files {
        all.extend(check_fixture(f));
    }
    assert!(
        all.is_empty(),
        "{} problems:\n{}",
        all.len(),
        all.join("\n")
    );
}

#[test]
fn joint_pairs_report_their_joint_axis_even_at_rest() {
    // spherical_sixbar: link 4 is at rest relative to link 1 at this instant (thesis 4.3).
    let fx = Fixture::load(&common::fixtures_dir().join("spherical_sixbar.json")).unwrap();
    let mut inst = fx.instantiate().unwrap();
    let report = axes_report(
        &inst.mechanism,
        &mut inst.workspace,
        inst.driver.map(|d| d.0),
        Some(1),
    )
    .unwrap();
    let (p, _) = pair(&report, "1", "4");
    assert_eq!(p.motion, MotionKind::Rest);
    assert!(p.twist.iter().all(|x| x.abs() < 1e-12), "{:?}", p.twist);
    let j41 = fx.joints.iter().find(|j| j.name == "J41").unwrap();
    let s = Vector3::new(j41.screws[0][0], j41.screws[0][1], j41.screws[0][2]).normalize();
    assert!(Vector3::from(p.direction).cross(&s).norm() < 1e-12);
    assert_eq!(p.pitch, Some(0.0));
}
