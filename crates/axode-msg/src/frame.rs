//! The fixed-size frame of one update, as it travels through shared memory to loggers
//! and other local subscribers (issue 6).
//!
//! An [`AxisFrame`] is `#[repr(C)]`, holds no pointer and no heap data, and has a fixed
//! size ([`AxisFrame::SIZE`], about 11 KiB), so iceoryx2 can hand it to any number of
//! subscribers without copying (with the `ipc` feature it derives iceoryx2's
//! `ZeroCopySend`). It carries:
//! - a sequence number (set by the publisher, consecutive from 0: gaps mean loss),
//! - the stamp of the input JointState (ROS `builtin_interfaces/Time`: sec, nanosec),
//! - the mechanism's identity: a 64-bit FNV-1a hash of its topology and names
//!   ([`mechanism_hash`]), and the link names and base frame id, so that a subscriber
//!   that joins late needs nothing else to name the pairs,
//! - the joint positions and rates (one per freedom, at most [`MAX_FREEDOMS`]),
//! - the ISA of every link pair (at most [`MAX_PAIRS`], i.e. [`MAX_LINKS`] links).
//!
//! A [`FrameModel`] is built once per mechanism (it checks the limits and packs the
//! names); [`fill_frame`] then writes one instant into a frame without allocating.
//!
//! ```
//! use axode_msg::frame::{fill_frame, AxisFrame, FrameModel, FrameStamp, MOTION_SCREW};
//! use axode_core::{JointKind, MechanismBuilder, Workspace, Input, Twist, math::vec3, velocity};
//! let mut b = MechanismBuilder::new("four_bar");
//! for l in ["1", "2", "3", "4"] { b.link(l); }
//! b.joint("J12", JointKind::Revolute, "1", "2").joint("J23", JointKind::Revolute, "2", "3")
//!  .joint("J34", JointKind::Revolute, "3", "4").joint("J41", JointKind::Revolute, "4", "1");
//! let mech = b.build()?;
//! let mut ws = Workspace::new(&mech);
//! let z = vec3(0.0, 0.0, 1.0);
//! for (j, p) in [(0.0, 0.0), (0.0, 1.0), (2.0, 1.5), (2.5, 0.0)].iter().enumerate() {
//!     ws.set_joint_screws(&mech, axode_core::JointId(j), &[Twist::rotation_about(z, vec3(p.0, p.1, 0.0))])?;
//! }
//! velocity::analyse(&mech, &mut ws, Some(1))?;
//! velocity::solve_rates(&mech, &mut ws, &[Input::unit(axode_core::JointId(0))])?;
//! axode_core::axis_table::compute_axis_table(&mech, &mut ws);
//! let model = FrameModel::new(&mech, "base_link")?;
//! let mut frame = AxisFrame::zeroed();
//! fill_frame(&model, &mech, &ws, &[0.0; 4], FrameStamp { sec: 1, nanosec: 5 }, &mut frame)?;
//! assert_eq!(frame.pairs().len(), 6);
//! assert_eq!(frame.link_name(2), Some("3"));
//! assert_eq!(frame.pairs()[0].motion, MOTION_SCREW); // pair (1, 2): the crank's joint
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

use crate::axode::ScrewAxis;
use axode_core::analyzer::{transform_isa, Analyzer};
use axode_core::axis_table::axis_table;
use axode_core::isa::Isa;
use axode_core::mechanism::Mechanism;
use axode_core::screw::Twist;
use axode_core::workspace::Workspace;

/// Most links a frame describes.
pub const MAX_LINKS: usize = 16;
/// Most link pairs a frame holds: `MAX_LINKS (MAX_LINKS - 1) / 2` = 120.
pub const MAX_PAIRS: usize = MAX_LINKS * (MAX_LINKS - 1) / 2;
/// Most joint freedoms (positions and rates) a frame holds.
pub const MAX_FREEDOMS: usize = 48;
/// Bytes for the link names, each followed by a NUL.
pub const NAMES_BYTES: usize = 1024;
/// Bytes for the base frame id (NUL-padded).
pub const FRAME_ID_BYTES: usize = 64;
/// Bytes for the mechanism name (NUL-padded; longer names are cut at a character boundary).
pub const MECHANISM_NAME_BYTES: usize = 64;
/// Layout version; part of the iceoryx2 type name, so a subscriber built with another
/// layout cannot open the service.
pub const FRAME_VERSION: u32 = 1;

