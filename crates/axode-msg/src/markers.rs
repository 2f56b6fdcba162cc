//! The MarkerArray of an instant: per selected pair `a/b` one namespace `a/b` with
//! - id 0: the axis, a finite segment (LINE_LIST) centred on the point of the axis
//!   nearest the two links' origins; a pure translation (axis at infinity) is drawn as an
//!   ARROW along the translation from the links' midpoint instead (a distinct style);
//! - id 1: a sphere at the instant centre (planar mechanisms: every finite axis parallel);
//! - id 2: a text label with the pair and the pitch.
//!
//! A marker that existed in the previous array and is not drawn now is deleted (DELETE of
//! its id); a pair that goes away (at rest with no joint, a new selection or model)
//! has its whole namespace cleared by DELETEALL. Deletions come first in the array; no
//! (ns, id) appears twice; every number is finite (a pair whose geometry is not is left
//! out and deleted).
//!
//! The one marker renderer of axode: the node draws its `~/markers` from the analyzer's
//! [`Snapshot`] (re-exported as `axode_ros::markers`), the logger its `/axode/markers`
//! from the Snapshot of a received frame
//! ([`AxisFrame::snapshot_into`](crate::frame::AxisFrame::snapshot_into)), so that a
//! recorded bag shows what the node showed live.

use crate::cdr::{CdrEncode, Encoded};
use crate::geometry::{Point, Vector3};
use crate::std::{ColorRGBA, Header, Time};
use crate::visualization::{Marker, MarkerArray};
use axode_core::analyzer::{PairSnapshot, SelectedPair, Snapshot};
use axode_core::isa::Isa;
use axode_core::math::{Real, Vec3};
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// Marker style: the node's `marker.*` parameters (and the `marker:` section of the
/// logger's configuration, which draws with the same builder). The default is the
/// node's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MarkerStyle {
    /// Length of each drawn axis segment (m); 0 = twice the mechanism's characteristic length.
    pub axis_length: f64,
    /// Line width (m); 0 = 1% of the mechanism's characteristic length.
    pub line_width: f64,
    /// Colour the axes by pitch (blue 0, red positive, green negative); else one colour.
    pub color_by_pitch: bool,
    /// Text labels with the pair and the pitch.
    pub labels: bool,
    /// Spheres at the instant centres of planar mechanisms.
    pub instant_centres: bool,
    /// Most pairs drawn (0: every selected pair). A big model's selection (200 links:
    /// 19,900 pairs, three markers each) is more than rviz draws at a useful rate, so the
    /// pairs with the base frame are drawn first, then the others in selection order
    /// ([`axode_core::analyzer::shown_pairs`]); the axis array still has every pair.
    pub max_pairs: usize,
}

impl Default for MarkerStyle {
    /// The node's defaults: lengths from the mechanism's size, everything drawn.
    fn default() -> Self {
        MarkerStyle {
            axis_length: 0.0,
            line_width: 0.0,
            color_by_pitch: true,
            labels: true,
            instant_centres: true,
            max_pairs: 200,
        }
    }
}

const ID_AXIS: i32 = 0;
const ID_CENTRE: i32 = 1;
const ID_LABEL: i32 = 2;
/// Largest coordinate drawn (m): an instant centre further than this is not drawn.
pub const MAX_COORD: Real = 1e5;

