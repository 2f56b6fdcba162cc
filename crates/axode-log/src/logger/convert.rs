//! An [`AxisFrame`] as the ROS 2 messages the node publishes: the axis array
//! (`axode_msgs/msg/ScrewAxisArray`), the twists (`geometry_msgs/msg/TwistStamped`, one
//! per selected pair) and the markers (`visualization_msgs/msg/MarkerArray`).
//!
//! Nothing here converts on its own: the frame is read back as the node's
//! [`Snapshot`] ([`AxisFrame::snapshot_into`]) and the node's converters make the
//! messages from it: [`ScrewAxisArray::set_snapshot`] (each axis by
//! [`ScrewAxis::set_motion`]), the pair's `PairAxis::twist`, and the node's
//! [`MarkerBuilder`]. So a bag shows what the node's `~/axes`, `~/twist/<a>/<b>` and
//! `~/markers` showed.
//!
//! Which pairs: a frame holds every link pair of the mechanism, `(a, b)` with `a < b`
//! in link order, whatever the node selected for its DDS topics (its `pairs` parameter
//! is not in the frame). The axis array holds all of them; the twists and the markers
//! are those of the pairs the logger's configuration selects ([`TwistPairs`]: `twists`
//! and `marker_pairs` in `config/logger.yaml`), the markers drawn in the configured
//! style (`marker:`, by default the node's default [`MarkerStyle`]). A pair drawn by
//! both has the same markers in the bag as on the node's `~/markers` (same style); with
//! the same selection (e.g. `all` or `ground` on both, the node's `base_frame` the URDF
//! root and every link with geometry) the arrays are equal.

use axode_core::analyzer::Snapshot;
use axode_msg::axode::{ScrewAxis, ScrewAxisArray};
use axode_msg::frame::{AxisFrame, PairRecord};
use axode_msg::geometry::TwistStamped;
use axode_msg::markers::{MarkerBuilder, MarkerStyle};
use axode_msg::std::{Header, Time};
use axode_msg::visualization::MarkerArray;
use serde::{Deserialize, Serialize};

/// Which pairs of a frame get a TwistStamped topic, or are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TwistPairs {
    /// None.
    None,
    /// Every link relative to the ground: the pairs `(0, b)` (link 0 of the frame, the
    /// mechanism's ground; of a URDF the root's body, as the node's `pairs: ground` with
    /// `base_frame` the root).
    Ground,
    /// Every pair of the frame.
    All,
}

impl TwistPairs {
    /// Is the pair of `rec` selected?
    pub fn selects(self, rec: &PairRecord) -> bool {
        match self {
            TwistPairs::None => false,
            TwistPairs::Ground => rec.a == 0,
            TwistPairs::All => true,
        }
    }
}

pub use axode_msg::name_token;

/// The frame's link name `i`, or `link<i>` when the frame lacks it.
pub fn link_name(frame: &AxisFrame, i: u16) -> String {
    let mut s = String::new();
    frame.write_link_name(i as usize, &mut s);
    s
}

/// The header of every message of a frame: its stamp, its base frame.
pub fn header(frame: &AxisFrame) -> Header {
    Header {
        stamp: Time {
            sec: frame.stamp.sec,
            nanosec: frame.stamp.nanosec,
        },
        frame_id: frame.frame_id().to_string(),
    }
}

/// The frame as a [`Snapshot`] of the pairs `which` selects
/// ([`AxisFrame::snapshot_into`]).
pub fn snapshot(frame: &AxisFrame, which: TwistPairs) -> Snapshot {
    frame.snapshot(|r| which.selects(r))
}

/// One pair as `axode_msgs/msg/ScrewAxis`: [`ScrewAxis::set_motion`] of the record's
/// [`PairAxis`](axode_core::axis_table::PairAxis), the frame's link names and the
/// record's class, as the node's `ScrewAxis::set_pair`.
pub fn screw_axis(frame: &AxisFrame, rec: &PairRecord) -> ScrewAxis {
    let mut m = ScrewAxis::default();
    m.set_motion(&rec.pair_axis());
    frame.write_link_name(rec.a as usize, &mut m.a);
    frame.write_link_name(rec.b as usize, &mut m.b);
    m.axis_class = ScrewAxis::class_code(rec.axis_class());
    m
}

