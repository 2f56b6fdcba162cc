//! Zero-copy fan-out of [`AxisFrame`]s through an iceoryx2 publish-subscribe service
//! (issue 6): the node publishes one frame per update ([`FramePublisher`], never
//! blocking), the built-in logger thread and any local process subscribe
//! ([`FrameSubscriber`], with gap detection by sequence number).
//!
//! The payload is a dynamic slice of [`FrameWord`]s (layout v3, issue 20): each sample
//! is one frame sized by its model ([`axode_msg::frame::FrameShape`]). The publisher
//! starts with room for frames of [`INITIAL_FRAME_SHAPE`] and grows its data segment
//! (iceoryx2's `AllocationStrategy::PowerOfTwo`) when a model needs more, once per model
//! ([`FramePublisher::reserve`], called when the node loads a model). Every sample the
//! service may hold then has that size: shared memory is about `samples x frame size`,
//! `samples` = `max_subscribers (subscriber_buffer + 2) + history + 2`; the publisher
//! refuses a model that would need more than `max_shared_memory`
//! ([`IpcError::SharedMemory`]).
//!
//! `subscriber_buffer` defaults to auto ([`SUBSCRIBER_BUFFER_AUTO`]): the publisher, which
//! creates the service, chooses the largest buffer (at most [`AUTO_BUFFER_MAX`]) with
//! which the frames of its model fit `max_shared_memory` ([`IpcConfig::auto_buffer`]),
//! and creates the service once it knows the model; an auto subscriber opens the service
//! as it exists and takes its buffer from the service's static configuration (and waits
//! for the publisher when the service does not exist yet: [`FrameSubscriber::new_waiting`]).
//!
//! Both sides must open the service with identical settings ([`IpcConfig`]): a
//! mismatch is reported as [`IpcError::Mismatch`] naming the setting. All of
//! iceoryx2's state (node and service files under `root_path`, shared memory under
//! `/dev/shm/<prefix>*`) is private to one `root_path` + `prefix`, so parallel tests
//! with their own values cannot collide. Stale resources of dead processes (kill -9)
//! are removed whenever a node is created ([`cleanup_dead_nodes`]).
//!
//! Beside the frames, two side streams carry what a bag needs to be replayed (issue 17,
//! [`records`], [`stream`]): the model (`<service_name>/model`, the robot description,
//! the freedoms' names, with history) and the JointStates the frames were computed from
//! (`<service_name>/inputs`). The frames stay as they are (zero-copy, layout v3).

mod publisher;
pub mod records;
pub mod stream;
mod subscriber;

pub use publisher::{FramePublisher, PublishStats};
pub use records::{InputRecord, ModelRecord, RecordError};
pub use stream::{RecordPublisher, RecordSubscriber, Stream};
pub use subscriber::{FrameSubscriber, GapEvent, GapTracker, PublisherSpan, SequenceCheck};

use axode_msg::frame::{AxisFrame, FrameShape, FrameWord, FRAME_TYPE_NAME};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError, PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use serde::{Deserialize, Serialize};

/// The iceoryx2 port factory of the frame service.
pub type FrameService =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [FrameWord], ()>;

/// The frames the publisher has room for before its first growth: those of a 16-link
/// mechanism with 48 freedoms and 1 KB of names (the v2 frame's limits, about 11 KB).
pub const INITIAL_FRAME_SHAPE: FrameShape = FrameShape {
    links: 16,
    freedoms: 48,
    names_bytes: 1024,
};

