//! The hook between the node and the frame fan-out (issue 6): one
//! [`axode_msg::frame::AxisFrame`] per update on the iceoryx2 service through
//! [`axode_log::ipc::FramePublisher`], and optionally the built-in logger thread
//! ([`axode_log::logger::LoggerThread`]) in this process.
//!
//! - The frame is filled in place in shared memory ([`fill_frame_from`](axode_msg::frame::fill_frame_from): the stamp of
//!   the input JointState, every pair's ISA in `base_frame`, the node's class); sending
//!   never blocks, frames a full subscriber queue could not take are counted
//!   (`undelivered`, in the status line and the exit summary).
//! - Frames are sized by the model (layout v3: a slice of the model's
//!   [`FrameShape`](axode_msg::frame::FrameShape)). When a model is loaded the publisher makes room for its
//!   frames once ([`FramePublisher::reserve`](axode_log::ipc::FramePublisher::reserve)); a model beyond the frame's limits
//!   (1,000 links) or whose frames would need more than `ipc.max_shared_memory` gets no
//!   frames, with a warning that says which limit and which settings to change.
//! - iceoryx2's signal handling is off: the node owns SIGINT/SIGTERM.
//! - Settings: `logger_config` (a file in the format of config/logger.yaml, the one
//!   `axode_logger --config` reads) and the overrides `ipc.service_name`, `ipc.root_path`,
//!   `ipc.prefix`, `logger.output_dir`, `logger.formats` (see config/axode.yaml).
//! - Nothing here stops the node: a service that cannot be opened (settings that differ
//!   from a running logger's, a publisher limit) disables the fan-out with a warning; a
//!   built-in logger that fails or panics is reported and the node keeps publishing, on
//!   DDS and to the other subscribers. A bad `logger_config` file or override is an error
//!   at start, like any bad parameter.
//! - Dead subscribers (a logger killed with -9) are cleaned up every few seconds, so that
//!   their full queues stop counting as undelivered; a restarted logger resumes (with
//!   `ipc.history` > 0 it first gets the frames the publisher still holds).
//!
//! - Beside the frames, the side streams a bag needs to be replayed (issue 17,
//!   [`axode_log::ipc::records`]): at every model install (and re-selection) the model
//!   record (the robot description text as the node got it, the mechanism hash, the
//!   freedoms' names in frame order, the resolved input and description topics), and for
//!   every JointState the analyzer ingested, the message's CDR bytes with the sequence
//!   number of the frame computed next ([`FrameOutput::note_input`], encoded into a reused
//!   buffer and copied into a loaned sample: no allocation once grown). A replay of those
//!   messages, one frame per message as they came, into a fresh node on the same model
//!   recomputes the same frames bit for bit (the analyzer is deterministic: the same
//!   inputs in the same order give the same warm starts).
//!
//! Without the `ipc` cargo feature the node still accepts the parameters and warns when
//! `ipc.enabled` is true.

use super::engine::Analyzer;
use super::params::NodeParams;
use axode_msg::std::Time;

#[cfg(feature = "ipc")]
pub use imp::{resolve_config, FrameOutput};

