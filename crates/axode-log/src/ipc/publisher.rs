//! The node's side: [`FramePublisher`] sends one frame per update and never blocks.

use super::{now_ns, FrameService, IpcConfig, IpcError};
use axode_msg::frame::AxisFrame;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::BackpressureAction;
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// What a [`FramePublisher`] has done so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PublishStats {
    /// Frames given a sequence number (sent or not).
    pub published: u64,
    /// (frame, subscriber) deliveries made.
    pub deliveries: u64,
    /// (frame, subscriber) deliveries dropped because that subscriber's queue was full.
    pub undelivered: u64,
    /// Frames not sent at all (no shared-memory sample could be loaned, or send failed).
    pub failed: u64,
}

/// Publishes [`AxisFrame`]s on the frame service. Sending never waits for a subscriber:
/// a full subscriber queue drops the new frame for that subscriber only and counts it
/// in [`PublishStats::undelivered`] (with `safe_overflow: false`, the default), and the
/// subscriber sees the gap in the sequence numbers.
///
/// Not `Send` (iceoryx2 nodes belong to one thread): create it on the thread that publishes.
pub struct FramePublisher {
    // Field order is drop order: the port before the service before the node.
    publisher: Publisher<ipc::Service, AxisFrame, ()>,
    service: FrameService,
    node: Node<ipc::Service>,
    sequence: u64,
    stats: PublishStats,
    undelivered: Arc<AtomicU64>,
    cleaned: u64,
}

impl FramePublisher {
    /// Opens (or creates) the service and a publisher on it. `node_name` names the
    /// iceoryx2 node (e.g. `axode`). iceoryx2's signal handling is off: the caller owns
    /// SIGINT/SIGTERM. Stale resources of dead processes are removed first.
    pub fn new(config: &IpcConfig, node_name: &str) -> Result<Self, IpcError> {
        let node = config.node(node_name, false)?;
        let (cleaned, _) = super::cleanup_dead_nodes(&node);
        let service = config.open_service(&node)?;
        let undelivered = Arc::new(AtomicU64::new(0));
        let counter = undelivered.clone();
        let publisher = service
            .publisher_builder()
            .max_loaned_samples(2)
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .set_backpressure_handler(move |_info: &iceoryx2::port::BackpressureInfo| {
                counter.fetch_add(1, Ordering::Relaxed);
                BackpressureAction::DiscardData
            })
            .create()
            .map_err(|e| match e {
                iceoryx2::port::publisher::PublisherCreateError::ExceedsMaxSupportedPublishers => {
                    IpcError::Limit {
                        service: config.service_name.clone(),
                        what: "publishers",
                        limit: config.max_publishers,
                    }
                }
                other => IpcError::Iceoryx {
                    op: "publisher creation",
                    detail: format!("{other:?}"),
                },
            })?;
        Ok(FramePublisher {
            publisher,
            service,
            node,
            sequence: 0,
            stats: PublishStats::default(),
            undelivered,
            cleaned,
        })
    }

    /// Fills a frame in shared memory with `fill` (it starts all zero) and sends it
    /// with the next sequence number and the current wall-clock time. Returns the
    /// number of subscribers it reached. No allocation; never blocks.
    pub fn publish_with(&mut self, fill: impl FnOnce(&mut AxisFrame)) -> Result<usize, IpcError> {
        let seq = self.sequence;
        self.sequence += 1;
        self.stats.published += 1;
        let mut sample = match self.publisher.loan_uninit() {
            Ok(s) => s,
            Err(e) => {
                self.stats.failed += 1;
                return Err(IpcError::Iceoryx {
                    op: "loan",
                    detail: format!("{e:?}"),
                });
            }
        };
        let slot = sample.payload_mut();
        // SAFETY: every field of AxisFrame is an integer, a float or an array of them,
        // so the all-zero bit pattern is a valid AxisFrame.
        let frame = unsafe {
            slot.as_mut_ptr().write_bytes(0, 1);
            slot.assume_init_mut()
        };
        fill(frame);
        frame.sequence = seq;
        frame.publish_time_ns = now_ns();
        // SAFETY: initialised above.
        let sample = unsafe { sample.assume_init() };
        let before = self.undelivered.load(Ordering::Relaxed);
        match sample.send() {
            Ok(n) => {
                self.stats.deliveries += n as u64;
                self.stats.undelivered = self.undelivered.load(Ordering::Relaxed);
                debug_assert!(self.stats.undelivered >= before);
                Ok(n)
            }
            Err(e) => {
                self.stats.failed += 1;
                Err(IpcError::Iceoryx {
                    op: "send",
                    detail: format!("{e:?}"),
                })
            }
        }
    }

    /// Sends a copy of `frame` (its `sequence` and `publish_time_ns` are replaced).
    pub fn publish(&mut self, frame: &AxisFrame) -> Result<usize, IpcError> {
        self.publish_with(|f| *f = *frame)
    }

    /// The counters so far.
    pub fn stats(&self) -> PublishStats {
        PublishStats {
            undelivered: self.undelivered.load(Ordering::Relaxed),
            ..self.stats
        }
    }

    /// The sequence number the next frame will get.
    pub fn next_sequence(&self) -> u64 {
        self.sequence
    }

    /// Subscribers currently connected to the service.
    pub fn subscriber_count(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }

    /// Dead processes whose resources were cleaned up when this publisher was created.
    pub fn cleaned_dead_nodes(&self) -> u64 {
        self.cleaned
    }

    /// Removes the resources of processes that died since (e.g. a logger killed with -9).
    pub fn cleanup_dead_nodes(&self) -> (u64, u64) {
        super::cleanup_dead_nodes(&self.node)
    }

    /// Delivers pending history to newly connected subscribers without sending a frame.
    pub fn update_connections(&self) -> Result<(), IpcError> {
        use iceoryx2::port::update_connections::UpdateConnections;
        self.publisher
            .update_connections()
            .map_err(|e| IpcError::Iceoryx {
                op: "update connections",
                detail: format!("{e:?}"),
            })
    }
}
