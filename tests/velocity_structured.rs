//! The structured velocity analysis (banded QR, `VelocityMethod::Structured`) against the
//! dense pivoted QR it replaces (`VelocityMethod::Dense`, the reference): same mobility
//! and rank, same rates for given inputs, same least-norm motion, same span of the free
//! directions (idle freedoms), same axis table, to 1e-9 relative; and the dense fallback
//! taken where the rank decision is not clear (a nearly flattened four-bar).
//!
//! Models: the generated families at 50 and 200 links at several driver angles, with and
//! without perturbed screws; every thesis fixture; random chains of loops with random
//! screws; the RSSR and the delta robot with S-S rods (idle spins); four-bars at and near
//! singular instants.

mod common;

use axode::analyzer::{Analyzer, PairSelection, Tolerances};
use axode::axis_table::compute_axis_table;
use axode::fixture::Fixture;
use axode::generate::{Family, Generated};
use axode::kinematics::KinematicModel;
use axode::math::{vec3, Real, Vec3};
use axode::position::PositionSolver;
use axode::velocity::{
    analyse, solve_rates_normalized, solve_rates_partial, Input, VelocityMethod, VelocityPath,
};
use axode::{JointId, JointKind, LinkId, Mechanism, MechanismBuilder, Twist, Workspace};
use nalgebra::DMatrix;

const REL: Real = 1e-9;

/// Copies of `ws` set to the dense and the structured method.
fn both(ws: &Workspace) -> (Workspace, Workspace) {
    let mut d = ws.clone();
    d.set_velocity_method(VelocityMethod::Dense);
    let mut s = ws.clone();
    s.set_velocity_method(VelocityMethod::Structured);
    (d, s)
}

fn max_abs(v: impl IntoIterator<Item = Real>) -> Real {
    v.into_iter().fold(0.0, |a, x| a.max(x.abs()))
}

/// A twist as six dimensionless numbers: `(w L, v at the centre)`.
fn parts(t: &Twist, centre: Vec3, length: Real) -> [Real; 6] {
    let w = t.w * length;
    let v = t.velocity_at(centre);
    [w.x, w.y, w.z, v.x, v.y, v.z]
}

/// Orthogonal projector on the column space of `m` (numerical rank by 1e-9 relative).
fn projector(m: &DMatrix<Real>) -> DMatrix<Real> {
    let svd = m.clone().svd(true, false);
    let u = svd.u.unwrap();
    let big = svd.singular_values.max();
    let mut p = DMatrix::zeros(m.nrows(), m.nrows());
    for (k, &s) in svd.singular_values.iter().enumerate() {
        if s > 1e-9 * big {
            let c = u.column(k);
            p += c * c.transpose();
        }
    }
    p
}

/// The free directions of a solve as link twists (6 n x free).
fn free_matrix(mech: &Mechanism, ws: &Workspace) -> DMatrix<Real> {
    let n = mech.links().len();
    let (c, l) = (ws.analysis().centre, ws.analysis().length);
    DMatrix::from_fn(6 * n, ws.free_directions(), |r, d| {
        parts(&ws.free_twist_of(d, LinkId(r / 6)), c, l)[r % 6]
    })
}

/// What one comparison saw.
#[derive(Debug, PartialEq)]
struct Seen {
    path: VelocityPath,
    mobility: usize,
    free: usize,
}