/// Builds marker arrays, remembering what the previous one drew. Its own state is
/// reused from one array to the next (the namespaces of the selected pairs, what each
/// drew, the drafts of the markers). A build first decides every marker as a compact
/// `Draft`, then writes the drafts out: as [`Marker`]s ([`MarkerBuilder::build_into`]
/// refills the previous array's markers in place, [`MarkerBuilder::build`] makes a new
/// array) or directly as the CDR bytes of the MarkerArray
/// ([`MarkerBuilder::encode_into`], what the node publishes: no Marker is filled at all).
/// The two give the same message (tested byte for byte).
#[derive(Debug, Default)]
pub struct MarkerBuilder {
    style: Option<MarkerStyle>,
    /// The namespaces `a/b` of the selected pairs, in order.
    labels: Vec<String>,
    /// Per selected pair (as `labels`): bit i set if its id i is in the last array.
    drawn: Vec<u8>,
    /// The namespaces drawn before and no longer selected, cleared (DELETEALL) by this
    /// build.
    removed: Vec<String>,
    /// This build's deletions (they go first in the array), then its markers.
    deletions: Vec<Draft>,
    drafts: Vec<Draft>,
    /// Of the last [`MarkerBuilder::encode_into`]: the body's length and the offset of
    /// each marker's `header.stamp` (for [`MarkerBuilder::restamp`]).
    encoded_len: usize,
    stamp_offsets: Vec<usize>,
    /// Per selected pair (as `labels`): drawn at all ([`MarkerStyle::max_pairs`]).
    shown: Vec<bool>,
    /// Selected pairs not drawn for [`MarkerStyle::max_pairs`].
    hidden: usize,
    /// The `max_pairs` and base frame `shown` was decided for.
    shown_for: Option<(usize, String)>,
    /// Markers left over when an array shrinks, kept (with their buffers) for one that
    /// grows again: with [`MarkerBuilder::build_into`] on the same array, a build
    /// allocates nothing once the buffers have grown to the size of the instant's strings
    /// and points.
    pool: Vec<Marker>,
}

/// Is `label` the namespace `a/b` of `p` (compared without building it)?
fn is_label_of(label: &str, p: &SelectedPair) -> bool {
    label
        .strip_prefix(p.a_name.as_str())
        .and_then(|rest| rest.strip_prefix('/'))
        == Some(p.b_name.as_str())
}

/// The bit of marker `id` in a namespace's mask.
fn bit(id: i32) -> u8 {
    1 << id
}

fn finite(v: &Vec3) -> bool {
    v.iter().all(|x| x.is_finite() && x.abs() <= MAX_COORD)
}

/// Which namespace a draft is in.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Ns {
    /// That of selected pair i (`MarkerBuilder::labels[i]`).
    Pair(usize),
    /// One of a pair no longer selected, cleared by this build
    /// (`MarkerBuilder::removed[i]`).
    Removed(usize),
}

/// What a pair's label says after its name.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Label {
    Pitch(Real),
    AtRest,
    Translation,
}

impl Label {
    /// The text of the label of namespace `ns`: `a/b h=0.0125` (the pitch in m/rad, four
    /// decimals), `a/b (joint axis, at rest)`, `a/b translation`.
    fn write(self, out: &mut impl Write, ns: &str) -> std::fmt::Result {
        out.write_str(ns)?;
        match self {
            Label::Pitch(h) if h.abs() < FIXED4_MAX => {
                out.write_str(" h=")?;
                let mut buf = [0; FIXED4_LEN];
                out.write_str(fixed4(h, &mut buf))
            }
            Label::Pitch(h) => write!(out, " h={h:.4}"),
            Label::AtRest => out.write_str(" (joint axis, at rest)"),
            Label::Translation => out.write_str(" translation"),
        }
    }
}

/// Magnitudes [`fixed4`] writes: 11 integer digits (so that `|x| 10^4` stays below
/// 2^53, where every integer is a double and the rounding is that of the product).
const FIXED4_MAX: Real = 1e11;
/// Room for [`fixed4`]: a sign, 11 integer digits, the point and 4 decimals.
const FIXED4_LEN: usize = 17;

/// `x` (|x| < [`FIXED4_MAX`]) with four decimals (`-0.0125`, `3.0000`; no sign when it
/// rounds to zero), written from the integer `round(|x| 10^4)`: the labels of every
/// update without the float formatting machinery of `core::fmt` (a cold path in the
/// node, whose caches are cold at each input).
fn fixed4(x: Real, buf: &mut [u8; FIXED4_LEN]) -> &str {
    debug_assert!(x.abs() < FIXED4_MAX);
    let mut n = (x.abs() * 1e4).round() as u64;
    let negative = x < 0.0 && n != 0;
    let mut at = FIXED4_LEN;
    let mut digits = 0;
    while digits < 5 || n > 0 {
        if digits == 4 {
            at -= 1;
            buf[at] = b'.';
        }
        at -= 1;
        buf[at] = b'0' + (n % 10) as u8;
        n /= 10;
        digits += 1;
    }
    if negative {
        at -= 1;
        buf[at] = b'-';
    }
    std::str::from_utf8(&buf[at..]).expect("ASCII digits")
}

