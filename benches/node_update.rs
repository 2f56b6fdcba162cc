//! The node's work per JointState, without DDS: ingest (validate, map names), compute
//! (warm-started position solve, velocity analysis, AxisTable), build the MarkerArray and
//! the ScrewAxisArray and serialize both to CDR as the publishers do. The
//! receive-to-published latency the node adds over a bare relay is this plus the DDS
//! writes of the larger messages (see benches/ros_latency.sh).
//!
//! Run: `cargo bench --bench node_update` (feature `ros`, on by default).

use axode::msg::cdr::Encoded;
use axode::msg::sensor::JointState;
use axode::msg::std::{Header, Time};
use axode::msg::visualization::MarkerArray;
use axode::msg::{to_cdr, Shared};
use axode::node::engine::Engine;
use axode::node::markers::MarkerBuilder;
use axode::node::params::{defaults, NodeParams};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::PathBuf;

fn bench(c: &mut Criterion) {
    let p = NodeParams::from_params(&defaults()).unwrap();
    let mut group = c.benchmark_group("node_update");
    for (file, crank, range) in [
        ("fourbar.urdf", "crank_joint", 0.5),
        ("planar_single_flyer.urdf", "J12", 0.05),
    ] {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("urdf")
            .join(file);
        let model = axode::urdf::load_file(&path).unwrap();
        let mut engine = Engine::new(model, &p.base_frame, &p.pairs).unwrap();
        let mut builder = MarkerBuilder::new(p.marker.clone());
        // Oscillate within +-range so every step is a small step on one branch.
        let mut angle = 0.0_f64;
        let mut dir = 1.0;
        let mut js = JointState {
            header: Header {
                stamp: Time { sec: 1, nanosec: 0 },
                frame_id: String::new(),
            },
            name: vec![crank.to_string()],
            position: vec![0.0],
            ..Default::default()
        };
        let mut next = move |js: &mut JointState| {
            if angle.abs() > range {
                dir = -dir;
            }
            angle += 0.01 * dir;
            js.position[0] = angle;
            js.header.stamp.nanosec = (js.header.stamp.nanosec + 1) % 1_000_000_000;
        };
        let name = file.trim_end_matches(".urdf");
        // A computed instant, whichever cases a filter selects.
        next(&mut js);
        engine.ingest(&js).unwrap();
        engine.compute().unwrap();
        group.bench_function(format!("{name}/ingest+compute"), |b| {
            b.iter(|| {
                next(&mut js);
                engine.ingest(black_box(&js)).unwrap();
                black_box(engine.compute().unwrap());
            })
        });
        let header = Header {
            stamp: js.header.stamp,
            frame_id: engine.base_frame().to_string(),
        };
        group.bench_function(format!("{name}/markers build"), |b| {
            b.iter(|| black_box(builder.build(&engine, black_box(&header))))
        });
        // As the node does it: the previous array refilled in place (no allocation).
        let mut out = MarkerArray::default();
        group.bench_function(format!("{name}/markers build_into"), |b| {
            b.iter(|| {
                builder.build_into(&engine, black_box(&header), &mut out);
                black_box(&out);
            })
        });
        let arr = builder.build(&engine, &header);
        group.bench_function(format!("{name}/markers cdr"), |b| {
            b.iter(|| black_box(to_cdr(black_box(&arr)).unwrap()))
        });
        // As the node does it: encoded directly into a kept buffer, then copied word by
        // word by the publisher's serializer.
        let mut cdr = Shared::<Encoded<MarkerArray>>::default();
        group.bench_function(format!("{name}/markers encode"), |b| {
            b.iter(|| {
                cdr.reuse().encode(black_box(&arr));
                black_box(&cdr);
            })
        });
        group.bench_function(format!("{name}/markers encode+cdr"), |b| {
            b.iter(|| {
                cdr.reuse().encode(black_box(&arr));
                black_box(to_cdr(&cdr).unwrap());
            })
        });
        // The node's path: the array's CDR bytes written straight from the drafts.
        group.bench_function(format!("{name}/markers encode_into"), |b| {
            b.iter(|| {
                builder.encode_into(&engine, black_box(&header), cdr.reuse());
                black_box(&cdr);
            })
        });
        group.bench_function(format!("{name}/markers build+cdr"), |b| {
            b.iter(|| {
                let arr = builder.build(&engine, black_box(&header));
                black_box(to_cdr(&arr).unwrap());
            })
        });
        let computed = engine.computed().unwrap();
        group.bench_function(format!("{name}/axes build+cdr"), |b| {
            b.iter(|| black_box(to_cdr(&engine.axis_array(&header, computed)).unwrap()))
        });
        group.bench_function(format!("{name}/full update"), |b| {
            b.iter(|| {
                next(&mut js);
                engine.ingest(&js).unwrap();
                let c = engine.compute().unwrap();
                builder.encode_into(&engine, &header, cdr.reuse());
                black_box(to_cdr(&cdr).unwrap());
                black_box(to_cdr(&engine.axis_array(&header, c)).unwrap());
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
