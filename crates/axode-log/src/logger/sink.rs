//! Output files: MCAP with the ROS 2 profile (plain or as a rosbag2 directory with
//! `metadata.yaml`), and CSV. Rotation by size or time; chunks flushed on a timer so a
//! killed logger leaves a file readable up to its last flushed chunk.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Errors of the output files; each names the file and, for an I/O failure, what kind
/// it is ([`write_failure`]): `disk full (ENOSPC)`, `disk quota exceeded (EDQUOT)`,
/// `file too large (EFBIG)` or `I/O error (<kind>)`.
#[derive(Debug, thiserror::Error)]
pub enum SinkError {
    /// A file or directory could not be created or written.
    #[error("{}: `{path}`: {source}", write_failure(source))]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The MCAP writer failed (an I/O error is found in its source chain, also inside
    /// the compression stream, and named like [`SinkError::Io`]).
    #[error("{}", mcap_message(path, source))]
    Mcap {
        /// The file.
        path: String,
        /// mcap's error.
        source: mcap::McapError,
    },
}

impl SinkError {
    /// The I/O error behind this one, if any (walking the source chain).
    pub fn io_error(&self) -> Option<&std::io::Error> {
        match self {
            SinkError::Io { source, .. } => Some(source),
            SinkError::Mcap { source, .. } => io_in_chain(source),
        }
    }

    /// True when the file system is full (ENOSPC, EDQUOT or EFBIG): nothing more can
    /// be written there.
    pub fn is_storage_full(&self) -> bool {
        self.io_error().is_some_and(is_storage_full)
    }

    /// The file that failed.
    pub fn path(&self) -> &str {
        match self {
            SinkError::Io { path, .. } | SinkError::Mcap { path, .. } => path,
        }
    }
}

/// The first [`std::io::Error`] in `e`'s source chain (`e` itself included).
pub fn io_in_chain<'a>(e: &'a (dyn std::error::Error + 'static)) -> Option<&'a std::io::Error> {
    let mut cur: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(c) = cur {
        if let Some(io) = c.downcast_ref::<std::io::Error>() {
            return Some(io);
        }
        cur = c.source();
    }
    None
}

const ENOSPC: i32 = 28;
const EFBIG: i32 = 27;
const EDQUOT: i32 = 122;

/// True for ENOSPC, EDQUOT and EFBIG (also as `ErrorKind::StorageFull`/`FileTooLarge`,
/// matched by name: they are not stable before Rust 1.83).
pub fn is_storage_full(e: &std::io::Error) -> bool {
    matches!(e.raw_os_error(), Some(ENOSPC | EDQUOT | EFBIG))
        || matches!(
            format!("{:?}", e.kind()).as_str(),
            "StorageFull" | "QuotaExceeded" | "FileTooLarge"
        )
}

/// What kind of failure `e` is, in words: `disk full (ENOSPC)`, `disk quota exceeded
/// (EDQUOT)`, `file too large (EFBIG)`, else `I/O error (<ErrorKind>)`.
pub fn write_failure(e: &std::io::Error) -> String {
    let kind = format!("{:?}", e.kind());
    match (e.raw_os_error(), kind.as_str()) {
        (Some(ENOSPC), _) | (_, "StorageFull") => "disk full (ENOSPC)".into(),
        (Some(EDQUOT), _) | (_, "QuotaExceeded") => "disk quota exceeded (EDQUOT)".into(),
        (Some(EFBIG), _) | (_, "FileTooLarge") => "file too large (EFBIG)".into(),
        _ => format!("I/O error ({kind})"),
    }
}

fn mcap_message(path: &str, e: &mcap::McapError) -> String {
    match io_in_chain(e) {
        Some(io) => format!("{}: MCAP `{path}`: {io}", write_failure(io)),
        None => format!("MCAP `{path}`: {e}"),
    }
}

/// A file that refuses every write, flush and seek after its first failure (with the
/// same error): a file cut by a full disk stays cut where the disk refused it, with
/// nothing appended after the cut (the MCAP writer's summary and footer, written on
/// drop, included), so that it reads, and recovers, up to its last complete record.
pub(crate) struct GuardedFile {
    file: File,
    failed: Option<(std::io::ErrorKind, Option<i32>)>,
}

impl GuardedFile {
    pub(crate) fn new(file: File) -> Self {
        GuardedFile { file, failed: None }
    }

    fn refuse(&self) -> std::io::Result<()> {
        match self.failed {
            None => Ok(()),
            Some((_, Some(code))) => Err(std::io::Error::from_raw_os_error(code)),
            Some((kind, None)) => Err(std::io::Error::new(
                kind,
                "an earlier write to this file failed",
            )),
        }
    }

    fn note<T>(&mut self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r {
            if e.kind() != std::io::ErrorKind::Interrupted {
                self.failed = Some((e.kind(), e.raw_os_error()));
            }
        }
        r
    }
}

impl Write for GuardedFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.refuse()?;
        let r = self.file.write(buf);
        self.note(r)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.refuse()?;
        let r = self.file.flush();
        self.note(r)
    }
}

