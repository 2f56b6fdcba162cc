//! One update of a URDF mechanism driven by its crank, as the node does per JointState:
//! warm-started position solve after a small input step (0.01 rad), the joint screws in
//! the base frame, then the full AxisTable (velocity::analyse, solve_rates,
//! compute_axis_table). Also the position solve alone.
//!
//! Run: `cargo bench --bench position`.

use axode::axis_table::compute_axis_table;
use axode::position::PositionSolver;
use axode::velocity::{analyse, solve_rates};
use axode::{Input, Workspace};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::PathBuf;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("position");
    for (file, crank) in [
        ("jansen_leg.urdf", "crank_joint"),
        ("planar_single_flyer.urdf", "J12"),
    ] {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("urdf")
            .join(file);
        let model = axode::urdf::load_file(&path).unwrap();
        let mech = model.mechanism();
        let driver = model.joints()[model.joint_id(crank).unwrap()]
            .mech_joint
            .unwrap();
        let input = [Input::unit(driver)];
        let coord = model.joints()[model.joint_id(crank).unwrap()].first_coord;
        let mut solver = PositionSolver::new(&model);
        let mut ws = Workspace::new(mech);
        // Oscillate within +-0.05 rad (the single flyer locks at J12 = 0.117 rad from the
        // thesis instant) so every step is a small step on one branch.
        let mut angle = 0.0_f64;
        let mut dir = 1.0;
        let mut next = move || {
            if angle.abs() > 0.05 {
                dir = -dir;
            }
            angle += 0.01 * dir;
            angle
        };
        group.bench_function(format!("{} update", model.name()), |b| {
            b.iter(|| {
                let q = next();
                solver.solve(&model, &[(coord, q)]).unwrap();
                solver.write_screws(&model, &mut ws).unwrap();
                analyse(mech, &mut ws, Some(1)).unwrap();
                solve_rates(mech, &mut ws, &input).unwrap();
                black_box(compute_axis_table(mech, &mut ws).pairs()[0].twist)
            })
        });
        group.bench_function(format!("{} position only", model.name()), |b| {
            b.iter(|| {
                let q = next();
                black_box(solver.solve(&model, &[(coord, q)]).unwrap().iterations)
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
