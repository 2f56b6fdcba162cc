//! A streaming reader of ROS 2 bags for `axode analyse`: a rosbag2 directory
//! (`metadata.yaml` and its files, storage `mcap` or `sqlite3`), a plain `.mcap` file or a
//! plain `.db3` file, read message by message with bounded memory, and the CDR decoders
//! of the two message types it needs (`sensor_msgs/msg/JointState`, `std_msgs/msg/String`).
//!
//! Contracts:
//! - Only the selected topics are read ([`TopicSpec`]); each is checked against its
//!   expected type (`WrongType`) and encoding (`cdr`); a required topic the bag does not
//!   hold is `NoTopic`, naming the topics it does hold.
//! - Order: log time (ties in file order). An indexed MCAP file (one with a summary and
//!   chunk indexes, as rosbag2 and the logger finish them) is read chunk by chunk in
//!   log-time order; an unindexed one (an unfinished recording, no summary) in file
//!   order, which is the order it was recorded in. A sqlite3 file is read through one
//!   `ORDER BY timestamp, id` cursor. The files of a rosbag2 directory are read one after
//!   the other, in `metadata.yaml`'s order (rosbag2 splits a recording in time).
//! - Memory: one decompressed chunk at a time (a few when chunks overlap in time) for
//!   MCAP, SQLite's own page cache for sqlite3; a record or chunk above
//!   [`RECORD_LIMIT`] is refused, never allocated. Nothing is loaded whole.
//! - A hostile bag gives a [`BagError`] (or, for one message's bytes, a [`DecodeError`]),
//!   never a panic: every CDR length is checked against the bytes that remain before
//!   anything is allocated for it.

use serde::Deserialize;
use std::collections::HashMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// The ROS 2 type of the joint states.
pub const JOINT_STATE_TYPE: &str = "sensor_msgs/msg/JointState";
/// The ROS 2 type of the robot description.
pub const STRING_TYPE: &str = "std_msgs/msg/String";
/// The largest MCAP record or chunk (compressed or not) read, in bytes.
pub const RECORD_LIMIT: usize = 256 << 20;
/// The largest `metadata.yaml` read, in bytes.
const METADATA_LIMIT: u64 = 16 << 20;
/// Bytes read from an unindexed MCAP file per read call.
const READ_STEP: usize = 1 << 20;

/// Why a bag cannot be read (every variant names the file).
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// The path cannot be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Neither a rosbag2 directory, a `.mcap` file nor a `.db3` file.
    #[error("{path}: not a bag (expected a rosbag2 directory with metadata.yaml, a .mcap file or a .db3 file)")]
    NotABag {
        /// The path.
        path: String,
    },
    /// `metadata.yaml` does not parse or lists nothing.
    #[error("{path}: bad rosbag2 metadata: {message}")]
    Metadata {
        /// The metadata file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A storage plugin other than `mcap` and `sqlite3`.
    #[error("{path}: storage `{storage}` is not supported (mcap or sqlite3)")]
    UnknownStorage {
        /// The bag.
        path: String,
        /// The storage identifier.
        storage: String,
    },
    /// A compressed rosbag2 bag (whole files or messages), which this reader does not
    /// decompress (MCAP's own chunk compression is read).
    #[error("{path}: rosbag2 compression `{format}` ({mode}) is not supported: decompress the bag first (`ros2 bag convert`)")]
    Compressed {
        /// The bag.
        path: String,
        /// `zstd`, ...
        format: String,
        /// `file` or `message`.
        mode: String,
    },
    /// A corrupt or truncated MCAP file.
    #[error("{path}: corrupt or truncated MCAP: {message}")]
    Mcap {
        /// The file.
        path: String,
        /// The reader's error.
        message: String,
    },
    /// A sqlite3 file that is not a rosbag2 database, or is corrupt.
    #[error("{path}: not a readable rosbag2 sqlite3 file: {message}")]
    Sqlite {
        /// The file.
        path: String,
        /// SQLite's error.
        message: String,
    },
    /// A required topic the bag does not hold.
    #[error("{path}: no topic `{topic}` in the bag (topics: {})", if topics.is_empty() { "none".to_string() } else { topics.join(", ") })]
    NoTopic {
        /// The bag.
        path: String,
        /// The topic asked for.
        topic: String,
        /// The topics of the bag (those seen, for an unindexed MCAP).
        topics: Vec<String>,
    },
    /// The topic carries another message type.
    #[error("{path}: topic `{topic}` is of type `{found}`, expected `{expected}`")]
    WrongType {
        /// The bag.
        path: String,
        /// The topic.
        topic: String,
        /// The type expected.
        expected: &'static str,
        /// The type found.
        found: String,
    },
    /// The topic is not CDR-encoded.
    #[error("{path}: topic `{topic}` is encoded as `{encoding}`, expected cdr")]
    Encoding {
        /// The bag.
        path: String,
        /// The topic.
        topic: String,
        /// The encoding found.
        encoding: String,
    },
}