impl std::io::Seek for GuardedFile {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.refuse()?;
        let r = self.file.seek(pos);
        self.note(r)
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SinkError + '_ {
    move |source| SinkError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Rotation and flush policy.
#[derive(Clone, Copy, Debug)]
pub struct Policy {
    /// Target chunk size (bytes, uncompressed).
    pub chunk_bytes: u64,
    /// Longest time between flushes (a killed logger loses at most this much).
    pub flush_interval: Duration,
    /// Start a new file after this many bytes (0: never).
    pub max_bytes: u64,
    /// Start a new file after this long (zero: never).
    pub max_duration: Duration,
}

struct Topic {
    type_name: &'static str,
    qos: String,
    count: u64,
}

struct OpenFile {
    writer: mcap::Writer<BufWriter<GuardedFile>>,
    path: PathBuf,
    channels: BTreeMap<String, u16>,
    schemas: BTreeMap<&'static str, u16>,
    opened: Instant,
    bytes: u64,
    count: u64,
    start_ns: u64,
    end_ns: u64,
}

/// Summary of one finished MCAP file.
#[derive(Clone, Debug, PartialEq)]
pub struct FileInfo {
    /// Its path.
    pub path: PathBuf,
    /// Messages in it.
    pub messages: u64,
    /// First log time (ns since the epoch).
    pub start_ns: u64,
    /// Last log time.
    pub end_ns: u64,
}

/// An MCAP output (ROS 2 profile, CDR channels, `ros2msg` schemas), optionally a rosbag2
/// directory: `<dir>/<name>_<i>.mcap` plus `metadata.yaml` rewritten at every rotation
/// and at [`McapSink::finish`].
pub struct McapSink {
    dir: PathBuf,
    name: String,
    rosbag2: bool,
    policy: Policy,
    file: Option<OpenFile>,
    index: u32,
    finished: Vec<FileInfo>,
    topics: BTreeMap<String, Topic>,
    qos: BTreeMap<String, String>,
    default_qos: String,
    last_flush: Instant,
}

impl McapSink {
    /// A new output. `rosbag2`: `dir` becomes a rosbag2 bag directory (created; it must
    /// not exist yet), else the files are `<dir>/<name>_<i>.mcap`.
    pub fn create(
        dir: &Path,
        name: &str,
        rosbag2: bool,
        policy: Policy,
    ) -> Result<Self, SinkError> {
        if rosbag2 && dir.exists() {
            return Err(SinkError::Io {
                path: dir.display().to_string(),
                source: std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    "the bag directory already exists",
                ),
            });
        }
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let mut s = McapSink {
            dir: dir.to_path_buf(),
            name: name.to_string(),
            rosbag2,
            policy,
            file: None,
            index: 0,
            finished: Vec::new(),
            topics: BTreeMap::new(),
            qos: BTreeMap::new(),
            default_qos: String::new(),
            last_flush: Instant::now(),
        };
        s.open_next()?;
        s.write_metadata()?;
        Ok(s)
    }

    fn open_next(&mut self) -> Result<(), SinkError> {
        let path = self.dir.join(format!("{}_{}.mcap", self.name, self.index));
        self.index += 1;
        let f = File::create(&path).map_err(io(&path))?;
        let opts = mcap::WriteOptions::new()
            .profile("ros2")
            .library("axode_logger")
            .compression(None)
            .chunk_size(Some(self.policy.chunk_bytes.max(1024)));
        let writer = mcap::Writer::with_options(
            BufWriter::with_capacity(1 << 16, GuardedFile::new(f)),
            opts,
        )
        .map_err(|e| mcap_err(&path, e))?;
        self.file = Some(OpenFile {
            writer,
            path,
            channels: BTreeMap::new(),
            schemas: BTreeMap::new(),
            opened: Instant::now(),
            bytes: 0,
            count: 0,
            start_ns: 0,
            end_ns: 0,
        });
        Ok(())
    }

