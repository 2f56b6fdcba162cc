//! Unit tests of the DDS-free parts of the node: the engine and the markers.

use super::engine::{Analyzer, IngestJointState, Rejected, SelectedPair};
use super::markers::{validate, MarkerBuilder};
use super::params::{defaults, MarkerStyle, NodeParams, PairSelection};
use axode_msg::axode::ScrewAxis;
use axode_msg::sensor::JointState;
use axode_msg::std::{Header, Time};
use axode_msg::visualization::Marker;

/// The `~/axes` entry of a selected pair at the last computed instant.
pub(crate) fn screw_axis(e: &Analyzer, p: &SelectedPair) -> Option<ScrewAxis> {
    let s = e.snapshot()?.pairs.iter().find(|s| s.pair == *p)?;
    let mut m = ScrewAxis::default();
    m.set_pair(s);
    Some(m)
}

fn engine(urdf: &str, pairs: PairSelection) -> Analyzer {
    let path = format!("{}/../../urdf/{urdf}", env!("CARGO_MANIFEST_DIR"));
    let model = axode_core::urdf::load_file(std::path::Path::new(&path)).unwrap();
    Analyzer::new(model, "", &pairs).unwrap()
}

fn js(names: &[&str], pos: &[f64], vel: &[f64]) -> JointState {
    JointState {
        name: names.iter().map(|s| s.to_string()).collect(),
        position: pos.to_vec(),
        velocity: vel.to_vec(),
        ..Default::default()
    }
}

fn header() -> Header {
    Header {
        stamp: Time { sec: 3, nanosec: 4 },
        frame_id: "ground".into(),
    }
}

#[test]
fn malformed_joint_states_are_rejected_whole() {
    let mut e = engine("fourbar.urdf", PairSelection::All);
    assert!(matches!(
        e.ingest_state(&js(&["crank_joint"], &[0.1, 0.2], &[])),
        Err(Rejected::PositionLength {
            names: 1,
            positions: 2
        })
    ));
    assert!(matches!(
        e.ingest_state(&js(&["crank_joint"], &[0.1], &[1.0, 2.0])),
        Err(Rejected::VelocityLength { .. })
    ));
    assert!(matches!(
        e.ingest_state(&js(&["crank_joint"], &[f64::NAN], &[])),
        Err(Rejected::NonFinite {
            what: "position",
            ..
        })
    ));
    assert!(matches!(
        e.ingest_state(&js(&["crank_joint"], &[0.1], &[f64::INFINITY])),
        Err(Rejected::NonFinite {
            what: "velocity",
            ..
        })
    ));
    assert!(matches!(
        e.ingest_state(&js(&["crank_joint", "crank_joint"], &[0.1, 0.1], &[])),
        Err(Rejected::Duplicate(_))
    ));
    // Nothing was taken in.
    assert!(e.compute().is_err());
    let ing = e
        .ingest_state(&js(&["crank_joint", "wheel"], &[0.3, 1.0], &[]))
        .unwrap();
    assert_eq!(ing.used, 1);
    assert_eq!(ing.unknown, vec!["wheel".to_string()]);
    let c = e.compute().unwrap();
    assert_eq!(c.mobility, 1);
    assert!(c.unit_rate);
}

#[test]
fn measured_rates_scale_the_twists() {
    let mut a = engine("fourbar.urdf", PairSelection::Ground);
    let mut b = engine("fourbar.urdf", PairSelection::Ground);
    a.ingest_state(&js(&["crank_joint"], &[0.7], &[])).unwrap();
    b.ingest_state(&js(&["crank_joint"], &[0.7], &[-2.5]))
        .unwrap();
    assert!(a.compute().unwrap().unit_rate);
    assert!(!b.compute().unwrap().unit_rate);
    for (pa, pb) in a.pairs().iter().zip(b.pairs()) {
        let (ta, tb) = (a.twist(pa).unwrap(), b.twist(pb).unwrap());
        assert!((ta * -2.5 - tb).w.norm() < 1e-12 && (ta * -2.5 - tb).v.norm() < 1e-12);
        let (sa, sb) = (screw_axis(&a, pa).unwrap(), screw_axis(&b, pb).unwrap());
        assert_eq!((sa.a.as_str(), sa.motion), (sb.a.as_str(), sb.motion));
        assert!((sa.pitch - sb.pitch).abs() < 1e-12);
    }
}