/// Errors of the frame output's settings (`logger_config` and the overrides).
#[derive(Debug, thiserror::Error)]
pub enum FramesError {
    /// The `logger_config` file does not load.
    #[cfg(feature = "ipc")]
    #[error("parameter `logger_config`: {source}")]
    LoggerConfig {
        /// The cause.
        source: axode_log::logger::LoggerError,
    },
    /// A `logger.formats` item that is no format.
    #[error("parameter `logger.formats`: unknown `{format}`")]
    UnknownFormat {
        /// The item.
        format: String,
    },
    /// The iceoryx2 settings are invalid.
    #[cfg(feature = "ipc")]
    #[error(transparent)]
    Ipc(#[from] axode_log::ipc::IpcError),
}

/// The frame service of the node `fq_name` when nothing names one: `<fq_name>/frames`
/// without the leading slash (`axode/frames`, the logger's default, for `/axode`).
pub fn service_for_node(fq_name: &str) -> String {
    format!("{}/frames", fq_name.trim_start_matches('/'))
}

/// The names of the Mechanism's freedoms in frame order (the frame's positions and
/// rates): a one-freedom joint's name, `<joint>/<k>` for freedom k of a multi-freedom one.
pub fn freedom_names(mech: &axode_core::Mechanism) -> Vec<String> {
    let mut out = Vec::with_capacity(mech.freedoms());
    for j in mech.joints() {
        let dof = j.kind.dof();
        if dof == 1 {
            out.push(j.name.clone());
        } else {
            out.extend((0..dof).map(|k| format!("{}/{k}", j.name)));
        }
    }
    out
}

/// The robot description text of a model loaded from the file `path` (as the node's
/// `urdf_path`): the file, or for a YAML closure sidecar the URDF it names (the
/// sidecar's closures are not part of that text). Empty when it cannot be read or is
/// not a regular file of at most [`axode_core::urdf::MAX_INPUT_BYTES`].
pub fn description_of_file(path: &str) -> String {
    let p = std::path::Path::new(path);
    let read = |p: &std::path::Path| {
        axode_core::bounded::read_text(p, axode_core::urdf::MAX_INPUT_BYTES).unwrap_or_default()
    };
    let text = read(p);
    if text.is_empty() {
        return text;
    }
    if !matches!(p.extension().and_then(|e| e.to_str()), Some("yaml" | "yml")) {
        return text;
    }
    match axode_core::urdf::Sidecar::parse(&text, path) {
        Ok(axode_core::urdf::Sidecar {
            urdf: Some(urdf), ..
        }) => read(&p.parent().unwrap_or(std::path::Path::new(".")).join(urdf)),
        _ => String::new(),
    }
}
#[cfg(not(feature = "ipc"))]
pub use stub::FrameOutput;

#[cfg(feature = "ipc")]
mod imp {
    use super::*;
    use crate::{node_info, node_warn};
    use axode_log::ipc::{
        FramePublisher, InputRecord, ModelRecord, PublishStats, RecordPublisher, Stream,
    };
    use axode_log::logger::{Config, Format, LoggerThread};
    use axode_msg::cdr::Encoded;
    use axode_msg::frame::{fill_frame_from, FrameModel, FrameStamp};
    use axode_msg::sensor::JointState;
    use std::path::{Path, PathBuf};
    use std::time::{Duration, Instant};

    /// The configuration the node `fq_name` uses: `logger_config` (or the built-in
    /// defaults) with the non-empty overrides applied, checked. Without a file and without
    /// `ipc.service_name`, the service is named after the node, `<fq_name>/frames` without
    /// the leading slash: `axode/frames` (the logger's default) for the default node,
    /// `robot1/isa/frames` for `/robot1/isa`, so that two nodes on one machine never share
    /// a service by accident.
    pub fn resolve_config(p: &NodeParams, fq_name: &str) -> Result<Config, FramesError> {
        let mut c = if p.ipc.config_file.is_empty() {
            let mut c = Config::default();
            c.ipc.service_name = service_for_node(fq_name);
            c
        } else {
            Config::load(Path::new(&p.ipc.config_file))
                .map_err(|source| FramesError::LoggerConfig { source })?
        };
        if !p.ipc.service_name.is_empty() {
            c.ipc.service_name = p.ipc.service_name.clone();
        }
        if !p.ipc.root_path.is_empty() {
            c.ipc.root_path = Some(p.ipc.root_path.clone());
        }
        if !p.ipc.prefix.is_empty() {
            c.ipc.prefix = p.ipc.prefix.clone();
        }
        if !p.logger.output_dir.is_empty() {
            c.logger.output_dir = PathBuf::from(&p.logger.output_dir);
        }
        if !p.logger.formats.is_empty() {
            c.logger.formats = p
                .logger
                .formats
                .iter()
                .map(|f| match f.as_str() {
                    "rosbag2" => Ok(Format::Rosbag2),
                    "mcap" => Ok(Format::Mcap),
                    "csv" => Ok(Format::Csv),
                    other => Err(FramesError::UnknownFormat {
                        format: other.to_string(),
                    }),
                })
                .collect::<Result<_, _>>()?;
        }
        c.ipc.validate()?;
        // The checks iceoryx2 would otherwise make later with a less clear error.
        c.ipc.iceoryx_config()?;
        Ok(c)
    }

