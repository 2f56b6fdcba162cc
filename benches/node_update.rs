//! The node's work per JointState, without DDS: ingest (validate, map names), compute
//! (warm-started position solve, velocity analysis, AxisTable), build the MarkerArray and
//! the ScrewAxisArray and serialize both to CDR as the publishers do. The
//! receive-to-published latency the node adds over a bare relay is this plus the DDS
//! writes of the larger messages (see benches/ros_latency.sh).
//!
//! Run: `cargo bench --bench node_update` (feature `ros`, on by default).

use axode::msg::axode::ScrewAxisArray;
use axode::msg::cdr::Encoded;
use axode::msg::std::Header;
use axode::msg::visualization::MarkerArray;
use axode::msg::{to_cdr, Shared};
use axode::node::engine::IngestJointState;
use axode::node::markers::MarkerBuilder;
use axode::node::params::{defaults, NodeParams};
use criterion::{criterion_group, criterion_main, Criterion};

mod common;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let p = NodeParams::from_params(&defaults()).unwrap();
    let mut group = c.benchmark_group("node_update");
    for (file, crank, range) in common::MECHANISMS {
        let mut engine = common::engine(file, &p);
        let mut builder = MarkerBuilder::new(p.marker.clone());
        let mut input = common::Input::new(crank, range);
        let name = file.trim_end_matches(".urdf");
        // A computed instant, whichever cases a filter selects.
        engine.ingest_state(input.next()).unwrap();
        engine.compute().unwrap();
        group.bench_function(format!("{name}/ingest+compute"), |b| {
            b.iter(|| {
                engine.ingest_state(black_box(input.next())).unwrap();
                black_box(engine.compute().unwrap());
            })
        });
        let header = Header {
            stamp: input.last().header.stamp,
            frame_id: engine.base_frame().to_string(),
        };
        group.bench_function(format!("{name}/markers build"), |b| {
            b.iter(|| black_box(builder.build(engine.snapshot().unwrap(), black_box(&header))))
        });
        // As the node does it: the previous array refilled in place (no allocation).
        let mut out = MarkerArray::default();
        group.bench_function(format!("{name}/markers build_into"), |b| {
            b.iter(|| {
                builder.build_into(engine.snapshot().unwrap(), black_box(&header), &mut out);
                black_box(&out);
            })
        });
        let arr = builder.build(engine.snapshot().unwrap(), &header);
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
                builder.encode_into(engine.snapshot().unwrap(), black_box(&header), cdr.reuse());
                black_box(&cdr);
            })
        });
        group.bench_function(format!("{name}/markers build+cdr"), |b| {
            b.iter(|| {
                let arr = builder.build(engine.snapshot().unwrap(), black_box(&header));
                black_box(to_cdr(&arr).unwrap());
            })
        });
        group.bench_function(format!("{name}/axes build+cdr"), |b| {
            b.iter(|| {
                let snap = engine.snapshot().unwrap();
                black_box(to_cdr(&ScrewAxisArray::from_snapshot(&header, snap)).unwrap())
            })
        });
        group.bench_function(format!("{name}/full update"), |b| {
            b.iter(|| {
                engine.ingest_state(input.next()).unwrap();
                let snap = engine.compute().unwrap();
                builder.encode_into(snap, &header, cdr.reuse());
                black_box(to_cdr(&cdr).unwrap());
                black_box(to_cdr(&ScrewAxisArray::from_snapshot(&header, snap)).unwrap());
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