#[test]
fn partial_messages_keep_the_other_joints() {
    let names = ["base1", "base2", "base3"];
    let mut e = engine("planar_3rrr.urdf", PairSelection::All);
    e.ingest_state(&js(&names, &[0.0, 0.0, 0.0], &[])).unwrap();
    e.compute().unwrap();
    e.ingest_state(&js(&["base2"], &[0.05], &[])).unwrap();
    let c = e.compute().unwrap();
    assert_eq!(c.mobility, 3);
    // The same as giving all three at once (from the same warm start).
    let mut f = engine("planar_3rrr.urdf", PairSelection::All);
    f.ingest_state(&js(&names, &[0.0, 0.0, 0.0], &[])).unwrap();
    f.compute().unwrap();
    f.ingest_state(&js(&names, &[0.0, 0.05, 0.0], &[])).unwrap();
    f.compute().unwrap();
    for (p, q) in e.pairs().iter().zip(f.pairs()) {
        let (t1, t2) = (e.twist(p).unwrap(), f.twist(q).unwrap());
        assert!(
            (t1 - t2).w.norm() < 1e-9 && (t1 - t2).v.norm() < 1e-9,
            "{}",
            p.label()
        );
    }
}

#[test]
fn markers_are_valid_and_translations_are_arrows() {
    let mut e = engine("slider_crank.urdf", PairSelection::All);
    e.ingest_state(&js(&["crank_joint"], &[0.4], &[])).unwrap();
    e.compute().unwrap();
    let style = NodeParams::from_params(&defaults()).unwrap().marker;
    let mut b = MarkerBuilder::new(style);
    let arr = b.build(e.snapshot().unwrap(), &header());
    validate(&arr).unwrap();
    let gs = arr
        .markers
        .iter()
        .find(|m| m.ns == "ground/slider" && m.id == 0)
        .unwrap();
    assert_eq!(gs.type_, Marker::ARROW);
    assert!(arr.markers.iter().all(|m| m.header == header()));
    // Every pair: an axis and a label; planar: a centre for each finite axis.
    let pairs = e.pairs().len();
    assert_eq!(arr.markers.iter().filter(|m| m.id == 0).count(), pairs);
    assert_eq!(arr.markers.iter().filter(|m| m.id == 2).count(), pairs);
    // Same pairs again: no deletions.
    let again = b.build(e.snapshot().unwrap(), &header());
    assert!(again.markers.iter().all(|m| m.action == Marker::ADD));
    // A model with other pairs: the old namespaces are cleared first, once each.
    let mut e2 = engine(
        "slider_crank.urdf",
        PairSelection::Explicit(vec![("ground".into(), "crank".into())]),
    );
    e2.ingest_state(&js(&["crank_joint"], &[0.4], &[])).unwrap();
    e2.compute().unwrap();
    let arr2 = b.build(e2.snapshot().unwrap(), &header());
    validate(&arr2).unwrap();
    let deleted: Vec<&str> = arr2
        .markers
        .iter()
        .filter(|m| m.action == Marker::DELETEALL)
        .map(|m| m.ns.as_str())
        .collect();
    assert_eq!(deleted.len(), pairs - 1);
    assert!(!deleted.contains(&"ground/crank"));
    let first_add = arr2
        .markers
        .iter()
        .position(|m| m.action == Marker::ADD)
        .unwrap();
    assert!(arr2.markers[first_add..]
        .iter()
        .all(|m| m.action == Marker::ADD));
    let cleared = b.clear(&header());
    assert_eq!(cleared.markers.len(), 1);
    assert_eq!(cleared.markers[0].action, Marker::DELETEALL);
}

