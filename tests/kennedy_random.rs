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

fn build(rng: &mut Rng, family: Family, spherical: bool) -> Instant {
    let (n, joints) = topology(rng, family);
    let mut b = MechanismBuilder::new(format!("{family:?}"));
    for l in 0..n {
        b.link(format!("{}", l + 1));
    }
    for (j, &(p, q)) in joints.iter().enumerate() {
        b.joint(
            format!("J{j}"),
            JointKind::Revolute,
            format!("{}", p + 1),
            format!("{}", q + 1),
        );
    }
    let mech = b.build().unwrap();
    let mut ws = Workspace::new(&mech);
    for j in 0..joints.len() {
        let s = if spherical {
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

fn run(family: Family, spherical: bool, seed: u64, samples: usize) {
    let mut rng = Rng(seed);
    let (mut done, mut worst, mut complete) = (0, 0.0f64, 0);
    for _ in 0..samples {
        let mut inst = build(&mut rng, family, spherical);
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
    run(Family::Dyads(0), false, 0x1234_5678, 200);
}

#[test]
fn random_planar_six_and_eight_bars_from_dyads() {
    run(Family::Dyads(1), false, 0x9e37_79b9, 100);
    run(Family::Dyads(2), false, 0x7f4a_7c15, 60);
}

#[test]
fn random_planar_eight_bars_with_a_triad_resolve_by_the_parameter_process() {
    run(Family::Triad, false, 0xdead_beef, 60);
}

#[test]
fn random_spherical_four_six_and_eight_bars_from_dyads() {
    run(Family::Dyads(0), true, 0x0bad_cafe, 200);
    run(Family::Dyads(1), true, 0x5151_5151, 100);
    run(Family::Dyads(2), true, 0x2222_1111, 60);
}

#[test]
fn random_spherical_eight_bars_with_a_triad_resolve_by_the_parameter_process() {
    run(Family::Triad, true, 0xfeed_f00d, 60);
}