    /// The frame publisher, the frame model of the current mechanism and the built-in
    /// logger thread, each optional.
    pub struct FrameOutput {
        publisher: Option<FramePublisher>,
        model: Option<FrameModel>,
        logger: Option<LoggerThread>,
        service: String,
        fill_errors: u64,
        next_cleanup: Instant,
        /// The side streams (None when not opened).
        model_pub: Option<RecordPublisher>,
        input_pub: Option<RecordPublisher>,
        /// The current model's record (its description kept for re-selections).
        model_record: ModelRecord,
        /// The last JointState noted, encoded (reused).
        input_cdr: Encoded<JointState>,
        input_errors: u64,
        /// The built-in logger's settings and name until it is started.
        pending_logger: Option<(Config, String)>,
    }

    impl FrameOutput {
        /// Opens the service (and starts the built-in logger) as the parameters say.
        /// Errors only for bad settings; a service that cannot be opened is a warning.
        /// `first`: the model the node starts with, if any (with `ipc.subscriber_buffer`
        /// auto the service is sized for its frames; without one, at the first model).
        pub fn start(
            p: &NodeParams,
            node_name: &str,
            fq_name: &str,
            first: Option<&Analyzer>,
        ) -> Result<FrameOutput, FramesError> {
            let mut out = FrameOutput {
                publisher: None,
                model: None,
                logger: None,
                service: String::new(),
                fill_errors: 0,
                next_cleanup: Instant::now() + Duration::from_secs(2),
                model_pub: None,
                input_pub: None,
                model_record: ModelRecord::default(),
                input_cdr: Encoded::default(),
                input_errors: 0,
                pending_logger: None,
            };
            if !p.ipc.enabled {
                if p.logger.enabled {
                    node_warn!("logger.enabled needs ipc.enabled: the built-in logger is off");
                }
                return Ok(out);
            }
            let config = resolve_config(p, fq_name)?;
            out.service = config.ipc.service_name.clone();
            let pid = std::process::id();
            let shape = first.and_then(|e| {
                FrameModel::new(e.mechanism(), e.base_frame())
                    .ok()
                    .map(|m| m.shape())
            });
            let iox_name = format!("{node_name}_{pid}");
            let created = match shape {
                Some(shape) => FramePublisher::with_shape(&config.ipc, &iox_name, shape),
                None => FramePublisher::new(&config.ipc, &iox_name),
            };
            match created {
                Ok(publ) => {
                    node_info!(
                        "publishing frames on iceoryx2 service `{}` (root {}, prefix {}){}",
                        config.ipc.service_name,
                        config
                            .ipc
                            .root_path
                            .as_deref()
                            .unwrap_or("iceoryx2's default"),
                        config.ipc.prefix,
                        match publ.cleaned_dead_nodes() {
                            0 => String::new(),
                            n => format!("; cleaned up {n} dead iceoryx2 node(s)"),
                        }
                    );
                    // On the frame publisher's iceoryx2 node: one node per process.
                    for (stream, slot, tag) in [
                        (Stream::Model, &mut out.model_pub, "model"),
                        (Stream::Inputs, &mut out.input_pub, "inputs"),
                    ] {
                        match RecordPublisher::on_node(publ.iceoryx_node(), &config.ipc, stream) {
                            Ok(p) => *slot = Some(p),
                            Err(e) => node_warn!(
                                "no {tag} stream beside the frames (bags will lack it): {e}"
                            ),
                        }
                    }
                    out.publisher = Some(publ);
                }
                Err(e) => {
                    node_warn!("no frame fan-out (the node keeps running on DDS): {e}");
                    return Ok(out);
                }
            }
            if p.logger.enabled {
                out.pending_logger = Some((config, format!("{node_name}_logger_{pid}")));
                out.start_logger();
            }
            Ok(out)
        }

