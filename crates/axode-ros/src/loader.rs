//! A model reload off the main loop: the URDF parse and `Analyzer::new` of a big model
//! (about 60–90 ms in release at 200 links, several times that in debug) run on a worker
//! thread, so the loop keeps taking joint states, answering the parameter services and
//! printing the status line; the current model serves until the new one is ready.
//!
//! [`Loader::start`] spawns one worker per request; a newer request (or a model
//! installed synchronously) supersedes the one in flight: its result is dropped unread,
//! only the latest is ever installed. [`Loader::poll`], once per turn of the loop, hands
//! the finished result to the node, which installs it or logs why it failed (the
//! previous model stays).
//!
//! The worker is born with SIGINT and SIGTERM blocked (they stay the main thread's, see
//! [`signals`](super::signals)), and runs with normal scheduling (`SCHED_OTHER`) even when the node's threads
//! run `SCHED_FIFO` (`thread_priority`): a FIFO worker would hold the loop's CPU.
//!
//! `AXODE_LOAD_GATE=<file>` (tests only): a worker holds its finished result until the
//! file exists (at most 120 s), so that a test can act while a load is in flight.

use super::engine::Analyzer;
use super::error::LoadError;
use super::params::NodeParams;
use std::sync::mpsc::{self, Receiver, TryRecvError};
use std::time::{Duration, Instant};

/// A model to build: what `build` parses, where it comes from, and the description text
/// (what the logger records).
#[derive(Clone, Debug)]
pub struct ModelSource {
    kind: Kind,
    /// Where the model comes from (`robot_description`, a file, a topic).
    pub origin: String,
    /// The description text.
    pub text: String,
}

#[derive(Clone, Debug)]
enum Kind {
    /// URDF text (a parameter, a message, the built-in model).
    Text,
    /// A file: a URDF or a YAML closure sidecar naming one.
    File(String),
}

impl ModelSource {
    /// URDF text from `origin`.
    pub fn text(text: String, origin: &str) -> ModelSource {
        ModelSource {
            kind: Kind::Text,
            origin: origin.to_string(),
            text,
        }
    }

    /// The file `path`, read now (a file that cannot be read is refused here, before
    /// any worker); the parse is [`ModelSource::build`]'s.
    pub fn file(path: &str) -> Result<ModelSource, LoadError> {
        // Type and size checked before reading (a FIFO or /dev/zero is refused).
        let limit = axode_core::urdf::MAX_INPUT_BYTES;
        axode_core::bounded::read_text(std::path::Path::new(path), limit).map_err(|e| {
            LoadError::UrdfPath {
                path: path.to_string(),
                message: e.to_string(),
            }
        })?;
        Ok(ModelSource {
            kind: Kind::File(path.to_string()),
            origin: path.to_string(),
            text: super::frames::description_of_file(path),
        })
    }

    /// Big enough to be built on a worker ([`BACKGROUND_LOAD_BYTES`]).
    pub fn is_big(&self) -> bool {
        self.text.len() > BACKGROUND_LOAD_BYTES
    }

    /// The analyzer of the model with the parameters' base frame, pairs and tolerances.
    pub fn build(&self, p: &NodeParams) -> Result<Analyzer, LoadError> {
        match &self.kind {
            Kind::Text => super::load_engine(&self.text, &self.origin, p),
            Kind::File(path) => super::load_file_engine(path, p),
        }
    }
}

/// Descriptions longer than this (bytes) are built on a worker; smaller ones (the
/// four-bar's 2.5 kB, a 30-link model) take a millisecond or two and load in the call,
/// where a URDF that does not load refuses the parameter set. A 200-link scissor lift
/// is about 150 kB.
pub const BACKGROUND_LOAD_BYTES: usize = 32 * 1024;

/// A finished load.
#[derive(Debug)]
pub struct Loaded {
    /// The analyzer, or why there is none.
    pub result: Result<Analyzer, LoadError>,
    /// What was built.
    pub source: ModelSource,
    /// The parameters it was built with.
    pub params: NodeParams,
    /// From [`Loader::start`] to the result.
    pub took: Duration,
}

#[derive(Debug)]
struct Pending {
    rx: Receiver<Result<Analyzer, LoadError>>,
    source: ModelSource,
    params: NodeParams,
    started: Instant,
}

/// The load in flight, if any (at most one is ever installed: the latest).
#[derive(Debug, Default)]
pub struct Loader {
    pending: Option<Pending>,
}