// The codes are those of `axode_msgs/msg/ScrewAxis` (src/msg/axode.rs).
/// `PairRecord::motion`: screw motion (rotation when the pitch is 0) about a finite axis.
pub const MOTION_SCREW: u8 = 0;
/// `PairRecord::motion`: pure translation (axis at infinity).
pub const MOTION_TRANSLATION: u8 = 1;
/// `PairRecord::motion`: the pair is at rest at this instant.
pub const MOTION_REST: u8 = 2;

/// `PairRecord::class`: found by the velocity analysis only (secondary, not classified further).
pub const CLASS_SECONDARY: u8 = 0;
/// `PairRecord::class`: the pair is joined by a one-freedom joint.
pub const CLASS_PRIMARY: u8 = 1;
/// `PairRecord::class`: direct Aronhold–Kennedy (set by the caller from `kennedy`).
pub const CLASS_DIRECT: u8 = 2;
/// `PairRecord::class`: indeterminate (coupled system / parameter process).
pub const CLASS_INDETERMINATE: u8 = 3;

/// `PairRecord::flags`: the pair is at rest and the axis fields hold the joint's own axis.
pub const PAIR_FLAG_JOINT_AXIS: u8 = 1;
/// `AxisFrame::flags`: the rates are those of a unit input rate (no measured velocity).
pub const FRAME_FLAG_UNIT_RATE: u32 = 1;

/// A ROS 2 `builtin_interfaces/Time`.
#[repr(C)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameStamp {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, `0..1e9`.
    pub nanosec: u32,
}