/// Analyses `ws` both ways, solves `inputs` (lenient form) and checks every output the
/// consumers read. `normalized`: solve the null-space motion instead (mobility 1).
fn compare(mech: &Mechanism, ws: &Workspace, inputs: &[Input], normalized: bool) -> Seen {
    let (mut d, mut s) = both(ws);
    let ad = analyse(mech, &mut d, None).unwrap();
    let as_ = analyse(mech, &mut s, None).unwrap();
    assert_eq!(d.velocity_path(), VelocityPath::Dense);
    assert_eq!(
        (ad.mobility, ad.rank, ad.equations, ad.freedoms),
        (as_.mobility, as_.rank, as_.equations, as_.freedoms),
        "{}: dense {ad:?} structured {as_:?}",
        mech.name()
    );
    assert_eq!((ad.centre, ad.length), (as_.centre, as_.length));
    let path = s.velocity_path();
    let seen = |free| Seen {
        path,
        mobility: ad.mobility,
        free,
    };
    if ad.mobility == 0 {
        return seen(0);
    }
    let free = if normalized {
        solve_rates_normalized(mech, &mut d).unwrap();
        solve_rates_normalized(mech, &mut s).unwrap();
        0
    } else {
        let rd = solve_rates_partial(mech, &mut d, inputs).unwrap();
        let rs = solve_rates_partial(mech, &mut s, inputs).unwrap();
        assert_eq!(rd.free, rs.free, "{}: free directions", mech.name());
        assert!(
            (rd.residual - rs.residual).abs() <= 1e-9 * rd.residual.max(1.0),
            "{rd:?} {rs:?}"
        );
        rd.free
    };
    // Joint rates (the least-norm motion when free > 0).
    let big = max_abs(d.rates().iter().copied());
    let diff = max_abs(d.rates().iter().zip(s.rates()).map(|(a, b)| a - b));
    assert!(
        diff <= REL * big.max(Real::MIN_POSITIVE) || (big == 0.0 && diff == 0.0),
        "{}: rates differ by {diff:e} (largest {big:e})",
        mech.name()
    );
    // Link twists.
    let (c, l) = (ad.centre, ad.length);
    let n = mech.links().len();
    let tw = |ws: &Workspace, k: usize| parts(&ws.twist_of(LinkId(k)), c, l);
    let big = max_abs((0..n).flat_map(|k| tw(&d, k)));
    for k in 0..n {
        let (a, b) = (tw(&d, k), tw(&s, k));
        for (x, y) in a.iter().zip(&b) {
            assert!(
                (x - y).abs() <= REL * big.max(1e-300),
                "{} link {k}: {a:?} vs {b:?}",
                mech.name()
            );
        }
    }
    // Span of the free directions.
    if free > 0 {
        let (pd, ps) = (
            projector(&free_matrix(mech, &d)),
            projector(&free_matrix(mech, &s)),
        );
        let e = (&pd - &ps).abs().max();
        assert!(e <= REL, "{}: free spans differ by {e:e}", mech.name());
    }
    // The axis table.
    let td = compute_axis_table(mech, &mut d).pairs().to_vec();
    let ts = compute_axis_table(mech, &mut s).pairs().to_vec();
    let big = max_abs(td.iter().flat_map(|p| parts(&p.twist, c, l)));
    for (a, b) in td.iter().zip(&ts) {
        assert_eq!((a.a, a.b, a.determined), (b.a, b.b, b.determined));
        assert_eq!(a.motion(), b.motion(), "{:?}/{:?}", a.a, a.b);
        assert_eq!(a.primary, b.primary);
        let (x, y) = (parts(&a.twist, c, l), parts(&b.twist, c, l));
        for (u, v) in x.iter().zip(&y) {
            assert!((u - v).abs() <= REL * big.max(1e-300));
        }
    }
    seen(free)
}

/// A generated model closed at the driver angle `q`, its workspace with the screws set
/// and the driver as a unit input.
fn generated(family: Family, links: usize, q: Real) -> (KinematicModel, Workspace, Input) {
    let g = Generated::with_links(family, links, 3);
    let model = axode::urdf::load_str(&g.urdf, "generated.urdf", None).unwrap();
    let j = model.joint_id(&g.driver).unwrap();
    let mut solver = PositionSolver::new(&model);
    let report = solver
        .solve(&model, &[(model.joints()[j].first_coord, q)])
        .unwrap();
    assert!(report.residual < 1e-9, "{report:?}");
    let mut ws = Workspace::new(model.mechanism());
    solver.write_screws(&model, &mut ws).unwrap();
    let input = Input::unit(model.joints()[j].mech_joint.unwrap());
    (model, ws, input)
}

/// Deterministic pseudo-random numbers in [-0.5, 0.5).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> Real {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as Real / (1u64 << 53) as Real - 0.5
    }
    fn vec(&mut self) -> Vec3 {
        vec3(self.next(), self.next(), self.next())
    }
}

