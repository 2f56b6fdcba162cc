//! `keep_warm_rate`: keeping the node's analysis in the CPU's caches between inputs.
//!
//! A CPU that has been idle for a few milliseconds has lost the node's code and data from
//! its caches (on this machine, a virtual machine: the host's deep idle state or another
//! guest on the physical core). `cargo bench --bench node_update_cold`, idle case, measured
//! the four-bar's ingest + compute at 4.7 µs warm, 5.0 µs after 1 ms of sleep, 8.7 µs after
//! 2 ms and 21–26 µs after 4–10 ms: at 100 Hz every JointState finds a cold CPU.
//!
//! With a rate `R > 0`, while no JointState arrives, the main loop re-runs the analysis of
//! the last instant every `1/R` s and encodes its markers into a scratch buffer, with a
//! marker builder of its own (the node's builder keeps its bookkeeping of what it drew, and
//! the DELETEALLs it owes, untouched). Nothing is published or counted; the engine computes
//! the instant it already holds, so its outputs stay those of the last JointState (a
//! position solve that had stopped between the fine target and the tolerance may refine
//! its last digits). The cost is one wake-up and one analysis per period while idle: at
//! 1000 Hz on the four-bar about 5 µs per millisecond, half a percent of a CPU. A pass
//! runs only after a successful update and never delays one: an input arriving during
//! the pass waits for its end (a few microseconds).

use super::engine::Analyzer;
use super::markers::MarkerBuilder;
use super::params::MarkerStyle;
use axode_msg::cdr::Encoded;
use axode_msg::std::Header;
use axode_msg::visualization::MarkerArray;
use std::time::{Duration, Instant};

/// The keep-warm passes of the main loop.
#[derive(Debug)]
pub struct KeepWarm {
    /// `1 / keep_warm_rate`; None = off.
    period: Option<Duration>,
    /// When the next pass is due (None: nothing to warm, e.g. before the first update or
    /// after a failed one).
    next: Option<Instant>,
    builder: MarkerBuilder,
    scratch: Encoded<MarkerArray>,
    passes: u64,
}

impl KeepWarm {
    /// Passes at `rate` Hz (0 = never); `style` is the markers' style at start-up (a
    /// later change of style is not followed: the scratch array is never seen, only the
    /// code and the engine's data it goes through matter).
    pub fn new(rate: f64, style: MarkerStyle) -> KeepWarm {
        KeepWarm {
            period: (rate > 0.0).then(|| Duration::from_secs_f64(1.0 / rate)),
            next: None,
            builder: MarkerBuilder::new(style),
            scratch: Encoded::default(),
            passes: 0,
        }
    }

    /// When the loop must wake for the next pass, if one is due at all.
    pub fn deadline(&self) -> Option<Instant> {
        self.next
    }

    /// After a successful update at `now`: the next pass is due a period later.
    pub fn arm(&mut self, now: Instant) {
        self.next = self.period.map(|p| now + p);
    }

    /// After a failed update or a new model: no pass until the next successful update.
    pub fn disarm(&mut self) {
        self.next = None;
    }

    /// Runs a pass on `engine` if one is due at `now`; true if it ran.
    pub fn tick(&mut self, now: Instant, engine: &mut Analyzer, header: &Header) -> bool {
        let (Some(next), Some(period)) = (self.next, self.period) else {
            return false;
        };
        if now < next {
            return false;
        }
        let Ok(snap) = engine.compute() else {
            self.next = None;
            return false;
        };
        self.builder.encode_into(snap, header, &mut self.scratch);
        std::hint::black_box(&self.scratch);
        self.passes += 1;
        self.next = Some(now + period);
        true
    }

    /// Passes run so far.
    pub fn passes(&self) -> u64 {
        self.passes
    }
}