/// The CDR of `pose.orientation` left at its default (x, y, z = 0, w = 1), at an 8-aligned
/// offset.
const IDENTITY_ORIENTATION: [u8; 32] = [
    0, 0, 0, 0, 0, 0, 0, 0, // x: 0.0
    0, 0, 0, 0, 0, 0, 0, 0, // y: 0.0
    0, 0, 0, 0, 0, 0, 0, 0, // z: 0.0
    0, 0, 0, 0, 0, 0, 0xf0, 0x3f, // w: 1.0 (0x3ff0000000000000, little endian)
];

/// The CDR of a Marker's defaults from `lifetime` (0 s) and `frame_locked` (false) up to
/// the `points` count, from a 4-aligned offset: 8 + 1 bytes, then 3 of padding.
const LIFETIME_TO_POINTS: [u8; 12] = [0; 12];

/// The CDR of a Marker's defaults from `colors` to `uv_coordinates`, from a 4-aligned
/// offset: colors (count 0), texture_resource (""), texture (header: stamp 0, frame_id
/// ""; format ""; data count 0), uv_coordinates (count 0), with their padding.
const COLORS_TO_UV: [u8; 44] = [
    0, 0, 0, 0, // colors: 0
    1, 0, 0, 0, 0, // texture_resource: "" (length 1, the NUL)
    0, 0, 0, // padding
    0, 0, 0, 0, 0, 0, 0, 0, // texture.header.stamp
    1, 0, 0, 0, 0, // texture.header.frame_id: ""
    0, 0, 0, // padding
    1, 0, 0, 0, 0, // texture.format: ""
    0, 0, 0, // padding
    0, 0, 0, 0, // texture.data: 0
    0, 0, 0, 0, // uv_coordinates: 0
];

/// The CDR of a Marker's defaults after `text`, from a 4-aligned offset: mesh_resource
/// (""), mesh_file (filename "", data count 0), mesh_use_embedded_materials (false).
const MESH_TO_END: [u8; 21] = [
    1, 0, 0, 0, 0, // mesh_resource: ""
    0, 0, 0, // padding
    1, 0, 0, 0, 0, // mesh_file.filename: ""
    0, 0, 0, // padding
    0, 0, 0, 0, // mesh_file.data: 0
    0, // mesh_use_embedded_materials: false
];

/// One marker as a build decides it: the fields this module sets. Every other field of
/// `visualization_msgs/Marker` keeps its default (identity orientation, no lifetime,
/// no per-point colours, texture or mesh); the header is the build's.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Draft {
    ns: Ns,
    id: i32,
    type_: i32,
    action: i32,
    position: Point,
    scale: Vector3,
    color: ColorRGBA,
    /// The first `n_points` are the marker's points.
    points: [Point; 2],
    n_points: u8,
    /// The text (TEXT_VIEW_FACING), if any.
    label: Option<Label>,
}

impl Draft {
    /// `(ns, id)` of this type, ADD, at the origin, every other field at its default.
    fn new(ns: Ns, id: i32, type_: i32) -> Draft {
        Draft {
            ns,
            id,
            type_,
            action: Marker::ADD,
            position: Point::default(),
            scale: Vector3::default(),
            color: ColorRGBA::default(),
            points: [Point::default(); 2],
            n_points: 0,
            label: None,
        }
    }

    /// A deletion: of `(ns, id)` (DELETE) or of the whole namespace (DELETEALL, id 0).
    fn delete(ns: Ns, id: i32, action: i32) -> Draft {
        Draft {
            action,
            ..Draft::new(ns, id, Marker::ARROW)
        }
    }

    fn points(&self) -> &[Point] {
        &self.points[..usize::from(self.n_points)]
    }
}

/// The markers of an array refilled in place: marker `len` is the next one, the marker at
/// the same index in the previous array if there is one (in a steady state the same
/// `(ns, id)`, so its buffers have the right size already), else one of `pool`, else a
/// new one. No marker is moved.
struct Slots<'a> {
    markers: &'a mut Vec<Marker>,
    len: usize,
    pool: &'a mut Vec<Marker>,
}