    /// The `offered_qos_profiles` of `topic` ([`super::qos::Profile::yaml`]), written in
    /// its channel's metadata and in metadata.yaml; set before its first message.
    pub fn set_qos(&mut self, topic: &str, offered_qos_profiles: String) {
        self.qos.insert(topic.to_string(), offered_qos_profiles);
    }

    /// The `offered_qos_profiles` of topics without their own ([`McapSink::set_qos`]);
    /// empty (rosbag2's "none recorded") until set.
    pub fn set_default_qos(&mut self, offered_qos_profiles: String) {
        self.default_qos = offered_qos_profiles;
    }

    /// Writes one CDR message on `topic` of type `type_name` with `ros2msg` `schema`.
    /// `sequence` is the frame's; `log_ns` the receive time; `publish_ns` the stamp.
    #[allow(clippy::too_many_arguments)]
    pub fn write(
        &mut self,
        topic: &str,
        type_name: &'static str,
        schema: &'static str,
        sequence: u64,
        log_ns: u64,
        publish_ns: u64,
        data: &[u8],
    ) -> Result<(), SinkError> {
        self.rotate_if_due()?;
        let qos = self.qos.get(topic).unwrap_or(&self.default_qos);
        let f = self.file.as_mut().expect("an open file");
        let channel = match f.channels.get(topic) {
            Some(&c) => c,
            None => {
                let sid = match f.schemas.get(type_name) {
                    Some(&s) => s,
                    None => {
                        let s = f
                            .writer
                            .add_schema(type_name, "ros2msg", schema.as_bytes())
                            .map_err(|e| mcap_err(&f.path, e))?;
                        f.schemas.insert(type_name, s);
                        s
                    }
                };
                let mut meta = BTreeMap::new();
                meta.insert("offered_qos_profiles".to_string(), qos.clone());
                let c = f
                    .writer
                    .add_channel(sid, topic, "cdr", &meta)
                    .map_err(|e| mcap_err(&f.path, e))?;
                f.channels.insert(topic.to_string(), c);
                c
            }
        };
        f.writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: sequence as u32,
                    log_time: log_ns,
                    publish_time: publish_ns,
                },
                data,
            )
            .map_err(|e| mcap_err(&f.path, e))?;
        if f.count == 0 {
            f.start_ns = log_ns;
        }
        f.start_ns = f.start_ns.min(log_ns);
        f.end_ns = f.end_ns.max(log_ns);
        f.count += 1;
        f.bytes += data.len() as u64 + 31;
        self.topics
            .entry(topic.to_string())
            .or_insert_with(|| Topic {
                type_name,
                qos: qos.clone(),
                count: 0,
            })
            .count += 1;
        Ok(())
    }

    /// Flushes the current chunk to the OS when the flush interval has passed (call it
    /// once per poll). Returns true when it flushed.
    pub fn tick(&mut self) -> Result<bool, SinkError> {
        if self.last_flush.elapsed() < self.policy.flush_interval {
            return Ok(false);
        }
        self.flush()?;
        Ok(true)
    }

    /// Ends the current chunk and hands everything written so far to the OS.
    pub fn flush(&mut self) -> Result<(), SinkError> {
        self.last_flush = Instant::now();
        if let Some(f) = self.file.as_mut() {
            f.writer.flush().map_err(|e| mcap_err(&f.path, e))?;
        }
        Ok(())
    }

    fn rotate_if_due(&mut self) -> Result<(), SinkError> {
        let f = self.file.as_ref().expect("an open file");
        let p = self.policy;
        let due = f.count > 0
            && ((p.max_bytes > 0 && f.bytes >= p.max_bytes)
                || (!p.max_duration.is_zero() && f.opened.elapsed() >= p.max_duration));
        if due {
            self.close_file()?;
            self.open_next()?;
            self.write_metadata()?;
        }
        Ok(())
    }

    fn close_file(&mut self) -> Result<(), SinkError> {
        if let Some(mut f) = self.file.take() {
            f.writer.finish().map_err(|e| mcap_err(&f.path, e))?;
            let mut w = f.writer.into_inner();
            w.flush().map_err(io(&f.path))?;
            self.finished.push(FileInfo {
                path: f.path,
                messages: f.count,
                start_ns: f.start_ns,
                end_ns: f.end_ns,
            });
        }
        Ok(())
    }

    /// Finishes the current file (summary, footer) and the bag's metadata; returns
    /// every file written.
    pub fn finish(mut self) -> Result<Vec<FileInfo>, SinkError> {
        self.close_file()?;
        self.write_metadata()?;
        Ok(std::mem::take(&mut self.finished))
    }

    /// Every file of this output so far: those finished and the one being written.
    pub fn paths(&self) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = self.finished.iter().map(|f| f.path.clone()).collect();
        v.extend(self.current_path().map(Path::to_path_buf));
        v
    }

    /// Files finished so far (rotation).
    pub fn finished_files(&self) -> &[FileInfo] {
        &self.finished
    }

    /// The file being written.
    pub fn current_path(&self) -> Option<&Path> {
        self.file.as_ref().map(|f| f.path.as_path())
    }

    /// `metadata.yaml` of a rosbag2 directory (version 5, storage `mcap`): every file so
    /// far (the open one included, with its counts so far).
    fn write_metadata(&self) -> Result<(), SinkError> {
        if !self.rosbag2 {
            return Ok(());
        }
        let mut files: Vec<FileInfo> = self.finished.clone();
        if let Some(f) = &self.file {
            files.push(FileInfo {
                path: f.path.clone(),
                messages: f.count,
                start_ns: f.start_ns,
                end_ns: f.end_ns,
            });
        }
        let fname = |p: &Path| p.file_name().unwrap().to_string_lossy().to_string();
        let names: Vec<String> = files.iter().map(|f| fname(&f.path)).collect();
        let listed: Vec<BagFile> = files
            .iter()
            .zip(&names)
            .map(|(f, name)| BagFile {
                name,
                start_ns: f.start_ns,
                end_ns: f.end_ns,
                messages: f.messages,
            })
            .collect();
        let topics: Vec<BagTopic> = self
            .topics
            .iter()
            .map(|(name, t)| BagTopic {
                name,
                type_name: t.type_name,
                offered_qos_profiles: &t.qos,
                messages: t.count,
            })
            .collect();
        let y = bag_metadata_yaml(&listed, &topics);
        let path = self.dir.join("metadata.yaml");
        let tmp = self.dir.join(".metadata.yaml.tmp");
        std::fs::write(&tmp, y).map_err(io(&tmp))?;
        std::fs::rename(&tmp, &path).map_err(io(&path))?;
        Ok(())
    }
}