impl Loader {
    /// Builds `source` with `p` on a new worker thread, superseding the load in flight.
    pub fn start(&mut self, source: ModelSource, p: &NodeParams) {
        let (tx, rx) = mpsc::sync_channel(1);
        let (src, params) = (source.clone(), p.clone());
        let gate = std::env::var_os("AXODE_LOAD_GATE");
        // SIGINT and SIGTERM stay the main thread's (see `signals`): the worker is born
        // with them blocked.
        let blocked = super::signals::block_stop_signals();
        let spawned = std::thread::Builder::new()
            .name("axode-load".into())
            .spawn(move || {
                normal_scheduling();
                let result = src.build(&params);
                if let Some(gate) = gate {
                    let t0 = Instant::now();
                    while !std::path::Path::new(&gate).exists()
                        && t0.elapsed() < Duration::from_secs(120)
                    {
                        std::thread::sleep(Duration::from_millis(10));
                    }
                }
                // The receiver is gone if a newer load superseded this one.
                let _ = tx.send(result);
            });
        drop(blocked);
        let started = Instant::now();
        match spawned {
            Ok(_) => {
                self.pending = Some(Pending {
                    rx,
                    source,
                    params: p.clone(),
                    started,
                })
            }
            Err(e) => {
                // No thread: built here, handed out by the next poll.
                crate::node_warn!("cannot start a loader thread ({e}): loading in the loop");
                let (tx, rx) = mpsc::sync_channel(1);
                let _ = tx.send(source.build(p));
                self.pending = Some(Pending {
                    rx,
                    source,
                    params: p.clone(),
                    started,
                });
            }
        }
    }

    /// Drops the load in flight (a model installed meanwhile supersedes it).
    pub fn cancel(&mut self) {
        self.pending = None;
    }

    /// Is a load in flight?
    pub fn pending(&self) -> bool {
        self.pending.is_some()
    }

    /// The finished load, once.
    pub fn poll(&mut self) -> Option<Loaded> {
        let p = self.pending.as_ref()?;
        let result = match p.rx.try_recv() {
            Ok(r) => r,
            Err(TryRecvError::Empty) => return None,
            Err(TryRecvError::Disconnected) => Err(LoadError::Worker),
        };
        let p = self.pending.take().expect("pending");
        Some(Loaded {
            result,
            took: p.started.elapsed(),
            source: p.source,
            params: p.params,
        })
    }
}

/// The calling thread back to `SCHED_OTHER` (a no-op when it is already).
fn normal_scheduling() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: `param` is a valid sched_param; pid 0 is the calling thread.
    unsafe {
        if libc::sched_getscheduler(0) != libc::SCHED_OTHER {
            libc::sched_setscheduler(0, libc::SCHED_OTHER, &param);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{defaults, NodeParams};
    use axode_core::generate::{Family, Generated};

    fn wait(l: &mut Loader) -> Loaded {
        let t0 = Instant::now();
        loop {
            if let Some(done) = l.poll() {
                return done;
            }
            assert!(t0.elapsed() < Duration::from_secs(120), "no result");
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    #[test]
    fn the_latest_load_wins_and_a_failure_is_a_result() {
        let p = NodeParams::from_params(&defaults()).unwrap();
        let big = Generated::with_links(Family::ScissorLift, 120, 3).urdf;
        let small = Generated::with_links(Family::ScissorLift, 10, 3).urdf;
        assert!(ModelSource::text(big.clone(), "a").is_big());
        assert!(!ModelSource::text(small, "s").is_big());
        let mut l = Loader::default();
        assert!(l.poll().is_none() && !l.pending());
        l.start(ModelSource::text(big.clone(), "first"), &p);
        l.start(ModelSource::text(big.clone(), "second"), &p);
        assert!(l.pending());
        let done = wait(&mut l);
        assert_eq!(done.source.origin, "second");
        let e = done.result.unwrap();
        assert_eq!(e.model().mechanism().links().len(), 120);
        assert!(!l.pending() && l.poll().is_none());
        // The first one's result never comes.
        std::thread::sleep(Duration::from_millis(50));
        assert!(l.poll().is_none());

        // A big text that does not parse: an error, handed out like a model.
        let broken = big.replacen("</robot>", "", 1);
        l.start(ModelSource::text(broken, "broken"), &p);
        assert!(matches!(wait(&mut l).result, Err(LoadError::Urdf(_))));
        // Cancelled: nothing is handed out.
        l.start(ModelSource::text(big, "cancelled"), &p);
        l.cancel();
        assert!(!l.pending() && l.poll().is_none());
    }

    #[test]
    fn an_unreadable_file_is_refused_before_any_worker() {
        let e = ModelSource::file("/nonexistent/axode.urdf").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("cannot read urdf_path /nonexistent/axode.urdf: "),
            "{e}"
        );
    }
}