impl Slots<'_> {
    /// The next marker, reset to its default (its buffers kept).
    fn next(&mut self) -> &mut Marker {
        if self.len == self.markers.len() {
            self.markers.push(self.pool.pop().unwrap_or_default());
        }
        let m = &mut self.markers[self.len];
        self.len += 1;
        m.reset();
        m
    }

    /// Ends the array at `len`; the markers after it go to the pool.
    fn finish(self) {
        let n = self.len;
        self.pool.extend(self.markers.drain(n..));
    }
}

/// Colour of an axis of pitch `h` on the length scale `l`: blue for a rotation, towards
/// red for positive and green for negative pitch (saturating at |h| = l).
pub fn pitch_colour(h: Real, l: Real) -> ColorRGBA {
    let t = (h / l.max(1e-12)).tanh().clamp(-1.0, 1.0) as f32;
    if t >= 0.0 {
        ColorRGBA::new(0.2 + 0.8 * t, 0.4 * (1.0 - t), 1.0 - 0.8 * t, 1.0)
    } else {
        let t = -t;
        ColorRGBA::new(0.2 * (1.0 - t), 0.4 + 0.5 * t, 1.0 - 0.8 * t, 1.0)
    }
}

const TRANSLATION: ColorRGBA = ColorRGBA::new(1.0, 0.6, 0.0, 1.0);
const AT_REST: ColorRGBA = ColorRGBA::new(0.6, 0.6, 0.6, 0.6);
const CENTRE: ColorRGBA = ColorRGBA::new(1.0, 1.0, 0.0, 1.0);
const LABEL: ColorRGBA = ColorRGBA::new(1.0, 1.0, 1.0, 1.0);

/// How a build draws: the style, the axis length and line width (m), and whether the
/// instant is planar (instant centres drawn).
struct Draw<'a> {
    style: &'a MarkerStyle,
    len: Real,
    width: Real,
    planar: bool,
}

impl MarkerBuilder {
    /// A builder with this style.
    pub fn new(style: MarkerStyle) -> Self {
        MarkerBuilder {
            style: Some(style),
            ..Default::default()
        }
    }

    /// A new style from the next array on; markers it no longer draws (labels, centres)
    /// are deleted then.
    pub fn set_style(&mut self, style: MarkerStyle) {
        self.style = Some(style);
    }

    /// The array of the engine's last computed instant, stamped `header`.
    pub fn build(&mut self, snap: &Snapshot, header: &Header) -> MarkerArray {
        let mut arr = MarkerArray::default();
        self.build_into(snap, header, &mut arr);
        arr
    }

    /// [`MarkerBuilder::build`] into `arr`, whose markers (the previous array) are
    /// reused: their strings and point vectors keep their buffers.
    pub fn build_into(&mut self, snap: &Snapshot, header: &Header, arr: &mut MarkerArray) {
        self.plan(snap);
        let mut slots = Slots {
            markers: &mut arr.markers,
            len: 0,
            pool: &mut self.pool,
        };
        for d in self.deletions.iter().chain(&self.drafts) {
            let ns = match d.ns {
                Ns::Pair(i) => &self.labels[i],
                Ns::Removed(i) => &self.removed[i],
            };
            let m = slots.next(); // every field at its default
            m.header.stamp = header.stamp;
            m.header.frame_id.push_str(&header.frame_id);
            m.ns.push_str(ns);
            m.id = d.id;
            m.type_ = d.type_;
            m.action = d.action;
            m.pose.position = d.position;
            m.scale = d.scale;
            m.color = d.color;
            m.points.extend_from_slice(d.points());
            if let Some(label) = d.label {
                // Written into the recycled string (no allocation once it is long enough).
                let _ = label.write(&mut m.text, ns);
            }
        }
        slots.finish();
    }