        /// Starts the built-in logger once the service is open (with
        /// `ipc.subscriber_buffer` auto and no model at start: at the first model).
        fn start_logger(&mut self) {
            if self
                .publisher
                .as_ref()
                .map_or(true, |p| p.subscriber_buffer().is_none())
            {
                return;
            }
            let Some((config, name)) = self.pending_logger.take() else {
                return;
            };
            match LoggerThread::spawn(config.clone(), &name) {
                Ok(t) => {
                    node_info!(
                        "built-in logger recording to {} ({:?}), session {}",
                        config.logger.output_dir.display(),
                        config.logger.formats,
                        t.session()
                    );
                    self.logger = Some(t);
                }
                Err(e) => {
                    node_warn!("the built-in logger did not start (the node keeps publishing): {e}")
                }
            }
        }

        /// The node's resolved input and description topics, recorded with every model.
        pub fn set_topics(&mut self, input_topic: &str, description_topic: &str) {
            self.model_record.input_topic = input_topic.to_string();
            self.model_record.description_topic = description_topic.to_string();
        }

        /// A new model: its frame model, and room for its frames in shared memory (a
        /// mechanism beyond the frame's limits, or whose frames need more shared memory
        /// than `ipc.max_shared_memory`, gets no frames, with a warning); then its model
        /// record is sent. `description`: the model's robot description text, `None` on a
        /// re-selection (the current model's is kept).
        pub fn set_model(&mut self, e: &Analyzer, description: Option<&str>) {
            if let Some(d) = description {
                self.model_record.description = d.to_string();
            }
            self.model_record.mechanism_hash = axode_msg::frame::mechanism_hash(e.mechanism());
            self.model_record.freedoms = super::freedom_names(e.mechanism());
            if let Some(p) = self.model_pub.as_mut() {
                if let Err(err) = p.publish(&self.model_record.to_bytes()) {
                    node_warn!("model record not sent: {err}");
                }
            }
            let Some(publ) = self.publisher.as_mut() else {
                return;
            };
            self.model = match FrameModel::new(e.mechanism(), e.base_frame()) {
                Ok(m) => match publ.reserve(m.shape()) {
                    Ok(()) => {
                        let (samples, chunk, need) = publ.shared_memory(m.shape());
                        let mib = |b: u64| b as f64 / (1u64 << 20) as f64;
                        node_info!(
                            "frames of {} bytes: ipc.subscriber_buffer {}{}, {samples} samples of {chunk} bytes = {:.1} MiB of shared memory (ipc.max_shared_memory {:.1} MiB)",
                            m.shape().words() * 8,
                            publ.subscriber_buffer().unwrap_or(0),
                            if publ.settings().is_auto() { " (auto)" } else { "" },
                            mib(need),
                            mib(publ.settings().max_shared_memory)
                        );
                        Some(m)
                    }
                    Err(err) => {
                        node_warn!("no frames for this model: {err}");
                        None
                    }
                },
                Err(err) => {
                    node_warn!("no frames for this model: {err}");
                    None
                }
            };
            self.start_logger();
        }

        /// Sends one JointState the analyzer ingested (it counted: some joint of the
        /// model was named), tagged with the sequence number of the next frame. Never
        /// blocks; no allocation once the buffers have grown to the message's size.
        pub fn note_input(&mut self, js: &JointState) {
            // A logger that connected since gets the model (the stream's history) first.
            self.model_connections();
            let (Some(ipub), Some(fpub)) = (self.input_pub.as_mut(), self.publisher.as_ref())
            else {
                return;
            };
            self.input_cdr.encode(js);
            let body = self.input_cdr.body();
            let frame_seq = fpub.next_sequence();
            let hash = self.model_record.mechanism_hash;
            let now = axode_log::ipc::now_ns();
            let len = InputRecord::len_for(body.len() + 4);
            let r = ipub.publish_with(len, |out| {
                InputRecord::write_into(
                    out,
                    0,
                    frame_seq,
                    hash,
                    js.header.stamp.sec,
                    js.header.stamp.nanosec,
                    now,
                    body,
                );
            });
            if let Err(err) = r {
                self.input_errors += 1;
                if self.input_errors.is_power_of_two() {
                    node_warn!(
                        "input not sent to the logger ({} so far): {err}",
                        self.input_errors
                    );
                }
            }
        }