/// Settings of the frame service (the `ipc:` section of `config/logger.yaml`).
/// Publisher and every subscriber must agree on all of them except `poll_interval_us`
/// and `max_shared_memory`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IpcConfig {
    /// iceoryx2 service name.
    pub service_name: String,
    /// Directory of iceoryx2's node and service files; `None`: iceoryx2's default (/tmp/iceoryx2).
    pub root_path: Option<String>,
    /// Prefix of every shared-memory object and file iceoryx2 creates.
    pub prefix: String,
    /// Frames each subscriber's queue holds (at 1 kHz, 1024 = 1 s of slack);
    /// [`SUBSCRIBER_BUFFER_AUTO`] (0, `auto` in YAML, the default): chosen by the
    /// publisher per model, the largest that fits `max_shared_memory` (at most
    /// [`AUTO_BUFFER_MAX`]), taken by subscribers from the service.
    #[serde(
        deserialize_with = "buffer_from_yaml",
        serialize_with = "buffer_to_yaml"
    )]
    pub subscriber_buffer: usize,
    /// Frames the publisher keeps for late or restarted subscribers (<= `subscriber_buffer`).
    pub history: usize,
    /// Most subscribers (the built-in logger counts as one).
    pub max_subscribers: usize,
    /// Most publishers.
    pub max_publishers: usize,
    /// Most iceoryx2 nodes (processes or threads) with the service open.
    pub max_nodes: usize,
    /// When true, a full subscriber queue drops its oldest frame (the publisher cannot
    /// count it; the subscriber sees a gap). When false (default) the new frame is not
    /// delivered to that subscriber and the publisher counts it.
    pub safe_overflow: bool,
    /// How often a subscriber polls for frames (microseconds).
    pub poll_interval_us: u64,
    /// Most bytes of shared memory the publisher's frames may take (every sample the
    /// service may hold is one frame of the current model: see the module documentation).
    /// A model whose frames need more gets none, with an error naming the settings.
    pub max_shared_memory: u64,
}

impl Default for IpcConfig {
    fn default() -> Self {
        IpcConfig {
            service_name: "axode/frames".into(),
            root_path: None,
            prefix: "axode_".into(),
            subscriber_buffer: SUBSCRIBER_BUFFER_AUTO,
            history: 0,
            max_subscribers: 4,
            max_publishers: 2,
            max_nodes: 16,
            safe_overflow: false,
            poll_interval_us: 500,
            max_shared_memory: 1 << 30,
        }
    }
}

/// `subscriber_buffer` value of auto (`auto` in YAML): see [`IpcConfig::subscriber_buffer`].
pub const SUBSCRIBER_BUFFER_AUTO: usize = 0;
/// The largest buffer auto chooses (1 s at 1 kHz).
pub const AUTO_BUFFER_MAX: usize = 1024;

fn buffer_from_yaml<'de, D: serde::Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Buffer {
        Frames(usize),
        Word(String),
    }
    match Buffer::deserialize(d)? {
        Buffer::Frames(0) => Err(serde::de::Error::custom(
            "subscriber_buffer must be at least 1 (or `auto`)",
        )),
        Buffer::Frames(n) => Ok(n),
        Buffer::Word(w) if w == "auto" => Ok(SUBSCRIBER_BUFFER_AUTO),
        Buffer::Word(w) => Err(serde::de::Error::custom(format!(
            "subscriber_buffer `{w}`: a number of frames or `auto`"
        ))),
    }
}

fn buffer_to_yaml<S: serde::Serializer>(b: &usize, s: S) -> Result<S::Ok, S::Error> {
    match *b {
        SUBSCRIBER_BUFFER_AUTO => s.serialize_str("auto"),
        n => s.serialize_u64(n as u64),
    }
}

/// Parses a `--buffer` argument: a number of frames (at least 1) or `auto`.
pub fn parse_buffer(text: &str) -> Result<usize, String> {
    match text {
        "auto" => Ok(SUBSCRIBER_BUFFER_AUTO),
        _ => match text.parse::<usize>() {
            Ok(0) => Err("must be at least 1 (or `auto`)".into()),
            Ok(n) => Ok(n),
            Err(_) => Err(format!("`{text}`: a number of frames or `auto`")),
        },
    }
}

