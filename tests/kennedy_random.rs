//! Random planar and spherical one-dof linkages of 4, 6 and 8 links (R pairs): the
//! geometric engine must agree with the velocity analysis on every pair it resolves,
//! resolve every determinate linkage (four-bar plus dyads) by direct Kennedy, and
//! resolve the indeterminate ones (four-bar plus a triad: the single flyer and the
//! spherical eight-bar families) completely by the parameter process.
//!
//! For an instantaneous analysis only the joint axes at the instant matter, so any
//! placement of the joint axes is a valid instant as long as the mobility is 1
//! (checked with `velocity::analyse`; other samples are skipped).

use axode::kennedy::{locate_axes, AxisClass, KennedyAxis};
use axode::math::vec3;
use axode::report::axes_report;
use axode::{
    velocity, JointId, JointKind, Mechanism, MechanismBuilder, MotionKind, Twist, Workspace,
};
use nalgebra::Vector3;

/// xorshift64*: a small seeded generator (no dependency).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Uniform in [-1, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Family {
    /// Four-bar plus `n` dyads: Assur class II, determinate by direct Kennedy.
    Dyads(usize),
    /// Four-bar plus one triad (ternary link and three binaries): 8 links, indeterminate.
    Triad,
}

/// Link pairs of the joints of a random topology of the family.
fn topology(rng: &mut Rng, family: Family) -> (usize, Vec<(usize, usize)>) {
    let mut joints = vec![(0, 1), (1, 2), (2, 3), (3, 0)];
    let mut n = 4;
    match family {
        Family::Dyads(k) => {
            for _ in 0..k {
                let p = rng.below(n);
                let mut q = rng.below(n - 1);
                if q >= p {
                    q += 1;
                }
                let (u, v) = (n, n + 1);
                joints.extend([(p, u), (u, v), (v, q)]);
                n += 2;
            }
        }
        Family::Triad => {
            // Three distinct links of the four-bar carry the three binaries.
            let skip = rng.below(4);
            let hosts: Vec<usize> = (0..4).filter(|&l| l != skip).collect();
            let t = 7;
            for (i, &h) in hosts.iter().enumerate() {
                joints.extend([(h, 4 + i), (4 + i, t)]);
            }
            n = 8;
        }
    }
    (n, joints)
}

struct Instant {
    mech: Mechanism,
    ws: Workspace,
    length: f64,
}

fn build(rng: &mut Rng, family: Family, spherical: bool, sliders: bool) -> Instant {
    let (n, joints) = topology(rng, family);
    let mut b = MechanismBuilder::new(format!("{family:?}"));
    for l in 0..n {
        b.link(format!("{}", l + 1));
    }
    // With `sliders`, about one planar joint in five is prismatic (a centre at infinity).
    let prismatic: Vec<bool> = joints
        .iter()
        .map(|_| sliders && rng.below(5) == 0)
        .collect();
    for (j, &(p, q)) in joints.iter().enumerate() {
        b.joint(
            format!("J{j}"),
            if prismatic[j] {
                JointKind::Prismatic
            } else {
                JointKind::Revolute
            },
            format!("{}", p + 1),
            format!("{}", q + 1),
        );
    }
    let mech = b.build().unwrap();
    let mut ws = Workspace::new(&mech);
    for (j, &slider) in prismatic.iter().enumerate() {
        let s = if slider {
            Twist::translation_along(vec3(rng.unit(), rng.unit(), 0.0))
        } else if spherical {
            let mut a = vec3(rng.unit(), rng.unit(), rng.unit());
            while a.norm() < 0.2 {
                a = vec3(rng.unit(), rng.unit(), rng.unit());
            }
            Twist::rotation_about(a, vec3(0.0, 0.0, 0.0))
        } else {
            let p = vec3(rng.unit() * 300.0 + 50.0, rng.unit() * 200.0 - 20.0, 0.0);
            Twist::rotation_about(vec3(0.0, 0.0, 1.0), p)
        };
        ws.set_joint_screws(&mech, JointId(j), &[s]).unwrap();
    }
    Instant {
        mech,
        ws,
        length: 0.0,
    }
}