/// Why one message's bytes do not decode.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Fewer than 4 bytes, or an encapsulation other than plain CDR (either byte order).
    #[error("CDR encapsulation {kind:#06x} is not plain CDR (0x0000 or 0x0001)")]
    Encapsulation {
        /// The encapsulation identifier (0xffff: the payload is shorter than 4 bytes).
        kind: u16,
    },
    /// The message ends before `what`.
    #[error("CDR: the message ends before {what} (offset {offset}, {len} bytes)")]
    Truncated {
        /// The field.
        what: &'static str,
        /// Where in the body.
        offset: usize,
        /// The body's length.
        len: usize,
    },
    /// A sequence or string length that the remaining bytes cannot hold.
    #[error("CDR: {what} claims {count} elements but only {remaining} bytes remain")]
    Length {
        /// The field.
        what: &'static str,
        /// The length read.
        count: u64,
        /// Bytes left in the body.
        remaining: usize,
    },
    /// A string without its NUL or not UTF-8.
    #[error("CDR: {what} is not a NUL-terminated UTF-8 string")]
    BadString {
        /// The field.
        what: &'static str,
    },
}

/// A topic to read: its name, the type it must have, and whether the bag must hold it.
#[derive(Clone, Debug)]
pub struct TopicSpec {
    /// The topic name, e.g. `/joint_states`.
    pub name: String,
    /// The ROS 2 type, e.g. [`JOINT_STATE_TYPE`].
    pub type_name: &'static str,
    /// A bag without it is a [`BagError::NoTopic`].
    pub required: bool,
}

/// One message of a selected topic.
#[derive(Clone, Copy, Debug)]
pub struct BagMessage<'a> {
    /// Its topic, as an index into the [`TopicSpec`]s given to [`Bag::open`].
    pub topic: usize,
    /// The log (receive) time, ns (a negative sqlite3 timestamp reads as 0).
    pub log_time: u64,
    /// The CDR payload (encapsulation header, then the body).
    pub data: &'a [u8],
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Storage {
    Mcap,
    Sqlite,
}

/// An opened bag: its files, checked topics and message count.
#[derive(Debug)]
pub struct Bag {
    path: String,
    files: Vec<(PathBuf, Storage)>,
    specs: Vec<TopicSpec>,
    total: Option<u64>,
    /// Topic -> seen in the bag (None: not known before streaming, an unindexed MCAP).
    present: Vec<Option<bool>>,
    /// Topics of the bag, for the NoTopic message.
    topics: Vec<String>,
}

#[derive(Deserialize)]
struct MetadataFile {
    rosbag2_bagfile_information: BagInfo,
}

#[derive(Deserialize)]
struct BagInfo {
    #[serde(default)]
    storage_identifier: String,
    #[serde(default)]
    relative_file_paths: Vec<String>,
    #[serde(default)]
    topics_with_message_count: Vec<TopicCount>,
    #[serde(default)]
    compression_format: String,
    #[serde(default)]
    compression_mode: String,
}

#[derive(Deserialize)]
struct TopicCount {
    topic_metadata: TopicMeta,
    #[serde(default)]
    message_count: u64,
}

#[derive(Deserialize)]
struct TopicMeta {
    name: String,
    #[serde(rename = "type", default)]
    type_name: String,
    #[serde(default)]
    serialization_format: String,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> BagError + '_ {
    move |source| BagError::Io {
        path: path.display().to_string(),
        source,
    }
}

fn storage_of(path: &Path) -> Option<Storage> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("mcap") => Some(Storage::Mcap),
        Some("db3") => Some(Storage::Sqlite),
        _ => None,
    }
}

impl Bag {
    /// Opens the bag at `path` for the topics `specs`: checks what it can before reading
    /// (the metadata, an MCAP summary, the sqlite3 topics table).
    pub fn open(path: &Path, specs: Vec<TopicSpec>) -> Result<Bag, BagError> {
        let shown = path.display().to_string();
        let meta = std::fs::metadata(path).map_err(io_err(path))?;
        let mut bag = Bag {
            path: shown.clone(),
            files: Vec::new(),
            present: vec![None; specs.len()],
            specs,
            total: None,
            topics: Vec::new(),
        };
        if meta.is_dir() {
            let yaml = path.join("metadata.yaml");
            if yaml.is_file() {
                bag.read_metadata(path, &yaml)?;
            } else {
                // A directory without metadata: its one bag file, if there is exactly one.
                let mut found = Vec::new();
                for e in std::fs::read_dir(path).map_err(io_err(path))? {
                    let p = e.map_err(io_err(path))?.path();
                    if let Some(s) = storage_of(&p) {
                        found.push((p, s));
                    }
                }
                if found.len() != 1 {
                    return Err(BagError::NotABag { path: shown });
                }
                bag.files = found;
            }
        } else {
            let s = storage_of(path).ok_or_else(|| BagError::NotABag {
                path: shown.clone(),
            })?;
            bag.files.push((path.to_path_buf(), s));
        }
        bag.inspect_files()?;
        Ok(bag)
    }

