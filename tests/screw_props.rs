//! Property tests of the screw algebra: invariance of the Klein and Killing forms under
//! rigid transforms, the twist -> ISA -> twist round trip, and the theorem of three axes
//! `V_ik = V_ij + V_jk` on solved mechanisms.

#![allow(clippy::needless_range_loop)] // joints are indexed by number, as in the thesis

use axode::axis_table::{axis_table, compute_axis_table};
use axode::math::{vec3, Iso3, Real, Rot3, Vec3};
use axode::velocity::{analyse, solve_rates};
use axode::{Input, Isa, JointId, JointKind, MechanismBuilder, MotionScale, Twist, Workspace};
use proptest::prelude::*;

fn v3(r: Real) -> impl Strategy<Value = Vec3> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| vec3(x, y, z))
}

fn twist() -> impl Strategy<Value = Twist> {
    (v3(3.0), v3(50.0)).prop_map(|(w, v)| Twist::new(w, v))
}

fn pose() -> impl Strategy<Value = Iso3> {
    (v3(100.0), v3(3.0)).prop_map(|(t, r)| Iso3::from_parts(t.into(), Rot3::from_scaled_axis(r)))
}

proptest! {
    // A random spatial 4R chain is mostly rigid (mobility 0, rejected): allow the rejects
    // that a large PROPTEST_CASES brings.
    #![proptest_config(ProptestConfig { max_global_rejects: 1 << 20, ..ProptestConfig::default() })]

    #[test]
    fn klein_and_killing_are_invariant_under_rigid_transforms(a in twist(), b in twist(), t in pose()) {
        let (ta, tb) = (a.transformed(&t), b.transformed(&t));
        let scale = 1.0 + a.magnitude(100.0) * b.magnitude(100.0);
        prop_assert!((ta.klein(&tb) - a.klein(&b)).abs() < 1e-11 * scale);
        prop_assert!((ta.killing(&tb) - a.killing(&b)).abs() < 1e-12 * scale);
        // The inverse transform brings the twist back.
        let back = ta.transformed(&t.inverse());
        prop_assert!((back - a).magnitude(100.0) < 1e-11 * (1.0 + a.magnitude(100.0)));
    }

    #[test]
    fn twist_to_isa_to_twist_round_trips(t in twist()) {
        prop_assume!(t.w.norm() > 1e-3);
        let isa = Isa::of(&t, &MotionScale::unit());
        let Isa::Screw { direction, point, pitch, rate } = isa else {
            return Err(TestCaseError::fail(format!("{isa:?}")));
        };
        prop_assert!((direction.norm() - 1.0).abs() < 1e-12);
        prop_assert!(point.dot(&direction).abs() < 1e-9 * (1.0 + point.norm()), "foot point");
        // The velocity of the points on the axis is along the axis (pitch * rate).
        let v_axis = t.velocity_at(point);
        prop_assert!((v_axis - direction * (pitch * rate)).norm() < 1e-9 * (1.0 + t.v.norm()));
        prop_assert!((isa.twist() - t).magnitude(1.0) < 1e-9 * (1.0 + t.magnitude(1.0)));
    }

    #[test]
    fn pure_translations_round_trip(v in v3(10.0)) {
        prop_assume!(v.norm() > 1e-3);
        let t = Twist::new(Vec3::zeros(), v);
        let isa = Isa::of(&t, &MotionScale::unit());
        prop_assert!(matches!(isa, Isa::Translation { .. }), "not a translation: {:?}", isa);
        prop_assert!((isa.twist() - t).magnitude(1.0) < 1e-12 * (1.0 + v.norm()));
        prop_assert_eq!(isa.pitch(), None);
    }

    #[test]
    fn screws_keep_their_geometry(axis in v3(1.0), point in v3(10.0), pitch in -5.0..5.0f64) {
        prop_assume!(axis.norm() > 1e-2);
        let s = Twist::helical_about(axis, point, pitch);
        let Isa::Screw { direction, point: foot, pitch: h, rate } = Isa::of(&s, &MotionScale::unit()) else {
            return Err(TestCaseError::fail("not a screw"));
        };
        prop_assert!(direction.cross(&axis.normalize()).norm() < 1e-12);
        prop_assert!(axode::isa::line_distance(foot, direction, point, direction) < 1e-9);
        prop_assert!((h - pitch).abs() < 1e-9 && (rate - 1.0).abs() < 1e-12);
    }

    /// Random spatial 4-bar instants with R/C/S joints (a 1-DOF RSSR or an RCCC-like
    /// chain), solved: for every three links, V_ik = V_ij + V_jk; each joint's pair twist
    /// lies in the joint's screw system.
    #[test]
    fn three_axes_theorem_holds_on_solved_chains(
        p in prop::collection::vec(v3(1.0), 4),
        d in prop::collection::vec(v3(1.0), 4),
        kinds in prop::collection::vec(0..3usize, 4),
    ) {
        let kinds: Vec<JointKind> = kinds.iter().map(|k| [JointKind::Revolute, JointKind::Cylindrical, JointKind::Spherical][*k]).collect();
        prop_assume!(d.iter().all(|x| x.norm() > 0.1));
        let mut b = MechanismBuilder::new("random");
        for l in ["1", "2", "3", "4"] { b.link(l); }
        let names = [("J12", "1", "2"), ("J23", "2", "3"), ("J34", "3", "4"), ("J41", "4", "1")];
        for (i, (n, a, c)) in names.iter().enumerate() {
            b.joint(*n, kinds[i], *a, *c);
        }
        let mech = b.build().unwrap();
        let mut ws = Workspace::new(&mech);
        for j in 0..4 {
            let sys = kinds[j].screw_system(d[j], p[j], d[(j + 1) % 4].cross(&d[j]) + vec3(0.1, 0.2, 0.3));
            ws.set_joint_screws(&mech, JointId(j), sys.screws()).unwrap();
        }
        let an = analyse(&mech, &mut ws, None).unwrap();
        let total: usize = kinds.iter().map(|k| k.dof()).sum();
        prop_assert_eq!(an.mobility, total - an.rank);
        prop_assume!(an.mobility >= 1);
        // Drive as many freedoms as the mobility needs: the first `mobility` columns of the
        // null space are fixed by inputs at freedoms chosen from the joint list.
        let mut inputs = Vec::new();
        for j in 0..4 {
            for f in 0..kinds[j].dof() {
                inputs.push(Input { joint: JointId(j), freedom: f, rate: 0.3 + (j * 3 + f) as Real * 0.1 });
            }
        }
        // Try subsets in order until one fixes the motion (not every subset can).
        let mut solved = false;
        for start in 0..inputs.len() {
            let chosen: Vec<Input> = inputs.iter().cycle().skip(start).take(an.mobility).copied().collect();
            if solve_rates(&mech, &mut ws, &chosen).is_ok() { solved = true; break; }
        }
        prop_assume!(solved);
        compute_axis_table(&mech, &mut ws);
        let table = axis_table(&mech, &ws);
        // Rounding is relative to the terms added, not to their sum: near a singular
        // instant the rates are large and the link twists cancel. Every link twist is a sum
        // of joint twists along the tree, so the sum of all |rate * screw| bounds them.
        let mut chain_scale = 1.0;
        for (j, joint) in mech.joints().iter().enumerate() {
            let screws = ws.joint_screws(&mech, JointId(j));
            for (s, c) in screws.iter().zip(joint.freedoms()) { chain_scale += (*s * ws.rates()[c]).magnitude(1.0); }
        }
        let ids: Vec<_> = mech.links().iter().map(|l| mech.link_id(&l.name).unwrap()).collect();
        for &i in &ids { for &j in &ids { for &k in &ids {
            if i == j || j == k || i == k { continue; }
            let lhs = table.twist_between(i, k);
            let rhs = table.twist_between(i, j) + table.twist_between(j, k);
            prop_assert!((lhs - rhs).magnitude(1.0) < 1e-12 * chain_scale, "{i:?} {j:?} {k:?}: chain scale {chain_scale:e}");
        }}}
        // Each joint's relative twist is a combination of its own screws (Klein-orthogonal
        // to every screw reciprocal to them): check by least squares residual.
        for (j, joint) in mech.joints().iter().enumerate() {
            let t = table.twist_between(joint.links[0], joint.links[1]);
            let screws = ws.joint_screws(&mech, JointId(j));
            let rates: Vec<Real> = joint.freedoms().map(|c| ws.rates()[c]).collect();
            let mut rebuilt = Twist::ZERO;
            for (s, r) in screws.iter().zip(&rates) { rebuilt += *s * *r; }
            prop_assert!((rebuilt - t).magnitude(1.0) < 1e-12 * chain_scale, "joint {j}: chain scale {chain_scale:e}");
        }
    }
}