/// Checks one random instant; returns None when it is skipped (mobility not 1 or an
/// ill-conditioned instant), else the largest relative error and whether the engine
/// resolved every pair.
fn check(inst: &mut Instant, family: Family) -> Option<(f64, bool)> {
    let mut ws = inst.ws.clone();
    let analysis = velocity::analyse(&inst.mech, &mut ws, Some(1)).ok()?;
    if analysis.mobility != 1 || analysis.rank_gap < 1e3 {
        return None;
    }
    inst.length = analysis.length;
    let table = locate_axes(&inst.mech, &inst.ws).unwrap();
    let axes = axes_report(&inst.mech, &mut ws, None, Some(1)).ok()?;
    let mut worst: f64 = 0.0;
    for (p, v) in table.pairs.iter().zip(&axes.pairs) {
        assert_eq!(inst.mech.link(p.a).name, v.a);
        if v.motion == MotionKind::Rest {
            continue;
        }
        let Some(axis) = p.axis else {
            assert_eq!(p.class, AxisClass::Unresolved, "{p:?}");
            continue;
        };
        assert!(!p.at_rest, "{family:?}: {p:?} at rest but {v:?}");
        let d = axis.direction();
        let dv = Vector3::from(v.direction);
        worst = worst.max(d.cross(&dv).norm());
        match (axis, v.point) {
            (KennedyAxis::Screw { point, .. }, Some(vp)) => {
                let r = Vector3::from(vp) - point;
                let dist = (r - d * r.dot(&d)).norm();
                worst = worst.max(dist / inst.length.max(Vector3::from(vp).norm()));
            }
            (KennedyAxis::Translation { .. }, None) => {}
            (a, b) => panic!("{family:?}: kind differs {a:?} vs {b:?}"),
        }
    }
    Some((worst, table.is_complete()))
}

fn run(family: Family, spherical: bool, sliders: bool, seed: u64, samples: usize) {
    let mut rng = Rng(seed);
    let (mut done, mut worst, mut complete) = (0, 0.0f64, 0);
    for _ in 0..samples {
        let mut inst = build(&mut rng, family, spherical, sliders);
        let Some((err, full)) = check(&mut inst, family) else {
            continue;
        };
        done += 1;
        worst = worst.max(err);
        complete += usize::from(full);
        let table = locate_axes(&inst.mech, &inst.ws).unwrap();
        if let Family::Dyads(_) = family {
            // Determinate: every pair without a joint by direct Kennedy.
            for p in &table.pairs {
                assert!(
                    matches!(p.class, AxisClass::Primary | AxisClass::Direct),
                    "{family:?} spherical={spherical}: {p:?}"
                );
            }
        }
    }
    assert!(
        done >= samples / 2,
        "{family:?}: only {done} usable samples"
    );
    assert!(
        worst < 1e-8,
        "{family:?} spherical={spherical}: worst relative error {worst:.2e}"
    );
    assert_eq!(
        complete,
        done,
        "{family:?} spherical={spherical}: {} of {done} incomplete",
        done - complete
    );
    eprintln!(
        "{family:?} spherical={spherical}: {done} instants, worst relative error {worst:.2e}"
    );
}

#[test]
fn random_planar_four_bars() {
    run(Family::Dyads(0), false, false, 0x1234_5678, 100);
}

#[test]
fn random_planar_six_and_eight_bars_from_dyads() {
    run(Family::Dyads(1), false, false, 0x9e37_79b9, 60);
    run(Family::Dyads(2), false, false, 0x7f4a_7c15, 40);
}

#[test]
fn random_planar_eight_bars_with_a_triad_resolve_by_the_parameter_process() {
    run(Family::Triad, false, false, 0xdead_beef, 60);
}

#[test]
fn random_planar_linkages_with_sliders() {
    run(Family::Dyads(0), false, true, 0x3141_5926, 80);
    run(Family::Dyads(1), false, true, 0x2718_2818, 60);
    run(Family::Dyads(2), false, true, 0x1618_0339, 40);
    run(Family::Triad, false, true, 0x1414_2135, 40);
}