    fn read_metadata(&mut self, dir: &Path, yaml: &Path) -> Result<(), BagError> {
        let bad = |message: String| BagError::Metadata {
            path: yaml.display().to_string(),
            message,
        };
        let f = File::open(yaml).map_err(io_err(yaml))?;
        let mut text = String::new();
        f.take(METADATA_LIMIT)
            .read_to_string(&mut text)
            .map_err(io_err(yaml))?;
        let m: MetadataFile = serde_yaml::from_str(&text).map_err(|e| bad(e.to_string()))?;
        let info = m.rosbag2_bagfile_information;
        if !info.compression_format.is_empty() || !info.compression_mode.is_empty() {
            return Err(BagError::Compressed {
                path: self.path.clone(),
                format: info.compression_format,
                mode: info.compression_mode,
            });
        }
        let storage = match info.storage_identifier.as_str() {
            "mcap" => Some(Storage::Mcap),
            "sqlite3" => Some(Storage::Sqlite),
            "" => None,
            other => {
                return Err(BagError::UnknownStorage {
                    path: self.path.clone(),
                    storage: other.to_string(),
                })
            }
        };
        if info.relative_file_paths.is_empty() {
            return Err(bad("no relative_file_paths".into()));
        }
        for rel in &info.relative_file_paths {
            // rosbag2 writes paths relative to the bag directory; older versions prefixed
            // the directory's own name.
            let rel_path = Path::new(rel);
            let candidates = [
                dir.join(rel_path),
                dir.parent()
                    .map_or(dir.join(rel_path), |p| p.join(rel_path)),
                dir.join(rel_path.file_name().unwrap_or_default()),
            ];
            let file = candidates
                .iter()
                .find(|c| c.is_file())
                .cloned()
                .ok_or_else(|| bad(format!("file `{rel}` is missing")))?;
            let s =
                storage
                    .or_else(|| storage_of(&file))
                    .ok_or_else(|| BagError::UnknownStorage {
                        path: self.path.clone(),
                        storage: String::new(),
                    })?;
            self.files.push((file, s));
        }
        let mut total = 0u64;
        for t in &info.topics_with_message_count {
            self.topics.push(t.topic_metadata.name.clone());
            for (i, spec) in self.specs.iter().enumerate() {
                if t.topic_metadata.name == spec.name {
                    self.check_type(
                        &spec.name,
                        spec.type_name,
                        &t.topic_metadata.type_name,
                        &t.topic_metadata.serialization_format,
                    )?;
                    self.present[i] = Some(true);
                    total = total.saturating_add(t.message_count);
                }
            }
        }
        if !info.topics_with_message_count.is_empty() {
            for p in &mut self.present {
                p.get_or_insert(false);
            }
            self.total = Some(total);
        }
        Ok(())
    }

    fn check_type(
        &self,
        topic: &str,
        expected: &'static str,
        found: &str,
        encoding: &str,
    ) -> Result<(), BagError> {
        // A type without its `msg/` (ROS 1 style names, some tools) is the same type.
        let same = found == expected || found.replacen("/", "/msg/", 1) == expected;
        if !same {
            return Err(BagError::WrongType {
                path: self.path.clone(),
                topic: topic.to_string(),
                expected,
                found: found.to_string(),
            });
        }
        if !(encoding.is_empty() || encoding == "cdr") {
            return Err(BagError::Encoding {
                path: self.path.clone(),
                topic: topic.to_string(),
                encoding: encoding.to_string(),
            });
        }
        Ok(())
    }