        /// Delivers the model stream's history to subscribers connected since its last
        /// record (iceoryx2 does it on a send or on this call only).
        fn model_connections(&self) {
            if let Some(p) = &self.model_pub {
                if let Err(err) = p.update_connections() {
                    node_warn!("model stream: {err}");
                }
            }
        }

        /// Publishes the engine's last computed instant, stamped `stamp`. Never blocks.
        pub fn publish(&mut self, e: &Analyzer, stamp: Time) {
            let (Some(publ), Some(model)) = (self.publisher.as_mut(), self.model.as_ref()) else {
                return;
            };
            let stamp = FrameStamp {
                sec: stamp.sec,
                nanosec: stamp.nanosec,
            };
            let mut filled = Ok(());
            let sent = publ.publish_with(model.shape(), |f| {
                filled = fill_frame_from(e, model, stamp, f)
            });
            if let Err(err) = filled {
                self.fill_errors += 1;
                if self.fill_errors == 1 {
                    node_warn!("frame not filled: {err}");
                }
            }
            if let Err(err) = sent {
                let failed = publ.stats().failed;
                if failed == 1 || failed.is_power_of_two() {
                    node_warn!("frame not sent ({failed} so far): {err}");
                }
            }
        }

        /// Housekeeping, once per loop: a built-in logger that ended by itself is
        /// reported (and dropped); dead subscribers are cleaned up every 2 s; a logger
        /// connected since gets the current model.
        pub fn poll(&mut self) {
            self.model_connections();
            if self.logger.as_ref().is_some_and(|l| l.is_finished()) {
                let t = self.logger.take().expect("checked");
                match t.stop() {
                    Ok(s) => node_warn!(
                        "the built-in logger stopped by itself after {} frames; the node keeps publishing",
                        s.frames
                    ),
                    Err(e) => node_warn!(
                        "the built-in logger stopped: {e}; the node keeps publishing"
                    ),
                }
            }
            let now = Instant::now();
            if now >= self.next_cleanup {
                self.next_cleanup = now + Duration::from_secs(2);
                if let Some(p) = &self.publisher {
                    let (cleaned, _) = p.cleanup_dead_nodes();
                    if cleaned > 0 {
                        node_info!("cleaned up {cleaned} dead iceoryx2 node(s)");
                    }
                }
            }
        }

        /// The publisher's counters, if it runs.
        pub fn stats(&self) -> Option<PublishStats> {
            self.publisher.as_ref().map(|p| p.stats())
        }

        /// `frames N published, M undelivered` for the status line.
        pub fn status(&self) -> Option<String> {
            let p = self.publisher.as_ref()?;
            let s = p.stats();
            let failed = if s.failed > 0 {
                format!(", {} failed", s.failed)
            } else {
                String::new()
            };
            Some(format!(
                "frames {} published, {} undelivered{failed}, {} subscriber(s)",
                s.published,
                s.undelivered,
                p.subscriber_count()
            ))
        }

        /// Stops the built-in logger (it drains its queue and finishes its files), then
        /// prints the publisher's totals and closes the service.
        pub fn finish(mut self) {
            if let Some(t) = self.logger.take() {
                match t.stop() {
                    Ok(s) => node_info!(
                        "built-in logger: {} frames, {} missing, files {:?}; {} inputs, {} missing; {} model(s)",
                        s.frames,
                        s.missing,
                        s.files,
                        s.inputs,
                        s.inputs_missing,
                        s.descriptions
                    ),
                    Err(e) => node_warn!("built-in logger: {e}"),
                }
            }
            if let Some(p) = self.publisher.take() {
                let s = p.stats();
                node_info!(
                    "frames: {} published, {} delivered, {} undelivered, {} failed, {} with no subscriber (service `{}`)",
                    s.published,
                    s.deliveries,
                    s.undelivered,
                    s.failed,
                    s.unattended,
                    self.service
                );
            }
            for (tag, p) in [("inputs", &self.input_pub), ("models", &self.model_pub)] {
                if let Some(p) = p {
                    let (undelivered, failed) = p.losses();
                    node_info!(
                        "{tag} to the logger: {} sent, {undelivered} undelivered, {failed} failed",
                        p.published()
                    );
                }
            }
        }
    }
}

#[cfg(not(feature = "ipc"))]
mod stub {
    use super::*;