/// Every joint screw of `ws` moved by a random amount of relative size `eps`.
fn perturbed(mech: &Mechanism, ws: &Workspace, eps: Real, rng: &mut Rng) -> Workspace {
    let mut out = ws.clone();
    for j in 0..mech.joints().len() {
        let screws: Vec<Twist> = ws
            .joint_screws(mech, JointId(j))
            .iter()
            .map(|s| {
                let size = s.w.norm().max(s.v.norm());
                Twist::new(s.w + rng.vec() * eps * size, s.v + rng.vec() * eps * size)
            })
            .collect();
        out.set_joint_screws(mech, JointId(j), &screws).unwrap();
    }
    out
}

#[test]
fn generated_models_at_50_and_200_links_agree_with_the_dense_path() {
    for family in Family::ALL {
        for links in [50, 200] {
            for q in [-0.04, 0.0, 0.03] {
                let (model, ws, input) = generated(family, links, q);
                let mech = model.mechanism();
                // Driven: one determined motion.
                let seen = compare(mech, &ws, &[input], false);
                assert_eq!(
                    seen,
                    Seen {
                        path: VelocityPath::Structured,
                        mobility: 1,
                        free: 0
                    },
                    "{} {links} at {q}",
                    family.name()
                );
                // No input: the whole null space is free (its span compared).
                let seen = compare(mech, &ws, &[], false);
                assert_eq!((seen.path, seen.free), (VelocityPath::Structured, 1));
            }
        }
    }
}

#[test]
fn perturbed_generated_models_agree_with_the_dense_path() {
    // Out-of-plane perturbations change the rank of the planar family (its redundant
    // rows become independent); both paths must decide it alike.
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut structured = 0;
    for family in Family::ALL {
        for links in [50, 200] {
            let (model, ws, input) = generated(family, links, 0.02);
            let mech = model.mechanism();
            for eps in [1e-6, 1e-3] {
                let p = perturbed(mech, &ws, eps, &mut rng);
                let seen = compare(mech, &p, &[input], false);
                structured += usize::from(seen.path == VelocityPath::Structured);
                compare(mech, &p, &[], false);
            }
        }
    }
    assert!(
        structured >= 4,
        "the structured path was taken {structured} times"
    );
}

#[test]
fn the_analyzer_takes_the_same_drivers_and_reports_the_same_pairs_at_100_links() {
    for family in Family::ALL {
        let g = Generated::with_links(family, 100, 3);
        let model = axode::urdf::load_str(&g.urdf, "generated.urdf", None).unwrap();
        let mut runs = Vec::new();
        for method in [VelocityMethod::Dense, VelocityMethod::Auto] {
            let mut an = Analyzer::new(model.clone(), "", &PairSelection::All).unwrap();
            an.set_velocity_method(method);
            let mut snaps = Vec::new();
            for q in [0.0, 0.02] {
                an.ingest(&[g.driver.as_str()], &[q], &[]).unwrap();
                snaps.push(an.compute().unwrap().clone());
            }
            let path = an.workspace().velocity_path();
            if method == VelocityMethod::Dense {
                assert_eq!(path, VelocityPath::Dense);
            } else if family == Family::SpatialChain {
                // (The scissor lift's smallest singular value at 100 links is near the
                // Analyzer's rank threshold: there the fallback may decide.)
                assert_eq!(path, VelocityPath::Structured);
            }
            runs.push(snaps);
        }
        for (d, s) in runs[0].iter().zip(&runs[1]) {
            assert_eq!(d.drivers, s.drivers);
            assert_eq!(d.mobility, s.mobility);
            assert_eq!(d.free_directions, s.free_directions);
            let big = max_abs(d.joint_rates.iter().copied());
            let diff = max_abs(d.joint_rates.iter().zip(&s.joint_rates).map(|(a, b)| a - b));
            assert!(diff <= REL * big, "{diff:e} {big:e}");
            assert_eq!(d.pairs.len(), s.pairs.len());
            for (a, b) in d.pairs.iter().zip(&s.pairs) {
                assert_eq!(a.class, b.class);
                assert_eq!(a.axis.motion(), b.axis.motion());
                let (x, y) = (a.axis.twist, b.axis.twist);
                let e = (x.w - y.w).norm() * d.length + (x.v - y.v).norm();
                let size = x.w.norm() * d.length + x.v.norm();
                assert!(e <= 1e-8 * size.max(1e-12), "{e:e} {size:e}");
            }
        }
    }
}

