//! The iceoryx2 services of the side streams ([`super::records`]): byte-slice
//! publish-subscribe services named after the frame service, `<service_name>/model` and
//! `<service_name>/inputs`, with the frame service's limits (`max_subscribers`,
//! `max_publishers`, `max_nodes`). The inputs service has the frames' queue, history
//! and overflow settings (an input is lost exactly when a frame would be); the model
//! service keeps [`MODEL_HISTORY`] record for late subscribers and a short queue that
//! drops its oldest record when full (only the newest model matters).
//!
//! A publisher loans a slice of the record's size: the data segment grows (power of
//! two) for a record larger than any before, otherwise sending allocates nothing.

use super::records::record_sequence;
use super::{now_ns, GapTracker, IpcConfig, IpcError, SequenceCheck};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::BackpressureAction;
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Records the model service keeps for subscribers that connect later.
pub const MODEL_HISTORY: usize = 1;
/// The model service's subscriber queue.
pub const MODEL_BUFFER: usize = 8;

/// Which side stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stream {
    /// `<service_name>/model`.
    Model,
    /// `<service_name>/inputs`.
    Inputs,
}

impl Stream {
    /// The service name of this stream beside the frame service `frames`.
    pub fn service_name(self, frames: &str) -> String {
        match self {
            Stream::Model => format!("{frames}/model"),
            Stream::Inputs => format!("{frames}/inputs"),
        }
    }

    /// The service settings: the frame service's with this stream's queue and history.
    pub fn config(self, frames: &IpcConfig) -> IpcConfig {
        let mut c = frames.clone();
        c.service_name = self.service_name(&frames.service_name);
        if c.is_auto() {
            // Records are small: auto's largest buffer.
            c.subscriber_buffer = super::AUTO_BUFFER_MAX;
        }
        if self == Stream::Model {
            c.subscriber_buffer = MODEL_BUFFER;
            c.history = MODEL_HISTORY;
            c.safe_overflow = true;
        }
        c
    }

    fn initial_bytes(self) -> usize {
        match self {
            Stream::Model => 64 * 1024,
            Stream::Inputs => 4 * 1024,
        }
    }
}

type ByteService =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [u8], ()>;

fn open(config: &IpcConfig, node: &Node<ipc::Service>) -> Result<ByteService, IpcError> {
    let name = ServiceName::new(&config.service_name).map_err(|e| IpcError::Config {
        setting: "service_name",
        reason: format!("`{}`: {e:?}", config.service_name),
    })?;
    node.service_builder(&name)
        .publish_subscribe::<[u8]>()
        .subscriber_max_buffer_size(config.subscriber_buffer)
        .history_size(config.history)
        .max_subscribers(config.max_subscribers)
        .max_publishers(config.max_publishers)
        .max_nodes(config.max_nodes)
        .enable_safe_overflow(config.safe_overflow)
        .subscriber_max_borrowed_samples(2)
        .open_or_create()
        .map_err(|e| IpcError::Mismatch {
            service: config.service_name.clone(),
            detail: format!("{e:?}"),
        })
}

/// Publishes the records of one side stream; never blocks (a full subscriber queue
/// drops the new record for that subscriber, who sees the gap in the sequence numbers).
/// Not `Send`: create it on the thread that publishes.
pub struct RecordPublisher {
    // Field order is drop order: the port before the service before the node.
    publisher: Publisher<ipc::Service, [u8], ()>,
    _service: ByteService,
    _node: Option<Node<ipc::Service>>,
    sequence: u64,
    failed: u64,
    undelivered: Arc<AtomicU64>,
}

impl RecordPublisher {
    /// Opens (or creates) the stream's service beside the frame service of `config`, on
    /// an iceoryx2 node of its own.
    pub fn new(config: &IpcConfig, stream: Stream, node_name: &str) -> Result<Self, IpcError> {
        let node = config.node(node_name, false)?;
        let mut p = Self::on_node(&node, config, stream)?;
        p._node = Some(node);
        Ok(p)
    }