/// Errors of the frame service; each names what failed.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// A setting is not valid (empty name, bad path, history larger than the buffer...).
    #[error("invalid ipc setting `{setting}`: {reason}")]
    Config {
        /// The setting.
        setting: &'static str,
        /// Why.
        reason: String,
    },
    /// The service exists with settings that differ from ours.
    #[error("service `{service}` exists with different settings: {detail} (both sides must use the same `ipc:` settings in config/logger.yaml)")]
    Mismatch {
        /// The service name.
        service: String,
        /// Which setting differs, as iceoryx2 reports it.
        detail: String,
    },
    /// The service does not exist (open without create).
    #[error(
        "service `{service}` does not exist (is the node running with the same root_path/prefix?)"
    )]
    NoService {
        /// The service name.
        service: String,
    },
    /// The subscriber or publisher limit of the service is reached.
    #[error("service `{service}`: {what} limit reached ({limit})")]
    Limit {
        /// The service name.
        service: String,
        /// `subscribers`, `publishers` or `nodes`.
        what: &'static str,
        /// The configured limit.
        limit: usize,
    },
    /// The frames of a model would need more shared memory than `max_shared_memory`.
    #[error("frames of {frame_bytes} bytes need about {need} bytes of shared memory ({samples} samples of {chunk_bytes} bytes: max_subscribers {max_subscribers} x (subscriber_buffer {subscriber_buffer} + 2) + history {history} + 2), more than ipc.max_shared_memory {max}; lower ipc.subscriber_buffer, ipc.history or ipc.max_subscribers (the same in every process) or raise ipc.max_shared_memory")]
    SharedMemory {
        /// Bytes of one frame.
        frame_bytes: usize,
        /// Bytes of one sample (the frame and iceoryx2's header, rounded up to a power of two).
        chunk_bytes: u64,
        /// Samples the service may hold.
        samples: u64,
        /// `samples x chunk_bytes`.
        need: u64,
        /// `max_shared_memory`.
        max: u64,
        /// The settings that make `samples`.
        max_subscribers: usize,
        /// See `max_subscribers`.
        subscriber_buffer: usize,
        /// See `max_subscribers`.
        history: usize,
    },
    /// Any other iceoryx2 failure.
    #[error("iceoryx2 {op} failed: {detail}")]
    Iceoryx {
        /// The operation.
        op: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
}

impl IpcConfig {
    /// Checks the values that iceoryx2 would otherwise reject with a less clear error.
    pub fn validate(&self) -> Result<(), IpcError> {
        let bad = |setting, reason: &str| {
            Err(IpcError::Config {
                setting,
                reason: reason.into(),
            })
        };
        if self.service_name.is_empty() {
            return bad("service_name", "empty");
        }
        if !self.is_auto() && self.history > self.subscriber_buffer {
            return bad(
                "history",
                &format!(
                    "{} is larger than subscriber_buffer {}",
                    self.history, self.subscriber_buffer
                ),
            );
        }
        if self.max_subscribers == 0 || self.max_publishers == 0 || self.max_nodes == 0 {
            return bad(
                "max_subscribers/max_publishers/max_nodes",
                "must be at least 1",
            );
        }
        Ok(())
    }

    /// True when `subscriber_buffer` is auto ([`SUBSCRIBER_BUFFER_AUTO`]).
    pub fn is_auto(&self) -> bool {
        self.subscriber_buffer == SUBSCRIBER_BUFFER_AUTO
    }

    /// These settings with `subscriber_buffer` set to `buffer`.
    pub fn with_buffer(&self, buffer: usize) -> IpcConfig {
        IpcConfig {
            subscriber_buffer: buffer,
            ..self.clone()
        }
    }

    /// Auto's choice for frames of `frame_bytes` bytes (each sample `header_bytes` more,
    /// rounded up to a power of two): the largest `subscriber_buffer`, at most
    /// [`AUTO_BUFFER_MAX`] and at least `max(history, 1)`, with which they fit
    /// `max_shared_memory`. Error: [`IpcError::SharedMemory`] when even the smallest does
    /// not fit (it names that buffer).
    pub fn auto_buffer(&self, frame_bytes: usize, header_bytes: usize) -> Result<usize, IpcError> {
        let chunk = (frame_bytes as u64 + header_bytes as u64).next_power_of_two();
        let fit = self.max_shared_memory / chunk.max(1);
        let fixed = self.history as u64 + PUBLISHER_LOANS as u64;
        let per_subscriber = fit.saturating_sub(fixed) / (self.max_subscribers.max(1) as u64);
        let buffer = per_subscriber
            .saturating_sub(SUBSCRIBER_BORROWED as u64)
            .min(AUTO_BUFFER_MAX as u64) as usize;
        let least = self.history.max(1);
        if buffer < least {
            self.with_buffer(least)
                .check_shared_memory(frame_bytes, header_bytes)?;
        }
        Ok(buffer.max(least))
    }