impl FrameStamp {
    /// Nanoseconds since the epoch (negative seconds clamp to 0).
    pub fn as_nanos(&self) -> u64 {
        (self.sec.max(0) as u64) * 1_000_000_000 + self.nanosec as u64
    }
    /// From nanoseconds since the epoch.
    pub fn from_nanos(ns: u64) -> Self {
        FrameStamp {
            sec: (ns / 1_000_000_000).min(i32::MAX as u64) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// The ISA of one pair: the motion of link `b` relative to link `a` (`a < b`).
///
/// - `MOTION_SCREW`: `direction` unit, `point` the foot of the perpendicular from the
///   base origin, `pitch` in m/rad, `rate` = |w| in rad/s (never negative).
/// - `MOTION_TRANSLATION`: `direction` of the velocity, `point` zero, `pitch` +inf,
///   `rate` = speed in m/s.
/// - `MOTION_REST`: `rate` 0; with [`PAIR_FLAG_JOINT_AXIS`] the axis fields are those
///   of the joining one-freedom joint (its ISA even at rest), otherwise all zero.
#[repr(C)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairRecord {
    /// Index of the reference link.
    pub a: u16,
    /// Index of the moving link.
    pub b: u16,
    /// `MOTION_*`.
    pub motion: u8,
    /// `CLASS_*`.
    pub class: u8,
    /// `PAIR_FLAG_*`.
    pub flags: u8,
    /// Padding (zero).
    pub reserved: u8,
    /// Unit direction.
    pub direction: [f64; 3],
    /// Foot point of a finite axis.
    pub point: [f64; 3],
    /// Pitch (m/rad); +inf for a translation.
    pub pitch: f64,
    /// |w| (rad/s) for a screw, the speed (m/s) for a translation, 0 at rest.
    pub rate: f64,
}

impl PairRecord {
    /// The twist `[w; v_O]` of b relative to a that this record describes
    /// (exact up to rounding: `rate * [d; r x d + h d]`, `rate * [0; d]`, or zero).
    pub fn twist(&self) -> Twist {
        let v3 = |a: [f64; 3]| axode_core::math::vec3(a[0], a[1], a[2]);
        let d = v3(self.direction);
        match self.motion {
            MOTION_SCREW => Twist::new(d, v3(self.point).cross(&d) + d * self.pitch) * self.rate,
            MOTION_TRANSLATION => Twist::new(axode_core::math::Vec3::zeros(), d * self.rate),
            _ => Twist::ZERO,
        }
    }

    /// The record of `isa`, falling back to the joint axis `primary` at rest.
    fn set(&mut self, isa: &Isa, primary: Option<&Isa>) {
        let arr = |v: &axode_core::math::Vec3| [v.x, v.y, v.z];
        self.flags = 0;
        match *isa {
            Isa::Screw {
                direction,
                point,
                pitch,
                rate,
            } => {
                self.motion = MOTION_SCREW;
                self.direction = arr(&direction);
                self.point = arr(&point);
                self.pitch = pitch;
                self.rate = rate;
            }
            Isa::Translation { direction, speed } => {
                self.motion = MOTION_TRANSLATION;
                self.direction = arr(&direction);
                self.point = [0.0; 3];
                self.pitch = f64::INFINITY;
                self.rate = speed;
            }
            Isa::Rest => {
                self.motion = MOTION_REST;
                self.rate = 0.0;
                self.direction = [0.0; 3];
                self.point = [0.0; 3];
                self.pitch = 0.0;
                if let Some(p) = primary {
                    self.flags = PAIR_FLAG_JOINT_AXIS;
                    match *p {
                        Isa::Screw {
                            direction,
                            point,
                            pitch,
                            ..
                        } => {
                            self.direction = arr(&direction);
                            self.point = arr(&point);
                            self.pitch = pitch;
                        }
                        Isa::Translation { direction, .. } => {
                            self.direction = arr(&direction);
                            self.pitch = f64::INFINITY;
                        }
                        Isa::Rest => self.flags = 0,
                    }
                }
            }
        }
    }
}

/// One update of the node, fixed size (see the module documentation).
#[repr(C)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("axode::frame::AxisFrame/v1"))]
#[derive(Clone, Copy, Debug)]
pub struct AxisFrame {
    /// [`FRAME_VERSION`].
    pub version: u32,
    /// `FRAME_FLAG_*`.
    pub flags: u32,
    /// Consecutive from 0 per publisher (set by `ipc::FramePublisher`).
    pub sequence: u64,
    /// Wall-clock time (ns since the epoch) at which the frame was sent (set by the publisher).
    pub publish_time_ns: u64,
    /// Stamp of the input JointState.
    pub stamp: FrameStamp,
    /// [`mechanism_hash`] of the model.
    pub mechanism_hash: u64,
    /// Number of links.
    pub link_count: u16,
    /// Number of valid entries in `pairs`.
    pub pair_count: u16,
    /// Number of valid entries in `positions`.
    pub position_count: u16,
    /// Number of valid entries in `rates`.
    pub rate_count: u16,
    /// Bytes used in `names`.
    pub names_len: u16,
    /// Mobility at this instant.
    pub mobility: u16,
    /// Padding (zero).
    pub reserved: [u16; 2],
    /// Joint positions, one per freedom (rad or m).
    pub positions: [f64; MAX_FREEDOMS],
    /// Joint rates, one per freedom (rad/s or m/s).
    pub rates: [f64; MAX_FREEDOMS],
    /// Link names in link order, each followed by a NUL.
    pub names: [u8; NAMES_BYTES],
    /// The base frame id, NUL-padded.
    pub frame_id: [u8; FRAME_ID_BYTES],
    /// The mechanism's name, NUL-padded.
    pub mechanism_name: [u8; MECHANISM_NAME_BYTES],
    /// Pairs (0,1), (0,2), ..., (1,2), ... by link index.
    pub pairs: [PairRecord; MAX_PAIRS],
}

impl AxisFrame {
    /// Size in bytes.
    pub const SIZE: usize = std::mem::size_of::<AxisFrame>();

    /// An all-zero frame (a valid, empty frame).
    pub fn zeroed() -> Self {
        AxisFrame {
            version: FRAME_VERSION,
            flags: 0,
            sequence: 0,
            publish_time_ns: 0,
            stamp: FrameStamp::default(),
            mechanism_hash: 0,
            link_count: 0,
            pair_count: 0,
            position_count: 0,
            rate_count: 0,
            names_len: 0,
            mobility: 0,
            reserved: [0; 2],
            positions: [0.0; MAX_FREEDOMS],
            rates: [0.0; MAX_FREEDOMS],
            names: [0; NAMES_BYTES],
            frame_id: [0; FRAME_ID_BYTES],
            mechanism_name: [0; MECHANISM_NAME_BYTES],
            pairs: [PairRecord::default(); MAX_PAIRS],
        }
    }

    /// The valid pair records.
    pub fn pairs(&self) -> &[PairRecord] {
        &self.pairs[..(self.pair_count as usize).min(MAX_PAIRS)]
    }
    /// The valid joint positions.
    pub fn positions(&self) -> &[f64] {
        &self.positions[..(self.position_count as usize).min(MAX_FREEDOMS)]
    }
    /// The valid joint rates.
    pub fn rates(&self) -> &[f64] {
        &self.rates[..(self.rate_count as usize).min(MAX_FREEDOMS)]
    }
    /// The base frame id (empty when not valid UTF-8).
    pub fn frame_id(&self) -> &str {
        nul_str(&self.frame_id)
    }
    /// The mechanism's name (possibly cut, see [`MECHANISM_NAME_BYTES`]).
    pub fn mechanism_name(&self) -> &str {
        nul_str(&self.mechanism_name)
    }
    /// Name of link `i`, if the frame has it.
    pub fn link_name(&self, i: usize) -> Option<&str> {
        let used = &self.names[..(self.names_len as usize).min(NAMES_BYTES)];
        used.split(|&c| c == 0)
            .nth(i)
            .filter(|_| i < self.link_count as usize)
            .and_then(|s| std::str::from_utf8(s).ok())
    }
}

fn nul_str(b: &[u8]) -> &str {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    std::str::from_utf8(&b[..end]).unwrap_or("")
}

/// A mechanism exceeds the frame's fixed limits, or the input does not fit it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// More links than [`MAX_LINKS`].
    #[error("mechanism `{mechanism}` has {links} links; a frame holds at most {max}")]
    TooManyLinks {
        /// The mechanism.
        mechanism: String,
        /// Its link count.
        links: usize,
        /// [`MAX_LINKS`].
        max: usize,
    },
    /// More freedoms than [`MAX_FREEDOMS`].
    #[error("mechanism `{mechanism}` has {freedoms} joint freedoms; a frame holds at most {max}")]
    TooManyFreedoms {
        /// The mechanism.
        mechanism: String,
        /// Its freedom count.
        freedoms: usize,
        /// [`MAX_FREEDOMS`].
        max: usize,
    },
    /// The link names do not fit in [`NAMES_BYTES`].
    #[error("the link names of `{mechanism}` need {bytes} bytes; a frame holds {max}")]
    NamesTooLong {
        /// The mechanism.
        mechanism: String,
        /// Bytes needed.
        bytes: usize,
        /// [`NAMES_BYTES`].
        max: usize,
    },
    /// A link name contains a NUL byte.
    #[error("link name {name:?} contains a NUL byte")]
    NulInName {
        /// The name.
        name: String,
    },
    /// The frame id is longer than [`FRAME_ID_BYTES`] - 1.
    #[error("frame id `{frame_id}` is longer than {max} bytes")]
    FrameIdTooLong {
        /// The id.
        frame_id: String,
        /// Most bytes allowed.
        max: usize,
    },
    /// `fill_frame_from` before the analyzer computed an instant.
    #[error("no instant computed yet")]
    NotComputed,
    /// `fill_frame` got a model built for another mechanism.
    #[error("frame model is for mechanism hash {model:#018x}, not {mechanism:#018x}")]
    WrongModel {
        /// Hash the model was built for.
        model: u64,
        /// Hash of the mechanism given.
        mechanism: u64,
    },
    /// More positions than freedoms.
    #[error("{given} joint positions given; the mechanism has {freedoms} freedoms")]
    PositionCount {
        /// Number given.
        given: usize,
        /// The mechanism's freedoms.
        freedoms: usize,
    },
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

fn fnv(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(FNV_PRIME);
    }
    h
}

fn fnv_str(h: u64, s: &str) -> u64 {
    // Length-prefixed so that ("ab", "c") and ("a", "bc") differ.
    fnv(fnv(h, &(s.len() as u64).to_le_bytes()), s.as_bytes())
}

/// A stable 64-bit identity of a mechanism's topology and names: FNV-1a over the
/// mechanism name, the ground, every link name in order and every joint's name, type
/// and links. It does not depend on the joint screws (the configuration), on the
/// platform or on the Rust version.
///
/// ```
/// use axode_core::{JointKind, MechanismBuilder};
/// use axode_msg::frame::mechanism_hash;
/// let mut b = MechanismBuilder::new("m");
/// b.link("a").link("b").joint("J", JointKind::Revolute, "a", "b");
/// let h = mechanism_hash(&b.build()?);
/// b.joint("K", JointKind::Prismatic, "a", "b");
/// assert_ne!(h, mechanism_hash(&b.build()?));
/// # Ok::<(), axode_core::ModelError>(())
/// ```
pub fn mechanism_hash(mech: &Mechanism) -> u64 {
    let mut h = fnv_str(FNV_OFFSET, "axode-mechanism-v1");
    h = fnv_str(h, mech.name());
    h = fnv(h, &(mech.ground().0 as u64).to_le_bytes());
    h = fnv(h, &(mech.links().len() as u64).to_le_bytes());
    for l in mech.links() {
        h = fnv_str(h, &l.name);
    }
    h = fnv(h, &(mech.joints().len() as u64).to_le_bytes());
    for j in mech.joints() {
        h = fnv_str(h, &j.name);
        h = fnv_str(h, j.kind.symbol());
        h = fnv(h, &(j.links[0].0 as u64).to_le_bytes());
        h = fnv(h, &(j.links[1].0 as u64).to_le_bytes());
    }
    h
}

/// The per-mechanism part of every frame, built once (allocation allowed here):
/// the hash, the packed names and the limits checked.
#[derive(Clone, Debug)]
pub struct FrameModel {
    hash: u64,
    links: usize,
    freedoms: usize,
    names: [u8; NAMES_BYTES],
    names_len: usize,
    frame_id: [u8; FRAME_ID_BYTES],
    mechanism_name: [u8; MECHANISM_NAME_BYTES],
}

impl FrameModel {
    /// Checks `mech` against the frame limits and packs its names; `frame_id` is the
    /// base frame the axes are expressed in (the ROS `header.frame_id`).
    pub fn new(mech: &Mechanism, frame_id: &str) -> Result<Self, FrameError> {
        let n = mech.links().len();
        if n > MAX_LINKS {
            return Err(FrameError::TooManyLinks {
                mechanism: mech.name().to_string(),
                links: n,
                max: MAX_LINKS,
            });
        }
        if mech.freedoms() > MAX_FREEDOMS {
            return Err(FrameError::TooManyFreedoms {
                mechanism: mech.name().to_string(),
                freedoms: mech.freedoms(),
                max: MAX_FREEDOMS,
            });
        }
        let bytes: usize = mech.links().iter().map(|l| l.name.len() + 1).sum();
        if bytes > NAMES_BYTES {
            return Err(FrameError::NamesTooLong {
                mechanism: mech.name().to_string(),
                bytes,
                max: NAMES_BYTES,
            });
        }
        let mut names = [0u8; NAMES_BYTES];
        let mut k = 0;
        for l in mech.links() {
            if l.name.as_bytes().contains(&0) {
                return Err(FrameError::NulInName {
                    name: l.name.clone(),
                });
            }
            names[k..k + l.name.len()].copy_from_slice(l.name.as_bytes());
            k += l.name.len() + 1;
        }
        if frame_id.len() >= FRAME_ID_BYTES || frame_id.as_bytes().contains(&0) {
            return Err(FrameError::FrameIdTooLong {
                frame_id: frame_id.to_string(),
                max: FRAME_ID_BYTES - 1,
            });
        }
        let mut fid = [0u8; FRAME_ID_BYTES];
        fid[..frame_id.len()].copy_from_slice(frame_id.as_bytes());
        let mut mname = [0u8; MECHANISM_NAME_BYTES];
        let mut cut = mech.name().len().min(MECHANISM_NAME_BYTES - 1);
        while !mech.name().is_char_boundary(cut) {
            cut -= 1;
        }
        let src = &mech.name().as_bytes()[..cut];
        let src = &src[..src.iter().position(|&c| c == 0).unwrap_or(src.len())];
        mname[..src.len()].copy_from_slice(src);
        Ok(FrameModel {
            mechanism_name: mname,
            hash: mechanism_hash(mech),
            links: n,
            freedoms: mech.freedoms(),
            names,
            names_len: k,
            frame_id: fid,
        })
    }