    /// Without the `ipc` feature: no frames.
    pub struct FrameOutput;

    impl FrameOutput {
        /// Warns when the parameters ask for frames.
        pub fn start(
            p: &NodeParams,
            _node_name: &str,
            _fq_name: &str,
            _first: Option<&Analyzer>,
        ) -> Result<FrameOutput, FramesError> {
            if p.ipc.enabled || p.logger.enabled {
                crate::node_warn!(
                    "built without the `ipc` feature: no iceoryx2 frames, no built-in logger"
                );
            }
            Ok(FrameOutput)
        }
        /// Nothing.
        pub fn set_topics(&mut self, _input_topic: &str, _description_topic: &str) {}
        /// Nothing.
        pub fn set_model(&mut self, _e: &Analyzer, _description: Option<&str>) {}
        /// Nothing.
        pub fn note_input(&mut self, _js: &axode_msg::sensor::JointState) {}
        /// Nothing.
        pub fn publish(&mut self, _e: &Analyzer, _stamp: Time) {}
        /// Nothing.
        pub fn poll(&mut self) {}
        /// None.
        pub fn status(&self) -> Option<String> {
            None
        }
        /// Nothing.
        pub fn finish(self) {}
    }
}

#[cfg(all(test, feature = "ipc"))]
mod tests {
    use super::*;
    use crate::engine::IngestJointState;
    use crate::params::{defaults, PairSelection, ParamValue};
    use crate::tests::screw_axis;
    use axode_core::isa::line_distance;
    use axode_core::math::vec3;
    use axode_msg::frame::{fill_frame_from, FrameModel};
    use axode_msg::frame::{FrameBuf, FrameStamp, MOTION_SCREW, MOTION_TRANSLATION};
    use axode_msg::sensor::JointState;

    fn engine(urdf: &str, base: &str) -> Analyzer {
        let path = format!("{}/../../urdf/{urdf}", env!("CARGO_MANIFEST_DIR"));
        let model = axode_core::urdf::load_file(std::path::Path::new(&path)).unwrap();
        Analyzer::new(model, base, &PairSelection::All).unwrap()
    }

    /// Every record of the frame is the node's `~/axes` entry of the same pair: in the
    /// base frame, with the node's class, at the measured rate.
    fn frame_matches_axes(urdf: &str, base: &str, joint: &str, q: f64, rate: f64) {
        let mut e = engine(urdf, base);
        e.ingest_state(&JointState {
            name: vec![joint.into()],
            position: vec![q],
            velocity: vec![rate],
            ..Default::default()
        })
        .unwrap();
        let c = e.compute().unwrap();
        assert!(!c.unit_rate);
        let model = FrameModel::new(e.mechanism(), e.base_frame()).unwrap();
        let mut f = FrameBuf::new(model.shape());
        fill_frame_from(&e, &model, FrameStamp { sec: 5, nanosec: 6 }, &mut f).unwrap();
        assert_eq!(f.frame_id(), e.base_frame());
        assert_eq!(f.stamp, FrameStamp { sec: 5, nanosec: 6 });
        assert_eq!(f.flags, 0, "measured rates");
        let mech = e.model().mechanism();
        assert_eq!(f.positions().len(), mech.freedoms());
        let j = e.model().joints()[e.model().joint_id(joint).unwrap()]
            .mech_joint
            .unwrap();
        assert_eq!(f.positions()[mech.joint(j).first_freedom], q);
        let pairs = e.pairs().to_vec();
        assert!(!pairs.is_empty());
        for p in &pairs {
            let m = screw_axis(&e, p).unwrap();
            let rec = f
                .pairs()
                .iter()
                .find(|r| {
                    (r.a as usize, r.b as usize) == (p.a.0, p.b.0)
                        || (r.a as usize, r.b as usize) == (p.b.0, p.a.0)
                })
                .unwrap_or_else(|| panic!("{}: not in the frame", p.label()));
            let d = vec3(rec.direction[0], rec.direction[1], rec.direction[2]);
            let md = vec3(m.direction.x, m.direction.y, m.direction.z);
            assert_eq!(rec.class, m.axis_class, "{}", p.label());
            assert_eq!(rec.motion, m.motion, "{}", p.label());
            assert!((rec.rate - m.rate).abs() < 1e-9, "{}", p.label());
            if rec.motion == MOTION_SCREW {
                assert!(d.cross(&md).norm() < 1e-9, "{}: direction", p.label());
                let pt = vec3(rec.point[0], rec.point[1], rec.point[2]);
                let mp = vec3(m.point.x, m.point.y, m.point.z);
                assert!(line_distance(pt, d, mp, md) < 1e-9, "{}: axis", p.label());
                assert!(pt.dot(&d).abs() < 1e-9, "{}: point is the foot", p.label());
                assert!((rec.pitch - m.pitch).abs() < 1e-9);
            } else if rec.motion == MOTION_TRANSLATION {
                assert!(d.cross(&md).norm() < 1e-9, "{}: direction", p.label());
            }
        }
    }

