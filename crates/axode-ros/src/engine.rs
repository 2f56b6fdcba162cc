//! The node's side of the core pipeline ([`axode_core::analyzer`]): a JointState into
//! [`Analyzer::ingest`], and the throttled report of names the model does not know.

pub use axode_core::analyzer::{
    Analyzer, ComputeError, Computed, Ingested, PairSelection, PairSnapshot, Rejected,
    SelectedPair, SetupError, Snapshot,
};
use axode_msg::sensor::JointState;
use std::collections::BTreeSet;

/// A `sensor_msgs/JointState` as the analyzer's input.
pub trait IngestJointState {
    /// [`Analyzer::ingest`] of the message's names, positions and velocities.
    fn ingest_state(&mut self, js: &JointState) -> Result<Ingested, Rejected>;
}

impl IngestJointState for Analyzer {
    fn ingest_state(&mut self, js: &JointState) -> Result<Ingested, Rejected> {
        self.ingest(&js.name, &js.position, &js.velocity)
    }
}

/// Names seen in JointStates that are not joints of the model, reported at most once
/// per `period` (a throttled warning).
#[derive(Debug)]
pub struct UnknownNames {
    names: BTreeSet<String>,
    last: Option<std::time::Instant>,
    period: std::time::Duration,
    /// Messages with unknown names since the last report.
    pub count: u64,
}

impl UnknownNames {
    /// Reports at most once per `period`.
    pub fn new(period: std::time::Duration) -> Self {
        UnknownNames {
            names: BTreeSet::new(),
            last: None,
            period,
            count: 0,
        }
    }

    /// Notes the unknown names of one message; returns the warning text when one is due.
    pub fn note(&mut self, unknown: &[String], now: std::time::Instant) -> Option<String> {
        if unknown.is_empty() {
            return None;
        }
        self.count += 1;
        for u in unknown {
            if self.names.len() < 64 {
                self.names.insert(u.clone());
            }
        }
        if self
            .last
            .is_some_and(|t| now.duration_since(t) < self.period)
        {
            return None;
        }
        self.last = Some(now);
        let list: Vec<&str> = self.names.iter().map(String::as_str).collect();
        let msg = format!(
            "ignoring joint names that are not one-coordinate joints of the model: {} ({} message(s))",
            list.join(", "),
            self.count
        );
        self.names.clear();
        self.count = 0;
        Some(msg)
    }
}