    /// The CDR body of [`MarkerBuilder::build`]'s array, written straight into `out` (its
    /// buffer reused): the node's path, which fills no [`Marker`].
    pub fn encode_into(
        &mut self,
        snap: &Snapshot,
        header: &Header,
        out: &mut Encoded<MarkerArray>,
    ) {
        self.plan(snap);
        let mut w = out.rewrite();
        w.u32((self.deletions.len() + self.drafts.len()) as u32);
        self.stamp_offsets.clear();
        for d in self.deletions.iter().chain(&self.drafts) {
            let ns = match d.ns {
                Ns::Pair(i) => &self.labels[i],
                Ns::Removed(i) => &self.removed[i],
            };
            // The fields of visualization_msgs/Marker in order (see `CdrEncode for
            // Marker`), the ones a draft leaves at their defaults written as such. A
            // marker starts with its stamp (int32 sec): its offset is the one after the
            // padding that aligns it.
            w.align(4);
            self.stamp_offsets.push(w.offset());
            header.encode(&mut w);
            w.str(ns);
            w.i32(d.id);
            w.i32(d.type_);
            w.i32(d.action);
            d.position.encode(&mut w);
            // The runs of default fields are written as prepared bytes (see the
            // constants), each at the alignment it starts at.
            w.raw(&IDENTITY_ORIENTATION); // 8-aligned, after the position
            d.scale.encode(&mut w);
            d.color.encode(&mut w);
            w.raw(&LIFETIME_TO_POINTS); // 4-aligned, after the colour
            w.seq(d.points());
            w.raw(&COLORS_TO_UV); // 4-aligned, after the points or their count
            match d.label {
                Some(label) => w.str_fmt(|t| label.write(t, ns)),
                None => w.str(""),
            }
            w.align(4);
            w.raw(&MESH_TO_END);
        }
        self.encoded_len = w.offset();
    }

    /// Rewrites the stamp of every marker of `out`, the array of this builder's last
    /// [`MarkerBuilder::encode_into`], leaving the rest as it is (the benchmark's
    /// `--replay`: the node's messages without the computation). False, and `out`
    /// unchanged, if `out` is not that array (e.g. a new, empty one).
    pub fn restamp(&self, out: &mut Encoded<MarkerArray>, stamp: Time) -> bool {
        if out.body().len() != self.encoded_len || self.stamp_offsets.is_empty() {
            return false;
        }
        self.stamp_offsets
            .iter()
            .all(|&at| out.patch_time(at, stamp))
    }

    /// Decides the markers of the engine's last computed instant: `deletions`, then
    /// `drafts`; updates what was drawn.
    fn plan(&mut self, snap: &Snapshot) {
        let style = self.style.clone().unwrap_or_default();
        let l = snap.length.max(1e-6);
        let len = if style.axis_length > 0.0 {
            style.axis_length
        } else {
            2.0 * l
        };
        let width = if style.line_width > 0.0 {
            style.line_width
        } else {
            0.01 * l
        };
        let planar = style.instant_centres && snap.planar;
        let pairs = &snap.pairs;
        self.removed.clear();
        if self.labels.len() != pairs.len()
            || self
                .labels
                .iter()
                .zip(pairs)
                .any(|(l, p)| !is_label_of(l, &p.pair))
        {
            self.reselect(pairs);
            self.shown_for = None;
        }
        if self.shown_for.as_ref().map_or(true, |(cap, base)| {
            *cap != style.max_pairs || *base != snap.base_frame
        }) {
            self.hidden = axode_core::analyzer::shown_pairs(
                pairs.iter().map(|p| &p.pair),
                &snap.base_frame,
                style.max_pairs,
                &mut self.shown,
            );
            self.shown_for = Some((style.max_pairs, snap.base_frame.clone()));
        }
        self.drafts.clear();
        self.deletions.clear();
        // First the namespaces of pairs no longer selected, cleared whole.
        for k in 0..self.removed.len() {
            self.deletions
                .push(Draft::delete(Ns::Removed(k), 0, Marker::DELETEALL));
        }
        let draw = Draw {
            style: &style,
            len,
            width,
            planar,
        };
        for (i, p) in pairs.iter().enumerate() {
            let mask = if self.shown.get(i).copied().unwrap_or(true) {
                pair_markers(snap, p, i, &draw, &mut self.drafts)
            } else {
                0
            };
            let before = std::mem::replace(&mut self.drawn[i], mask);
            if mask == 0 {
                // Nothing drawable now: a namespace drawn before is cleared whole.
                if before != 0 {
                    self.deletions
                        .push(Draft::delete(Ns::Pair(i), 0, Marker::DELETEALL));
                }
                continue;
            }
            for id in [ID_AXIS, ID_CENTRE, ID_LABEL] {
                if before & bit(id) != 0 && mask & bit(id) == 0 {
                    self.deletions
                        .push(Draft::delete(Ns::Pair(i), id, Marker::DELETE));
                }
            }
        }
    }