#[test]
fn spatial_mechanism_markers_have_no_instant_centres() {
    let mut e = engine("bennett.urdf", PairSelection::All);
    let joint = e.actuated_joints()[0].clone();
    e.ingest_state(&js(&[&joint], &[0.2], &[])).unwrap();
    e.compute().unwrap();
    let mut b = MarkerBuilder::new(NodeParams::from_params(&defaults()).unwrap().marker);
    let arr = b.build(e.snapshot().unwrap(), &header());
    validate(&arr).unwrap();
    assert!(arr.markers.iter().all(|m| m.id != 1));
    assert!(arr.markers.iter().any(|m| m.text.contains("h=")));
}

#[test]
fn bad_setup_is_named() {
    let path = format!("{}/../../urdf/fourbar.urdf", env!("CARGO_MANIFEST_DIR"));
    let model = axode_core::urdf::load_file(std::path::Path::new(&path)).unwrap();
    let e = Analyzer::new(
        model.clone(),
        "",
        &PairSelection::Explicit(vec![("ground".into(), "wheel".into())]),
    )
    .unwrap_err();
    assert!(e.to_string().contains("wheel"));
    assert!(Analyzer::new(model, "nowhere", &PairSelection::All)
        .unwrap_err()
        .to_string()
        .contains("nowhere"));
}

#[test]
fn axis_classes_come_from_the_geometric_engine() {
    use axode_msg::axode::ScrewAxis;
    let mut e = engine("planar_single_flyer.urdf", PairSelection::All);
    e.ingest_state(&js(&["J12"], &[0.0], &[])).unwrap();
    e.compute().unwrap();
    let mech = e.model().mechanism();
    let id = |n: &str| mech.link_id(n).unwrap();
    // Thesis 3.3: O21 is a joint, O31 direct Kennedy, O62 only by the lambda process.
    assert_eq!(
        ScrewAxis::class_code(e.pair_class(id("l1"), id("l2"))),
        ScrewAxis::CLASS_PRIMARY
    );
    assert_eq!(
        ScrewAxis::class_code(e.pair_class(id("l1"), id("l3"))),
        ScrewAxis::CLASS_KENNEDY
    );
    assert_eq!(
        ScrewAxis::class_code(e.pair_class(id("l2"), id("l6"))),
        ScrewAxis::CLASS_INDETERMINATE
    );
}