    /// Shared memory frames of `frame_bytes` bytes need with these settings:
    /// (samples, bytes of one sample, samples x sample bytes).
    pub fn shared_memory(&self, frame_bytes: usize, header_bytes: usize) -> (u64, u64, u64) {
        let chunk = (frame_bytes as u64 + header_bytes as u64).next_power_of_two();
        let samples = self.samples();
        (samples, chunk, samples.saturating_mul(chunk))
    }

    /// Samples of the publisher's data segment: every subscriber's queue and borrowed
    /// samples, the history and the publisher's own loans (iceoryx2's worst case).
    pub fn samples(&self) -> u64 {
        (self.max_subscribers as u64)
            .saturating_mul(self.subscriber_buffer as u64 + SUBSCRIBER_BORROWED as u64)
            .saturating_add(self.history as u64)
            .saturating_add(PUBLISHER_LOANS as u64)
    }

    /// Checks that frames of `frame_bytes` bytes fit `max_shared_memory`, each sample
    /// taking `header_bytes` more (iceoryx2's headers) rounded up to a power of two (the
    /// allocation strategy).
    pub fn check_shared_memory(
        &self,
        frame_bytes: usize,
        header_bytes: usize,
    ) -> Result<(), IpcError> {
        let (samples, chunk, need) = self.shared_memory(frame_bytes, header_bytes);
        if need > self.max_shared_memory {
            return Err(IpcError::SharedMemory {
                frame_bytes,
                chunk_bytes: chunk,
                samples,
                need,
                max: self.max_shared_memory,
                max_subscribers: self.max_subscribers,
                subscriber_buffer: self.subscriber_buffer,
                history: self.history,
            });
        }
        Ok(())
    }

    /// The iceoryx2 configuration: our root path and prefix, dead-node cleanup on.
    pub fn iceoryx_config(&self) -> Result<iceoryx2::config::Config, IpcError> {
        self.validate()?;
        let mut c = iceoryx2::config::Config::default();
        if let Some(root) = &self.root_path {
            let p = Path::new(root.as_bytes()).map_err(|e| IpcError::Config {
                setting: "root_path",
                reason: format!("`{root}`: {e:?}"),
            })?;
            c.global.set_root_path(&p);
        }
        c.global.prefix = FileName::new(self.prefix.as_bytes()).map_err(|e| IpcError::Config {
            setting: "prefix",
            reason: format!("`{}`: {e:?}", self.prefix),
        })?;
        c.global.node.cleanup_dead_nodes_on_creation = true;
        c.global.service.cleanup_dead_nodes_on_open = true;
        Ok(c)
    }

    /// An iceoryx2 node with this configuration. `handle_signals`: let iceoryx2 catch
    /// SIGINT/SIGTERM (standalone tools); false where the application owns the signals.
    pub fn node(&self, name: &str, handle_signals: bool) -> Result<Node<ipc::Service>, IpcError> {
        let config = self.iceoryx_config()?;
        let mode = if handle_signals {
            SignalHandlingMode::HandleTerminationRequests
        } else {
            SignalHandlingMode::Disabled
        };
        let node_name = NodeName::new(name).map_err(|e| IpcError::Config {
            setting: "node name",
            reason: format!("`{name}`: {e:?}"),
        })?;
        NodeBuilder::new()
            .name(&node_name)
            .config(&config)
            .signal_handling_mode(mode)
            .create::<ipc::Service>()
            .map_err(|e| IpcError::Iceoryx {
                op: "node creation",
                detail: format!("{e:?}"),
            })
    }

    /// Opens the frame service, creating it if it does not exist yet, with exactly
    /// these settings; a service that exists with other settings gives
    /// [`IpcError::Mismatch`].
    pub fn open_service(&self, node: &Node<ipc::Service>) -> Result<FrameService, IpcError> {
        let name = self.frame_service_name()?;
        self.service_builder(node, &name)
            .subscriber_max_buffer_size(self.subscriber_buffer)
            .open_or_create()
            .map_err(|e| self.open_error(e))
    }