    /// Checks each file's topics where it can be done without reading the messages, and
    /// adds up the message count when no metadata gave it.
    fn inspect_files(&mut self) -> Result<(), BagError> {
        let from_metadata = self.total.is_some();
        let mut total = Some(0u64);
        let mut present: Vec<Option<bool>> = vec![Some(false); self.specs.len()];
        let files = self.files.clone();
        for (file, storage) in &files {
            let found = match storage {
                Storage::Mcap => self.mcap_topics(file)?,
                Storage::Sqlite => Some(self.sqlite_topics(file)?),
            };
            match found {
                Some(list) => {
                    for (name, type_name, encoding, count) in list {
                        if !self.topics.contains(&name) {
                            self.topics.push(name.clone());
                        }
                        for (i, spec) in self.specs.iter().enumerate() {
                            if name == spec.name {
                                self.check_type(&spec.name, spec.type_name, &type_name, &encoding)?;
                                present[i] = Some(true);
                                total = total.zip(count).map(|(t, c)| t.saturating_add(c));
                            }
                        }
                    }
                }
                None => {
                    total = None;
                    present = vec![None; self.specs.len()];
                }
            }
        }
        if !from_metadata {
            self.total = total;
            self.present = present;
        } else {
            // The files are the truth: a topic listed but in no file is absent.
            for (p, f) in self.present.iter_mut().zip(present) {
                if f.is_some() {
                    *p = f;
                }
            }
        }
        for (i, spec) in self.specs.iter().enumerate() {
            if spec.required && self.present[i] == Some(false) {
                return Err(self.no_topic(i));
            }
        }
        Ok(())
    }

    fn no_topic(&self, i: usize) -> BagError {
        BagError::NoTopic {
            path: self.path.clone(),
            topic: self.specs[i].name.clone(),
            topics: self.topics.clone(),
        }
    }

    /// The topics of an indexed MCAP file (name, type, encoding, message count if
    /// known), or None when it has no summary (read in file order then).
    #[allow(clippy::type_complexity)]
    fn mcap_topics(
        &self,
        file: &Path,
    ) -> Result<Option<Vec<(String, String, String, Option<u64>)>>, BagError> {
        let Some(summary) = read_summary(file)? else {
            return Ok(None);
        };
        let counts = summary.stats.as_ref().map(|s| &s.channel_message_counts);
        let mut out = Vec::new();
        for (id, c) in &summary.channels {
            let type_name = c.schema.as_ref().map_or(String::new(), |s| s.name.clone());
            let count = counts.map(|m| m.get(id).copied().unwrap_or(0));
            out.push((
                c.topic.clone(),
                type_name,
                c.message_encoding.clone(),
                count,
            ));
        }
        out.sort();
        Ok(Some(out))
    }

    #[allow(clippy::type_complexity)]
    fn sqlite_topics(
        &self,
        file: &Path,
    ) -> Result<Vec<(String, String, String, Option<u64>)>, BagError> {
        let conn = open_sqlite(file)?;
        let err = sqlite_err(file);
        let mut st = conn
            .prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id")
            .map_err(&err)?;
        let rows = st
            .query_map([], |r| {
                Ok((
                    r.get::<_, i64>(0)?,
                    r.get::<_, String>(1)?,
                    r.get::<_, String>(2)?,
                    r.get::<_, String>(3)?,
                ))
            })
            .map_err(&err)?;
        let mut out = Vec::new();
        for r in rows {
            let (id, name, type_name, enc) = r.map_err(&err)?;
            let count: i64 = conn
                .query_row(
                    "SELECT COUNT(*) FROM messages WHERE topic_id = ?1",
                    [id],
                    |r| r.get(0),
                )
                .map_err(&err)?;
            out.push((name, type_name, enc, Some(count.max(0) as u64)));
        }
        Ok(out)
    }

    /// The messages of the selected topics, from the bag's metadata or index (None when
    /// not known before reading: an unindexed MCAP).
    pub fn total(&self) -> Option<u64> {
        self.total
    }

    /// Whether the bag holds topic `i` (None: not known before reading).
    pub fn has_topic(&self, i: usize) -> Option<bool> {
        self.present[i]
    }

