//! The subscriber's side: [`FrameSubscriber`] and the sequence-number bookkeeping
//! ([`GapTracker`]) that makes every loss visible.

use super::{FrameService, IpcConfig, IpcError};
use axode_msg::frame::{AxisFrame, FrameWord};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::time::Duration;

/// How a received frame's sequence number relates to the ones before it from the same
/// publisher.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SequenceCheck {
    /// The first frame seen from this publisher (a subscriber that joins or resumes
    /// late starts at whatever sequence the publisher is at).
    First {
        /// Its sequence number.
        sequence: u64,
    },
    /// The next one expected.
    InOrder,
    /// Frames `first..=last` never arrived.
    Gap {
        /// First missing sequence number.
        first: u64,
        /// Last missing sequence number.
        last: u64,
    },
    /// The sequence went backwards: the publisher restarted (or a duplicate).
    Restart {
        /// The sequence expected.
        expected: u64,
        /// The one received.
        got: u64,
    },
}

/// One detected loss.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GapEvent {
    /// The publisher (iceoryx2 unique port id).
    pub publisher: u128,
    /// First missing sequence number.
    pub first: u64,
    /// Last missing sequence number.
    pub last: u64,
}

impl GapEvent {
    /// Number of frames lost.
    pub fn count(&self) -> u64 {
        self.last - self.first + 1
    }
}

/// Per-publisher expected sequence numbers; totals of received and missing frames.
#[derive(Clone, Debug, Default)]
pub struct GapTracker {
    next: Vec<(u128, u64)>,
    /// Frames received.
    pub received: u64,
    /// Frames missing (sum of all gaps).
    pub missing: u64,
    /// Publisher restarts seen.
    pub restarts: u64,
    /// The most recent gaps (at most [`GapTracker::KEEP`]).
    pub gaps: Vec<GapEvent>,
}

impl GapTracker {
    /// Most gap events kept (the totals count every one).
    pub const KEEP: usize = 1000;

    /// Records frame `seq` of `publisher`.
    pub fn check(&mut self, publisher: u128, seq: u64) -> SequenceCheck {
        self.received += 1;
        let Some(entry) = self.next.iter_mut().find(|(p, _)| *p == publisher) else {
            self.next.push((publisher, seq + 1));
            return SequenceCheck::First { sequence: seq };
        };
        let expected = entry.1;
        entry.1 = seq + 1;
        if seq == expected {
            SequenceCheck::InOrder
        } else if seq > expected {
            self.missing += seq - expected;
            if self.gaps.len() == Self::KEEP {
                self.gaps.remove(0);
            }
            self.gaps.push(GapEvent {
                publisher,
                first: expected,
                last: seq - 1,
            });
            SequenceCheck::Gap {
                first: expected,
                last: seq - 1,
            }
        } else {
            self.restarts += 1;
            SequenceCheck::Restart { expected, got: seq }
        }
    }
}

/// A subscriber of the frame service with gap detection.
///
/// Not `Send`: create it on the thread that receives.
pub struct FrameSubscriber {
    subscriber: Subscriber<ipc::Service, [FrameWord], ()>,
    service: FrameService,
    node: Node<ipc::Service>,
    tracker: GapTracker,
    malformed: u64,
    poll: Duration,
    cleaned: u64,
}

impl FrameSubscriber {
    /// Opens (or creates) the service and subscribes, asking for up to `config.history`
    /// frames of history. `handle_signals`: let iceoryx2 catch SIGINT/SIGTERM so that
    /// [`FrameSubscriber::wait`] returns false on them (standalone tools only).
    pub fn new(
        config: &IpcConfig,
        node_name: &str,
        handle_signals: bool,
    ) -> Result<Self, IpcError> {
        let node = config.node(node_name, handle_signals)?;
        let (cleaned, _) = super::cleanup_dead_nodes(&node);
        let service = config.open_service(&node)?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(config.subscriber_buffer)
            .history_request(config.history)
            .create()
            .map_err(|e| match e {
                iceoryx2::port::subscriber::SubscriberCreateError::ExceedsMaxSupportedSubscribers => {
                    IpcError::Limit {
                        service: config.service_name.clone(),
                        what: "subscribers",
                        limit: config.max_subscribers,
                    }
                }
                other => IpcError::Iceoryx {
                    op: "subscriber creation",
                    detail: format!("{other:?}"),
                },
            })?;
        Ok(FrameSubscriber {
            subscriber,
            service,
            node,
            tracker: GapTracker::default(),
            malformed: 0,
            poll: Duration::from_micros(config.poll_interval_us.max(1)),
            cleaned,
        })
    }

    /// Takes up to `max` queued frames, calling `f` on each with its sequence check
    /// (zero-copy: `f` reads the frame in shared memory, whatever its size). Returns how
    /// many it took. A sample shorter than a frame's header is taken, not passed on and
    /// counted ([`FrameSubscriber::malformed`]).
    pub fn receive(
        &mut self,
        max: usize,
        mut f: impl FnMut(&AxisFrame, SequenceCheck),
    ) -> Result<usize, IpcError> {
        let mut n = 0;
        while n < max {
            let sample = self.subscriber.receive().map_err(|e| IpcError::Iceoryx {
                op: "receive",
                detail: format!("{e:?}"),
            })?;
            let Some(sample) = sample else { break };
            n += 1;
            let Some(frame) = AxisFrame::from_words(sample.payload()) else {
                self.malformed += 1;
                continue;
            };
            let check = self.tracker.check(sample.origin().value(), frame.sequence);
            f(frame, check);
        }
        Ok(n)
    }

    /// Sleeps one poll interval. Returns false when iceoryx2 caught SIGINT/SIGTERM
    /// (only with `handle_signals`).
    pub fn wait(&self) -> bool {
        self.node.wait(self.poll).is_ok()
    }

    /// True when iceoryx2 caught SIGINT/SIGTERM (only with `handle_signals`); does not sleep.
    pub fn termination_requested(&self) -> bool {
        self.node.wait(Duration::ZERO).is_err()
    }

    /// The poll interval.
    pub fn poll_interval(&self) -> Duration {
        self.poll
    }

    /// Gap bookkeeping so far.
    pub fn tracker(&self) -> &GapTracker {
        &self.tracker
    }

    /// Samples received that were too short to be a frame.
    pub fn malformed(&self) -> u64 {
        self.malformed
    }

    /// Publishers currently connected to the service.
    pub fn publisher_count(&self) -> usize {
        self.service.dynamic_config().number_of_publishers()
    }

    /// The iceoryx2 node (for the side streams' subscribers, [`super::RecordSubscriber::on_node`]).
    pub fn iceoryx_node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// Dead processes whose resources were cleaned up when this subscriber was created.
    pub fn cleaned_dead_nodes(&self) -> u64 {
        self.cleaned
    }
}
