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
    /// The first frame of a publisher seen after another one (a node restart: a new
    /// iceoryx2 publisher, its sequence numbers starting again), in this session or, by
    /// [`GapTracker::count_from_start`], in the session before.
    NewPublisher {
        /// The sequence number received.
        sequence: u64,
        /// The last sequence number received from the publisher before.
        previous_last: u64,
        /// Frames `first..=last` of the new publisher that never arrived (with
        /// [`GapTracker::count_from_start`]: those it sent before this one).
        missed: Option<(u64, u64)>,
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

/// A run of sequence numbers from one publisher, as received: a new one starts at
/// every publisher restart ([`SequenceCheck::NewPublisher`], [`SequenceCheck::Restart`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PublisherSpan {
    /// The publisher (iceoryx2 unique port id).
    pub publisher: u128,
    /// First sequence number received in the run.
    pub first: u64,
    /// Last sequence number received in the run.
    pub last: u64,
}

/// Per-publisher expected sequence numbers; totals of received and missing frames.
#[derive(Clone, Debug, Default)]
pub struct GapTracker {
    next: Vec<(u128, u64)>,
    /// With [`GapTracker::count_from_start`]: frames a publisher sent before the first
    /// one received are missing.
    from_start: bool,
    /// Where the session before stopped: (publisher, last sequence recorded).
    resume: Option<(u128, u64)>,
    /// The runs of sequence numbers received, oldest first (at most [`GapTracker::KEEP`]).
    pub spans: Vec<PublisherSpan>,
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

    /// Counts as missing what a publisher sent before the first frame received from it
    /// (a logger that joins late, or a restarted one whose history does not reach back):
    /// from its sequence 0, or, for the publisher of `resume` (publisher, last sequence
    /// recorded by the session before), from the frame after that one. A `resume` of
    /// another publisher than the first seen counts as a restart.
    pub fn count_from_start(&mut self, resume: Option<(u128, u64)>) {
        self.from_start = true;
        self.resume = resume;
    }

    /// The session before's stop point given to [`GapTracker::count_from_start`].
    pub fn resumed_from(&self) -> Option<(u128, u64)> {
        self.resume
    }

    /// The publisher and sequence number of the last frame received.
    pub fn last_received(&self) -> Option<(u128, u64)> {
        self.spans.last().map(|s| (s.publisher, s.last))
    }

    fn gap(&mut self, publisher: u128, first: u64, last: u64) {
        self.missing += last - first + 1;
        if self.gaps.len() == Self::KEEP {
            self.gaps.remove(0);
        }
        self.gaps.push(GapEvent {
            publisher,
            first,
            last,
        });
    }

    fn span(&mut self, publisher: u128, seq: u64) {
        if self.spans.len() == Self::KEEP {
            self.spans.remove(0);
        }
        self.spans.push(PublisherSpan {
            publisher,
            first: seq,
            last: seq,
        });
    }