    /// The bag's path as given.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Reads every message of the selected topics in order (see the module's contracts)
    /// and hands each to `f`; the first error of `f` or of the bag ends the reading.
    pub fn for_each<E, F>(&mut self, mut f: F) -> Result<(), E>
    where
        E: From<BagError>,
        F: FnMut(BagMessage<'_>) -> Result<(), E>,
    {
        let files = self.files.clone();
        let mut seen = vec![false; self.specs.len()];
        for (file, storage) in &files {
            match storage {
                Storage::Mcap => self.read_mcap(file, &mut seen, &mut f)?,
                Storage::Sqlite => self.read_sqlite(file, &mut seen, &mut f)?,
            }
        }
        for (i, spec) in self.specs.iter().enumerate() {
            if spec.required && !seen[i] && self.present[i] != Some(true) {
                return Err(self.no_topic(i).into());
            }
        }
        Ok(())
    }

    /// The spec a channel of `topic` with this type and encoding feeds (None: not
    /// selected); a wrong type or encoding is an error.
    fn channel_spec(
        &self,
        topic: &str,
        type_name: &str,
        encoding: &str,
    ) -> Result<Option<usize>, BagError> {
        match self.specs.iter().position(|s| s.name == topic) {
            Some(i) => {
                self.check_type(topic, self.specs[i].type_name, type_name, encoding)?;
                Ok(Some(i))
            }
            None => Ok(None),
        }
    }

    fn read_mcap<E, F>(&mut self, file: &Path, seen: &mut [bool], f: &mut F) -> Result<(), E>
    where
        E: From<BagError>,
        F: FnMut(BagMessage<'_>) -> Result<(), E>,
    {
        match read_summary(file)? {
            Some(summary) if !summary.chunk_indexes.is_empty() => {
                self.read_mcap_indexed(file, &summary, seen, f)
            }
            _ => self.read_mcap_linear(file, seen, f),
        }
    }

    fn read_mcap_indexed<E, F>(
        &mut self,
        file: &Path,
        summary: &mcap::Summary,
        seen: &mut [bool],
        f: &mut F,
    ) -> Result<(), E>
    where
        E: From<BagError>,
        F: FnMut(BagMessage<'_>) -> Result<(), E>,
    {
        use mcap::sans_io::indexed_reader::{
            IndexedReadEvent, IndexedReader, IndexedReaderOptions, ReadOrder,
        };
        let corrupt = mcap_err(file);
        let mut channels: HashMap<u16, usize> = HashMap::new();
        for (id, c) in &summary.channels {
            let type_name = c.schema.as_ref().map_or("", |s| s.name.as_str());
            if let Some(i) = self.channel_spec(&c.topic, type_name, &c.message_encoding)? {
                channels.insert(*id, i);
            }
        }
        if channels.is_empty() {
            return Ok(());
        }
        let topics: Vec<String> = self.specs.iter().map(|s| s.name.clone()).collect();
        let opts = IndexedReaderOptions::new()
            .with_order(ReadOrder::LogTime)
            .include_topics(topics)
            .with_record_length_limit(RECORD_LIMIT);
        let mut reader = IndexedReader::new_with_options(summary, opts).map_err(&corrupt)?;
        let mut fh = File::open(file).map_err(io_err(file))?;
        let size = fh.metadata().map_err(io_err(file))?.len();
        let mut buf = Vec::new();
        while let Some(event) = reader.next_event() {
            match event.map_err(&corrupt)? {
                IndexedReadEvent::ReadChunkRequest { offset, length } => {
                    if offset
                        .checked_add(length as u64)
                        .map_or(true, |end| end > size)
                    {
                        return Err(corrupt(mcap::McapError::UnexpectedEof).into());
                    }
                    fh.seek(SeekFrom::Start(offset)).map_err(io_err(file))?;
                    buf.resize(length, 0);
                    fh.read_exact(&mut buf).map_err(io_err(file))?;
                    reader
                        .insert_chunk_record_data(offset, &buf)
                        .map_err(&corrupt)?;
                }
                IndexedReadEvent::Message { header, data } => {
                    if let Some(&i) = channels.get(&header.channel_id) {
                        seen[i] = true;
                        f(BagMessage {
                            topic: i,
                            log_time: header.log_time,
                            data,
                        })?;
                    }
                }
            }
        }
        Ok(())
    }

    fn read_mcap_linear<E, F>(&mut self, file: &Path, seen: &mut [bool], f: &mut F) -> Result<(), E>
    where
        E: From<BagError>,
        F: FnMut(BagMessage<'_>) -> Result<(), E>,
    {
        use mcap::records::Record;
        use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
        let corrupt = mcap_err(file);
        let mut fh = File::open(file).map_err(io_err(file))?;
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default().with_record_length_limit(RECORD_LIMIT),
        );
        let mut schemas: HashMap<u16, String> = HashMap::new();
        let mut channels: HashMap<u16, Option<usize>> = HashMap::new();
        // Bounded: every turn either reads bytes from the file (finite) or consumes a
        // record of the bytes read.
        while let Some(event) = reader.next_event() {
            match event.map_err(&corrupt)? {
                LinearReadEvent::ReadRequest(n) => {
                    let chunk = reader.insert(n.clamp(1, READ_STEP));
                    let got = fh.read(chunk).map_err(io_err(file))?;
                    reader.notify_read(got);
                }
                LinearReadEvent::Record { data, opcode } => {
                    match mcap::parse_record(opcode, data).map_err(&corrupt)? {
                        Record::Schema { header, .. } => {
                            schemas.insert(header.id, header.name);
                        }
                        Record::Channel(c) => {
                            if !self.topics.contains(&c.topic) {
                                self.topics.push(c.topic.clone());
                            }
                            let type_name = schemas.get(&c.schema_id).map_or("", |s| s.as_str());
                            let spec =
                                self.channel_spec(&c.topic, type_name, &c.message_encoding)?;
                            channels.insert(c.id, spec);
                        }
                        Record::Message { header, data } => {
                            if let Some(Some(i)) = channels.get(&header.channel_id) {
                                seen[*i] = true;
                                f(BagMessage {
                                    topic: *i,
                                    log_time: header.log_time,
                                    data: &data,
                                })?;
                            }
                        }
                        _ => {}
                    }
                }
            }
        }
        Ok(())
    }

    fn read_sqlite<E, F>(&mut self, file: &Path, seen: &mut [bool], f: &mut F) -> Result<(), E>
    where
        E: From<BagError>,
        F: FnMut(BagMessage<'_>) -> Result<(), E>,
    {
        let conn = open_sqlite(file)?;
        let err = sqlite_err(file);
        let mut ids: HashMap<i64, usize> = HashMap::new();
        {
            let mut st = conn
                .prepare("SELECT id, name, type, serialization_format FROM topics")
                .map_err(&err)?;
            let mut rows = st.query([]).map_err(&err)?;
            while let Some(r) = rows.next().map_err(&err)? {
                let id: i64 = r.get(0).map_err(&err)?;
                let name: String = r.get(1).map_err(&err)?;
                let type_name: String = r.get(2).map_err(&err)?;
                let enc: String = r.get(3).map_err(&err)?;
                if let Some(i) = self.channel_spec(&name, &type_name, &enc)? {
                    ids.insert(id, i);
                }
            }
        }
        if ids.is_empty() {
            return Ok(());
        }
        // The ids are integers read from the file itself: no quoting issue.
        let list: Vec<String> = ids.keys().map(|k| k.to_string()).collect();
        let sql = format!(
            "SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({}) ORDER BY timestamp, id",
            list.join(",")
        );
        let mut st = conn.prepare(&sql).map_err(&err)?;
        let mut rows = st.query([]).map_err(&err)?;
        while let Some(r) = rows.next().map_err(&err)? {
            let tid: i64 = r.get(0).map_err(&err)?;
            let ts: i64 = r.get(1).map_err(&err)?;
            let data = match r.get_ref(2).map_err(&err)? {
                rusqlite::types::ValueRef::Blob(b) => b,
                rusqlite::types::ValueRef::Text(t) => t,
                rusqlite::types::ValueRef::Null => &[],
                _ => {
                    return Err(BagError::Sqlite {
                        path: file.display().to_string(),
                        message: "a message's data is not a blob".into(),
                    }
                    .into())
                }
            };
            let Some(&i) = ids.get(&tid) else { continue };
            seen[i] = true;
            f(BagMessage {
                topic: i,
                log_time: ts.max(0) as u64,
                data,
            })?;
        }
        Ok(())
    }
}

fn mcap_err(file: &Path) -> impl Fn(mcap::McapError) -> BagError + '_ {
    move |e| BagError::Mcap {
        path: file.display().to_string(),
        message: e.to_string(),
    }
}

fn sqlite_err(file: &Path) -> impl Fn(rusqlite::Error) -> BagError + '_ {
    move |e| BagError::Sqlite {
        path: file.display().to_string(),
        message: e.to_string(),
    }
}

fn open_sqlite(file: &Path) -> Result<rusqlite::Connection, BagError> {
    use rusqlite::OpenFlags;
    rusqlite::Connection::open_with_flags(
        file,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(sqlite_err(file))
}

/// The summary of an MCAP file: None when it has none (an unfinished recording, a file
/// whose footer is missing or damaged): such a file is read in file order.
fn read_summary(file: &Path) -> Result<Option<mcap::Summary>, BagError> {
    use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
    let mut fh = File::open(file).map_err(io_err(file))?;
    let size = fh.metadata().map_err(io_err(file))?.len();
    let mut reader = SummaryReader::new_with_options(
        SummaryReaderOptions::default()
            .with_file_size(size)
            .with_record_length_limit(RECORD_LIMIT),
    );
    while let Some(event) = reader.next_event() {
        let Ok(event) = event else {
            // No usable footer or summary: read linearly (which reports real damage).
            return Ok(None);
        };
        match event {
            SummaryReadEvent::ReadRequest(n) => {
                let buf = reader.insert(n);
                let got = fh.read(buf).map_err(io_err(file))?;
                reader.notify_read(got);
            }
            SummaryReadEvent::SeekRequest(to) => {
                let pos = fh.seek(to).map_err(io_err(file))?;
                reader.notify_seeked(pos);
            }
        }
    }
    Ok(reader.finish())
}

/// A `sensor_msgs/msg/JointState` as `axode analyse` needs it (efforts are skipped).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointStateIn {
    /// Header stamp, seconds.
    pub sec: i32,
    /// Header stamp, nanoseconds.
    pub nanosec: u32,
    /// Header frame.
    pub frame_id: String,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions.
    pub position: Vec<f64>,
    /// Velocities (empty or one per name).
    pub velocity: Vec<f64>,
}

/// Reads CDR (XCDR1, either byte order): alignment counts from the body's start; every
/// length is checked against the bytes that remain before anything is allocated.
struct CdrReader<'a> {
    body: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> CdrReader<'a> {
    /// The reader of a payload (encapsulation header, then the body).
    fn new(payload: &'a [u8]) -> Result<Self, DecodeError> {
        if payload.len() < 4 {
            return Err(DecodeError::Encapsulation { kind: 0xffff });
        }
        let kind = u16::from_be_bytes([payload[0], payload[1]]);
        let little = match kind {
            0 => false,
            1 => true,
            _ => return Err(DecodeError::Encapsulation { kind }),
        };
        Ok(CdrReader {
            body: &payload[4..],
            pos: 0,
            little,
        })
    }

    fn remaining(&self) -> usize {
        self.body.len() - self.pos
    }

    fn take(
        &mut self,
        n: usize,
        align: usize,
        what: &'static str,
    ) -> Result<&'a [u8], DecodeError> {
        let start = self.pos.next_multiple_of(align);
        let end = start.checked_add(n).filter(|&e| e <= self.body.len());
        let Some(end) = end else {
            return Err(DecodeError::Truncated {
                what,
                offset: self.pos,
                len: self.body.len(),
            });
        };
        self.pos = end;
        Ok(&self.body[start..end])
    }

