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
/// With `subscriber_buffer` auto the service is created (or opened) only when the first
/// model's frame shape is known ([`FramePublisher::with_shape`], or the first
/// [`FramePublisher::reserve`]), with the largest buffer those frames fit
/// ([`IpcConfig::auto_buffer`]); a later model that does not fit re-creates the service
/// with a smaller buffer when no subscriber is connected (else the error of
/// [`IpcError::SharedMemory`]).
///
/// Not `Send` (iceoryx2 nodes belong to one thread): create it on the thread that publishes.
pub struct FramePublisher {
    // Field order is drop order: the port before the node.
    port: Option<Port>,
    node: Node<ipc::Service>,
    /// The settings as given (`subscriber_buffer` maybe auto).
    given: IpcConfig,
    /// The settings in effect: `subscriber_buffer` that of the open service.
    config: IpcConfig,
    header_bytes: usize,
    reserved_words: usize,
    sequence: u64,
    stats: PublishStats,
    undelivered: Arc<AtomicU64>,
    cleaned: u64,
}

/// The open service and our publisher on it.
struct Port {
    // Field order is drop order: the port before the service.
    publisher: Publisher<ipc::Service, [FrameWord], ()>,
    service: FrameService,
}

impl FramePublisher {
    /// Opens (or creates) the service and a publisher on it. `node_name` names the
    /// iceoryx2 node (e.g. `axode`). iceoryx2's signal handling is off: the caller owns
    /// SIGINT/SIGTERM. Stale resources of dead processes are removed first. With
    /// `subscriber_buffer` auto the service is opened at the first
    /// [`FramePublisher::reserve`] (or publish), sized for those frames.
    pub fn new(config: &IpcConfig, node_name: &str) -> Result<Self, IpcError> {
        Self::create(config, node_name, None)
    }

    /// [`FramePublisher::new`] for a first model whose frames have `shape`: with
    /// `subscriber_buffer` auto the service is created (or opened) now with the largest
    /// buffer those frames fit (the smallest one when none fits: the model then gets the
    /// error at [`FramePublisher::reserve`]).
    pub fn with_shape(
        config: &IpcConfig,
        node_name: &str,
        shape: FrameShape,
    ) -> Result<Self, IpcError> {
        Self::create(config, node_name, Some(shape))
    }

    fn create(
        config: &IpcConfig,
        node_name: &str,
        shape: Option<FrameShape>,
    ) -> Result<Self, IpcError> {
        config.validate()?;
        let node = config.node(node_name, false)?;
        let (cleaned, _) = super::cleanup_dead_nodes(&node);
        let mut p = FramePublisher {
            port: None,
            node,
            given: config.clone(),
            config: config.clone(),
            header_bytes: super::sample_header_bytes(),
            reserved_words: INITIAL_FRAME_SHAPE.words(),
            sequence: 0,
            stats: PublishStats::default(),
            undelivered: Arc::new(AtomicU64::new(0)),
            cleaned,
        };
        if !config.is_auto() {
            p.open_port(None)?;
        } else if let Some(shape) = shape {
            p.open_port(Some(shape))?;
        }
        Ok(p)
    }

    /// Opens the service and our publisher (auto: sized for frames of `shape`, or of
    /// [`INITIAL_FRAME_SHAPE`]).
    fn open_port(&mut self, shape: Option<FrameShape>) -> Result<(), IpcError> {
        let config = &self.given;
        let service = if config.is_auto() {
            let words = shape.unwrap_or(INITIAL_FRAME_SHAPE).words();
            let frame_bytes = words.saturating_mul(8);
            let buffer = config
                .auto_buffer(frame_bytes, self.header_bytes)
                .unwrap_or(config.history.max(1));
            config.open_service_auto(&self.node, Some(buffer))?
        } else {
            config.open_service(&self.node)?
        };
        let details = service.static_config().message_type_details();
        self.header_bytes = details.header.size() + details.user_header.size();
        self.config = config.with_buffer(super::service_buffer(&service));
        let counter = self.undelivered.clone();
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(self.reserved_words.max(INITIAL_FRAME_SHAPE.words()))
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
        self.port = Some(Port { publisher, service });
        Ok(())
    }

    /// Makes room for frames of `shape` once (a model's: [`FrameModel::shape`]), off the
    /// update path: checks the shared memory they need against `max_shared_memory` and
    /// loans (without sending) one frame of that size, which grows the data segment if
    /// needed. With `subscriber_buffer` auto, opens the service sized for them first if
    /// not open yet, or re-creates it with a smaller buffer when they do not fit and no
    /// subscriber is connected. Errors: [`IpcError::SharedMemory`], or iceoryx2 could not
    /// open the service or grow the segment.
    ///
    /// [`FrameModel::shape`]: axode_msg::frame::FrameModel::shape
    pub fn reserve(&mut self, shape: FrameShape) -> Result<(), IpcError> {
        let words = shape.words();
        if self.port.is_none() {
            self.open_port(Some(shape))?;
        } else if self.given.is_auto()
            && self.check_shared_memory(words).is_err()
            && self.subscriber_count() == 0
        {
            // Closed first, so that the service goes (no one else holds it) and is
            // created again with the buffer these frames fit.
            self.port = None;
            self.open_port(Some(shape))?;
        }
        self.check_shared_memory(words)?;
        if words > self.reserved_words {
            let port = self.port.as_ref().expect("opened above");
            let sample =
                port.publisher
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

    /// The subscriber buffer of the service (auto's choice, or the configured one);
    /// `None` while the service is not open (auto, before the first model).
    pub fn subscriber_buffer(&self) -> Option<usize> {
        self.port.as_ref().map(|_| self.config.subscriber_buffer)
    }

    /// The settings as given (`subscriber_buffer` maybe auto).
    pub fn settings(&self) -> &IpcConfig {
        &self.given
    }

    /// Shared memory frames of `shape` take with the service's settings: (samples,
    /// bytes of one sample, bytes in all); see [`IpcConfig::shared_memory`].
    pub fn shared_memory(&self, shape: FrameShape) -> (u64, u64, u64) {
        self.config
            .shared_memory(shape.words().saturating_mul(8), self.header_bytes)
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
        if self.port.is_none() {
            if let Err(e) = self.open_port(Some(shape)) {
                self.stats.failed += 1;
                return Err(e);
            }
        }
        if words > self.reserved_words {
            if let Err(e) = self.check_shared_memory(words) {
                self.stats.failed += 1;
                return Err(e);
            }
            self.reserved_words = words;
        }
        let port = self.port.as_ref().expect("opened above");
        let mut sample = match port.publisher.loan_slice_uninit(words) {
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
        self.port
            .as_ref()
            .map_or(0, |p| p.service.dynamic_config().number_of_subscribers())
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
        let Some(port) = self.port.as_ref() else {
            return Ok(());
        };
        port.publisher
            .update_connections()
            .map_err(|e| IpcError::Iceoryx {
                op: "update connections",
                detail: format!("{e:?}"),
            })
    }
}