    /// Records frame `seq` of `publisher`.
    pub fn check(&mut self, publisher: u128, seq: u64) -> SequenceCheck {
        self.received += 1;
        let Some(i) = self.next.iter().position(|(p, _)| *p == publisher) else {
            // The publisher before: the last one seen, else the session before's.
            let previous = self
                .spans
                .last()
                .map(|s| (s.publisher, s.last))
                .or(self.resume);
            let from = match self.resume {
                Some((p, last)) if p == publisher => last + 1,
                _ => 0,
            };
            let missed = (self.from_start && seq > from).then(|| (from, seq - 1));
            if let Some((a, b)) = missed {
                self.gap(publisher, a, b);
            }
            self.next.push((publisher, seq + 1));
            self.span(publisher, seq);
            return match previous {
                Some((p, last)) if p != publisher => {
                    self.restarts += 1;
                    SequenceCheck::NewPublisher {
                        sequence: seq,
                        previous_last: last,
                        missed,
                    }
                }
                _ => match missed {
                    Some((first, last)) => SequenceCheck::Gap { first, last },
                    None => SequenceCheck::First { sequence: seq },
                },
            };
        };
        let expected = self.next[i].1;
        self.next[i].1 = seq + 1;
        let restart = seq < expected;
        match self.spans.last_mut() {
            Some(s) if s.publisher == publisher && !restart => s.last = seq,
            _ => self.span(publisher, seq),
        }
        if seq == expected {
            SequenceCheck::InOrder
        } else if seq > expected {
            self.gap(publisher, expected, seq - 1);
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

type Parts = (u64, FrameService, Subscriber<ipc::Service, [FrameWord], ()>);

/// A subscriber of the frame service with gap detection.
///
/// Not `Send`: create it on the thread that receives.
pub struct FrameSubscriber {
    buffer: usize,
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
    /// [`FrameSubscriber::wait`] returns false on them (standalone tools only). With
    /// `subscriber_buffer` auto the service must exist ([`IpcError::NoService`] else: its
    /// publisher sizes it) and the subscriber takes the service's buffer.
    pub fn new(
        config: &IpcConfig,
        node_name: &str,
        handle_signals: bool,
    ) -> Result<Self, IpcError> {
        let node = config.node(node_name, handle_signals)?;
        Self::on_node(node, config)
    }

    /// [`FrameSubscriber::new`] that, with `subscriber_buffer` auto, waits for the
    /// service to exist (for its publisher to create it), calling `waiting` once if it
    /// has to. `None` when `stop` was set or (with `handle_signals`) iceoryx2 caught
    /// SIGINT/SIGTERM meanwhile.
    pub fn new_waiting(
        config: &IpcConfig,
        node_name: &str,
        handle_signals: bool,
        stop: &std::sync::atomic::AtomicBool,
        waiting: impl FnOnce(),
    ) -> Result<Option<Self>, IpcError> {
        let node = config.node(node_name, handle_signals)?;
        if !config.is_auto() {
            return Self::on_node(node, config).map(Some);
        }
        let mut waiting = Some(waiting);
        loop {
            match Self::on_node_ref(&node, config) {
                Err(IpcError::NoService { .. }) => {}
                Ok(parts) => return Ok(Some(Self::assemble(node, config, parts))),
                Err(e) => return Err(e),
            }
            if let Some(w) = waiting.take() {
                w();
            }
            if stop.load(std::sync::atomic::Ordering::Relaxed)
                || node.wait(Duration::from_millis(20)).is_err()
            {
                return Ok(None);
            }
        }
    }

    fn on_node(node: Node<ipc::Service>, config: &IpcConfig) -> Result<Self, IpcError> {
        let parts = Self::on_node_ref(&node, config)?;
        Ok(Self::assemble(node, config, parts))
    }

    fn assemble(
        node: Node<ipc::Service>,
        config: &IpcConfig,
        (cleaned, service, subscriber): Parts,
    ) -> Self {
        FrameSubscriber {
            buffer: subscriber.buffer_size(),
            subscriber,
            service,
            node,
            tracker: GapTracker::default(),
            malformed: 0,
            poll: Duration::from_micros(config.poll_interval_us.max(1)),
            cleaned,
        }
    }

    fn on_node_ref(node: &Node<ipc::Service>, config: &IpcConfig) -> Result<Parts, IpcError> {
        let (cleaned, _) = super::cleanup_dead_nodes(node);
        let (service, buffer) = if config.is_auto() {
            let service = config.open_service_auto(node, None)?;
            let buffer = super::service_buffer(&service);
            (service, buffer)
        } else {
            (config.open_service(node)?, config.subscriber_buffer)
        };
        let subscriber = service
            .subscriber_builder()
            .buffer_size(buffer)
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
        Ok((cleaned, service, subscriber))
    }

    /// Frames this subscriber's queue holds (auto: the service's buffer).
    pub fn buffer_size(&self) -> usize {
        self.buffer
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

    /// Gap bookkeeping, to set up ([`GapTracker::count_from_start`]).
    pub fn tracker_mut(&mut self) -> &mut GapTracker {
        &mut self.tracker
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_before_the_first_count_from_zero_or_the_resume_point() {
        // A late joiner: 0..=4 missing.
        let mut t = GapTracker::default();
        t.count_from_start(None);
        assert_eq!(t.check(7, 5), SequenceCheck::Gap { first: 0, last: 4 });
        assert_eq!(t.check(7, 6), SequenceCheck::InOrder);
        assert_eq!((t.missing, t.restarts), (5, 0));
        // Resumed after frame 9 of the same publisher: 10..=19 missing.
        let mut t = GapTracker::default();
        t.count_from_start(Some((7, 9)));
        assert_eq!(
            t.check(7, 20),
            SequenceCheck::Gap {
                first: 10,
                last: 19
            }
        );
        assert_eq!(t.missing, 10);
        // The history reaches back: nothing missing.
        let mut t = GapTracker::default();
        t.count_from_start(Some((7, 9)));
        assert_eq!(t.check(7, 3), SequenceCheck::First { sequence: 3 });
        assert_eq!(t.missing, 0);
        // The publisher of the resume point is gone: a restart, 0..=1 of the new one missing.
        let mut t = GapTracker::default();
        t.count_from_start(Some((7, 9)));
        assert_eq!(
            t.check(8, 2),
            SequenceCheck::NewPublisher {
                sequence: 2,
                previous_last: 9,
                missed: Some((0, 1))
            }
        );
        assert_eq!((t.missing, t.restarts), (2, 1));
        // Off (the default): a late joiner is not missing anything.
        let mut t = GapTracker::default();
        assert_eq!(t.check(7, 5), SequenceCheck::First { sequence: 5 });
        assert_eq!(t.missing, 0);
    }

    #[test]
    fn a_new_publisher_or_a_sequence_going_back_is_a_restart_with_its_own_span() {
        let mut t = GapTracker::default();
        for s in 0..3 {
            t.check(1, s);
        }
        assert_eq!(
            t.check(2, 0),
            SequenceCheck::NewPublisher {
                sequence: 0,
                previous_last: 2,
                missed: None
            }
        );
        t.check(2, 1);
        assert_eq!(
            t.check(2, 0),
            SequenceCheck::Restart {
                expected: 2,
                got: 0
            }
        );
        assert_eq!(t.restarts, 2);
        let spans: Vec<(u128, u64, u64)> = t
            .spans
            .iter()
            .map(|s| (s.publisher, s.first, s.last))
            .collect();
        assert_eq!(spans, [(1, 0, 2), (2, 0, 1), (2, 0, 0)]);
        assert_eq!(t.last_received(), Some((2, 0)));
    }
}