    fn u32(&mut self, what: &'static str) -> Result<u32, DecodeError> {
        let b: [u8; 4] = self.take(4, 4, what)?.try_into().expect("4 bytes");
        Ok(if self.little {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        })
    }

    fn f64(&mut self, what: &'static str) -> Result<f64, DecodeError> {
        let b: [u8; 8] = self.take(8, 8, what)?.try_into().expect("8 bytes");
        Ok(if self.little {
            f64::from_le_bytes(b)
        } else {
            f64::from_be_bytes(b)
        })
    }

    /// A sequence length whose elements take at least `min_size` bytes each.
    fn count(&mut self, min_size: usize, what: &'static str) -> Result<usize, DecodeError> {
        let n = self.u32(what)? as usize;
        if n.saturating_mul(min_size) > self.remaining() {
            return Err(DecodeError::Length {
                what,
                count: n as u64,
                remaining: self.remaining(),
            });
        }
        Ok(n)
    }

    fn string(&mut self, what: &'static str) -> Result<String, DecodeError> {
        let n = self.count(1, what)?;
        let bytes = self.take(n, 1, what)?;
        match bytes.split_last() {
            Some((0, text)) => std::str::from_utf8(text)
                .map(str::to_string)
                .map_err(|_| DecodeError::BadString { what }),
            // A zero length (some writers' empty string) is an empty string.
            None => Ok(String::new()),
            Some(_) => Err(DecodeError::BadString { what }),
        }
    }

