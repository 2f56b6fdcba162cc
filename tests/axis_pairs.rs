//! Only the selected pairs (issue 20 item 2): `compute_axis_pairs` fills exactly the
//! entries `compute_axis_table` gives those pairs and leaves the others alone; an
//! Analyzer computing only its selection (`set_selected_pairs_only`) publishes the same
//! snapshot as one computing every pair, and hides the table that is not filled.

use axode::analyzer::{Analyzer, PairSelection};
use axode::axis_table::{compute_axis_pairs, compute_axis_table};
use axode::generate::{Family, Generated};
use axode::mechanism::pair_index;
use axode::position::PositionSolver;
use axode::velocity::{analyse, solve_rates, solve_rates_partial};
use axode::{Input, LinkId, Workspace};

#[test]
fn selected_entries_equal_the_full_table_and_others_are_untouched() {
    for family in Family::ALL {
        let g = Generated::with_links(family, 30, 3);
        let model = axode::urdf::load_str(&g.urdf, "generated.urdf", None).unwrap();
        let mech = model.mechanism();
        let j = model.joint_id(&g.driver).unwrap();
        let input = [Input::unit(model.joints()[j].mech_joint.unwrap())];
        let solver = PositionSolver::new(&model);
        let mut ws = Workspace::new(mech);
        solver.write_screws(&model, &mut ws).unwrap();
        analyse(mech, &mut ws, None).unwrap();
        solve_rates(mech, &mut ws, &input).unwrap();
        let mut part = ws.clone();
        let full = compute_axis_table(mech, &mut ws).pairs().to_vec();
        let n = mech.links().len();
        // The ground pairs and a few others (with a repeat and one out of range).
        let mut chosen: Vec<usize> = (1..n)
            .map(|b| pair_index(n, LinkId(0), LinkId(b)))
            .collect();
        chosen.extend([
            pair_index(n, LinkId(3), LinkId(7)),
            pair_index(n, LinkId(3), LinkId(7)),
        ]);
        chosen.push(usize::MAX);
        let before = axode::axis_table::axis_table(mech, &part).pairs().to_vec();
        compute_axis_pairs(mech, &mut part, &chosen);
        let after = axode::axis_table::axis_table(mech, &part).pairs();
        for (i, p) in after.iter().enumerate() {
            if chosen.contains(&i) {
                assert_eq!(*p, full[i], "pair {i}");
            } else {
                assert_eq!(*p, before[i], "pair {i} was not asked for");
            }
        }
    }
}

#[test]
fn idle_freedoms_are_undetermined_in_the_selected_entries_as_in_the_full_table() {
    let p = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/mjcf/delta_ss.xml");
    let model = axode::urdf::load_file(&p).unwrap();
    let mech = model.mechanism();
    let solver = PositionSolver::new(&model);
    let mut ws = Workspace::new(mech);
    solver.write_screws(&model, &mut ws).unwrap();
    analyse(mech, &mut ws, None).unwrap();
    let inputs: Vec<Input> = ["arm1_hinge", "arm2_hinge", "arm3_hinge"]
        .iter()
        .map(|a| {
            Input::unit(
                model.joints()[model.joint_id(a).unwrap()]
                    .mech_joint
                    .unwrap(),
            )
        })
        .collect();
    let r = solve_rates_partial(mech, &mut ws, &inputs).unwrap();
    assert_eq!(r.free, 6);
    let mut part = ws.clone();
    let full = compute_axis_table(mech, &mut ws).pairs().to_vec();
    assert!(full.iter().any(|p| !p.determined) && full.iter().any(|p| p.determined));
    let every: Vec<usize> = (0..full.len()).rev().collect();
    compute_axis_pairs(mech, &mut part, &every);
    assert_eq!(
        axode::axis_table::axis_table(mech, &part).pairs(),
        &full[..]
    );
}

#[test]
fn an_analyzer_computing_only_its_selection_publishes_the_same_snapshot() {
    for family in Family::ALL {
        let g = Generated::with_links(family, 40, 3);
        let model = axode::urdf::load_str(&g.urdf, "generated.urdf", None).unwrap();
        let names: Vec<String> = model
            .mechanism()
            .links()
            .iter()
            .map(|l| l.name.clone())
            .collect();
        let list = PairSelection::Explicit(vec![
            (names[2].clone(), names[5].clone()),
            (names[9].clone(), names[1].clone()),
        ]);
        for selection in [PairSelection::Ground, list] {
            let mut full = Analyzer::new(model.clone(), "", &selection).unwrap();
            let mut part = Analyzer::new(model.clone(), "", &selection).unwrap();
            part.set_selected_pairs_only(true);
            for q in [0.0, 0.01, -0.02] {
                full.ingest(&[g.driver.as_str()], &[q], &[]).unwrap();
                part.ingest(&[g.driver.as_str()], &[q], &[]).unwrap();
                let a = full.compute().unwrap().clone();
                let b = part.compute().unwrap().clone();
                assert_eq!(a.pairs, b.pairs, "{} {selection:?} at {q}", family.name());
                assert_eq!(a.planar, b.planar);
                // Decided from the link twists as the table decides it.
                let table_planar = axode::analyzer::planar(&full.table().unwrap(), a.length);
                assert_eq!(a.planar, table_planar, "{} at {q}", family.name());
                assert_eq!(a.joint_rates, b.joint_rates);
                assert!(full.table().is_some());
                assert!(part.table().is_none(), "a partial table is not shown");
                assert_eq!(part.pairs_in_base().count(), 0);
            }
            // The planar family is planar, the spatial one not: both decided alike.
            assert_eq!(
                full.snapshot().unwrap().planar,
                family == Family::ScissorLift
            );
            // A new selection is filled at once from the solved motion.
            full.reselect("", &PairSelection::All).unwrap();
            part.reselect("", &PairSelection::Ground).unwrap();
            let all = full.snapshot().unwrap();
            for p in &part.snapshot().unwrap().pairs {
                let q = all
                    .pairs
                    .iter()
                    .find(|s| s.pair.a == p.pair.a && s.pair.b == p.pair.b);
                assert_eq!(q.map(|s| s.axis), Some(p.axis));
            }
        }
    }
}
