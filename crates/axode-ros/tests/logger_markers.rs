//! One set of converters (issue 15): what the logger makes of a frame is what the node
//! published for the same instant. An analyzer computes a sequence of instants (moving, at
//! rest, moving again); each is drawn by the node's MarkerBuilder from the analyzer's
//! snapshot and, through the frame `fill_frame_from` fills, by the logger's converter;
//! the two MarkerArrays are the same bytes, instant after instant (deletions included).
//! The logger's axes and twists of the selected pairs are the node's too.
#![cfg(feature = "ipc")]

use axode_core::analyzer::{Analyzer, PairSelection};
use axode_log::logger::convert::{self, FrameMarkers, TwistPairs};
use axode_msg::axode::ScrewAxis;
use axode_msg::frame::{fill_frame_from, FrameBuf, FrameModel, FrameStamp};
use axode_msg::markers::{validate, MarkerBuilder, MarkerStyle};
use axode_msg::std::{Header, Time};
use axode_msg::visualization::Marker;

fn analyzer(urdf: &str, base: &str, pairs: &PairSelection) -> Analyzer {
    let path = format!("{}/../../urdf/{urdf}", env!("CARGO_MANIFEST_DIR"));
    let model = axode_core::urdf::load_file(std::path::Path::new(&path)).unwrap();
    Analyzer::new(model, base, pairs).unwrap()
}

/// Joint positions and measured rates of the instants: moving, at rest, moving again.
const INSTANTS: [(f64, f64); 5] = [(0.3, 1.0), (0.5, 2.0), (0.7, 0.0), (0.9, -1.5), (1.1, 0.5)];

struct Case {
    urdf: &'static str,
    base: &'static str,
    joint: &'static str,
    node: PairSelection,
    logger: TwistPairs,
    style: MarkerStyle,
}

/// Returns the marker types drawn over the instants.
fn node_and_logger_agree(c: &Case) -> Vec<i32> {
    let mut e = analyzer(c.urdf, c.base, &c.node);
    let model = FrameModel::new(e.mechanism(), e.base_frame()).unwrap();
    let n = e.mechanism().links().len();
    if c.node == PairSelection::All {
        // The node draws every pair too (every link has geometry): the same selection.
        assert_eq!(e.pairs().len(), n * (n - 1) / 2, "{}", c.urdf);
    }
    let mut node = MarkerBuilder::new(c.style.clone());
    let mut logger = FrameMarkers::new(c.style.clone(), c.logger);
    let mut frame = FrameBuf::new(model.shape());
    let mut types = Vec::new();
    for (k, &(q, rate)) in INSTANTS.iter().enumerate() {
        let ctx = format!("{} in `{}`, instant {k}", c.urdf, c.base);
        e.ingest(&[c.joint], &[q], &[rate]).unwrap();
        e.compute().unwrap();
        let stamp = FrameStamp {
            sec: 10 + k as i32,
            nanosec: 7,
        };
        fill_frame_from(&e, &model, stamp, &mut frame).unwrap();
        let header = Header {
            stamp: Time {
                sec: stamp.sec,
                nanosec: stamp.nanosec,
            },
            frame_id: e.base_frame().to_string(),
        };
        let snap = e.snapshot().unwrap();

        // Markers: equal, and the same CDR bytes (every double bit for bit).
        let live = node.build(snap, &header);
        let bag = logger.build(&frame);
        validate(&live).unwrap();
        assert!(
            live.markers.iter().any(|m| m.action == Marker::ADD),
            "{ctx}: nothing drawn"
        );
        assert_eq!(bag.markers.len(), live.markers.len(), "{ctx}: marker count");
        for (b, l) in bag.markers.iter().zip(&live.markers) {
            assert!(
                b == l,
                "{ctx}: ({}, {}):\n bag  {b:?}\n live {l:?}",
                l.ns,
                l.id
            );
        }
        assert_eq!(bag, live, "{ctx}");
        assert_eq!(
            axode_msg::to_cdr(&bag).unwrap(),
            axode_msg::to_cdr(&live).unwrap(),
            "{ctx}"
        );
        types.extend(live.markers.iter().map(|m| match m.action {
            Marker::ADD => m.type_,
            _ => -1, // a deletion
        }));

        // Axes: every selected pair as the node's ~/axes entry (the twist is rebuilt
        // from the record: equal up to rounding).
        let axes = convert::axis_array(&frame, &snap.mechanism);
        assert_eq!(axes.header, header, "{ctx}");
        assert_eq!(axes.mechanism, snap.mechanism, "{ctx}");
        assert_eq!(axes.mobility as usize, snap.mobility, "{ctx}");
        assert_eq!(axes.unit_rate, snap.unit_rate, "{ctx}");
        let twists = convert::twists(&frame, c.logger);
        assert_eq!(twists.len(), snap.pairs.len(), "{ctx}");
        let close = |a: &axode_msg::geometry::Twist, b: &axode_msg::geometry::Twist| {
            let (x, y) = (
                [
                    a.angular.x,
                    a.angular.y,
                    a.angular.z,
                    a.linear.x,
                    a.linear.y,
                    a.linear.z,
                ],
                [
                    b.angular.x,
                    b.angular.y,
                    b.angular.z,
                    b.linear.x,
                    b.linear.y,
                    b.linear.z,
                ],
            );
            let size = y.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            x.iter().zip(&y).all(|(u, v)| (u - v).abs() <= 1e-12 * size)
        };
        for (p, (topic, t)) in snap.pairs.iter().zip(&twists) {
            let mut want = ScrewAxis::default();
            want.set_pair(p);
            let got = axes
                .axes
                .iter()
                .find(|m| (m.a.as_str(), m.b.as_str()) == (want.a.as_str(), want.b.as_str()))
                .unwrap_or_else(|| panic!("{ctx}: {} not in the axes", p.pair.label()));
            assert!(close(&got.twist, &want.twist), "{ctx}: {}", p.pair.label());
            let twist = got.twist;
            assert_eq!(*got, ScrewAxis { twist, ..want }, "{ctx}");
            assert_eq!(
                *topic,
                format!(
                    "twist/{}/{}",
                    axode_msg::name_token(&p.pair.a_name),
                    axode_msg::name_token(&p.pair.b_name)
                ),
                "{ctx}"
            );
            assert_eq!(t.header, header, "{ctx}");
            assert!(close(&t.twist, &p.axis.twist.into()), "{ctx}: twist");
        }
    }
    types
}

