//! The node's work per JointState, without DDS: ingest (validate, map names), compute
//! (warm-started position solve, velocity analysis, AxisTable), build the MarkerArray and
//! the ScrewAxisArray and serialize both to CDR as the publishers do. The
//! receive-to-published latency the node adds over a bare relay is this plus the DDS
//! writes of the larger messages (see benches/ros_latency.sh).
//!
//! Run: `cargo bench --bench node_update` (feature `ros`, on by default).
//!
//! `generated/<family>_50/node update`: the node's whole update on the 50-link
//! generated mechanisms (`axode_core::generate`, every pair selected as by default:
//! 1,225 pairs): ingest, compute, and `publish_update` of every output (markers of at
//! most `marker.max_pairs`, the axis array of every pair, `max_twist_topics` twists) into
//! a sink that copies each message as a DDS writer does (the DDS writes not included).

use axode::generate::{Family, Generated};
use axode::msg::axode::ScrewAxisArray;
use axode::msg::cdr::Encoded;
use axode::msg::geometry::TwistStamped;
use axode::msg::std::Header;
use axode::msg::visualization::MarkerArray;
use axode::msg::{to_cdr, Shared};
use axode::node::engine::{Analyzer, IngestJointState};
use axode::node::markers::MarkerBuilder;
use axode::node::params::{defaults, NodeParams};
use axode::node::update::{publish_update, OutputSink, UpdateEncoder};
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

/// Every output wanted (twists up to the node's cap); "sent" as a DDS writer does: its
/// clone copied, then dropped.
struct Sink {
    twist_cap: usize,
}
impl OutputSink for Sink {
    fn markers_wanted(&self) -> bool {
        true
    }
    fn send_markers(&mut self, cdr: &Shared<Encoded<MarkerArray>>) {
        drop(black_box(cdr.clone()));
    }
    fn axes_wanted(&self) -> bool {
        true
    }
    fn send_axes(&mut self, cdr: &Shared<Encoded<ScrewAxisArray>>) {
        drop(black_box(cdr.clone()));
    }
    fn twist_wanted(&self, i: usize) -> bool {
        i < self.twist_cap
    }
    fn send_twist(&mut self, _i: usize, cdr: &Shared<Encoded<TwistStamped>>) {
        drop(black_box(cdr.clone()));
    }
}

fn bench_generated(c: &mut Criterion) {
    let p = NodeParams::from_params(&defaults()).unwrap();
    let mut group = c.benchmark_group("node_update");
    for family in Family::ALL {
        let g = Generated::with_links(family, 50, 3);
        let model = axode::urdf::load_str(&g.urdf, "generated.urdf", None).unwrap();
        let mut engine = Analyzer::new(model, &p.base_frame, &p.pairs).unwrap();
        let mut enc = UpdateEncoder::new(p.marker.clone());
        let mut sink = Sink {
            twist_cap: p.max_twist_topics,
        };
        let mut input = common::Input::new(&g.driver, 0.05);
        // The first compute runs the geometric engine (once per model).
        engine.ingest_state(input.next()).unwrap();
        engine.compute().unwrap();
        let header = Header {
            stamp: input.last().header.stamp,
            frame_id: engine.base_frame().to_string(),
        };
        let name = format!("generated/{}_{}", family.name(), g.links);
        group.bench_function(format!("{name}/node update"), |b| {
            b.iter(|| {
                engine.ingest_state(input.next()).unwrap();
                let snap = engine.compute().unwrap();
                black_box(publish_update(&mut enc, &mut sink, snap, &header));
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(2));
    targets = bench, bench_generated
}
criterion_main!(benches);
