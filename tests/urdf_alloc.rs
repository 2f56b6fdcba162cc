//! A warm-started update (position solve, screws, AxisTable) does not allocate.

use axode::axis_table::compute_axis_table;
use axode::position::PositionSolver;
use axode::velocity::{analyse, solve_rates};
use axode::{Input, Workspace};

#[path = "common/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::{allocations, count_this_thread};

#[test]
fn an_update_does_not_allocate() {
    count_this_thread();
    for (file, crank) in [
        ("jansen_leg.urdf", "crank_joint"),
        ("planar_single_flyer.urdf", "J12"),
        ("spatial_rccc.urdf", "J12"),
    ] {
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("urdf")
            .join(file);
        let model = axode::urdf::load_file(&path).unwrap();
        let mech = model.mechanism();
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
        for k in 2..50 {
            n += update(&mut solver, &mut ws, 0.002 * k as f64);
        }
        let after = allocations();
        assert!(n > 0);
        assert_eq!(after - before, 0, "{file}: {} allocations", after - before);
    }
}
