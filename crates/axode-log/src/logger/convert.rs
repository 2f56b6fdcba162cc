//! An [`AxisFrame`] as the ROS 2 messages the node publishes: the axis array
//! (`axode_msgs/msg/ScrewAxisArray`), the twists (`geometry_msgs/msg/TwistStamped`, one
//! per selected pair) and the markers (`visualization_msgs/msg/MarkerArray`).

use axode_msg::axode::{ScrewAxis, ScrewAxisArray};
use axode_msg::frame::{
    AxisFrame, PairRecord, MOTION_REST, MOTION_SCREW, MOTION_TRANSLATION, PAIR_FLAG_JOINT_AXIS,
};
use axode_msg::geometry::{Point, Pose, Quaternion, Twist, TwistStamped, Vector3};
use axode_msg::std::{ColorRGBA, Header, Time};
use axode_msg::visualization::{Marker, MarkerArray};
use serde::{Deserialize, Serialize};

/// Which pairs get a TwistStamped topic.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TwistPairs {
    /// None.
    None,
    /// Every link relative to the ground (link 0 of the frame).
    Ground,
    /// Every pair.
    All,
}

pub use axode_msg::name_token;

/// The frame's link name `i`, or `link<i>` when the frame lacks it.
pub fn link_name(frame: &AxisFrame, i: u16) -> String {
    frame
        .link_name(i as usize)
        .map(str::to_string)
        .unwrap_or_else(|| format!("link{i}"))
}

fn header(frame: &AxisFrame) -> Header {
    Header {
        stamp: Time {
            sec: frame.stamp.sec,
            nanosec: frame.stamp.nanosec,
        },
        frame_id: frame.frame_id().to_string(),
    }
}

fn v3(a: [f64; 3]) -> Vector3 {
    Vector3 {
        x: a[0],
        y: a[1],
        z: a[2],
    }
}

fn p3(a: [f64; 3]) -> Point {
    Point {
        x: a[0],
        y: a[1],
        z: a[2],
    }
}

/// One pair as `axode_msgs/msg/ScrewAxis` (the same content as
/// `ScrewAxis::from_pair` on the node's side: pitch 0 and point 0 for a translation).
pub fn screw_axis(frame: &AxisFrame, rec: &PairRecord) -> ScrewAxis {
    let has_axis = rec.motion != MOTION_REST || rec.flags & PAIR_FLAG_JOINT_AXIS != 0;
    let finite = rec.pitch.is_finite();
    ScrewAxis {
        a: link_name(frame, rec.a),
        b: link_name(frame, rec.b),
        motion: rec.motion,
        axis_class: rec.class,
        has_axis,
        direction: v3(rec.direction),
        point: p3(rec.point),
        pitch: if finite { rec.pitch } else { 0.0 },
        rate: rec.rate,
        twist: rec.twist().into(),
    }
}

/// The whole frame as `axode_msgs/msg/ScrewAxisArray`; `mechanism` is its name (the
/// frame carries only the hash; the logger writes `hash:0x...` when it has no name).
pub fn axis_array(frame: &AxisFrame, mechanism: &str) -> ScrewAxisArray {
    ScrewAxisArray {
        header: header(frame),
        mechanism: mechanism.to_string(),
        mobility: frame.mobility as u32,
        unit_rate: frame.flags & axode_msg::frame::FRAME_FLAG_UNIT_RATE != 0,
        axes: frame.pairs().iter().map(|r| screw_axis(frame, r)).collect(),
    }
}

/// The selected pairs' twists, each with its topic suffix `twist/<a>/<b>`.
pub fn twists(frame: &AxisFrame, which: TwistPairs) -> Vec<(String, TwistStamped)> {
    let h = header(frame);
    frame
        .pairs()
        .iter()
        .filter(|r| match which {
            TwistPairs::None => false,
            TwistPairs::Ground => r.a == 0,
            TwistPairs::All => true,
        })
        .map(|r| {
            let topic = format!(
                "twist/{}/{}",
                name_token(&link_name(frame, r.a)),
                name_token(&link_name(frame, r.b))
            );
            let t: Twist = r.twist().into();
            (
                topic,
                TwistStamped {
                    header: h.clone(),
                    twist: t,
                },
            )
        })
        .collect()
}

