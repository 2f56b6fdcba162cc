//! A warm-started update (position solve, screws, AxisTable) of the generated scalable
//! mechanisms (axode::generate) does not allocate: the position solver lays its sparse
//! normal equations out once per model, the structured velocity analysis (from
//! `STRUCTURED_MIN_FREEDOMS` on, here at 200 links) its banded QR. One test per file: the
//! counter is global.

use axode::axis_table::compute_axis_table;
use axode::position::PositionSolver;
use axode::velocity::{analyse, solve_rates, VelocityPath};
use axode::{Input, Workspace};

#[path = "common/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::{allocations, count_this_thread};

#[test]
fn an_update_of_a_generated_mechanism_does_not_allocate() {
    count_this_thread();
    use axode::generate::{Family, Generated};
    for (family, links) in Family::ALL.into_iter().flat_map(|f| [(f, 26), (f, 200)]) {
        let g = Generated::with_links(family, links, 3);
        let model = axode::urdf::load_str(&g.urdf, "generated.urdf", None).unwrap();
        let mech = model.mechanism();
        let crank = g.driver.as_str();
        let j = model.joint_id(crank).unwrap();
        let input = [Input::unit(model.joints()[j].mech_joint.unwrap())];
        let mut solver = PositionSolver::new(&model);
        let mut ws = Workspace::new(mech);
        let update = |solver: &mut PositionSolver, ws: &mut Workspace, q: f64| {
            solver.solve_named(&model, &[crank], &[q]).unwrap();
            solver.write_screws(&model, ws).unwrap();
            analyse(mech, ws, Some(1)).unwrap();
            solve_rates(mech, ws, &input).unwrap();
            compute_axis_table(mech, ws).pairs().len()
        };
        update(&mut solver, &mut ws, 0.01);
        let before = allocations();
        let mut n = 0;
        for k in 2..20 {
            n += update(&mut solver, &mut ws, 0.002 * k as f64);
        }
        let after = allocations();
        assert!(n > 0);
        if links == 200 {
            assert_eq!(ws.velocity_path(), VelocityPath::Structured);
        }
        assert_eq!(
            after - before,
            0,
            "{family:?} {links}: {} allocations",
            after - before
        );
    }
}