    fn frame_service_name(&self) -> Result<ServiceName, IpcError> {
        ServiceName::new(&self.service_name).map_err(|e| IpcError::Config {
            setting: "service_name",
            reason: format!("`{}`: {e:?}", self.service_name),
        })
    }

    /// The frame service's builder with every setting but the subscriber buffer.
    fn service_builder(
        &self,
        node: &Node<ipc::Service>,
        name: &ServiceName,
    ) -> iceoryx2::service::builder::publish_subscribe::Builder<[FrameWord], (), ipc::Service> {
        node.service_builder(name)
            .publish_subscribe::<[FrameWord]>()
            .history_size(self.history)
            .max_subscribers(self.max_subscribers)
            .max_publishers(self.max_publishers)
            .max_nodes(self.max_nodes)
            .enable_safe_overflow(self.safe_overflow)
            .subscriber_max_borrowed_samples(SUBSCRIBER_BORROWED)
    }

    /// Opens the frame service with these settings but whatever subscriber buffer it has
    /// (auto: [`IpcConfig::is_auto`]); when it does not exist and `create_buffer` is
    /// given, creates it with that buffer; else [`IpcError::NoService`]. The buffer of
    /// the service is in its static configuration ([`service_buffer`]).
    pub fn open_service_auto(
        &self,
        node: &Node<ipc::Service>,
        create_buffer: Option<usize>,
    ) -> Result<FrameService, IpcError> {
        let name = self.frame_service_name()?;
        let builder = || self.service_builder(node, &name);
        let open_err =
            |e| self.open_error(PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(e));
        // Two tries: another process may create it between our open and our create.
        for _ in 0..2 {
            match builder().open() {
                Ok(s) => return Ok(s),
                Err(PublishSubscribeOpenError::DoesNotExist) => {}
                Err(e) => return Err(open_err(e)),
            }
            let Some(buffer) = create_buffer else {
                return Err(IpcError::NoService {
                    service: self.service_name.clone(),
                });
            };
            match builder().subscriber_max_buffer_size(buffer).create() {
                Ok(s) => return Ok(s),
                Err(PublishSubscribeCreateError::AlreadyExists) => {}
                Err(e) => {
                    return Err(self.with_buffer(buffer).open_error(
                        PublishSubscribeOpenOrCreateError::PublishSubscribeCreateError(e),
                    ))
                }
            }
        }
        builder().open().map_err(open_err)
    }

    fn open_error(&self, e: PublishSubscribeOpenOrCreateError) -> IpcError {
        use PublishSubscribeOpenError as O;
        let service = self.service_name.clone();
        let mismatch = |detail: String| IpcError::Mismatch {
            service: service.clone(),
            detail,
        };
        match e {
            PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(o) => match o {
                O::IncompatibleTypes => mismatch(format!(
                    "the payload type differs (this side: slices of `{FRAME_TYPE_NAME}`, frame layout v{}, {}-byte header; a peer of another layout version cannot share the service)",
                    axode_msg::frame::FRAME_VERSION,
                    AxisFrame::HEADER_BYTES,
                )),
                O::DoesNotSupportRequestedMinBufferSize => mismatch(format!(
                    "subscriber_buffer: the service's is smaller than this side's {}",
                    self.subscriber_buffer
                )),
                O::DoesNotSupportRequestedMinHistorySize => mismatch(format!(
                    "history: the service's is smaller than this side's {}",
                    self.history
                )),
                O::DoesNotSupportRequestedAmountOfSubscribers => mismatch(format!(
                    "max_subscribers: the service's is smaller than this side's {}",
                    self.max_subscribers
                )),
                O::DoesNotSupportRequestedAmountOfPublishers => mismatch(format!(
                    "max_publishers: the service's is smaller than this side's {}",
                    self.max_publishers
                )),
                O::DoesNotSupportRequestedAmountOfNodes => mismatch(format!(
                    "max_nodes: the service's is smaller than this side's {}",
                    self.max_nodes
                )),
                O::IncompatibleOverflowBehavior => mismatch(format!(
                    "safe_overflow: this side has {}, the service the opposite",
                    self.safe_overflow
                )),
                O::DoesNotSupportRequestedMinSubscriberBorrowedSamples => {
                    mismatch("subscriber borrowed samples".into())
                }
                O::IncompatibleMessagingPattern => {
                    mismatch("the service is not publish-subscribe".into())
                }
                O::IncompatibleAttributes => mismatch("service attributes".into()),
                O::DoesNotExist => IpcError::NoService { service },
                O::ExceedsMaxNumberOfNodes => IpcError::Limit {
                    service,
                    what: "nodes",
                    limit: self.max_nodes,
                },
                other => IpcError::Iceoryx {
                    op: "service open",
                    detail: format!("{other:?}"),
                },
            },
            PublishSubscribeOpenOrCreateError::PublishSubscribeCreateError(
                PublishSubscribeCreateError::SubscriberBufferMustBeLargerThanHistorySize,
            ) => IpcError::Config {
                setting: "history",
                reason: "must not exceed subscriber_buffer".into(),
            },
            other => IpcError::Iceoryx {
                op: "service open",
                detail: format!("{other:?}"),
            },
        }
    }
}