/// Colour by pitch: red for rotations (pitch 0), blue for screws, green for translations.
fn colour(rec: &PairRecord) -> ColorRGBA {
    match rec.motion {
        MOTION_TRANSLATION => ColorRGBA {
            r: 0.1,
            g: 0.8,
            b: 0.2,
            a: 1.0,
        },
        MOTION_SCREW if rec.pitch.abs() > 1e-9 => ColorRGBA {
            r: 0.2,
            g: 0.3,
            b: 1.0,
            a: 1.0,
        },
        _ => ColorRGBA {
            r: 1.0,
            g: 0.2,
            b: 0.1,
            a: 1.0,
        },
    }
}

/// Markers of a frame: per pair with an axis, a finite arrow of `length` along the
/// axis centred on its foot point (a translation: from the origin along its direction)
/// in namespace `axes`, and a label `a/b h=...` in namespace `labels`; ids are the pair
/// indices, so (ns, id) never repeats. Every number is finite.
///
/// The node's own marker builder (issue 5) places the axes near the links; this is the
/// logger's self-contained rendering for bags recorded from frames.
pub fn markers(frame: &AxisFrame, length: f64) -> MarkerArray {
    let h = header(frame);
    let mut out = Vec::with_capacity(2 * frame.pairs().len());
    let identity = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };
    for (k, rec) in frame.pairs().iter().enumerate() {
        let has_axis = rec.motion != MOTION_REST || rec.flags & PAIR_FLAG_JOINT_AXIS != 0;
        let finite = |a: [f64; 3]| a.iter().all(|x| x.is_finite());
        if !has_axis || !finite(rec.direction) || !finite(rec.point) {
            continue;
        }
        let d = rec.direction;
        let (start, end) = if rec.pitch.is_finite() {
            let c = rec.point;
            (
                [
                    c[0] - 0.5 * length * d[0],
                    c[1] - 0.5 * length * d[1],
                    c[2] - 0.5 * length * d[2],
                ],
                [
                    c[0] + 0.5 * length * d[0],
                    c[1] + 0.5 * length * d[1],
                    c[2] + 0.5 * length * d[2],
                ],
            )
        } else {
            ([0.0; 3], [length * d[0], length * d[1], length * d[2]])
        };
        let name = format!("{}/{}", link_name(frame, rec.a), link_name(frame, rec.b));
        let label = if rec.pitch.is_finite() {
            format!("{name} h={:.4}", rec.pitch)
        } else {
            format!("{name} translation")
        };
        out.push(Marker {
            header: h.clone(),
            ns: "axes".into(),
            id: k as i32,
            type_: Marker::ARROW,
            action: Marker::ADD,
            pose: Pose {
                orientation: identity,
                ..Default::default()
            },
            scale: Vector3 {
                x: 0.01 * length.max(1e-6),
                y: 0.02 * length.max(1e-6),
                z: 0.0,
            },
            color: colour(rec),
            points: vec![p3(start), p3(end)],
            ..Default::default()
        });
        out.push(Marker {
            header: h.clone(),
            ns: "labels".into(),
            id: k as i32,
            type_: Marker::TEXT_VIEW_FACING,
            action: Marker::ADD,
            pose: Pose {
                position: p3(end),
                orientation: identity,
            },
            scale: Vector3 {
                x: 0.0,
                y: 0.0,
                z: 0.05 * length.max(1e-6),
            },
            color: ColorRGBA {
                r: 1.0,
                g: 1.0,
                b: 1.0,
                a: 1.0,
            },
            text: label,
            ..Default::default()
        });
    }
    MarkerArray { markers: out }
}