    #[test]
    fn frame_is_in_the_base_frame_with_the_nodes_class() {
        frame_matches_axes("fourbar.urdf", "", "crank_joint", 0.4, 2.0);
        frame_matches_axes("fourbar.urdf", "coupler", "crank_joint", 0.4, 2.0);
        frame_matches_axes("slider_crank.urdf", "crank", "crank_joint", 0.7, -1.5);
        frame_matches_axes("spherical_fourbar.urdf", "coupler", "crank_joint", 0.3, 1.0);
    }

    #[test]
    fn config_file_and_overrides() {
        let mut p = defaults();
        p.set(
            "logger_config",
            ParamValue::String(
                concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/logger.yaml").into(),
            ),
        );
        p.set("ipc.service_name", ParamValue::String("axode/x".into()));
        p.set("ipc.root_path", ParamValue::String("/tmp/axode_x".into()));
        p.set("logger.formats", ParamValue::parse_cli("[mcap, csv]"));
        let np = NodeParams::from_params(&p).unwrap();
        let c = resolve_config(&np, "/robot1/isa").unwrap();
        assert_eq!(c.ipc.service_name, "axode/x");
        assert_eq!(c.ipc.root_path.as_deref(), Some("/tmp/axode_x"));
        assert_eq!(c.ipc.history, 256, "from the file");
        assert_eq!(c.ipc.prefix, "axode_", "not overridden");
        use axode_log::logger::Format;
        assert_eq!(c.logger.formats, vec![Format::Mcap, Format::Csv]);
        // Empty parameters: exactly the built-in defaults (axode_logger without --config).
        let np = NodeParams::from_params(&defaults()).unwrap();
        assert_eq!(
            resolve_config(&np, "/axode").unwrap(),
            axode_log::logger::Config::default()
        );
        // ... except the service, named after the node.
        let c = resolve_config(&np, "/robot1/isa").unwrap();
        assert_eq!(c.ipc.service_name, "robot1/isa/frames");
        // With a file, the file's service (both sides read the same file).
        let mut p = defaults();
        p.set(
            "logger_config",
            ParamValue::String(
                concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/logger.yaml").into(),
            ),
        );
        let np = NodeParams::from_params(&p).unwrap();
        let c = resolve_config(&np, "/robot1/isa").unwrap();
        assert_eq!(c.ipc.service_name, "axode/frames");
        // Bad values are named.
        let mut p = defaults();
        p.set("logger.formats", ParamValue::String("rosbag2,bag".into()));
        assert!(NodeParams::from_params(&p)
            .unwrap_err()
            .to_string()
            .contains("bag"));
        let mut p = defaults();
        p.set("logger_config", ParamValue::String("/no/such.yaml".into()));
        let np = NodeParams::from_params(&p).unwrap();
        assert!(resolve_config(&np, "/axode")
            .unwrap_err()
            .to_string()
            .contains("logger_config"));
    }
}