    /// Selected pairs the last build left out for [`MarkerStyle::max_pairs`].
    pub fn pairs_not_drawn(&self) -> usize {
        self.hidden
    }

    /// A new selection of pairs: what each pair still selected drew is carried over, the
    /// namespaces drawn and no longer selected go to `removed` (this build clears them).
    /// Only when the selection or the model changes.
    fn reselect(&mut self, pairs: &[PairSnapshot]) {
        let mut pool: Vec<(String, u8)> = self
            .labels
            .drain(..)
            .zip(self.drawn.drain(..))
            .filter(|(_, mask)| *mask != 0)
            .collect();
        self.labels = pairs.iter().map(|p| p.pair.label()).collect();
        self.drawn = self
            .labels
            .iter()
            .map(|l| {
                pool.iter()
                    .position(|(ns, _)| ns == l)
                    .map_or(0, |k| pool.swap_remove(k).1)
            })
            .collect();
        self.removed.extend(pool.into_iter().map(|(ns, _)| ns));
    }

    /// DELETEALL for every namespace drawn so far (on shutdown or a model change).
    pub fn clear(&mut self, header: &Header) -> MarkerArray {
        let markers = self
            .labels
            .iter()
            .zip(&self.drawn)
            .filter(|(_, mask)| **mask != 0)
            .map(|(ns, _)| Marker {
                header: header.clone(),
                ns: ns.clone(),
                action: Marker::DELETEALL,
                ..Default::default()
            })
            .collect();
        self.drawn.iter_mut().for_each(|mask| *mask = 0);
        MarkerArray { markers }
    }
}

/// Appends the drafts of pair `p` (the `i`-th selected) to `out`; returns the mask of
/// the ids drawn (0: nothing drawable).
fn pair_markers(
    snap: &Snapshot,
    p: &PairSnapshot,
    i: usize,
    draw: &Draw,
    out: &mut Vec<Draft>,
) -> u8 {
    let Draw {
        style,
        len,
        width,
        planar,
    } = *draw;
    let Some(axis) = p.axis.axis() else {
        return 0;
    };
    let ns = Ns::Pair(i);
    let moving = Some(p.axis.isa != Isa::Rest);
    let mid = (snap.link_origins[p.pair.a.0] + snap.link_origins[p.pair.b.0]) * 0.5;
    let start = out.len();
    let label_at;
    let label: Label;
    match axis {
        Isa::Screw {
            direction: d,
            point,
            pitch,
            ..
        } => {
            let c = point + d * (mid - point).dot(&d);
            let (p0, p1) = (c - d * (0.5 * len), c + d * (0.5 * len));
            if !(finite(&p0) && finite(&p1) && pitch.is_finite()) {
                return 0;
            }
            let mut m = Draft::new(ns, ID_AXIS, Marker::LINE_LIST);
            m.points = [p0.into(), p1.into()];
            m.n_points = 2;
            m.scale = Vector3 {
                x: width,
                y: 0.0,
                z: 0.0,
            };
            m.color = if moving != Some(true) {
                AT_REST
            } else if style.color_by_pitch {
                pitch_colour(pitch, snap.length)
            } else {
                ColorRGBA::new(0.2, 0.4, 1.0, 1.0)
            };
            out.push(m);
            if planar {
                let mut s = Draft::new(ns, ID_CENTRE, Marker::SPHERE);
                s.position = c.into();
                s.scale = Vector3 {
                    x: 4.0 * width,
                    y: 4.0 * width,
                    z: 4.0 * width,
                };
                s.color = CENTRE;
                out.push(s);
            }
            label_at = p1;
            label = if moving == Some(true) {
                Label::Pitch(pitch)
            } else {
                Label::AtRest
            };
        }
        Isa::Translation { direction: d, .. } => {
            let p1 = mid + d * (0.5 * len);
            if !(finite(&mid) && finite(&p1)) {
                return 0;
            }
            let mut m = Draft::new(ns, ID_AXIS, Marker::ARROW);
            m.points = [mid.into(), p1.into()];
            m.n_points = 2;
            m.scale = Vector3 {
                x: width,
                y: 3.0 * width,
                z: 6.0 * width,
            };
            m.color = TRANSLATION;
            out.push(m);
            label_at = p1;
            label = Label::Translation;
        }
        Isa::Rest => return 0,
    }
    if style.labels {
        let mut t = Draft::new(ns, ID_LABEL, Marker::TEXT_VIEW_FACING);
        t.position = (label_at + Vec3::new(0.0, 0.0, 2.0 * width)).into();
        t.scale = Vector3 {
            x: 0.0,
            y: 0.0,
            z: (0.05 * len).max(3.0 * width),
        };
        t.color = LABEL;
        t.label = Some(label);
        out.push(t);
    }
    out[start..].iter().fold(0, |mask, m| mask | bit(m.id))
}

