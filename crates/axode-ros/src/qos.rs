//! QoS profiles, set explicitly (ros2-client's defaults differ from rclcpp's).

use super::params::JointStatesQos;
use ros2_client::qos::{Durability, History, QosProfile, Reliability, WhenFull};
use std::time::Duration;

/// joint_states: rclcpp's SensorDataQoS (best effort, volatile, keep last 5), or reliable.
/// A best-effort reader matches reliable and best-effort writers alike.
pub fn joint_states(q: JointStatesQos) -> QosProfile {
    match q {
        JointStatesQos::SensorData => QosProfile::subscription_default()
            .reliability(Reliability::BestEffort)
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 5 }),
        JointStatesQos::Reliable => QosProfile::subscription_default()
            .reliability(Reliability::Reliable {
                when_full: WhenFull::Fail,
            })
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 10 }),
    }
}

/// /robot_description as robot_state_publisher offers it: reliable, transient local,
/// keep last 1.
pub fn robot_description() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(100)),
        })
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// The node's outputs (markers, twists, axes) and the demo's joint_states: rclcpp's
/// default (reliable, volatile, keep last 10). A full send window drops rather than
/// blocks, so a slow reader never stalls the node.
pub fn output() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Fail,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// /clock as rclcpp's TimeSource reads it (`rclcpp::ClockQoS`): best effort, volatile,
/// keep last 1. A best-effort reader matches the best-effort `/clock` of
/// `ros2 bag play --clock` and a reliable one (a simulator's bridge) alike.
pub fn clock() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 })
}