    /// The same on an existing iceoryx2 node (the frame publisher's: one node per
    /// process, so a dead process leaves one node to clean up).
    pub fn on_node(
        node: &Node<ipc::Service>,
        config: &IpcConfig,
        stream: Stream,
    ) -> Result<Self, IpcError> {
        let config = stream.config(config);
        let service = open(&config, node)?;
        let undelivered = Arc::new(AtomicU64::new(0));
        let counter = undelivered.clone();
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(stream.initial_bytes())
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .max_loaned_samples(2)
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .set_backpressure_handler(move |_info: &iceoryx2::port::BackpressureInfo| {
                counter.fetch_add(1, Ordering::Relaxed);
                BackpressureAction::DiscardData
            })
            .create()
            .map_err(|e| IpcError::Iceoryx {
                op: "publisher creation",
                detail: format!("{e:?}"),
            })?;
        Ok(RecordPublisher {
            publisher,
            _service: service,
            _node: None,
            sequence: 0,
            failed: 0,
            undelivered,
        })
    }

    /// Sends a record of `len` bytes that `fill` writes (all of it; it starts zeroed),
    /// with the next sequence number written at bytes 8..16 after `fill`. Returns the
    /// subscribers reached. A record shorter than 16 bytes is refused.
    pub fn publish_with(
        &mut self,
        len: usize,
        fill: impl FnOnce(&mut [u8]),
    ) -> Result<usize, IpcError> {
        if len < 16 {
            return Err(IpcError::Config {
                setting: "record",
                reason: format!("{len} bytes, shorter than a record header"),
            });
        }
        let seq = self.sequence;
        self.sequence += 1;
        let sample = match self.publisher.loan_slice(len) {
            Ok(s) => s,
            Err(e) => {
                self.failed += 1;
                return Err(IpcError::Iceoryx {
                    op: "loan",
                    detail: format!("{e:?}"),
                });
            }
        };
        let mut sample = sample;
        let bytes = sample.payload_mut();
        fill(bytes);
        bytes[8..16].copy_from_slice(&seq.to_le_bytes());
        sample.send().map_err(|e| {
            self.failed += 1;
            IpcError::Iceoryx {
                op: "send",
                detail: format!("{e:?}"),
            }
        })
    }

    /// Sends `record` as it is but for its sequence number.
    pub fn publish(&mut self, record: &[u8]) -> Result<usize, IpcError> {
        self.publish_with(record.len(), |b| b.copy_from_slice(record))
    }

    /// Records given a sequence number so far.
    pub fn published(&self) -> u64 {
        self.sequence
    }

    /// (record, subscriber) deliveries dropped because that subscriber's queue was full,
    /// and records not sent at all.
    pub fn losses(&self) -> (u64, u64) {
        (self.undelivered.load(Ordering::Relaxed), self.failed)
    }

    /// Delivers pending history to newly connected subscribers.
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

/// A subscriber of one side stream with gap detection by the records' sequence numbers.
/// Not `Send`: create it on the thread that receives.
pub struct RecordSubscriber {
    subscriber: Subscriber<ipc::Service, [u8], ()>,
    _service: ByteService,
    _node: Option<Node<ipc::Service>>,
    tracker: GapTracker,
    malformed: u64,
}

impl RecordSubscriber {
    /// Opens (or creates) the stream's service and subscribes, asking for its history,
    /// on an iceoryx2 node of its own.
    pub fn new(config: &IpcConfig, stream: Stream, node_name: &str) -> Result<Self, IpcError> {
        let node = config.node(node_name, false)?;
        let mut s = Self::on_node(&node, config, stream)?;
        s._node = Some(node);
        Ok(s)
    }

    /// The same on an existing iceoryx2 node (the frame subscriber's).
    pub fn on_node(
        node: &Node<ipc::Service>,
        config: &IpcConfig,
        stream: Stream,
    ) -> Result<Self, IpcError> {
        let config = stream.config(config);
        let service = open(&config, node)?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(config.subscriber_buffer)
            .history_request(config.history)
            .create()
            .map_err(|e| IpcError::Iceoryx {
                op: "subscriber creation",
                detail: format!("{e:?}"),
            })?;
        Ok(RecordSubscriber {
            subscriber,
            _service: service,
            _node: None,
            tracker: GapTracker::default(),
            malformed: 0,
        })
    }

