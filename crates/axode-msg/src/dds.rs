//! The middleware's marker trait on the message types the node sends and takes over DDS
//! (feature `dds`: ros2-client). Serialisation is the types' own serde, in `.msg` order.

use crate::axode::ScrewAxisArray;
use crate::geometry::TwistStamped;
use crate::rosgraph::Clock;
use crate::sensor::JointState;
use crate::std::RosString;
use crate::visualization::MarkerArray;

impl ros2_client::Message for JointState {}
impl ros2_client::Message for MarkerArray {}
impl ros2_client::Message for TwistStamped {}
impl ros2_client::Message for ScrewAxisArray {}
impl ros2_client::Message for RosString {}
impl ros2_client::Message for Clock {}