/// One file of a rosbag2 directory, as `metadata.yaml` lists it.
pub(crate) struct BagFile<'a> {
    /// File name, relative to the directory.
    pub name: &'a str,
    /// Log time of its first and last message (ns).
    pub start_ns: u64,
    pub end_ns: u64,
    /// Messages in it.
    pub messages: u64,
}

/// One topic of a rosbag2 directory: name, type, messages over all files.
pub(crate) struct BagTopic<'a> {
    pub name: &'a str,
    pub type_name: &'a str,
    /// The channel's `offered_qos_profiles` (YAML text, maybe empty).
    pub offered_qos_profiles: &'a str,
    pub messages: u64,
}

/// `metadata.yaml` of a rosbag2 directory (version 5, storage `mcap`), as the sink writes
/// it at every rotation and `axode_logger recover` rebuilds it: the bag's time span is
/// that of the files holding messages.
pub(crate) fn bag_metadata_yaml(files: &[BagFile], topics: &[BagTopic]) -> String {
    let with_msgs = || files.iter().filter(|f| f.messages > 0);
    let start = with_msgs().map(|f| f.start_ns).min().unwrap_or(0);
    let end = with_msgs().map(|f| f.end_ns).max().unwrap_or(0);
    let total: u64 = files.iter().map(|f| f.messages).sum();
    let mut y = String::new();
    y.push_str("rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n");
    y.push_str(&format!(
        "  duration:\n    nanoseconds: {}\n  starting_time:\n    nanoseconds_since_epoch: {}\n  message_count: {}\n",
        end.saturating_sub(start),
        start,
        total
    ));
    y.push_str("  topics_with_message_count:\n");
    for t in topics {
        y.push_str(&format!(
            "    - topic_metadata:\n        name: {}\n        type: {}\n        serialization_format: cdr\n        offered_qos_profiles: {}\n      message_count: {}\n",
            t.name,
            t.type_name,
            super::qos::quoted(t.offered_qos_profiles),
            t.messages
        ));
    }
    if topics.is_empty() {
        y.push_str("    []\n");
    }
    y.push_str("  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n");
    for f in files {
        y.push_str(&format!("    - {}\n", f.name));
    }
    y.push_str("  files:\n");
    for f in files {
        y.push_str(&format!(
            "    - path: {}\n      starting_time:\n        nanoseconds_since_epoch: {}\n      duration:\n        nanoseconds: {}\n      message_count: {}\n",
            f.name,
            f.start_ns,
            f.end_ns.saturating_sub(f.start_ns),
            f.messages
        ));
    }
    y
}

