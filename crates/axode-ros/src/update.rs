//! One update's outputs, free of DDS: the snapshot of an instant encoded as the node's
//! messages (markers, axis array, one twist per selected pair) into buffers that are
//! reused from update to update, and handed to an [`OutputSink`] (the node's DDS
//! writers, or a test's). [`publish_update`] is the node's per-update path after the
//! analysis; `tests/no_alloc.rs` runs the same function.

use super::markers::MarkerBuilder;
use super::params::MarkerStyle;
use axode_core::analyzer::Snapshot;
use axode_msg::axode::ScrewAxisArray;
use axode_msg::cdr::Encoded;
use axode_msg::geometry::TwistStamped;
use axode_msg::std::Header;
use axode_msg::visualization::MarkerArray;
use axode_msg::Shared;
use std::time::{Duration, Instant};

/// Where an update's messages go. `*_wanted` are asked first: an output nobody
/// subscribes to is neither built nor sent (rclcpp's `get_subscription_count() > 0`).
pub trait OutputSink {
    /// Does anyone take `~/markers`?
    fn markers_wanted(&self) -> bool;
    /// Sends the encoded MarkerArray (the sink copies the bytes and drops its clone).
    fn send_markers(&mut self, cdr: &Shared<Encoded<MarkerArray>>);
    /// Does anyone take `~/axes`?
    fn axes_wanted(&self) -> bool;
    /// Sends the encoded axis array.
    fn send_axes(&mut self, cdr: &Shared<Encoded<ScrewAxisArray>>);
    /// Does anyone take the twist of the `i`-th selected pair?
    fn twist_wanted(&self, i: usize) -> bool;
    /// Sends the encoded twist of the `i`-th selected pair.
    fn send_twist(&mut self, i: usize, cdr: &Shared<Encoded<TwistStamped>>);
}

/// The buffers an update encodes into (no allocation once they have grown to the
/// instant's size; the twist buffers follow the number of selected pairs).
#[derive(Debug, Default)]
pub struct UpdateEncoder {
    /// The marker builder (its style, and what it has drawn).
    pub builder: MarkerBuilder,
    markers: Shared<Encoded<MarkerArray>>,
    axes_msg: ScrewAxisArray,
    axes: Shared<Encoded<ScrewAxisArray>>,
    twist_msg: TwistStamped,
    twists: Vec<Shared<Encoded<TwistStamped>>>,
}

/// How long the markers took in an update (for the node's exit summary).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarkerTimes {
    /// Encoding the MarkerArray.
    pub encoded: Duration,
    /// Handing it to the sink.
    pub sent: Duration,
}

impl UpdateEncoder {
    /// Markers drawn in `style`.
    pub fn new(style: MarkerStyle) -> Self {
        UpdateEncoder {
            builder: MarkerBuilder::new(style),
            ..Default::default()
        }
    }

    /// The MarkerArray bytes of the last update that drew markers.
    pub fn markers(&self) -> &Shared<Encoded<MarkerArray>> {
        &self.markers
    }
}

/// Encodes every wanted output of the instant `snap`, stamped `header`, and sends it to
/// `sink`. Returns the markers' times when markers were built.
pub fn publish_update(
    enc: &mut UpdateEncoder,
    sink: &mut impl OutputSink,
    snap: &Snapshot,
    header: &Header,
) -> Option<MarkerTimes> {
    let mut times = None;
    if sink.markers_wanted() {
        let t0 = Instant::now();
        enc.builder.encode_into(snap, header, enc.markers.reuse());
        let t1 = Instant::now();
        sink.send_markers(&enc.markers);
        times = Some(MarkerTimes {
            encoded: t1 - t0,
            sent: t1.elapsed(),
        });
    }
    if sink.axes_wanted() {
        enc.axes_msg.set_snapshot(header, snap);
        enc.axes.reuse().encode(&enc.axes_msg);
        sink.send_axes(&enc.axes);
    }
    enc.twists.resize_with(snap.pairs.len(), Default::default);
    let msg = &mut enc.twist_msg;
    msg.header.set(header.stamp, &header.frame_id);
    for (i, (p, cdr)) in snap.pairs.iter().zip(&mut enc.twists).enumerate() {
        if !sink.twist_wanted(i) {
            continue;
        }
        msg.twist = p.axis.twist.into();
        cdr.reuse().encode(msg);
        sink.send_twist(i, cdr);
    }
    times
}
