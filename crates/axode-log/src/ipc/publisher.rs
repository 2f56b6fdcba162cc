//! The node's side: [`FramePublisher`] sends one frame per update and never blocks.

use super::{now_ns, FrameService, IpcConfig, IpcError, INITIAL_FRAME_SHAPE, PUBLISHER_LOANS};
use axode_msg::frame::{AxisFrame, FrameShape, FrameWord};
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
    /// Frames sent while no subscriber was connected (only the history, if any, keeps
    /// them; a logger started later learns them missing from their sequence numbers).
    pub unattended: u64,
}

/// Publishes [`AxisFrame`]s on the frame service. Sending never waits for a subscriber:
/// a full subscriber queue drops the new frame for that subscriber only and counts it
/// in [`PublishStats::undelivered`] (with `safe_overflow: false`, the default), and the
/// subscriber sees the gap in the sequence numbers.
///
/// Each frame is a slice of the size its shape needs ([`FrameShape::words`]); the data
/// segment grows (power-of-two steps) when a shape needs more than it has room for.
/// [`FramePublisher::reserve`] does that growth when a model is loaded, so that the
/// updates only loan, fill and send (no allocation).
///
/// Not `Send` (iceoryx2 nodes belong to one thread): create it on the thread that publishes.
pub struct FramePublisher {
    // Field order is drop order: the port before the service before the node.
    publisher: Publisher<ipc::Service, [FrameWord], ()>,
    service: FrameService,
    node: Node<ipc::Service>,
    config: IpcConfig,
    header_bytes: usize,
    reserved_words: usize,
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
        let details = service.static_config().message_type_details();
        let header_bytes = details.header.size() + details.user_header.size();
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(INITIAL_FRAME_SHAPE.words())
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .max_loaned_samples(PUBLISHER_LOANS)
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
            config: config.clone(),
            header_bytes,
            reserved_words: INITIAL_FRAME_SHAPE.words(),
            sequence: 0,
            stats: PublishStats::default(),
            undelivered,
            cleaned,
        })
    }

    /// Makes room for frames of `shape` once (a model's: [`FrameModel::shape`]), off the
    /// update path: checks the shared memory they need against `max_shared_memory` and
    /// loans (without sending) one frame of that size, which grows the data segment if
    /// needed. Errors: [`IpcError::SharedMemory`], or iceoryx2 could not grow the segment.
    ///
    /// [`FrameModel::shape`]: axode_msg::frame::FrameModel::shape
    pub fn reserve(&mut self, shape: FrameShape) -> Result<(), IpcError> {
        let words = shape.words();
        self.check_shared_memory(words)?;
        if words > self.reserved_words {
            let sample =
                self.publisher
                    .loan_slice_uninit(words)
                    .map_err(|e| IpcError::Iceoryx {
                        op: "loan",
                        detail: format!("{e:?}"),
                    })?;
            drop(sample);
            self.reserved_words = words;
        }
        Ok(())
    }

    fn check_shared_memory(&self, words: usize) -> Result<(), IpcError> {
        self.config
            .check_shared_memory(words.saturating_mul(8), self.header_bytes)
    }

    /// Frames of up to this many words are sent without growing the data segment.
    pub fn reserved_words(&self) -> usize {
        self.reserved_words
    }

    /// Formats a frame of `shape` in shared memory ([`AxisFrame::format`]: all zero but
    /// its version and shape), fills it with `fill` and sends it with the next sequence
    /// number and the current wall-clock time. Returns the number of subscribers it
    /// reached. No allocation once [`FramePublisher::reserve`] made room for `shape`
    /// (else the data segment grows here); never blocks.
    pub fn publish_with(
        &mut self,
        shape: FrameShape,
        fill: impl FnOnce(&mut AxisFrame),
    ) -> Result<usize, IpcError> {
        let seq = self.sequence;
        self.sequence += 1;
        self.stats.published += 1;
        let words = shape.words();
        if words > self.reserved_words {
            if let Err(e) = self.check_shared_memory(words) {
                self.stats.failed += 1;
                return Err(e);
            }
            self.reserved_words = words;
        }
        let mut sample = match self.publisher.loan_slice_uninit(words) {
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
        // SAFETY: a FrameWord is a u64: the all-zero bit pattern is a valid one, so the
        // zeroed slice is initialised.
        let slot: &mut [FrameWord] = unsafe {
            slot.as_mut_ptr().write_bytes(0, slot.len());
            &mut *(slot as *mut [std::mem::MaybeUninit<FrameWord>] as *mut [FrameWord])
        };
        let frame = match AxisFrame::format_zeroed(slot, shape) {
            Ok(f) => f,
            Err(e) => {
                self.stats.failed += 1;
                return Err(IpcError::Iceoryx {
                    op: "format",
                    detail: e.to_string(),
                });
            }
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
                self.stats.unattended += (n == 0) as u64;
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

    /// Sends a copy of `frame` (its `sequence` and `publish_time_ns` are replaced). A
    /// frame whose words do not match its shape is sent as far as they go.
    pub fn publish(&mut self, frame: &AxisFrame) -> Result<usize, IpcError> {
        let src = frame.as_words();
        self.publish_with(frame.shape(), |f| {
            let dst = f.as_words_mut();
            let n = dst.len().min(src.len());
            dst[..n].copy_from_slice(&src[..n]);
        })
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

    /// The iceoryx2 node (for the side streams' publishers, [`super::RecordPublisher::on_node`]).
    pub fn iceoryx_node(&self) -> &Node<ipc::Service> {
        &self.node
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