fn mcap_err(path: &Path, e: mcap::McapError) -> SinkError {
    SinkError::Mcap {
        path: path.display().to_string(),
        source: e,
    }
}

/// A CSV output for spreadsheets: one row per (frame, pair), header
/// `sequence,stamp_sec,stamp_nanosec,a,b,motion,class,dx,dy,dz,px,py,pz,pitch,rate`
/// ([`CsvSink::HEADER`]) then the frame's joints: `<freedom>.position` for every
/// freedom, then `<freedom>.rate` for every freedom (the names of the model's freedoms,
/// [`crate::ipc::ModelRecord::freedoms`]; `freedom<i>` when the model is not known), the
/// same values on every row of a frame. A file holds the frames of one set of freedoms:
/// when it changes (another model) the next file starts, with its own header.
/// Rotates like the MCAP output (`<dir>/<name>_<i>.csv`); flushed on the same timer.
pub struct CsvSink {
    dir: PathBuf,
    name: String,
    policy: Policy,
    out: BufWriter<GuardedFile>,
    path: PathBuf,
    index: u32,
    bytes: u64,
    opened: Instant,
    last_flush: Instant,
    files: Vec<PathBuf>,
    columns: Vec<String>,
    /// `columns` are `freedom<i>` (the model was not known).
    generic: bool,
    line: String,
}

/// `s` as one CSV field (quoted when it holds a comma, a quote or a line break).
pub fn csv_field(s: &str) -> std::borrow::Cow<'_, str> {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\"")).into()
    } else {
        s.into()
    }
}

impl CsvSink {
    /// The header line's first columns (then the joint columns).
    pub const HEADER: &'static str =
        "sequence,stamp_sec,stamp_nanosec,a,b,motion,class,dx,dy,dz,px,py,pz,pitch,rate";

    /// A new CSV output in `dir`.
    pub fn create(dir: &Path, name: &str, policy: Policy) -> Result<Self, SinkError> {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let (out, path) = Self::open(dir, name, 0, &[])?;
        Ok(CsvSink {
            dir: dir.to_path_buf(),
            name: name.to_string(),
            policy,
            out,
            files: vec![path.clone()],
            path,
            index: 1,
            bytes: 0,
            opened: Instant::now(),
            last_flush: Instant::now(),
            columns: Vec::new(),
            generic: false,
            line: String::new(),
        })
    }

    /// The header line of a file whose frames have the freedoms `columns`.
    pub fn header(columns: &[String]) -> String {
        let mut h = Self::HEADER.to_string();
        for suffix in ["position", "rate"] {
            for c in columns {
                h.push(',');
                h.push_str(&csv_field(&format!("{c}.{suffix}")));
            }
        }
        h
    }

    fn open(
        dir: &Path,
        name: &str,
        i: u32,
        columns: &[String],
    ) -> Result<(BufWriter<GuardedFile>, PathBuf), SinkError> {
        let path = dir.join(format!("{name}_{i}.csv"));
        let f = File::create(&path).map_err(io(&path))?;
        let mut w = BufWriter::new(GuardedFile::new(f));
        writeln!(w, "{}", Self::header(columns)).map_err(io(&path))?;
        Ok((w, path))
    }

    fn next_file(&mut self) -> Result<(), SinkError> {
        self.out.flush().map_err(io(&self.path))?;
        if self.bytes == 0 {
            // Nothing but the header yet: the same file again, with the new header.
            let (out, _) = Self::open(&self.dir, &self.name, self.index - 1, &self.columns)?;
            self.out = out;
            return Ok(());
        }
        let (out, path) = Self::open(&self.dir, &self.name, self.index, &self.columns)?;
        self.index += 1;
        self.out = out;
        self.files.push(path.clone());
        self.path = path;
        self.bytes = 0;
        self.opened = Instant::now();
        Ok(())
    }

