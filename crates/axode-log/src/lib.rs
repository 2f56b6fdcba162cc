//! # axode-log
//!
//! The node's frames to local subscribers over iceoryx2 ([`ipc`]: zero-copy
//! publisher/subscriber with loss accounting) and the logger that records them as MCAP,
//! rosbag2 or CSV, with recovery of files cut by a crash ([`logger`]).
#![warn(missing_docs)]

pub mod ipc;
pub mod logger;