#[test]
fn random_spherical_four_six_and_eight_bars_from_dyads() {
    run(Family::Dyads(0), true, false, 0x0bad_cafe, 100);
    run(Family::Dyads(1), true, false, 0x5151_5151, 60);
    run(Family::Dyads(2), true, false, 0x2222_1111, 40);
}

#[test]
fn random_spherical_eight_bars_with_a_triad_resolve_by_the_parameter_process() {
    run(Family::Triad, true, false, 0xfeed_f00d, 60);
}

/// A single loop with the given screws (joint i joins links i and i+1, the last
/// closes back to link 1).
fn single_loop(kinds: &[JointKind], screws: &[Vec<Twist>]) -> Instant {
    let n = kinds.len();
    let mut b = MechanismBuilder::new("loop");
    for l in 0..n {
        b.link(format!("{}", l + 1));
    }
    for (j, kind) in kinds.iter().enumerate() {
        b.joint(
            format!("J{j}"),
            *kind,
            format!("{}", j + 1),
            format!("{}", (j + 1) % n + 1),
        );
    }
    let mech = b.build().unwrap();
    let mut ws = Workspace::new(&mech);
    for (j, s) in screws.iter().enumerate() {
        ws.set_joint_screws(&mech, JointId(j), s).unwrap();
    }
    Instant {
        mech,
        ws,
        length: 0.0,
    }
}

/// Checks every resolved pair against the velocity analysis; returns (usable, worst
/// error, complete, table).
fn check_loop(inst: &mut Instant) -> Option<(f64, axode::kennedy::KennedyTable)> {
    let mut ws = inst.ws.clone();
    let analysis = velocity::analyse(&inst.mech, &mut ws, Some(1)).ok()?;
    if analysis.mobility != 1 || analysis.rank_gap < 1e3 {
        return None;
    }
    inst.length = analysis.length;
    let table = locate_axes(&inst.mech, &inst.ws).unwrap();
    let axes = axes_report(&inst.mech, &mut ws, None, Some(1)).ok()?;
    let mut worst: f64 = 0.0;
    for (p, v) in table.pairs.iter().zip(&axes.pairs) {
        if v.motion == MotionKind::Rest {
            continue;
        }
        let Some(axis) = p.axis else { continue };
        assert!(!p.at_rest, "{p:?} at rest but {v:?}");
        let d = axis.direction();
        worst = worst.max(d.cross(&Vector3::from(v.direction)).norm());
        match (axis, v.point) {
            (KennedyAxis::Screw { point, pitch, .. }, Some(vp)) => {
                let r = Vector3::from(vp) - point;
                let dist = (r - d * r.dot(&d)).norm();
                worst = worst.max(dist / inst.length.max(Vector3::from(vp).norm()));
                if let (Some(h), Some(hv)) = (pitch, v.pitch) {
                    worst = worst.max((h - hv).abs() / inst.length.max(hv.abs()));
                }
            }
            (KennedyAxis::Translation { .. }, None) => {}
            (a, b) => panic!("kind differs {a:?} vs {b:?}"),
        }
    }
    Some((worst, table))
}

