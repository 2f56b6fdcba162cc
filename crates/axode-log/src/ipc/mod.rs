//! Zero-copy fan-out of [`AxisFrame`]s through an iceoryx2 publish-subscribe service
//! (issue 6): the node publishes one frame per update ([`FramePublisher`], never
//! blocking), the built-in logger thread and any local process subscribe
//! ([`FrameSubscriber`], with gap detection by sequence number).
//!
//! Both sides must open the service with identical settings ([`IpcConfig`]): a
//! mismatch is reported as [`IpcError::Mismatch`] naming the setting. All of
//! iceoryx2's state (node and service files under `root_path`, shared memory under
//! `/dev/shm/<prefix>*`) is private to one `root_path` + `prefix`, so parallel tests
//! with their own values cannot collide. Stale resources of dead processes (kill -9)
//! are removed whenever a node is created ([`cleanup_dead_nodes`]).

mod publisher;
mod subscriber;

pub use publisher::{FramePublisher, PublishStats};
pub use subscriber::{FrameSubscriber, GapEvent, GapTracker, SequenceCheck};

use axode_msg::frame::AxisFrame;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError, PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use serde::{Deserialize, Serialize};

/// The iceoryx2 port factory of the frame service.
pub type FrameService =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, AxisFrame, ()>;

/// Settings of the frame service (the `ipc:` section of `config/logger.yaml`).
/// Publisher and every subscriber must agree on all of them except `poll_interval_us`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IpcConfig {
    /// iceoryx2 service name.
    pub service_name: String,
    /// Directory of iceoryx2's node and service files; `None`: iceoryx2's default (/tmp/iceoryx2).
    pub root_path: Option<String>,
    /// Prefix of every shared-memory object and file iceoryx2 creates.
    pub prefix: String,
    /// Frames each subscriber's queue holds (at 1 kHz, 1024 = 1 s of slack).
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
}

impl Default for IpcConfig {
    fn default() -> Self {
        IpcConfig {
            service_name: "axode/frames".into(),
            root_path: None,
            prefix: "axode_".into(),
            subscriber_buffer: 1024,
            history: 0,
            max_subscribers: 4,
            max_publishers: 2,
            max_nodes: 16,
            safe_overflow: false,
            poll_interval_us: 500,
        }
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
        if self.subscriber_buffer == 0 {
            return bad("subscriber_buffer", "must be at least 1");
        }
        if self.history > self.subscriber_buffer {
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
        let name = ServiceName::new(&self.service_name).map_err(|e| IpcError::Config {
            setting: "service_name",
            reason: format!("`{}`: {e:?}", self.service_name),
        })?;
        node.service_builder(&name)
            .publish_subscribe::<AxisFrame>()
            .subscriber_max_buffer_size(self.subscriber_buffer)
            .history_size(self.history)
            .max_subscribers(self.max_subscribers)
            .max_publishers(self.max_publishers)
            .max_nodes(self.max_nodes)
            .enable_safe_overflow(self.safe_overflow)
            .subscriber_max_borrowed_samples(2)
            .open_or_create()
            .map_err(|e| self.open_error(e))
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
                    "the payload type differs (this side: {} of {} bytes, frame layout v{})",
                    core::any::type_name::<AxisFrame>(),
                    AxisFrame::SIZE,
                    axode_msg::frame::FRAME_VERSION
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