#[test]
fn every_fixture_agrees_with_the_dense_path() {
    let mut structured = 0;
    let files = common::fixture_files();
    for f in &files {
        let fx = Fixture::load(f).unwrap();
        let inst = fx.instantiate().unwrap();
        let inputs: Vec<Input> = inst
            .driver
            .map(|(j, rate)| Input {
                joint: j,
                freedom: 0,
                rate,
            })
            .into_iter()
            .collect();
        let seen = compare(&inst.mechanism, &inst.workspace, &inputs, false);
        structured += usize::from(seen.path == VelocityPath::Structured);
    }
    assert!(
        structured * 2 >= files.len(),
        "structured on {structured} of {} fixtures",
        files.len()
    );
}

/// A chain of `loops` loops of random joints with random screws: loop k closes links
/// 3k, 3k+1, 3k+2, 3k+3 (joints of the chain shared with the next loop).
fn random_chain(loops: usize, rng: &mut Rng) -> (Mechanism, Workspace) {
    let mut b = MechanismBuilder::new("random_chain");
    let links = 3 * loops + 1;
    for l in 0..links {
        b.link(format!("l{l}"));
    }
    let kinds = [
        JointKind::Revolute,
        JointKind::Revolute,
        JointKind::Prismatic,
        JointKind::Spherical,
        JointKind::Cylindrical,
    ];
    let mut joint = 0;
    let mut add = |b: &mut MechanismBuilder, a: usize, c: usize, rng: &mut Rng| {
        let k = kinds[((rng.next() + 0.5) * kinds.len() as Real) as usize % kinds.len()];
        b.joint(format!("j{joint}"), k, format!("l{a}"), format!("l{c}"));
        joint += 1;
    };
    add(&mut b, 0, 1, rng);
    for k in 0..loops {
        let base = 3 * k;
        add(&mut b, base + 1, base + 2, rng);
        add(&mut b, base + 2, base + 3, rng);
        add(&mut b, base + 3, base, rng);
        if k + 1 < loops {
            add(&mut b, base + 3, base + 4, rng);
        }
    }
    let mech = b.build().unwrap();
    let mut ws = Workspace::new(&mech);
    for j in 0..mech.joints().len() {
        let screws: Vec<Twist> = (0..mech.joints()[j].kind.dof())
            .map(|_| Twist::rotation_about(rng.vec().normalize(), rng.vec()))
            .collect();
        ws.set_joint_screws(&mech, JointId(j), &screws).unwrap();
    }
    (mech, ws)
}

#[test]
fn random_chains_of_loops_agree_with_the_dense_path() {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut structured = 0;
    let mut with_free = 0;
    for trial in 0..40 {
        let (mech, ws) = random_chain(2 + trial % 9, &mut rng);
        // Unit rates of the first few joints' first freedoms, as many as they come.
        let k = (trial % 4) + 1;
        let inputs: Vec<Input> = (0..k.min(mech.joints().len()))
            .map(|j| Input {
                joint: JointId(j * 2),
                freedom: 0,
                rate: 1.0 + j as Real,
            })
            .filter(|i| i.joint.0 < mech.joints().len())
            .collect();
        let seen = compare(&mech, &ws, &inputs, false);
        structured += usize::from(seen.path == VelocityPath::Structured);
        with_free += usize::from(seen.free > 0);
    }
    assert!(structured >= 30, "structured {structured} of 40");
    assert!(with_free >= 5, "free directions in {with_free} of 40");
}