#[test]
fn random_schoenflies_five_bars_resolve_by_the_coupled_system() {
    // R/H pairs about z at random points with random pitches, one P pair in a random
    // direction: the thesis's x_u five-bars (6.5-6.7).
    let mut rng = Rng(0x5c40_e11e);
    let (mut done, mut worst) = (0, 0.0f64);
    for _ in 0..80 {
        let p_at = rng.below(5);
        let mut kinds = Vec::new();
        let mut screws = Vec::new();
        for j in 0..5 {
            let pt = vec3(rng.unit() * 400.0, rng.unit() * 400.0, rng.unit() * 50.0);
            let z = vec3(0.0, 0.0, 1.0);
            if j == p_at {
                let d = vec3(rng.unit(), rng.unit(), rng.unit());
                kinds.push(JointKind::Prismatic);
                screws.push(vec![Twist::translation_along(d)]);
            } else if rng.below(3) == 0 {
                kinds.push(JointKind::Revolute);
                screws.push(vec![Twist::rotation_about(z, pt)]);
            } else {
                let h = rng.unit() * 10.0;
                kinds.push(JointKind::Helical { pitch: h });
                screws.push(vec![Twist::helical_about(z, pt, h)]);
            }
        }
        let mut inst = single_loop(&kinds, &screws);
        let Some((err, table)) = check_loop(&mut inst) else {
            continue;
        };
        done += 1;
        worst = worst.max(err);
        assert!(table.is_complete(), "unresolved {:?}", table.unresolved());
        assert_eq!(table.subalgebra_dim, 4);
        for p in table.pairs.iter().filter(|p| p.joint.is_none()) {
            assert_eq!(p.class, AxisClass::Indeterminate, "{p:?}");
        }
    }
    assert!(done >= 40, "only {done} usable five-bars");
    assert!(worst < 1e-8, "worst relative error {worst:.2e}");
}

#[test]
fn random_yu_four_bars_are_determinate_with_the_common_pitch() {
    let mut rng = Rng(0x0f0f_1234);
    let mut done = 0;
    for _ in 0..60 {
        let h = rng.unit() * 8.0;
        let kinds = vec![JointKind::Helical { pitch: h }; 4];
        let screws: Vec<Vec<Twist>> = (0..4)
            .map(|_| {
                let pt = vec3(rng.unit() * 300.0, rng.unit() * 300.0, rng.unit() * 30.0);
                vec![Twist::helical_about(vec3(0.0, 0.0, 1.0), pt, h)]
            })
            .collect();
        let mut inst = single_loop(&kinds, &screws);
        let Some((err, table)) = check_loop(&mut inst) else {
            continue;
        };
        done += 1;
        assert!(err < 1e-8, "relative error {err:.2e}");
        for p in &table.pairs {
            assert!(matches!(p.class, AxisClass::Primary | AxisClass::Direct));
            match p.axis {
                Some(KennedyAxis::Screw {
                    pitch: Some(ph), ..
                }) => {
                    assert!((ph - h).abs() < 1e-9 * 300.0, "pitch {ph} vs {h}")
                }
                other => panic!("{other:?}"),
            }
        }
    }
    assert!(done >= 30);
}

#[test]
fn random_spatial_rccc_and_7r_loops_agree_where_resolved() {
    let mut rng = Rng(0x7777_aaaa);
    let rand_dir = |rng: &mut Rng| loop {
        let d = vec3(rng.unit(), rng.unit(), rng.unit());
        if d.norm() > 0.2 {
            break d.normalize();
        }
    };
    let (mut rccc, mut seven, mut resolved7, mut worst) = (0, 0, 0, 0.0f64);
    for case in 0..80 {
        let (kinds, screws): (Vec<JointKind>, Vec<Vec<Twist>>) = if case % 2 == 0 {
            // R-C-C-C (thesis 7.1): mobility 7 - 6 = 1.
            (0..4)
                .map(|j| {
                    let (d, p) = (
                        rand_dir(&mut rng),
                        vec3(rng.unit(), rng.unit(), rng.unit()) * 300.0,
                    );
                    if j == 0 {
                        (JointKind::Revolute, vec![Twist::rotation_about(d, p)])
                    } else {
                        (
                            JointKind::Cylindrical,
                            vec![Twist::rotation_about(d, p), Twist::translation_along(d)],
                        )
                    }
                })
                .unzip()
        } else {
            // 7R single loop: mobility 7 - 6 = 1.
            (0..7)
                .map(|_| {
                    let (d, p) = (
                        rand_dir(&mut rng),
                        vec3(rng.unit(), rng.unit(), rng.unit()) * 300.0,
                    );
                    (JointKind::Revolute, vec![Twist::rotation_about(d, p)])
                })
                .unzip()
        };
        let mut inst = single_loop(&kinds, &screws);
        let Some((err, table)) = check_loop(&mut inst) else {
            continue;
        };
        worst = worst.max(err);
        if kinds.len() == 4 {
            rccc += 1;
            // Both secondaries by direct Kennedy (7.11-7.17, 7.27-7.33), and the C pairs'
            // pitches follow from them.
            assert!(table.is_complete(), "{:?}", table.unresolved());
            for p in table.pairs.iter().filter(|p| p.joint.is_none()) {
                assert_eq!(p.class, AxisClass::Direct);
            }
            for p in table.pairs.iter().filter(|p| p.joint.is_some()) {
                assert!(
                    matches!(p.axis, Some(KennedyAxis::Screw { pitch: Some(_), .. })),
                    "{p:?}"
                );
            }
        } else {
            seven += 1;
            resolved7 += usize::from(table.is_complete());
            // Unresolved pairs are named and carry no axis.
            for (a, b) in table.unresolved() {
                assert!(table.pair(a, b).axis.is_none());
            }
        }
    }
    assert!(rccc >= 30 && seven >= 30, "{rccc} RCCC, {seven} 7R");
    assert!(worst < 1e-7, "worst relative error {worst:.2e}");
    eprintln!("7R loops: {resolved7} of {seven} resolved completely");
}

