//! # axode
//!
//! Instantaneous screw axes (ISAs) of every pair of links of a closed-chain mechanism,
//! after Valderrama Rodríguez (Universidad de Guanajuato, 2018). This package re-exports
//! the workspace's crates under one name and holds the binaries `axode`, `axode_node`
//! and `axode_logger`:
//!
//! | path | crate | what |
//! |---|---|---|
//! | `axode::{screw, mechanism, velocity, ...}` | `axode-core` | the model and the analysis (no ROS) |
//! | [`axode::msg`](msg), [`axode::frame`](frame) | `axode-msg` | ROS 2 messages, CDR, the iceoryx2 frame |
//! | `axode::ipc`, `axode::logger` | `axode-log` | frame fan-out, the logger (feature `ipc`) |
//! | `axode::node` | `axode-ros` | the ROS 2 node (feature `ros`) |
//! | [`axode::cli`](cli) | `axode-cli` | the `axode` command |
//!
//! A library user who needs only the mathematics depends on `axode-core`.
#![warn(missing_docs)]

pub use axode_core::*;

pub use axode_cli as cli;
pub use axode_msg as msg;
pub use axode_msg::frame;

#[cfg(feature = "ipc")]
pub use axode_log::{ipc, logger};
#[cfg(feature = "ros")]
pub use axode_ros as node;