    /// Appends the rows of one frame, whose freedoms are named `freedoms` (in frame
    /// order; `None`: not known, `freedom<i>`).
    pub fn write(
        &mut self,
        frame: &axode_msg::frame::AxisFrame,
        freedoms: Option<&[String]>,
    ) -> Result<(), SinkError> {
        use std::fmt::Write as _;
        let f = frame.shape().freedoms;
        let same = match freedoms {
            Some(names) => names.len() == f && self.columns[..] == names[..],
            None => self.generic && self.columns.len() == f,
        };
        if !same {
            self.generic = freedoms.is_none();
            self.columns = match freedoms {
                Some(names) => (0..f)
                    .map(|i| {
                        names
                            .get(i)
                            .cloned()
                            .unwrap_or_else(|| format!("freedom{i}"))
                    })
                    .collect(),
                None => (0..f).map(|i| format!("freedom{i}")).collect(),
            };
            self.next_file()?;
        }
        let p = self.policy;
        if self.bytes > 0
            && ((p.max_bytes > 0 && self.bytes >= p.max_bytes)
                || (!p.max_duration.is_zero() && self.opened.elapsed() >= p.max_duration))
        {
            let (out, path) = Self::open(&self.dir, &self.name, self.index, &self.columns)?;
            self.out.flush().map_err(io(&self.path))?;
            self.index += 1;
            self.out = out;
            self.files.push(path.clone());
            self.path = path;
            self.bytes = 0;
            self.opened = Instant::now();
        }
        // The joint columns, once per frame: an absent value (beyond the frame's
        // counts) is an empty field.
        let mut joints = String::new();
        let (q, qd) = (frame.positions(), frame.rates());
        for values in [q, qd] {
            for i in 0..f {
                joints.push(',');
                if let Some(v) = values.get(i) {
                    let _ = write!(joints, "{v:e}");
                }
            }
        }
        for r in frame.pairs() {
            let line = &mut self.line;
            line.clear();
            let _ = writeln!(
                line,
                "{},{},{},{},{},{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}{joints}",
                frame.sequence,
                frame.stamp.sec,
                frame.stamp.nanosec,
                csv_field(&super::convert::link_name(frame, r.a)),
                csv_field(&super::convert::link_name(frame, r.b)),
                r.motion,
                r.class,
                r.direction[0],
                r.direction[1],
                r.direction[2],
                r.point[0],
                r.point[1],
                r.point[2],
                r.pitch,
                r.rate
            );
            self.bytes += line.len() as u64;
            self.out
                .write_all(line.as_bytes())
                .map_err(io(&self.path))?;
        }
        Ok(())
    }

    /// Flushes when the flush interval has passed.
    pub fn tick(&mut self) -> Result<(), SinkError> {
        if self.last_flush.elapsed() >= self.policy.flush_interval {
            self.last_flush = Instant::now();
            self.out.flush().map_err(io(&self.path))?;
        }
        Ok(())
    }

    /// Hands everything written so far to the OS.
    pub fn flush(&mut self) -> Result<(), SinkError> {
        self.last_flush = Instant::now();
        self.out.flush().map_err(io(&self.path))
    }

    /// The files written so far (the current one last).
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// Flushes and closes; returns the files written.
    pub fn finish(mut self) -> Result<Vec<PathBuf>, SinkError> {
        self.out.flush().map_err(io(&self.path))?;
        Ok(self.files)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_disk_is_named_through_the_mcap_error_and_the_file_refuses_more() {
        let Ok(f) = File::options().write(true).open("/dev/full") else {
            return; // no /dev/full here
        };
        // Dropping the writer (it finishes the file) writes nothing more and never panics.
        let e = mcap::Writer::new(BufWriter::with_capacity(16, GuardedFile::new(f)))
            .and_then(|mut w| {
                w.add_schema("x", "ros2msg", &[0u8; 64])?;
                w.flush()
            })
            .unwrap_err();
        let e = SinkError::Mcap {
            path: "/x/a.mcap".into(),
            source: e,
        };
        assert!(e.is_storage_full());
        let msg = e.to_string();
        assert!(
            msg.starts_with("disk full (ENOSPC): MCAP `/x/a.mcap`: "),
            "{msg}"
        );
        let other = std::io::Error::from(std::io::ErrorKind::PermissionDenied);
        assert_eq!(write_failure(&other), "I/O error (PermissionDenied)");
        assert_eq!(
            write_failure(&std::io::Error::from_raw_os_error(122)),
            "disk quota exceeded (EDQUOT)"
        );
        let mut g = GuardedFile::new(File::options().write(true).open("/dev/null").unwrap());
        g.failed = Some((std::io::ErrorKind::Other, Some(28)));
        assert_eq!(g.write(b"x").unwrap_err().raw_os_error(), Some(28));
    }
}