#[test]
fn degenerate_geometry_never_panics_and_never_gives_nan() {
    // Joint points from a tiny grid (coincident joints, collinear centres, parallel
    // lines), random sliders, any mobility: the engine must return finite axes or
    // leave pairs unresolved, and the report and the picture must stay finite.
    let mut rng = Rng(0xabad_1dea);
    for case in 0..150 {
        let family = match case % 4 {
            0 => Family::Dyads(0),
            1 => Family::Dyads(1),
            2 => Family::Dyads(2),
            _ => Family::Triad,
        };
        let (n, joints) = topology(&mut rng, family);
        let spherical = case % 5 == 4;
        let mut b = MechanismBuilder::new("degenerate");
        for l in 0..n {
            b.link(format!("{}", l + 1));
        }
        let mut screws = Vec::new();
        for (j, &(p, q)) in joints.iter().enumerate() {
            let grid = |rng: &mut Rng| (rng.below(3) as f64 - 1.0) * 100.0;
            let (kind, s) = if !spherical && rng.below(6) == 0 {
                let d = vec3(grid(&mut rng), grid(&mut rng), 0.0);
                let d = if d.norm() == 0.0 {
                    vec3(1.0, 0.0, 0.0)
                } else {
                    d
                };
                (JointKind::Prismatic, Twist::translation_along(d))
            } else if spherical {
                let a = vec3(grid(&mut rng), grid(&mut rng), 100.0);
                (
                    JointKind::Revolute,
                    Twist::rotation_about(a, vec3(0.0, 0.0, 0.0)),
                )
            } else {
                let pt = vec3(grid(&mut rng), grid(&mut rng), 0.0);
                (
                    JointKind::Revolute,
                    Twist::rotation_about(vec3(0.0, 0.0, 1.0), pt),
                )
            };
            b.joint(
                format!("J{j}"),
                kind,
                format!("{}", p + 1),
                format!("{}", q + 1),
            );
            screws.push(s);
        }
        let mech = b.build().unwrap();
        let mut ws = Workspace::new(&mech);
        for (j, s) in screws.iter().enumerate() {
            ws.set_joint_screws(&mech, JointId(j), &[*s]).unwrap();
        }
        let table = locate_axes(&mech, &ws).unwrap();
        for p in &table.pairs {
            if let Some(a) = p.axis {
                let s = a.unit_screw();
                assert!(s.is_finite(), "case {case}: {p:?}");
            }
        }
        for pr in &table.processes {
            assert!(pr.kept.is_finite() && pr.coefficients.iter().all(|c| c.is_finite()));
        }
        let json = axode::kennedy::report::KennedyReport::new(&mech, &table, None).to_json();
        // (serde_json would write a NaN as null: the finiteness checks above cover it.)
        assert!(json.contains("\"pairs\""));
        if let Ok(svg) = axode::draw::svg(&mech, &ws, &table) {
            assert!(
                !svg.contains("NaN") && !svg.contains("\"inf"),
                "case {case}"
            );
        }
    }
}