/// The subscriber buffer of an open frame service (its static configuration).
pub fn service_buffer(service: &FrameService) -> usize {
    service.static_config().subscriber_max_buffer_size()
}

/// Bytes iceoryx2 puts before each frame in a sample (its header; no user header).
pub fn sample_header_bytes() -> usize {
    std::mem::size_of::<iceoryx2::service::header::publish_subscribe::Header>()
}

/// Samples a subscriber may hold borrowed at once.
const SUBSCRIBER_BORROWED: usize = 2;
/// Samples the publisher may have loaned at once.
pub(crate) const PUBLISHER_LOANS: usize = 2;

/// Removes the stale resources (shared memory, node and service files) of dead
/// processes under this configuration's root and prefix; returns (cleaned, failed).
pub fn cleanup_dead_nodes(node: &Node<ipc::Service>) -> (u64, u64) {
    let s = node.try_cleanup_dead_nodes();
    (s.cleanups, s.failed_cleanups)
}

/// Wall-clock nanoseconds since the epoch (the clock of `publish_time_ns`).
pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ipc::{FramePublisher, FrameSubscriber};

    /// The payload of a layout v2 peer: one fixed-size frame of 11,008 bytes.
    #[repr(C)]
    #[derive(Debug, ZeroCopySend)]
    #[type_name("axode::frame::AxisFrame/v2")]
    struct AxisFrameV2 {
        words: [u64; 1376],
    }

    fn private(tag: &str) -> (IpcConfig, std::path::PathBuf) {
        let pid = std::process::id();
        let dir = std::env::temp_dir().join(format!("axode_ipc_{tag}_{pid}"));
        let _ = std::fs::remove_dir_all(&dir);
        let cfg = IpcConfig {
            service_name: format!("axode/test/{tag}/{pid}"),
            root_path: Some(dir.join("iox").display().to_string()),
            prefix: format!("u{tag}{pid}_"),
            subscriber_buffer: 16,
            ..IpcConfig::default()
        };
        (cfg, dir)
    }

    fn open_v2(
        cfg: &IpcConfig,
        node: &Node<ipc::Service>,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<
            ipc::Service,
            AxisFrameV2,
            (),
        >,
        PublishSubscribeOpenOrCreateError,
    > {
        node.service_builder(&ServiceName::new(&cfg.service_name).unwrap())
            .publish_subscribe::<AxisFrameV2>()
            .subscriber_max_buffer_size(cfg.subscriber_buffer)
            .history_size(cfg.history)
            .max_subscribers(cfg.max_subscribers)
            .max_publishers(cfg.max_publishers)
            .max_nodes(cfg.max_nodes)
            .enable_safe_overflow(cfg.safe_overflow)
            .subscriber_max_borrowed_samples(SUBSCRIBER_BORROWED)
            .open_or_create()
    }

    #[test]
    fn a_v2_peer_and_this_side_refuse_each_other_naming_the_layout() {
        // A v2 node holds the service: this side's subscriber and publisher are refused.
        let (cfg, dir) = private("v2old");
        let node = cfg.node("v2", false).unwrap();
        let v2 = open_v2(&cfg, &node).unwrap();
        let e = FrameSubscriber::new(&cfg, "v3", false)
            .err()
            .expect("refused");
        let msg = e.to_string();
        assert!(matches!(e, IpcError::Mismatch { .. }), "{msg}");
        for what in [
            "payload type",
            "frame layout v3",
            FRAME_TYPE_NAME,
            &cfg.service_name,
        ] {
            assert!(msg.contains(what), "`{what}` not in: {msg}");
        }
        let e = FramePublisher::new(&cfg, "v3pub").err().expect("refused");
        assert!(e.to_string().contains("frame layout v3"), "{e}");
        drop(v2);
        drop(node);
        // This side holds it: a v2 peer cannot open it.
        let (cfg, dir2) = private("v2new");
        let _publisher = FramePublisher::new(&cfg, "v3pub").unwrap();
        let node = cfg.node("v2", false).unwrap();
        let r = open_v2(&cfg, &node).map(|_| ());
        assert!(
            matches!(
                r,
                Err(
                    PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                        PublishSubscribeOpenError::IncompatibleTypes
                    )
                )
            ),
            "{r:?}"
        );
        let _ = std::fs::remove_dir_all(dir);
        let _ = std::fs::remove_dir_all(dir2);
    }

    #[test]
    fn shared_memory_is_counted_per_sample() {
        let c = IpcConfig::default().with_buffer(1024);
        // 4 x (1024 + 2) + 0 + 2
        assert_eq!(c.samples(), 4106);
        // 50 links: 90 KB frames in 128 KiB samples fit 1 GiB; 200 links do not.
        c.check_shared_memory(92_000, 64).unwrap();
        let e = c.check_shared_memory(1_443_576, 64).unwrap_err();
        assert!(
            e.to_string().contains("4106 samples of 2097152 bytes"),
            "{e}"
        );
    }

    #[test]
    fn auto_chooses_the_largest_buffer_that_fits() {
        let c = IpcConfig::default();
        assert!(c.is_auto());
        // Small frames: the cap.
        assert_eq!(c.auto_buffer(1_000, 64).unwrap(), AUTO_BUFFER_MAX);
        assert_eq!(c.auto_buffer(92_000, 64).unwrap(), AUTO_BUFFER_MAX);
        // 200 links: 2 MiB samples, 512 fit 1 GiB: 4 x (125 + 2) + 2 = 510.
        let b = c.auto_buffer(1_443_576, 64).unwrap();
        assert_eq!(b, 125);
        c.with_buffer(b).check_shared_memory(1_443_576, 64).unwrap();
        c.with_buffer(b + 1)
            .check_shared_memory(1_443_576, 64)
            .unwrap_err();
        // Nothing fits: the error names the smallest buffer (the history).
        let tight = IpcConfig {
            history: 64,
            max_shared_memory: 64 << 20,
            ..IpcConfig::default()
        };
        let e = tight.auto_buffer(1_443_576, 64).unwrap_err().to_string();
        assert!(
            e.contains("subscriber_buffer 64") && e.contains("history 64"),
            "{e}"
        );
        // YAML: `auto`, a number, and 0 or a word refused.
        let y: IpcConfig = serde_yaml::from_str("subscriber_buffer: auto").unwrap();
        assert!(y.is_auto());
        let y: IpcConfig = serde_yaml::from_str("subscriber_buffer: 100").unwrap();
        assert_eq!(y.subscriber_buffer, 100);
        assert!(serde_yaml::from_str::<IpcConfig>("subscriber_buffer: 0").is_err());
        assert!(serde_yaml::from_str::<IpcConfig>("subscriber_buffer: big").is_err());
        assert_eq!(parse_buffer("auto"), Ok(SUBSCRIBER_BUFFER_AUTO));
        assert_eq!(parse_buffer("7"), Ok(7));
        assert!(parse_buffer("0").is_err());
    }
}