#[test]
fn the_loggers_markers_are_the_nodes() {
    let custom = MarkerStyle {
        axis_length: 0.3,
        line_width: 0.002,
        color_by_pitch: false,
        labels: false,
        instant_centres: true,
        max_pairs: 0,
    };
    let cases = [
        // Planar: instant centres; at rest, the joints' axes and deletions.
        Case {
            urdf: "fourbar.urdf",
            base: "",
            joint: "crank_joint",
            node: PairSelection::All,
            logger: TwistPairs::All,
            style: MarkerStyle::default(),
        },
        Case {
            urdf: "fourbar.urdf",
            base: "coupler",
            joint: "crank_joint",
            node: PairSelection::All,
            logger: TwistPairs::All,
            style: custom.clone(),
        },
        Case {
            urdf: "fourbar.urdf",
            base: "",
            joint: "crank_joint",
            node: PairSelection::Ground,
            logger: TwistPairs::Ground,
            style: MarkerStyle::default(),
        },
        // Idle freedom: the RSSR's coupler pairs are undetermined (not drawn), in the
        // bag as live.
        Case {
            urdf: "rssr.urdf",
            base: "",
            joint: "crank_joint",
            // The logger's `ground` is every link of the frame, the ball's inner frames
            // included: the node names them all.
            node: PairSelection::Explicit(
                ["crank", "ball_x", "ball_y", "coupler", "rocker"]
                    .map(|b| ("ground".to_string(), b.to_string()))
                    .to_vec(),
            ),
            logger: TwistPairs::Ground,
            style: MarkerStyle::default(),
        },
        // A slider: translations drawn as arrows.
        Case {
            urdf: "slider_crank.urdf",
            base: "",
            joint: "crank_joint",
            node: PairSelection::All,
            logger: TwistPairs::All,
            style: MarkerStyle::default(),
        },
        Case {
            urdf: "slider_crank.urdf",
            base: "crank",
            joint: "crank_joint",
            node: PairSelection::All,
            logger: TwistPairs::All,
            style: custom,
        },
        // Spatial: no instant centres.
        Case {
            urdf: "spherical_fourbar.urdf",
            base: "coupler",
            joint: "crank_joint",
            node: PairSelection::All,
            logger: TwistPairs::All,
            style: MarkerStyle::default(),
        },
    ];
    let mut types = Vec::new();
    for c in &cases {
        types.extend(node_and_logger_agree(c));
    }
    // Every kind of marker was compared.
    for t in [
        Marker::LINE_LIST,
        Marker::ARROW,
        Marker::SPHERE,
        Marker::TEXT_VIEW_FACING,
        -1,
    ] {
        assert!(types.contains(&t), "no marker of type {t} was compared");
    }
}