    fn f64s(&mut self, what: &'static str) -> Result<Vec<f64>, DecodeError> {
        let n = self.count(8, what)?;
        let mut v = Vec::with_capacity(n);
        for _ in 0..n {
            v.push(self.f64(what)?);
        }
        Ok(v)
    }
}

/// Decodes a `sensor_msgs/msg/JointState` CDR payload.
pub fn decode_joint_state(payload: &[u8]) -> Result<JointStateIn, DecodeError> {
    let mut r = CdrReader::new(payload)?;
    let sec = r.u32("header.stamp.sec")? as i32;
    let nanosec = r.u32("header.stamp.nanosec")?;
    let frame_id = r.string("header.frame_id")?;
    // A string takes at least its 4-byte length.
    let n = r.count(4, "name")?;
    let mut name = Vec::with_capacity(n);
    for _ in 0..n {
        name.push(r.string("name")?);
    }
    let position = r.f64s("position")?;
    let velocity = r.f64s("velocity")?;
    Ok(JointStateIn {
        sec,
        nanosec,
        frame_id,
        name,
        position,
        velocity,
    })
}

/// Decodes a `std_msgs/msg/String` CDR payload.
pub fn decode_string(payload: &[u8]) -> Result<String, DecodeError> {
    CdrReader::new(payload)?.string("data")
}

#[cfg(test)]
mod tests {
    use super::*;
    use axode_msg::sensor::JointState;