    /// Takes up to `max` queued records, calling `f` on each (in shared memory) with its
    /// sequence check and the time it was taken. A record without a sequence number is
    /// counted ([`RecordSubscriber::malformed`]) and not passed on.
    pub fn receive(
        &mut self,
        max: usize,
        mut f: impl FnMut(&[u8], SequenceCheck, u64),
    ) -> Result<usize, IpcError> {
        let mut n = 0;
        while n < max {
            let sample = self.subscriber.receive().map_err(|e| IpcError::Iceoryx {
                op: "receive",
                detail: format!("{e:?}"),
            })?;
            let Some(sample) = sample else { break };
            n += 1;
            let data = sample.payload();
            let Some(seq) = record_sequence(data) else {
                self.malformed += 1;
                continue;
            };
            let check = self.tracker.check(sample.origin().value(), seq);
            f(data, check, now_ns());
        }
        Ok(n)
    }

    /// Gap bookkeeping so far.
    pub fn tracker(&self) -> &GapTracker {
        &self.tracker
    }

    /// Records too short to carry a sequence number, or that the caller could not read
    /// ([`RecordSubscriber::count_malformed`]).
    pub fn malformed(&self) -> u64 {
        self.malformed
    }

    /// Counts one record the caller could not read.
    pub fn count_malformed(&mut self) {
        self.malformed += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ipc::records::ModelRecord;

    fn private(tag: &str) -> (IpcConfig, std::path::PathBuf) {
        let pid = std::process::id();
        let dir = std::env::temp_dir().join(format!("axode_stream_{tag}_{pid}"));
        let _ = std::fs::remove_dir_all(&dir);
        let cfg = IpcConfig {
            service_name: format!("axode/test/stream/{tag}/{pid}"),
            root_path: Some(dir.join("iox").display().to_string()),
            prefix: format!("s{tag}{pid}_"),
            subscriber_buffer: 4,
            ..IpcConfig::default()
        };
        (cfg, dir)
    }

    fn record(seq_hint: u8) -> Vec<u8> {
        let mut r = vec![seq_hint; 24];
        r[..8].copy_from_slice(b"AXINPUT1");
        r
    }

    #[test]
    fn lost_inputs_are_counted_by_sequence() {
        let (cfg, dir) = private("gaps");
        let mut publ = RecordPublisher::new(&cfg, Stream::Inputs, "p").unwrap();
        let mut sub = RecordSubscriber::new(&cfg, Stream::Inputs, "s").unwrap();
        publ.update_connections().unwrap();
        // 10 records into a queue of 4: the last 6 are not delivered (safe_overflow off).
        for i in 0..10 {
            publ.publish(&record(i)).unwrap();
        }
        let mut seen = Vec::new();
        sub.receive(100, |d, check, _| {
            seen.push((record_sequence(d).unwrap(), check, d[16]))
        })
        .unwrap();
        assert_eq!(seen.iter().map(|s| s.0).collect::<Vec<_>>(), [0, 1, 2, 3]);
        // The payload is the record's but for the sequence number.
        assert_eq!(seen[2].2, 2);
        assert_eq!(publ.losses().0, 6);
        publ.publish(&record(10)).unwrap();
        let mut checks = Vec::new();
        sub.receive(100, |_, check, _| checks.push(check)).unwrap();
        assert_eq!(checks, [SequenceCheck::Gap { first: 4, last: 9 }]);
        assert_eq!((sub.tracker().received, sub.tracker().missing), (5, 6));
        // Too short to carry a sequence number: refused by the publisher.
        assert!(publ.publish(&[0; 8]).is_err());
        drop((sub, publ));
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn a_late_subscriber_gets_the_newest_model() {
        let (cfg, dir) = private("late");
        let mut publ = RecordPublisher::new(&cfg, Stream::Model, "p").unwrap();
        for h in [1u64, 2] {
            let m = ModelRecord {
                mechanism_hash: h,
                description: format!("<robot name=\"r{h}\"/>"),
                ..ModelRecord::default()
            };
            publ.publish(&m.to_bytes()).unwrap();
        }
        let mut sub = RecordSubscriber::new(&cfg, Stream::Model, "s").unwrap();
        publ.update_connections().unwrap();
        let mut got = Vec::new();
        sub.receive(100, |d, check, _| {
            got.push((ModelRecord::parse(d).unwrap(), check))
        })
        .unwrap();
        assert_eq!(got.len(), 1, "{got:?}");
        assert_eq!(got[0].0.mechanism_hash, 2);
        assert_eq!(got[0].0.sequence, 1);
        assert_eq!(got[0].1, SequenceCheck::First { sequence: 1 });
        drop((sub, publ));
        let _ = std::fs::remove_dir_all(dir);
    }
}