/// The whole frame as `axode_msgs/msg/ScrewAxisArray` ([`ScrewAxisArray::set_snapshot`]
/// of every pair); `mechanism` is its name (the logger writes `hash:0x...` when the
/// frame has none).
pub fn axis_array(frame: &AxisFrame, mechanism: &str) -> ScrewAxisArray {
    let mut snap = snapshot(frame, TwistPairs::All);
    snap.mechanism = mechanism.to_string();
    ScrewAxisArray::from_snapshot(&header(frame), &snap)
}

/// The selected pairs' twists (each the pair's `PairAxis::twist`, as the node's
/// `~/twist/<a>/<b>`), each with its topic suffix `twist/<a>/<b>`.
pub fn twists(frame: &AxisFrame, which: TwistPairs) -> Vec<(String, TwistStamped)> {
    let h = header(frame);
    snapshot(frame, which)
        .pairs
        .iter()
        .map(|p| {
            let topic = format!(
                "twist/{}/{}",
                name_token(&p.pair.a_name),
                name_token(&p.pair.b_name)
            );
            (
                topic,
                TwistStamped {
                    header: h.clone(),
                    twist: p.axis.twist.into(),
                },
            )
        })
        .collect()
}

/// The logger's markers: the node's [`MarkerBuilder`] drawing the pairs it selects of
/// each frame. It remembers what the previous array drew, as the node's does, so a
/// marker no longer drawn is deleted in the bag as it was live.
#[derive(Debug)]
pub struct FrameMarkers {
    builder: MarkerBuilder,
    pairs: TwistPairs,
    snap: Snapshot,
}

impl FrameMarkers {
    /// Draws the pairs `pairs` selects, in `style`.
    pub fn new(style: MarkerStyle, pairs: TwistPairs) -> Self {
        FrameMarkers {
            builder: MarkerBuilder::new(style),
            pairs,
            snap: Snapshot::default(),
        }
    }

    /// The MarkerArray of `frame` ([`MarkerBuilder::build`] of its Snapshot), stamped and
    /// framed as the frame.
    pub fn build(&mut self, frame: &AxisFrame) -> MarkerArray {
        let pairs = self.pairs;
        frame.snapshot_into(&mut self.snap, |r| pairs.selects(r));
        self.builder.build(&self.snap, &header(frame))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logger::{Config, LoggerConfig};

    #[test]
    fn the_shipped_config_draws_every_pair_in_the_nodes_default_style() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/logger.yaml");
        let c = Config::load(std::path::Path::new(path)).unwrap();
        assert_eq!(c.logger.marker, MarkerStyle::default());
        assert_eq!(c.logger.marker_pairs, TwistPairs::All);
        assert_eq!(c.logger.twists, TwistPairs::Ground);
        let d = LoggerConfig::default();
        assert_eq!(
            (d.marker, d.marker_pairs),
            (c.logger.marker, c.logger.marker_pairs)
        );
        // A partial style keeps the node's defaults for the rest; unknown keys are named.
        let c: LoggerConfig =
            serde_yaml::from_str("marker_pairs: ground\nmarker: {labels: false}\n").unwrap();
        assert_eq!(c.marker_pairs, TwistPairs::Ground);
        assert_eq!(
            c.marker,
            MarkerStyle {
                labels: false,
                ..MarkerStyle::default()
            }
        );
        let e = serde_yaml::from_str::<LoggerConfig>("marker_axis_length: 0.5\n").unwrap_err();
        assert!(e.to_string().contains("marker_axis_length"), "{e}");
        let e = serde_yaml::from_str::<LoggerConfig>("marker: {width: 1}\n").unwrap_err();
        assert!(e.to_string().contains("width"), "{e}");
    }

    #[test]
    fn selections_pick_the_frames_pairs() {
        let rec = |a, b| PairRecord {
            a,
            b,
            ..Default::default()
        };
        let (g, o) = (rec(0, 3), rec(1, 3));
        assert!(TwistPairs::All.selects(&g) && TwistPairs::All.selects(&o));
        assert!(TwistPairs::Ground.selects(&g) && !TwistPairs::Ground.selects(&o));
        assert!(!TwistPairs::None.selects(&g) && !TwistPairs::None.selects(&o));
    }
}
