//! ROS 2 message types as plain serde structs, in `.msg` field order, with no DDS
//! dependency: the node (`axode_node`) adds the middleware trait, the logger serialises
//! them to CDR for MCAP files (see [`to_cdr`]).
//!
//! Every type implements [`RosMessage`]: its ROS 2 name, its own `.msg` text and the
//! full `ros2msg` schema (the main definition followed by one
//! `================================================================================\nMSG: pkg/Type\n`
//! block per dependency), as MCAP's ROS 2 profile and rosbag2 embed it.
//!
//! ```
//! use axode_msg::{RosMessage, sensor::JointState};
//! assert_eq!(JointState::TYPE_NAME, "sensor_msgs/msg/JointState");
//! assert!(JointState::SCHEMA.contains("MSG: std_msgs/Header"));
//! ```
#![warn(missing_docs)]

pub mod axode;
pub mod cdr;
#[cfg(feature = "dds")]
mod dds;
pub mod frame;
pub mod geometry;
pub mod live_axodes;
pub mod markers;
pub mod rosgraph;
pub mod sensor;
pub mod std;
pub mod visualization;

/// The separator line between definitions in a `ros2msg` schema.
pub const SCHEMA_SEPARATOR: &str =
    "================================================================================";

/// A ROS 2 message type.
pub trait RosMessage: serde::Serialize + serde::de::DeserializeOwned {
    /// Package, e.g. `sensor_msgs`.
    const PACKAGE: &'static str;
    /// Type name inside the package, e.g. `JointState`.
    const NAME: &'static str;
    /// Full ROS 2 name, e.g. `sensor_msgs/msg/JointState` (MCAP schema name).
    const TYPE_NAME: &'static str;
    /// The type's own `.msg` text.
    const DEFINITION: &'static str;
    /// The `ros2msg` schema: [`RosMessage::DEFINITION`] then every dependency.
    const SCHEMA: &'static str;

    /// The DDS type name ROS 2 uses on the wire, e.g. `sensor_msgs::msg::dds_::JointState_`.
    fn dds_type_name() -> String {
        format!("{}::msg::dds_::{}_", Self::PACKAGE, Self::NAME)
    }
}

/// A link name made into a valid ROS name token (for topic names such as
/// `~/twist/<a>/<b>`): characters other than `[A-Za-z0-9_]` become `_`, a leading digit
/// (or an empty name) gets a `_` in front. The node and the logger share this rule.
pub fn name_token(link: &str) -> String {
    let mut s: String = link
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, '_');
    }
    s
}

/// `s = v` in `s`'s own buffer: no allocation once it is long enough (for messages
/// refilled in place).
pub fn set_str(s: &mut String, v: &str) {
    if s != v {
        s.clear();
        s.push_str(v);
    }
}

/// A message handed to a publisher by reference count: it serialises as `M`, and since
/// a publisher drops its clone once it has serialised it, the owner gets the message back
/// ([`Shared::reuse`]) and refills its strings and vectors in place for the next one: a
/// steady state with no allocation on the owner's side.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Shared<M>(pub ::std::sync::Arc<M>);

impl<M: Default> Shared<M> {
    /// The message, to fill in again: the same one if no publisher still holds a clone,
    /// else a new default one (which costs the allocations reuse saves).
    pub fn reuse(&mut self) -> &mut M {
        if ::std::sync::Arc::get_mut(&mut self.0).is_none() {
            self.0 = ::std::sync::Arc::new(M::default());
        }
        ::std::sync::Arc::get_mut(&mut self.0).expect("a new Arc has no other owner")
    }
}

impl<M> From<M> for Shared<M> {
    fn from(m: M) -> Self {
        Shared(::std::sync::Arc::new(m))
    }
}

impl<M: serde::Serialize> serde::Serialize for Shared<M> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

/// Serialises `msg` as a ROS 2 CDR payload: the encapsulation header `00 01 00 00`
/// (CDR, little endian) followed by the body, as rosbag2 stores it.
pub fn to_cdr<M: serde::Serialize>(msg: &M) -> Result<Vec<u8>, CdrError> {
    let body = cdr_encoding::to_vec::<M, byteorder::LittleEndian>(msg)
        .map_err(|e| CdrError(e.to_string()))?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0, 1, 0, 0]);
    out.extend_from_slice(&body);
    Ok(out)
}

/// Parses a ROS 2 CDR payload written by [`to_cdr`] (or by any ROS 2 node: either
/// byte order).
pub fn from_cdr<M: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<M, CdrError> {
    if bytes.len() < 4 || bytes[0] != 0 {
        return Err(CdrError(
            "missing or unknown CDR encapsulation header".into(),
        ));
    }
    let body = &bytes[4..];
    let r = match bytes[1] {
        0 => cdr_encoding::from_bytes::<M, byteorder::BigEndian>(body),
        1 => cdr_encoding::from_bytes::<M, byteorder::LittleEndian>(body),
        k => return Err(CdrError(format!("unsupported CDR encapsulation kind {k}"))),
    };
    r.map(|(m, _)| m).map_err(|e| CdrError(e.to_string()))
}

/// A CDR encoding or decoding failure.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("CDR: {0}")]
pub struct CdrError(pub String);

/// Implements [`RosMessage`] for a struct: package, name, definition macro, then the
/// dependency list as `"pkg/Type" => definition_macro` pairs.
macro_rules! ros_message {
    ($ty:ty, $pkg:literal, $name:literal, $def:ident $(, $dep:literal => $depdef:ident)* $(,)?) => {
        impl $crate::RosMessage for $ty {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
            const TYPE_NAME: &'static str = concat!($pkg, "/msg/", $name);
            const DEFINITION: &'static str = $def!();
            const SCHEMA: &'static str = concat!(
                $def!()
                $(, "================================================================================\nMSG: ", $dep, "\n", $depdef!())*
            );
        }
    };
}
pub(crate) use ros_message;

#[cfg(test)]
mod tests;