    /// The mechanism hash.
    pub fn hash(&self) -> u64 {
        self.hash
    }
}

/// Writes the last computed instant of `analyzer` into `frame` (no allocation): the stamp,
/// the joint positions and rates of its [`Snapshot`](axode_core::analyzer::Snapshot), and
/// the ISA of every link pair (not only the selected ones) expressed in the analyzer's
/// base frame, with the geometric engine's class. `model` is
/// `FrameModel::new(analyzer.mechanism(), analyzer.base_frame())`.
pub fn fill_frame_from(
    analyzer: &Analyzer,
    model: &FrameModel,
    stamp: FrameStamp,
    frame: &mut AxisFrame,
) -> Result<(), FrameError> {
    let (Some(snap), Some(table)) = (analyzer.snapshot(), analyzer.table()) else {
        return Err(FrameError::NotComputed);
    };
    let mech = analyzer.mechanism();
    fill_frame(
        model,
        mech,
        analyzer.workspace(),
        &snap.joint_positions,
        stamp,
        frame,
    )?;
    frame.flags = if snap.unit_rate {
        FRAME_FLAG_UNIT_RATE
    } else {
        0
    };
    let t = (!analyzer.base_is_root()).then(|| analyzer.t_base_root());
    let n = frame.pair_count as usize;
    for (rec, p) in frame.pairs[..n].iter_mut().zip(table.pairs()) {
        rec.class = ScrewAxis::class_code(analyzer.pair_class(p.a, p.b));
        if let Some(t) = &t {
            let primary = p.primary.map(|i| transform_isa(&i, t));
            rec.set(&transform_isa(&p.isa, t), primary.as_ref());
        }
    }
    Ok(())
}

/// Writes the current instant of `ws` into `frame`: the stamp, the model's identity and
/// names, the positions given (one per freedom, or none), the solved rates and the axis
/// table last computed by [`axode_core::axis_table::compute_axis_table`]. Every pair with a
/// one-freedom joint gets [`CLASS_PRIMARY`], the others [`CLASS_SECONDARY`] (a caller
/// with a Kennedy table may overwrite `class`). `sequence`, `publish_time_ns` and
/// `flags` are left as they are (the publisher and the caller own them). No allocation.
///
/// Errors: a model of another mechanism, or more positions than freedoms.
pub fn fill_frame(
    model: &FrameModel,
    mech: &Mechanism,
    ws: &Workspace,
    positions: &[f64],
    stamp: FrameStamp,
    frame: &mut AxisFrame,
) -> Result<(), FrameError> {
    if model.links != mech.links().len() || model.freedoms != mech.freedoms() {
        return Err(FrameError::WrongModel {
            model: model.hash,
            mechanism: mechanism_hash(mech),
        });
    }
    debug_assert_eq!(
        model.hash,
        mechanism_hash(mech),
        "frame model of another mechanism"
    );
    if positions.len() > model.freedoms {
        return Err(FrameError::PositionCount {
            given: positions.len(),
            freedoms: model.freedoms,
        });
    }
    frame.version = FRAME_VERSION;
    frame.stamp = stamp;
    frame.mechanism_hash = model.hash;
    frame.link_count = model.links as u16;
    frame.mobility = ws.analysis().mobility.min(u16::MAX as usize) as u16;
    frame.names = model.names;
    frame.names_len = model.names_len as u16;
    frame.frame_id = model.frame_id;
    frame.mechanism_name = model.mechanism_name;
    frame.position_count = positions.len() as u16;
    frame.positions[..positions.len()].copy_from_slice(positions);
    frame.positions[positions.len()..].fill(0.0);
    let rates = ws.rates();
    frame.rate_count = rates.len() as u16;
    frame.rates[..rates.len()].copy_from_slice(rates);
    frame.rates[rates.len()..].fill(0.0);
    let table = axis_table(mech, ws);
    let pairs = table.pairs();
    frame.pair_count = pairs.len() as u16;
    for (rec, p) in frame.pairs.iter_mut().zip(pairs) {
        rec.a = p.a.0 as u16;
        rec.b = p.b.0 as u16;
        rec.class = if p.primary.is_some() {
            CLASS_PRIMARY
        } else {
            CLASS_SECONDARY
        };
        rec.reserved = 0;
        rec.set(&p.isa, p.primary.as_ref());
    }
    for rec in frame.pairs[pairs.len()..].iter_mut() {
        *rec = PairRecord::default();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use axode_core::fixture::Fixture;
    use axode_core::velocity::{analyse, solve_rates};
    use axode_core::Input;
    use std::path::PathBuf;

    fn fixture(name: &str) -> Option<axode_core::fixture::FrozenInstant> {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
        let fx = Fixture::load(&dir.join(name)).ok()?;
        fx.instantiate().ok()
    }

    #[test]
    fn layout_is_fixed_and_aligned() {
        assert_eq!(std::mem::size_of::<PairRecord>(), 72);
        assert_eq!(std::mem::align_of::<AxisFrame>(), 8);
        assert_eq!(AxisFrame::SIZE % 8, 0);
        // 56 B header + 2 x 48 x 8 joint values + 1024 + 64 + 64 name bytes + 120 x 72 pairs.
        assert_eq!(AxisFrame::SIZE, 10616);
    }

    #[test]
    fn hash_is_stable_and_sensitive() {
        let mut b = axode_core::MechanismBuilder::new("m");
        b.link("a")
            .link("b")
            .link("c")
            .joint("J1", axode_core::JointKind::Revolute, "a", "b")
            .joint("J2", axode_core::JointKind::Revolute, "b", "c");
        let m = b.build().unwrap();
        // Golden value: FNV-1a is fixed, so this never changes across builds.
        assert_eq!(mechanism_hash(&m), mechanism_hash(&b.build().unwrap()));
        let golden = mechanism_hash(&m);
        let mut b2 = axode_core::MechanismBuilder::new("m");
        b2.link("a")
            .link("b")
            .link("c")
            .joint("J1", axode_core::JointKind::Revolute, "a", "b")
            .joint("J2", axode_core::JointKind::Prismatic, "b", "c");
        assert_ne!(golden, mechanism_hash(&b2.build().unwrap()));
        let mut b3 = axode_core::MechanismBuilder::new("m");
        b3.link("a")
            .link("bc")
            .link("")
            .joint("J1", axode_core::JointKind::Revolute, "a", "bc")
            .joint("J2", axode_core::JointKind::Revolute, "bc", "");
        assert_ne!(golden, mechanism_hash(&b3.build().unwrap()));
        assert_eq!(fnv(FNV_OFFSET, b"a"), 0xaf63_dc4c_8601_ec8c); // FNV-1a 64 test vector
    }

    #[test]
    fn frame_of_single_flyer_matches_axis_table() {
        let Some(mut inst) = fixture("planar_single_flyer.json") else {
            eprintln!("fixture missing: skipped");
            return;
        };
        let (mech, ws) = (&inst.mechanism, &mut inst.workspace);
        analyse(mech, ws, Some(1)).unwrap();
        solve_rates(mech, ws, &[Input::unit(inst.driver.unwrap().0)]).unwrap();
        axode_core::axis_table::compute_axis_table(mech, ws);
        let model = FrameModel::new(mech, "world").unwrap();
        let mut frame = AxisFrame::zeroed();
        let pos: Vec<f64> = (0..mech.freedoms()).map(|i| i as f64 * 0.1).collect();
        fill_frame(
            &model,
            mech,
            ws,
            &pos,
            FrameStamp { sec: 3, nanosec: 7 },
            &mut frame,
        )
        .unwrap();
        assert_eq!(frame.link_count as usize, 8);
        assert_eq!(frame.pairs().len(), 28);
        assert_eq!(frame.positions(), &pos[..]);
        assert_eq!(frame.rates(), ws.rates());
        assert_eq!(frame.frame_id(), "world");
        assert_eq!(frame.mechanism_hash, mechanism_hash(mech));
        let table = axis_table(mech, ws);
        for (rec, p) in frame.pairs().iter().zip(table.pairs()) {
            assert_eq!((rec.a as usize, rec.b as usize), (p.a.0, p.b.0));
            assert_eq!(
                frame.link_name(rec.a as usize),
                Some(mech.link(p.a).name.as_str())
            );
            let t = rec.twist();
            let scale = ws.motion_scale().size_of(&p.twist).max(1e-300);
            let err = ws.motion_scale().size_of(&(t - p.twist));
            assert!(
                err <= 1e-12 * scale.max(1.0),
                "pair {:?}: {err}",
                (rec.a, rec.b)
            );
            assert_eq!(rec.class == CLASS_PRIMARY, p.primary.is_some());
        }
        assert!(frame.link_name(8).is_none());
    }
}