#[test]
fn status_line_has_no_nan_when_nothing_was_computed() {
    let mut stats = super::Stats::default();
    let idle = stats.line(6, None);
    assert!(idle.contains("latency median - ms p99 - ms"), "{idle}");
    assert!(!idle.contains("NaN"), "{idle}");
    for ms in [1, 2, 3] {
        stats.record(std::time::Duration::from_millis(ms));
    }
    let busy = stats.line(6, Some(1));
    // The histogram's buckets are 1/32 of an octave: quantiles within 3.2%.
    let ms_after = |key: &str| -> f64 {
        let rest = &busy[busy.find(key).unwrap() + key.len()..];
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    assert!(
        (ms_after("latency median ") - 2.0).abs() <= 2.0 / 32.0,
        "{busy}"
    );
    assert!((ms_after("p99 ") - 3.0).abs() <= 3.0 / 32.0, "{busy}");
    assert!(busy.contains("mobility 1"), "{busy}");
    // The window is reset; the total is kept for the exit summary.
    assert!(stats.line(6, Some(1)).contains("median - ms"));
    let summary = stats.summary();
    assert!(summary.starts_with("3 updates published"), "{summary}");
    assert!(summary.contains("max 3000.0 µs"), "{summary}");
    assert!(!summary.contains("of which"), "no part timed: {summary}");
    // The parts timed, each with its own quantiles (within a bucket, 1/32 octave).
    stats.record_phase(super::Phase::Analysis, std::time::Duration::from_micros(10));
    stats.record_phase(
        super::Phase::MarkersPublished,
        std::time::Duration::from_micros(40),
    );
    let summary = stats.summary();
    let part = |key: &str| -> f64 {
        let rest = &summary[summary.find(key).unwrap() + key.len()..];
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    assert!((part("analysis ") - 10.0).abs() <= 10.0 / 32.0, "{summary}");
    assert!(
        (part("markers published ") - 40.0).abs() <= 40.0 / 32.0,
        "{summary}"
    );
    assert!(!summary.contains("markers encoded"), "{summary}");
    assert!(summary.ends_with("; 0 rejected"), "{summary}");
}

#[test]
fn markers_no_longer_drawn_are_deleted_by_id_and_new_names_get_new_namespaces() {
    let mut e = engine("fourbar.urdf", PairSelection::All);
    e.ingest_state(&js(&["crank_joint"], &[0.4], &[])).unwrap();
    e.compute().unwrap();
    let style = NodeParams::from_params(&defaults()).unwrap().marker;
    let mut b = MarkerBuilder::new(style.clone());
    let first = b.build(e.snapshot().unwrap(), &header());
    let pairs = e.pairs().len();
    assert_eq!(first.markers.iter().filter(|m| m.id == 2).count(), pairs);
    // Labels off: each namespace deletes its label (id 2) and keeps the rest.
    b.set_style(MarkerStyle {
        labels: false,
        ..style.clone()
    });
    let second = b.build(e.snapshot().unwrap(), &header());
    validate(&second).unwrap();
    let deletes: Vec<_> = second
        .markers
        .iter()
        .filter(|m| m.action == Marker::DELETE)
        .collect();
    assert_eq!(deletes.len(), pairs);
    assert!(deletes.iter().all(|m| m.id == 2));
    assert!(second.markers[..pairs]
        .iter()
        .all(|m| m.action == Marker::DELETE));
    assert!(second.markers[pairs..]
        .iter()
        .all(|m| m.action == Marker::ADD && m.id != 2));
    // Unchanged again: nothing deleted.
    let third = b.build(e.snapshot().unwrap(), &header());
    assert!(third.markers.iter().all(|m| m.action == Marker::ADD));
    // Another model whose pairs have the same link ids but other names: every old
    // namespace is cleared and the new ones are drawn under the new names.
    let mut e2 = engine("slider_crank.urdf", PairSelection::All);
    e2.ingest_state(&js(&["crank_joint"], &[0.4], &[])).unwrap();
    e2.compute().unwrap();
    let fourth = b.build(e2.snapshot().unwrap(), &header());
    validate(&fourth).unwrap();
    let labels: Vec<String> = e2.pairs().iter().map(|p| p.label()).collect();
    for m in fourth.markers.iter().filter(|m| m.action == Marker::ADD) {
        assert!(
            labels.contains(&m.ns),
            "{} is not a slider-crank pair",
            m.ns
        );
    }
    let old: Vec<String> = e.pairs().iter().map(|p| p.label()).collect();
    for m in fourth
        .markers
        .iter()
        .filter(|m| m.action == Marker::DELETEALL)
    {
        assert!(old.contains(&m.ns) && !labels.contains(&m.ns), "{}", m.ns);
    }
}

#[test]
fn arrays_refilled_in_place_or_encoded_directly_equal_fresh_ones() {
    // Three builders through the same sequence (motion, a style change that deletes
    // labels, a model change that clears namespaces): one builds new arrays, one refills
    // one array, one encodes the CDR bytes directly; every array must be the same.
    let style = NodeParams::from_params(&defaults()).unwrap().marker;
    let (mut fresh, mut reused, mut direct) = (
        MarkerBuilder::new(style.clone()),
        MarkerBuilder::new(style.clone()),
        MarkerBuilder::new(style.clone()),
    );
    let mut out = axode_msg::visualization::MarkerArray::default();
    let mut cdr = axode_msg::cdr::Encoded::default();
    let (mut deletes, mut delete_alls) = (0, 0);
    let mut e = engine("fourbar.urdf", PairSelection::All);
    let mut e2 = engine("slider_crank.urdf", PairSelection::All);
    for step in 0..8 {
        let model = if step < 6 { &mut e } else { &mut e2 };
        model
            .ingest_state(&js(&["crank_joint"], &[0.3 + 0.05 * step as f64], &[]))
            .unwrap();
        model.compute().unwrap();
        if step == 3 {
            let no_labels = MarkerStyle {
                labels: false,
                ..style.clone()
            };
            fresh.set_style(no_labels.clone());
            reused.set_style(no_labels.clone());
            direct.set_style(no_labels);
        }
        let want = fresh.build(model.snapshot().unwrap(), &header());
        reused.build_into(model.snapshot().unwrap(), &header(), &mut out);
        assert_eq!(out, want, "step {step}");
        validate(&out).unwrap();
        direct.encode_into(model.snapshot().unwrap(), &header(), &mut cdr);
        assert_eq!(
            cdr.body(),
            &axode_msg::to_cdr(&want).unwrap()[4..],
            "step {step}"
        );
        deletes += want
            .markers
            .iter()
            .filter(|m| m.action == Marker::DELETE)
            .count();
        delete_alls += want
            .markers
            .iter()
            .filter(|m| m.action == Marker::DELETEALL)
            .count();
    }
    // The sequence went through both kinds of deletion.
    assert!(deletes > 0 && delete_alls > 0, "{deletes} {delete_alls}");
}

#[test]
fn a_restamped_array_equals_one_encoded_with_the_new_stamp() {
    // The replay's path: every marker's stamp rewritten in the bytes of the last array.
    let style = NodeParams::from_params(&defaults()).unwrap().marker;
    let mut e = engine("fourbar.urdf", PairSelection::All);
    e.ingest_state(&js(&["crank_joint"], &[0.4], &[])).unwrap();
    e.compute().unwrap();
    let (mut first, mut second) = (MarkerBuilder::new(style.clone()), MarkerBuilder::new(style));
    let mut out = axode_msg::cdr::Encoded::default();
    assert!(
        !first.restamp(&mut out, Time::default()),
        "nothing encoded yet"
    );
    first.encode_into(e.snapshot().unwrap(), &header(), &mut out);
    let later = Time {
        sec: 77,
        nanosec: 999_999_999,
    };
    assert!(first.restamp(&mut out, later));
    let mut want = axode_msg::cdr::Encoded::default();
    let h = Header {
        stamp: later,
        ..header()
    };
    second.encode_into(e.snapshot().unwrap(), &h, &mut want);
    assert_eq!(out.body(), want.body());
    let arr: axode_msg::visualization::MarkerArray =
        axode_msg::from_cdr(&axode_msg::to_cdr(&out).unwrap()).unwrap();
    assert!(arr.markers.len() > 3);
    assert!(arr.markers.iter().all(|m| m.header.stamp == later));
    // Another array (here an empty one) is left alone.
    let mut other = axode_msg::cdr::Encoded::of(&axode_msg::visualization::MarkerArray::default());
    assert!(!first.restamp(&mut other, later));
}

#[test]
fn axis_arrays_refilled_in_place_equal_fresh_ones() {
    // All pairs, then fewer (the ground's), then all again, into one array.
    let mut all = engine("fourbar.urdf", PairSelection::All);
    let mut ground = engine("fourbar.urdf", PairSelection::Ground);
    let mut out = axode_msg::axode::ScrewAxisArray::default();
    for step in 0..3 {
        let e = if step == 1 { &mut ground } else { &mut all };
        e.ingest_state(&js(&["crank_joint"], &[0.2 + 0.1 * step as f64], &[]))
            .unwrap();
        let snap = e.compute().unwrap();
        out.set_snapshot(&header(), snap);
        assert_eq!(
            out,
            axode_msg::axode::ScrewAxisArray::from_snapshot(&header(), snap),
            "step {step}"
        );
        assert_eq!(out.axes.len(), e.pairs().len(), "step {step}");
    }
}

#[test]
fn keep_warm_passes_run_on_schedule_and_change_no_output() {
    use super::warm::KeepWarm;
    use axode_msg::cdr::Encoded;
    use std::time::{Duration, Instant};
    let style = NodeParams::from_params(&defaults()).unwrap().marker;
    let mut e = engine("fourbar.urdf", PairSelection::All);
    e.ingest_state(&js(&["crank_joint"], &[0.4], &[])).unwrap();
    e.compute().unwrap();
    let mut builder = MarkerBuilder::new(style.clone());
    let mut before = Encoded::default();
    builder.encode_into(e.snapshot().unwrap(), &header(), &mut before);

    let ms = Duration::from_millis(1);
    let t0 = Instant::now();
    let mut warm = KeepWarm::new(1000.0, style.clone());
    assert!(
        !warm.tick(t0 + 5 * ms, &mut e, &header()),
        "not armed before an update"
    );
    warm.arm(t0);
    assert_eq!(warm.deadline(), Some(t0 + ms));
    assert!(!warm.tick(t0 + ms / 2, &mut e, &header()));
    assert!(warm.tick(t0 + ms, &mut e, &header()));
    assert!(!warm.tick(t0 + ms + ms / 2, &mut e, &header()));
    assert!(warm.tick(t0 + 2 * ms, &mut e, &header()));
    assert_eq!(warm.passes(), 2);

    // The instant is the same: the node's next array is the same, bit for bit.
    let mut after = Encoded::default();
    builder.encode_into(e.snapshot().unwrap(), &header(), &mut after);
    assert_eq!(after.body(), before.body());

    // A selection change owes DELETEALLs: a pass in between leaves them to the node's
    // builder (the pass has a builder of its own).
    e.reselect("", &PairSelection::Ground).unwrap();
    let mut reference = engine("fourbar.urdf", PairSelection::All);
    reference
        .ingest_state(&js(&["crank_joint"], &[0.4], &[]))
        .unwrap();
    reference.compute().unwrap();
    let mut ref_builder = MarkerBuilder::new(style.clone());
    ref_builder.encode_into(
        reference.snapshot().unwrap(),
        &header(),
        &mut Encoded::default(),
    );
    reference.reselect("", &PairSelection::Ground).unwrap();
    let mut want = Encoded::default();
    ref_builder.encode_into(reference.snapshot().unwrap(), &header(), &mut want);
    assert!(warm.tick(t0 + 3 * ms, &mut e, &header()));
    let mut got = Encoded::default();
    builder.encode_into(e.snapshot().unwrap(), &header(), &mut got);
    assert_eq!(got.body(), want.body());
    let arr: axode_msg::visualization::MarkerArray =
        axode_msg::from_cdr(&axode_msg::to_cdr(&got).unwrap()).unwrap();
    assert!(arr.markers.iter().any(|m| m.action == Marker::DELETEALL));

    // A failed (or no) update stops the passes; a rate of 0 never starts them.
    warm.disarm();
    assert_eq!(warm.deadline(), None);
    assert!(!warm.tick(t0 + 10 * ms, &mut e, &header()));
    let mut off = KeepWarm::new(0.0, style);
    off.arm(t0);
    assert_eq!(off.deadline(), None);
    assert!(!off.tick(t0 + 10 * ms, &mut e, &header()));
}