/// Screws of a model file at its written pose.
fn model_at_written_pose(path: &str) -> (KinematicModel, Workspace) {
    let p = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path);
    let model = axode::urdf::load_file(&p).unwrap();
    let solver = PositionSolver::new(&model);
    let mut ws = Workspace::new(model.mechanism());
    solver.write_screws(&model, &mut ws).unwrap();
    (model, ws)
}

fn unit_inputs(model: &KinematicModel, names: &[&str]) -> Vec<Input> {
    names
        .iter()
        .map(|n| {
            Input::unit(
                model.joints()[model.joint_id(n).unwrap()]
                    .mech_joint
                    .unwrap(),
            )
        })
        .collect()
}

#[test]
fn idle_spins_of_the_rssr_and_the_delta_robot_agree_with_the_dense_path() {
    let (rssr, ws) = model_at_written_pose("urdf/rssr.urdf");
    let inputs = unit_inputs(&rssr, &["crank_joint"]);
    let seen = compare(rssr.mechanism(), &ws, &inputs, false);
    assert_eq!(
        seen,
        Seen {
            path: VelocityPath::Structured,
            mobility: 2,
            free: 1
        }
    );
    let (delta, ws) = model_at_written_pose("models/mjcf/delta_ss.xml");
    let inputs = unit_inputs(&delta, &["arm1_hinge", "arm2_hinge", "arm3_hinge"]);
    let seen = compare(delta.mechanism(), &ws, &inputs, false);
    assert_eq!(
        seen,
        Seen {
            path: VelocityPath::Structured,
            mobility: 9,
            free: 6
        }
    );
}

/// A planar four-bar whose pivots are at `pts` (ground-crank, crank-coupler,
/// coupler-rocker, rocker-ground).
fn four_bar(pts: [Vec3; 4]) -> (Mechanism, Workspace) {
    let mech = common::four_bar();
    let ws = common::planar_four_bar_at(&mech, pts, Tolerances::default().rank);
    (mech, ws)
}

#[test]
fn a_nearly_flattened_four_bar_falls_back_to_the_dense_path() {
    // All four pivots on a line is a singular instant (mobility 2); `h` off the line the
    // smallest singular value is about h: near the rank threshold (1e-5 relative) the
    // structured path cannot decide and the dense one does.
    let at = |h: Real| {
        four_bar([
            vec3(0.0, 0.0, 0.0),
            vec3(0.1, 0.0, 0.0),
            vec3(0.3, h, 0.0),
            vec3(0.4, 0.0, 0.0),
        ])
    };
    let crank = [Input::unit(JointId(0))];
    for h in [1e-5, 3e-6, 1e-6, 1e-7] {
        let (mech, ws) = at(h);
        let seen = compare(&mech, &ws, &crank, false);
        assert_eq!(seen.path, VelocityPath::DenseFallback, "h = {h}");
    }
    // Clear cases: far from the line, and exactly on it.
    let (mech, ws) = at(0.05);
    assert_eq!(
        compare(&mech, &ws, &crank, false),
        Seen {
            path: VelocityPath::Structured,
            mobility: 1,
            free: 0
        }
    );
    let (mech, ws) = at(0.0);
    let seen = compare(&mech, &ws, &crank, false);
    assert_eq!((seen.path, seen.mobility), (VelocityPath::Structured, 2));
}

#[test]
fn a_four_bar_at_its_toggle_takes_the_dense_null_space_motion() {
    // Coupler and rocker in line (C on the segment B-D): the crank's rate is zero in
    // every motion, so it cannot drive; the motion shown is the null-space motion, whose
    // sign is the dense path's.
    let (mech, ws) = four_bar([
        vec3(0.0, 0.0, 0.0),
        vec3(0.1, 0.0, 0.0),
        vec3(0.25, 0.1, 0.0),
        vec3(0.4, 0.2, 0.0),
    ]);
    let (_, mut s) = both(&ws);
    analyse(&mech, &mut s, None).unwrap();
    let r = solve_rates_partial(&mech, &mut s, &[Input::unit(JointId(0))]).unwrap();
    assert_eq!(r.free, 1, "the crank is locked at the toggle");
    let seen = compare(&mech, &ws, &[], true);
    assert_eq!(seen.mobility, 1);
}