    fn sample() -> JointState {
        let mut js = JointState::default();
        js.header.stamp.sec = 12;
        js.header.stamp.nanosec = 345;
        js.header.frame_id = "base".into();
        js.name = vec!["a".into(), "bee".into()];
        js.position = vec![0.5, -1.25];
        js.velocity = vec![2.0, 3.0];
        js.effort = vec![1.0];
        js
    }

    #[test]
    fn joint_state_decodes_what_cdr_encoding_writes() {
        let js = sample();
        let bytes = axode_msg::to_cdr(&js).unwrap();
        let d = decode_joint_state(&bytes).unwrap();
        assert_eq!((d.sec, d.nanosec, d.frame_id.as_str()), (12, 345, "base"));
        assert_eq!(d.name, js.name);
        assert_eq!(d.position, js.position);
        assert_eq!(d.velocity, js.velocity);
    }

    #[test]
    fn big_endian_joint_state_decodes() {
        let js = sample();
        let body = cdr_body_be(&js);
        let mut payload = vec![0, 0, 0, 0];
        payload.extend_from_slice(&body);
        let d = decode_joint_state(&payload).unwrap();
        assert_eq!(d.name, js.name);
        assert_eq!(d.position, js.position);
    }

    fn cdr_body_be(js: &JointState) -> Vec<u8> {
        // Written by hand, big endian, with XCDR1 alignment from the body's start.
        let mut b: Vec<u8> = Vec::new();
        let align = |b: &mut Vec<u8>, n: usize| {
            while b.len() % n != 0 {
                b.push(0);
            }
        };
        let s = |b: &mut Vec<u8>, t: &str| {
            align(b, 4);
            b.extend_from_slice(&((t.len() + 1) as u32).to_be_bytes());
            b.extend_from_slice(t.as_bytes());
            b.push(0);
        };
        b.extend_from_slice(&(js.header.stamp.sec as u32).to_be_bytes());
        b.extend_from_slice(&js.header.stamp.nanosec.to_be_bytes());
        s(&mut b, &js.header.frame_id);
        align(&mut b, 4);
        b.extend_from_slice(&(js.name.len() as u32).to_be_bytes());
        for n in &js.name {
            s(&mut b, n);
        }
        for v in [&js.position, &js.velocity, &js.effort] {
            align(&mut b, 4);
            b.extend_from_slice(&(v.len() as u32).to_be_bytes());
            for x in v.iter() {
                align(&mut b, 8);
                b.extend_from_slice(&x.to_be_bytes());
            }
        }
        b
    }

    #[test]
    fn every_truncation_is_an_error_not_a_panic() {
        let bytes = axode_msg::to_cdr(&sample()).unwrap();
        // Up to the end of the velocities (the efforts are not read): the payload without
        // efforts but its empty count.
        let mut no_effort = sample();
        no_effort.effort.clear();
        let needed = axode_msg::to_cdr(&no_effort).unwrap().len() - 4;
        assert!(decode_joint_state(&bytes[..needed]).is_ok());
        for n in 0..needed {
            assert!(
                decode_joint_state(&bytes[..n]).is_err(),
                "{n} bytes decoded"
            );
        }
    }

    #[test]
    fn absurd_lengths_are_refused_before_allocating() {
        let mut bytes = axode_msg::to_cdr(&sample()).unwrap();
        // The names count (after stamp 8 + frame_id 4 + "base\0" 5, aligned to 20).
        bytes[4 + 20..4 + 24].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            decode_joint_state(&bytes),
            Err(DecodeError::Length { what: "name", .. })
        ));
        let mut bytes = axode_msg::to_cdr(&sample()).unwrap();
        // The frame_id length.
        bytes[4 + 8..4 + 12].copy_from_slice(&0x7fff_ffffu32.to_le_bytes());
        assert!(matches!(
            decode_joint_state(&bytes),
            Err(DecodeError::Length {
                what: "header.frame_id",
                ..
            })
        ));
        assert!(matches!(
            decode_joint_state(&[0, 7, 0, 0, 1, 2, 3, 4]),
            Err(DecodeError::Encapsulation { kind: 7 })
        ));
    }

    #[test]
    fn string_decodes_and_checks_its_nul() {
        let s = axode_msg::std::RosString {
            data: "<robot/>".into(),
        };
        let bytes = axode_msg::to_cdr(&s).unwrap();
        assert_eq!(decode_string(&bytes).unwrap(), "<robot/>");
        let mut bad = bytes.clone();
        let last = bad.len() - 1;
        bad[last] = b'x';
        assert_eq!(
            decode_string(&bad),
            Err(DecodeError::BadString { what: "data" })
        );
    }
}