/// Checks what rviz checks: every number finite, no (ns, id) twice. Returns the first
/// problem.
pub fn validate(arr: &MarkerArray) -> Result<(), String> {
    let mut seen = std::collections::BTreeSet::new();
    for m in &arr.markers {
        if m.action != Marker::DELETEALL && !seen.insert((m.ns.clone(), m.id)) {
            return Err(format!("duplicate marker ({}, {})", m.ns, m.id));
        }
        let p = &m.pose;
        let mut nums = vec![
            p.position.x,
            p.position.y,
            p.position.z,
            p.orientation.x,
            p.orientation.y,
            p.orientation.z,
            p.orientation.w,
            m.scale.x,
            m.scale.y,
            m.scale.z,
        ];
        for q in &m.points {
            nums.extend([q.x, q.y, q.z]);
        }
        if !nums.iter().all(|x| x.is_finite()) {
            return Err(format!("non-finite number in marker ({}, {})", m.ns, m.id));
        }
        let c = &m.color;
        if ![c.r, c.g, c.b, c.a].iter().all(|x| x.is_finite()) {
            return Err(format!("non-finite colour in marker ({}, {})", m.ns, m.id));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pitches_are_written_with_four_decimals_as_core_fmt_rounds_them() {
        let mut buf = [0; FIXED4_LEN];
        for (x, want) in [
            (0.0, "0.0000"),
            (-0.0, "0.0000"),
            (-1e-9, "0.0000"),
            (0.0125, "0.0125"),
            (-0.0125, "-0.0125"),
            (3.0, "3.0000"),
            (12.34567, "12.3457"),
            (-0.00049, "-0.0005"),
            (99_999_999_999.98, "99999999999.9800"),
        ] {
            assert_eq!(fixed4(x, &mut buf), want, "{x}");
        }
        // Away from exact ties, the same text as `{:.4}` (sign of zero aside).
        let mut k = 0u64;
        for i in 0..20_000 {
            k = k
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let x = ((k >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10f64.powi(i % 12 - 4);
            let fmt = format!("{x:.4}");
            let fmt = fmt
                .strip_prefix('-')
                .filter(|r| r.bytes().all(|b| b == b'0' || b == b'.'))
                .unwrap_or(&fmt);
            let tie = ((x.abs() * 1e4).fract() - 0.5).abs() < 1e-6;
            if !tie {
                assert_eq!(fixed4(x, &mut buf), fmt, "{x:e}");
            }
        }
    }

    #[test]
    fn labels_say_the_pair_and_the_pitch() {
        let text = |l: Label| {
            let mut s = String::new();
            l.write(&mut s, "ground/crank").unwrap();
            s
        };
        assert_eq!(text(Label::Pitch(-0.25)), "ground/crank h=-0.2500");
        assert_eq!(
            text(Label::Pitch(2e15)),
            "ground/crank h=2000000000000000.0000"
        );
        assert_eq!(text(Label::Pitch(1e11)), "ground/crank h=100000000000.0000");
        assert_eq!(text(Label::AtRest), "ground/crank (joint axis, at rest)");
        assert_eq!(text(Label::Translation), "ground/crank translation");
    }
}
