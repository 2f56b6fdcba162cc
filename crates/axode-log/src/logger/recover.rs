//! Recovery of MCAP files cut short (the logger killed with -9, a full disk, a power
//! cut), like `mcap recover` / `ros2 bag reindex`: the file is read record by record
//! from its start ([`mcap::read::LinearReader`], chunks decoded and CRC-checked with
//! [`mcap::read::ChunkReader`]) up to the first truncated or invalid record (an
//! uncompressed chunk the writer had not finished, its length still mcap's placeholder,
//! gives the records complete before the cut: a full disk or a kill -9 cuts the chunk
//! being written), and every
//! schema, channel, message, metadata record and attachment read before it is written
//! into a new, complete MCAP (summary, indexes and footer) with the sink's options
//! (ROS 2 profile, library `axode_logger`, uncompressed chunks). Schema and channel IDs
//! are kept, and so is every message's channel, sequence, log and publish time.
//!
//! [`recover_bag_dir`] does it in place for a rosbag2 directory and rewrites its
//! `metadata.yaml` (the format [`super::sink::McapSink`] writes) from the files' contents.
//!
//! The input is read into memory whole (at most the rotation size, 512 MiB by default):
//! the readers of `mcap` over a byte slice need it, and a recovery tool runs rarely.
//! No input makes it panic: every length read from the file is checked before use.

use super::sink::{bag_metadata_yaml, BagFile, BagTopic};
use super::LoggerConfig;
use mcap::records::{self, op, Record};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

/// Appended to the output's name while it is written; renamed over the output when
/// complete, so that no half-written file ever carries the output's name.
pub const RECOVERING_SUFFIX: &str = ".recovering";

/// Errors of a recovery; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum RecoverError {
    /// The file does not start with the MCAP magic.
    #[error("`{path}` is not an MCAP file (bad magic)")]
    NotMcap {
        /// The file.
        path: String,
    },
    /// A file or directory could not be read or written.
    #[error("`{path}`: {source}")]
    Io {
        /// The file or directory.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Not even the MCAP header record (or, for a directory, no `.mcap` file) is readable.
    #[error("`{path}`: nothing readable ({detail})")]
    NothingReadable {
        /// The file or directory.
        path: String,
        /// Why.
        detail: String,
    },
    /// The MCAP writer failed on the output.
    #[error("writing `{path}`: {detail}")]
    Write {
        /// The output file.
        path: String,
        /// mcap's error.
        detail: String,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RecoverError + '_ {
    move |source| RecoverError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Options of the recovered file.
#[derive(Clone, Copy, Debug)]
pub struct RecoverOptions {
    /// Target chunk size (bytes), as `logger.chunk_bytes`.
    pub chunk_bytes: u64,
}

impl Default for RecoverOptions {
    fn default() -> Self {
        RecoverOptions {
            chunk_bytes: LoggerConfig::default().chunk_bytes,
        }
    }
}

/// Messages of one topic.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct TopicCount {
    /// The ROS 2 type (the name of the channel's schema; empty without a schema).
    pub type_name: String,
    /// The channel's `offered_qos_profiles` (its metadata, as rosbag2 writes it; empty
    /// without), carried into a rebuilt metadata.yaml.
    pub offered_qos_profiles: String,
    /// Messages recovered.
    pub messages: u64,
}

/// What [`recover_mcap`] read and wrote.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct RecoverReport {
    /// The input file.
    pub input: PathBuf,
    /// The recovered file (the input's path for an in-place recovery), `None` when the
    /// input was only read ([`recover_bag_dir`] for a complete file).
    pub output: Option<PathBuf>,
    /// The input was read to its end magic with no error: it was already complete
    /// (summary and footer); it is still rewritten.
    pub complete: bool,
    /// A footer record was read (a file with a footer can still be damaged before it).
    pub had_footer: bool,
    /// Messages recovered (all topics).
    pub messages: u64,
    /// Messages per topic.
    pub topics: BTreeMap<String, TopicCount>,
    /// Schemas recovered.
    pub schemas: usize,
    /// Channels recovered.
    pub channels: usize,
    /// Metadata records recovered.
    pub metadata: usize,
    /// Attachments recovered.
    pub attachments: usize,
    /// Size of the input.
    pub input_bytes: u64,
    /// Bytes from the start of the input up to the end of the last record read whole
    /// (a chunk counts only when all of it was read and its CRC matched).
    pub readable_bytes: u64,
    /// `input_bytes - readable_bytes`: the truncated or damaged tail, dropped.
    pub unreadable_bytes: u64,
    /// Why reading stopped before the end magic (`None` for a complete input).
    pub stopped: Option<String>,
    /// Earliest message log time (ns since the epoch; 0 without messages).
    pub start_ns: u64,
    /// Latest message log time (0 without messages).
    pub end_ns: u64,
}

/// What happened to one file of a rosbag2 directory.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BagFileAction {
    /// Already complete: left as it was, only read.
    Complete,
    /// Had no footer (or was damaged): rewritten in place.
    Recovered,
    /// Nothing readable (or not MCAP): left as it was and not listed in metadata.yaml.
    Skipped,
}

/// One `.mcap` file of a rosbag2 directory.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct BagFileReport {
    /// The file name (relative to the directory).
    pub file: String,
    /// What was done.
    pub action: BagFileAction,
    /// The file's report (`None` when skipped).
    pub report: Option<RecoverReport>,
    /// Why the file was skipped.
    pub skipped: Option<String>,
}

/// What [`recover_bag_dir`] did.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct BagRecoverReport {
    /// The rosbag2 directory.
    pub dir: PathBuf,
    /// Every `.mcap` file, in bag order.
    pub files: Vec<BagFileReport>,
    /// Messages in the files listed in metadata.yaml.
    pub messages: u64,
    /// Messages per topic over those files.
    pub topics: BTreeMap<String, TopicCount>,
    /// The bag's starting time (ns since the epoch; 0 without messages).
    pub start_ns: u64,
    /// The bag's duration (ns).
    pub duration_ns: u64,
    /// The rewritten metadata.yaml.
    pub metadata_yaml: PathBuf,
    /// Leftover `*.mcap.recovering` files of an interrupted earlier recovery, removed
    /// (their originals were never replaced).
    pub removed_leftovers: Vec<String>,
}

/// The default output of [`recover_mcap`]: `<stem>.recovered.mcap` beside the input.
pub fn default_output(input: &Path) -> PathBuf {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recovered".into());
    input.with_file_name(format!("{stem}.recovered.mcap"))
}

/// Recovers `input` into `output` (which may be `input` itself: the input is read whole
/// first) with the default [`RecoverOptions`].
pub fn recover_mcap(input: &Path, output: &Path) -> Result<RecoverReport, RecoverError> {
    recover_mcap_with(input, output, &RecoverOptions::default())
}

/// [`recover_mcap`] with explicit options. The output is written to
/// `<output>.recovering`, synced, then renamed over `output`; on any error that file is
/// removed and `output` is left untouched.
pub fn recover_mcap_with(
    input: &Path,
    output: &Path,
    opts: &RecoverOptions,
) -> Result<RecoverReport, RecoverError> {
    let data = std::fs::read(input).map_err(io_err(input))?;
    recover_data(&data, input, output, opts)
}

fn recover_data(
    data: &[u8],
    input: &Path,
    output: &Path,
    opts: &RecoverOptions,
) -> Result<RecoverReport, RecoverError> {
    let mut tmp_name = output.as_os_str().to_owned();
    tmp_name.push(RECOVERING_SUFFIX);
    let tmp = PathBuf::from(tmp_name);
    let written = write_recovered(data, input, &tmp, opts);
    let result = written.and_then(|mut report| {
        std::fs::rename(&tmp, output).map_err(io_err(output))?;
        // The rename itself is durable only once the directory is synced (best effort:
        // not every filesystem lets a directory be opened for that).
        if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty()) {
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        report.output = Some(output.to_path_buf());
        Ok(report)
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn write_recovered(
    data: &[u8],
    input: &Path,
    tmp: &Path,
    opts: &RecoverOptions,
) -> Result<RecoverReport, RecoverError> {
    let write_err = |e: mcap::McapError| RecoverError::Write {
        path: tmp.display().to_string(),
        detail: e.to_string(),
    };
    // Checked before the output is created, so that a wrong input leaves nothing behind.
    check_magic(data).map_err(|e| e.at(input, tmp))?;
    let file = File::create(tmp).map_err(io_err(tmp))?;
    let mut writer =
        new_writer(BufWriter::with_capacity(1 << 16, file), opts).map_err(write_err)?;
    let report = scan(data, Some(&mut writer)).map_err(|e| e.at(input, tmp))?;
    writer.finish().map_err(write_err)?;
    let file = writer
        .into_inner()
        .into_inner()
        .map_err(|e| RecoverError::Io {
            path: tmp.display().to_string(),
            source: e.into_error(),
        })?;
    file.sync_all().map_err(io_err(tmp))?;
    Ok(RecoverReport {
        input: input.to_path_buf(),
        ..report
    })
}

/// The sink's writer options (`McapSink`'s), with the chunk size of `opts`.
fn new_writer<W: Write + Seek>(w: W, opts: &RecoverOptions) -> mcap::McapResult<mcap::Writer<W>> {
    let o = mcap::WriteOptions::new()
        .profile("ros2")
        .library("axode_logger")
        .compression(None)
        .chunk_size(Some(opts.chunk_bytes.max(1024)));
    mcap::Writer::with_options(w, o)
}

/// Why a scan failed, before the paths are known.
#[derive(Debug)]
enum ScanError {
    NotMcap,
    NothingReadable { detail: String },
    Write { source: mcap::McapError },
}

impl ScanError {
    fn at(self, input: &Path, output: &Path) -> RecoverError {
        match self {
            ScanError::NotMcap => RecoverError::NotMcap {
                path: input.display().to_string(),
            },
            ScanError::NothingReadable { detail } => RecoverError::NothingReadable {
                path: input.display().to_string(),
                detail,
            },
            ScanError::Write { source } => RecoverError::Write {
                path: output.display().to_string(),
                detail: source.to_string(),
            },
        }
    }
}

fn check_magic(data: &[u8]) -> Result<(), ScanError> {
    let n = data.len().min(mcap::MAGIC.len());
    if data[..n] != mcap::MAGIC[..n] {
        return Err(ScanError::NotMcap);
    }
    if n < mcap::MAGIC.len() {
        return Err(ScanError::NothingReadable {
            detail: format!("{} bytes, shorter than the MCAP magic", data.len()),
        });
    }
    Ok(())
}

/// Why applying one record stopped the scan.
enum Stop {
    /// The input is invalid here: stop reading, keep what came before.
    Invalid { reason: String },
    /// The output failed: the recovery fails.
    Write { source: mcap::McapError },
}

impl Stop {
    fn invalid(reason: impl Into<String>) -> Stop {
        Stop::Invalid {
            reason: reason.into(),
        }
    }

    /// Adds where in the file the invalid record is.
    fn placed(self, place: &str) -> Stop {
        match self {
            Stop::Invalid { reason } => Stop::Invalid {
                reason: format!("{reason} ({place})"),
            },
            w => w,
        }
    }
}

#[derive(PartialEq)]
struct SchemaKey {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

/// Schemas, channels and counts seen so far, and the writer they go to.
struct State<'w, W: Write + Seek> {
    out: Option<&'w mut mcap::Writer<W>>,
    schemas: BTreeMap<u16, SchemaKey>,
    channels: BTreeMap<u16, records::Channel>,
    report: RecoverReport,
}

/// Is `key` the first definition of schema or channel `id`? The summary section repeats
/// the data section's schemas and channels: the same definition again is skipped, a
/// different one under the same ID is invalid.
fn first_definition<K: PartialEq>(
    seen: &BTreeMap<u16, K>,
    id: u16,
    key: &K,
    what: &str,
) -> Result<bool, Stop> {
    match seen.get(&id) {
        Some(k) if k == key => Ok(false),
        Some(_) => Err(Stop::invalid(format!("{what} {id} redefined differently"))),
        None => Ok(true),
    }
}

impl<W: Write + Seek> State<'_, W> {
    fn apply(&mut self, rec: Record<'_>) -> Result<(), Stop> {
        match rec {
            Record::Schema { header, data } => {
                if header.id == 0 {
                    return Err(Stop::invalid("a schema with ID 0"));
                }
                let key = SchemaKey {
                    name: header.name,
                    encoding: header.encoding,
                    data: data.into_owned(),
                };
                if !first_definition(&self.schemas, header.id, &key, "schema")? {
                    return Ok(());
                }
                if let Some(w) = self.out.as_mut() {
                    w.add_schema_with_id(header.id, &key.name, &key.encoding, &key.data)
                        .map_err(|source| Stop::Write { source })?;
                }
                self.schemas.insert(header.id, key);
            }
            Record::Channel(c) => {
                if c.schema_id != 0 && !self.schemas.contains_key(&c.schema_id) {
                    return Err(Stop::invalid(format!(
                        "channel {} (`{}`) refers to unknown schema {}",
                        c.id, c.topic, c.schema_id
                    )));
                }
                if !first_definition(&self.channels, c.id, &c, "channel")? {
                    return Ok(());
                }
                if let Some(w) = self.out.as_mut() {
                    w.add_channel_with_id(
                        c.id,
                        c.schema_id,
                        &c.topic,
                        &c.message_encoding,
                        &c.metadata,
                    )
                    .map_err(|source| Stop::Write { source })?;
                }
                self.channels.insert(c.id, c);
            }
            Record::Message { header, data } => {
                let Some(c) = self.channels.get(&header.channel_id) else {
                    return Err(Stop::invalid(format!(
                        "a message on unknown channel {}",
                        header.channel_id
                    )));
                };
                if let Some(w) = self.out.as_mut() {
                    w.write_to_known_channel(&header, &data)
                        .map_err(|source| Stop::Write { source })?;
                }
                let r = &mut self.report;
                let topic = r
                    .topics
                    .entry(c.topic.clone())
                    .or_insert_with(|| TopicCount {
                        type_name: self
                            .schemas
                            .get(&c.schema_id)
                            .map(|s| s.name.clone())
                            .unwrap_or_default(),
                        offered_qos_profiles: c
                            .metadata
                            .get("offered_qos_profiles")
                            .cloned()
                            .unwrap_or_default(),
                        messages: 0,
                    });
                topic.messages += 1;
                if r.messages == 0 {
                    r.start_ns = header.log_time;
                    r.end_ns = header.log_time;
                }
                r.start_ns = r.start_ns.min(header.log_time);
                r.end_ns = r.end_ns.max(header.log_time);
                r.messages += 1;
            }
            Record::Metadata(m) => {
                if let Some(w) = self.out.as_mut() {
                    w.write_metadata(&m)
                        .map_err(|source| Stop::Write { source })?;
                }
                self.report.metadata += 1;
            }
            Record::Attachment { header, data, .. } => {
                if let Some(w) = self.out.as_mut() {
                    w.attach(&mcap::Attachment {
                        log_time: header.log_time,
                        create_time: header.create_time,
                        name: header.name,
                        media_type: header.media_type,
                        data,
                    })
                    .map_err(|source| Stop::Write { source })?;
                }
                self.report.attachments += 1;
            }
            Record::Header(_) => return Err(Stop::invalid("a second header record")),
            Record::Chunk { .. } => return Err(Stop::invalid("a chunk inside a chunk")),
            // Indexes, statistics and summary offsets are rebuilt by the writer; private
            // records (unknown opcodes) are not ours to copy.
            Record::Footer(_)
            | Record::MessageIndex(_)
            | Record::ChunkIndex(_)
            | Record::AttachmentIndex(_)
            | Record::Statistics(_)
            | Record::MetadataIndex(_)
            | Record::SummaryOffset(_)
            | Record::DataEnd(_)
            | Record::Unknown { .. } => {}
        }
        Ok(())
    }
}

/// Opcode, body and end offset of the record framed at `at` (opcode, u64 length, body),
/// when all of it is in `data`.
fn frame(data: &[u8], at: usize) -> Option<(u8, &[u8], usize)> {
    let opcode = *data.get(at)?;
    let len = data.get(at + 1..at + 9)?;
    let len = usize::try_from(u64::from_le_bytes(len.try_into().ok()?)).ok()?;
    let end = (at + 9).checked_add(len)?;
    Some((opcode, data.get(at + 9..end)?, end))
}

/// How the file ends at `at` when the record there is cut by its end (what a killed
/// writer leaves), rather than damaged.
fn cut_record(data: &[u8], at: usize) -> Option<String> {
    if at == data.len() {
        return Some(
            "the file ends after its last complete record, without summary and footer".into(),
        );
    }
    let Some(len) = data.get(at + 1..at + 9) else {
        return Some(format!(
            "a record header at byte {at} cut by the end of the file"
        ));
    };
    let (opcode, len) = (data[at], u64::from_le_bytes(len.try_into().ok()?));
    if opcode == op::CHUNK && len == u64::MAX {
        // mcap's writer streams a chunk out with this placeholder and writes the real
        // length once the chunk is complete.
        return Some(format!(
            "an unfinished chunk at byte {at}, {} bytes written",
            data.len() - at
        ));
    }
    let end = (at as u64).checked_add(9)?.checked_add(len)?;
    (end > data.len() as u64)
        .then(|| format!("a record (opcode {opcode:#04x}) at byte {at} cut by the end of the file"))
}

/// Whether an attachment record's body holds its fixed fields and CRC. mcap 0.26's
/// `parse_record` slices `body[header_len..body.len() - 4]` unchecked, which panics on a
/// body that ends inside its data length field's 4 following bytes; such a record is
/// invalid anyway.
fn attachment_body_ok(body: &[u8]) -> bool {
    let u32_at = |at: usize| -> Option<usize> {
        let b = body.get(at..at.checked_add(4)?)?;
        usize::try_from(u32::from_le_bytes(b.try_into().ok()?)).ok()
    };
    let check = || -> Option<bool> {
        let name_end = 16usize.checked_add(4)?.checked_add(u32_at(16)?)?;
        let media_end = name_end.checked_add(4)?.checked_add(u32_at(name_end)?)?;
        let header_len = media_end.checked_add(8)?;
        Some(body.len() >= header_len.checked_add(4)?)
    };
    check().unwrap_or(false)
}

/// Whether every attachment record framed inside an uncompressed chunk's records is
/// safe to parse (see [`attachment_body_ok`]).
fn chunk_attachments_ok(records: &[u8]) -> bool {
    let mut at = 0;
    while let Some((opcode, body, end)) = frame(records, at) {
        if opcode == op::ATTACHMENT && !attachment_body_ok(body) {
            return false;
        }
        at = end;
    }
    true
}

/// Decodes a whole chunk (CRC checked): all its records, or the reason it is unreadable.
fn decode_chunk(header: records::ChunkHeader, data: &[u8]) -> Result<Vec<Record<'static>>, String> {
    if header.compression.is_empty() && !chunk_attachments_ok(data) {
        return Err("an invalid attachment record in a chunk".into());
    }
    let reader = mcap::read::ChunkReader::new(header, data).map_err(|e| e.to_string())?;
    // Collected first: the CRC is checked only after the last record, and a chunk that
    // fails it has no record we can trust.
    reader
        .map(|r| r.map(Record::into_owned).map_err(|e| e.to_string()))
        .collect()
}

/// The records of the unfinished chunk at `at` (mcap's writer streams a chunk out with
/// a placeholder length, patched when the chunk completes: a full disk or a kill leaves
/// it so): for an uncompressed chunk, every record complete before the cut is applied
/// (a record boundary: nothing after the first cut or unparsable record). Returns the
/// records applied and the byte after the last, `None` when the record at `at` is not
/// such a chunk or is compressed.
fn salvage_open_chunk<W: Write + Seek>(
    data: &[u8],
    at: usize,
    state: &mut State<'_, W>,
) -> Result<Option<(u64, usize)>, Stop> {
    let u64_at = |i: usize| -> Option<u64> {
        Some(u64::from_le_bytes(
            data.get(i..i.checked_add(8)?)?.try_into().ok()?,
        ))
    };
    if data.get(at) != Some(&op::CHUNK) || u64_at(at + 1) != Some(u64::MAX) {
        return Ok(None);
    }
    // Start and end time, uncompressed size (u64 each), CRC (u32), compression (u32
    // length + text), records length (u64), then the records.
    let clen_at = at + 9 + 8 + 8 + 8 + 4;
    let Some(clen) = data
        .get(clen_at..clen_at + 4)
        .map(|b| u32::from_le_bytes(b.try_into().unwrap()) as usize)
    else {
        return Ok(None);
    };
    if clen != 0 {
        return Ok(None);
    }
    let mut i = clen_at + 4 + 8;
    let mut n = 0;
    while let Some((opcode, body, end)) = frame(data, i) {
        if opcode == op::ATTACHMENT || opcode == op::CHUNK {
            break;
        }
        let Ok(rec) = mcap::parse_record(opcode, body) else {
            break;
        };
        state
            .apply(rec.into_owned())
            .map_err(|s| s.placed(&format!("in the unfinished chunk at byte {at}")))?;
        n += 1;
        i = end;
    }
    Ok((n > 0).then_some((n, i)))
}

/// Reads `data` linearly, handing every readable record to `out` (when given).
fn scan<W: Write + Seek>(
    data: &[u8],
    out: Option<&mut mcap::Writer<W>>,
) -> Result<RecoverReport, ScanError> {
    check_magic(data)?;
    let mut state = State {
        out,
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
        report: RecoverReport {
            input_bytes: data.len() as u64,
            ..RecoverReport::default()
        },
    };
    let mut reader =
        mcap::read::LinearReader::new(data).map_err(|e| ScanError::NothingReadable {
            detail: e.to_string(),
        })?;
    // Offset of the next top-level record, framed in step with the reader: it gives the
    // readable length and lets a record be checked before mcap parses it.
    let mut at = mcap::MAGIC.len();
    let mut readable = at;
    let mut seen_header = false;
    let mut stopped: Option<String> = None;
    loop {
        let framed = frame(data, at);
        if let Some((op::ATTACHMENT, body, _)) = framed {
            if !attachment_body_ok(body) {
                stopped = Some(format!("an invalid attachment record at byte {at}"));
                break;
            }
        }
        let rec = match reader.next() {
            None => {
                // Only after the footer and the end magic.
                readable = at + mcap::MAGIC.len();
                state.report.complete = readable == data.len();
                if !state.report.complete {
                    stopped = Some(format!(
                        "{} bytes after the end magic",
                        data.len() - readable
                    ));
                }
                break;
            }
            Some(Err(e)) => {
                let mut reason =
                    cut_record(data, at).unwrap_or_else(|| format!("{e} (record at byte {at})"));
                if seen_header {
                    match salvage_open_chunk(data, at, &mut state) {
                        Ok(Some((records, upto))) => {
                            reason.push_str(&format!(
                                ": its first {records} records (to byte {upto}) salvaged"
                            ));
                        }
                        Ok(None) => {}
                        Err(Stop::Invalid { reason: r }) => {
                            reason.push_str(&format!(": {r}"));
                        }
                        Err(Stop::Write { source }) => return Err(ScanError::Write { source }),
                    }
                }
                stopped = Some(reason);
                break;
            }
            Some(Ok(rec)) => rec,
        };
        let Some((_, _, end)) = framed else {
            // The reader returned a record the framing does not see: never expected;
            // stop rather than guess offsets.
            stopped = Some(format!("unexpected record at byte {at}"));
            break;
        };
        if !seen_header {
            if !matches!(rec, Record::Header(_)) {
                stopped = Some(format!("the first record (at byte {at}) is not a header"));
                break;
            }
            seen_header = true;
        } else {
            // The reason, placed in the file, when the record is invalid.
            let result = match rec {
                Record::Chunk { header, data: body } => match decode_chunk(header, &body) {
                    Ok(records) => records
                        .into_iter()
                        .try_for_each(|r| state.apply(r))
                        .map_err(|s| s.placed(&format!("in the chunk at byte {at}"))),
                    Err(reason) => Err(Stop::invalid(format!("the chunk at byte {at}: {reason}"))),
                },
                Record::Footer(_) => {
                    state.report.had_footer = true;
                    Ok(())
                }
                other => state
                    .apply(other)
                    .map_err(|s| s.placed(&format!("record at byte {at}"))),
            };
            match result {
                Ok(()) => {}
                Err(Stop::Invalid { reason }) => {
                    stopped = Some(reason);
                    break;
                }
                Err(Stop::Write { source }) => return Err(ScanError::Write { source }),
            }
        }
        at = end;
        readable = end;
    }
    if !seen_header {
        return Err(ScanError::NothingReadable {
            detail: stopped.unwrap_or_else(|| "no header record".into()),
        });
    }
    let mut report = state.report;
    report.schemas = state.schemas.len();
    report.channels = state.channels.len();
    report.readable_bytes = readable as u64;
    report.unreadable_bytes = (data.len() - readable) as u64;
    report.stopped = if report.complete { None } else { stopped };
    Ok(report)
}

/// Orders a bag's files as the sink numbers them, `<name>_<i>.mcap` by `i` (not by
/// text: `_10` after `_9`).
fn bag_order(name: &str) -> (String, u64, String) {
    let stem = name.strip_suffix(".mcap").unwrap_or(name);
    match stem.rsplit_once('_') {
        Some((prefix, i)) if !i.is_empty() && i.bytes().all(|b| b.is_ascii_digit()) => (
            prefix.to_string(),
            i.parse().unwrap_or(u64::MAX),
            name.to_string(),
        ),
        _ => (stem.to_string(), u64::MAX, name.to_string()),
    }
}

/// Recovers a rosbag2 directory in place: every `.mcap` file that is not complete is
/// rewritten ([`recover_mcap`] to `<name>.mcap.recovering`, then renamed over it), and
/// `metadata.yaml` is rewritten to list every readable file with its messages, topics,
/// starting time and duration, in the format the sink writes. A file with nothing
/// readable is left as it is and not listed. Leftovers of an interrupted earlier
/// recovery are removed first. Run it on a bag no logger writes to any more: a file
/// renamed over under a running logger would lose what it writes next.
pub fn recover_bag_dir(dir: &Path) -> Result<BagRecoverReport, RecoverError> {
    recover_bag_dir_with(dir, &RecoverOptions::default())
}

/// [`recover_bag_dir`] with explicit options.
pub fn recover_bag_dir_with(
    dir: &Path,
    opts: &RecoverOptions,
) -> Result<BagRecoverReport, RecoverError> {
    let mut names = Vec::new();
    let mut removed_leftovers = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io_err(dir))? {
        let entry = entry.map_err(io_err(dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let path = entry.path();
        if name.ends_with(&format!(".mcap{RECOVERING_SUFFIX}")) {
            std::fs::remove_file(&path).map_err(io_err(&path))?;
            removed_leftovers.push(name);
        } else if name.ends_with(".mcap") && path.is_file() {
            names.push(name);
        }
    }
    removed_leftovers.sort();
    names.sort_by_key(|n| bag_order(n));
    if names.is_empty() {
        return Err(RecoverError::NothingReadable {
            path: dir.display().to_string(),
            detail: "no .mcap file in the directory".into(),
        });
    }
    let mut files = Vec::new();
    for name in names {
        let path = dir.join(&name);
        let data = std::fs::read(&path).map_err(io_err(&path))?;
        let scanned = scan::<std::io::Cursor<Vec<u8>>>(&data, None);
        let outcome = match scanned {
            Ok(r) if r.complete => Ok((
                BagFileAction::Complete,
                RecoverReport {
                    input: path.clone(),
                    ..r
                },
            )),
            Ok(_) => recover_data(&data, &path, &path, opts).map(|r| (BagFileAction::Recovered, r)),
            Err(e) => Err(e.at(&path, &path)),
        };
        files.push(match outcome {
            Ok((action, report)) => BagFileReport {
                file: name,
                action,
                report: Some(report),
                skipped: None,
            },
            Err(e @ (RecoverError::NotMcap { .. } | RecoverError::NothingReadable { .. })) => {
                BagFileReport {
                    file: name,
                    action: BagFileAction::Skipped,
                    report: None,
                    skipped: Some(e.to_string()),
                }
            }
            Err(e) => return Err(e),
        });
    }
    let listed: Vec<(&str, &RecoverReport)> = files
        .iter()
        .filter_map(|f| f.report.as_ref().map(|r| (f.file.as_str(), r)))
        .collect();
    if listed.is_empty() {
        return Err(RecoverError::NothingReadable {
            path: dir.display().to_string(),
            detail: "no .mcap file in it is readable".into(),
        });
    }
    let mut topics: BTreeMap<String, TopicCount> = BTreeMap::new();
    for (_, r) in &listed {
        for (name, t) in &r.topics {
            let e = topics.entry(name.clone()).or_insert_with(|| TopicCount {
                type_name: t.type_name.clone(),
                offered_qos_profiles: t.offered_qos_profiles.clone(),
                messages: 0,
            });
            e.messages += t.messages;
        }
    }
    let with_msgs = || listed.iter().filter(|(_, r)| r.messages > 0);
    let start_ns = with_msgs().map(|(_, r)| r.start_ns).min().unwrap_or(0);
    let end_ns = with_msgs().map(|(_, r)| r.end_ns).max().unwrap_or(0);
    let messages = listed.iter().map(|(_, r)| r.messages).sum();
    let bag_files: Vec<BagFile> = listed
        .iter()
        .map(|(name, r)| BagFile {
            name,
            start_ns: r.start_ns,
            end_ns: r.end_ns,
            messages: r.messages,
        })
        .collect();
    let bag_topics: Vec<BagTopic> = topics
        .iter()
        .map(|(name, t)| BagTopic {
            name,
            type_name: &t.type_name,
            offered_qos_profiles: &t.offered_qos_profiles,
            messages: t.messages,
        })
        .collect();
    let yaml = bag_metadata_yaml(&bag_files, &bag_topics);
    let path = dir.join("metadata.yaml");
    // As the sink: written beside, then renamed, so a reader never sees half of it.
    let tmp = dir.join(".metadata.yaml.tmp");
    std::fs::write(&tmp, yaml).map_err(io_err(&tmp))?;
    std::fs::rename(&tmp, &path).map_err(io_err(&path))?;
    Ok(BagRecoverReport {
        dir: dir.to_path_buf(),
        files,
        messages,
        topics,
        start_ns,
        duration_ns: end_ns.saturating_sub(start_ns),
        metadata_yaml: path,
        removed_leftovers,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logger::sink::{McapSink, Policy};
    use std::time::Duration;

    fn tmp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("axode_recover_{}_{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn policy(max_bytes: u64) -> Policy {
        Policy {
            chunk_bytes: 1024,
            flush_interval: Duration::from_secs(3600),
            max_bytes,
            max_duration: Duration::ZERO,
        }
    }

    const TOPICS: [(&str, &str); 2] = [("/t/a", "pkg/msg/A"), ("/t/b", "pkg/msg/B")];

    /// Writes `n` messages (two topics) through the sink, flushing every `flush_every`,
    /// and calls `snapshot` after each flush with the number of messages written.
    fn write_sink(
        sink: &mut McapSink,
        n: u64,
        flush_every: u64,
        mut snapshot: impl FnMut(&McapSink, u64),
    ) {
        for i in 0..n {
            let (topic, ty) = TOPICS[(i % 2) as usize];
            let data: Vec<u8> = (0..40 + (i % 7) as u8).map(|b| b ^ i as u8).collect();
            sink.write(topic, ty, "int32 x", i, 1_000 + i * 10, 5 + i, &data)
                .unwrap();
            if (i + 1) % flush_every == 0 {
                sink.flush().unwrap();
                snapshot(sink, i + 1);
            }
        }
    }

    /// (topic, sequence, log, publish, data) of every message, by the indexed reader.
    fn messages(data: &[u8]) -> Vec<(String, u32, u64, u64, Vec<u8>)> {
        assert!(mcap::Summary::read(data).unwrap().is_some(), "no summary");
        mcap::MessageStream::new(data)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                (
                    m.channel.topic.clone(),
                    m.sequence,
                    m.log_time,
                    m.publish_time,
                    m.data.into_owned(),
                )
            })
            .collect()
    }

    fn small_file(dir: &Path, n: u64) -> Vec<u8> {
        let mut sink = McapSink::create(dir, "s", false, policy(0)).unwrap();
        write_sink(&mut sink, n, 5, |_, _| {});
        let files = sink.finish().unwrap();
        std::fs::read(&files[0].path).unwrap()
    }

    #[test]
    fn complete_file_is_rewritten_and_reported_complete() {
        let dir = tmp_dir("complete");
        let data = small_file(&dir, 30);
        let input = dir.join("s_0.mcap");
        let out = default_output(&input);
        assert_eq!(out, dir.join("s_0.recovered.mcap"));
        let r = recover_mcap(&input, &out).unwrap();
        assert!(r.complete && r.had_footer, "{r:?}");
        assert_eq!(
            (r.messages, r.unreadable_bytes, r.stopped.clone()),
            (30, 0, None)
        );
        assert_eq!((r.schemas, r.channels), (2, 2));
        assert_eq!(r.topics["/t/a"].messages, 15);
        assert_eq!(r.topics["/t/b"].type_name, "pkg/msg/B");
        assert_eq!((r.start_ns, r.end_ns), (1_000, 1_290));
        let rec = std::fs::read(&out).unwrap();
        assert_eq!(messages(&rec), messages(&data));
        assert!(!dir.join("s_0.recovered.mcap.recovering").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_cut_file_keeps_its_flushed_chunks() {
        let dir = tmp_dir("cut");
        let mut sink = McapSink::create(&dir, "s", false, policy(0)).unwrap();
        let path = sink.current_path().unwrap().to_path_buf();
        // What a kill -9 leaves: the file as it was after a flush.
        let mut snaps = Vec::new();
        write_sink(&mut sink, 45, 10, |_, n| {
            snaps.push((n, std::fs::read(&path).unwrap()))
        });
        let full = std::fs::read(&sink.finish().unwrap()[0].path).unwrap();
        let want = messages(&full);
        for (n, snap) in &snaps {
            // ... and with half of the next record written.
            let tail = (full.len() - snap.len()).min(100);
            let mut cut = snap.clone();
            cut.extend_from_slice(&full[snap.len()..snap.len() + tail]);
            for (bytes, junk) in [(snap, 0), (&cut, tail)] {
                std::fs::write(dir.join("cut.mcap"), bytes).unwrap();
                let r = recover_mcap(&dir.join("cut.mcap"), &dir.join("out.mcap")).unwrap();
                assert!(!r.complete && !r.had_footer);
                assert_eq!(r.messages, *n);
                assert_eq!(r.unreadable_bytes, junk as u64, "{r:?}");
                assert!(r.stopped.is_some());
                let got = messages(&std::fs::read(dir.join("out.mcap")).unwrap());
                assert_eq!(got[..], want[..*n as usize]);
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_unfinished_chunk_gives_its_complete_records() {
        let dir = tmp_dir("open");
        let mut sink = McapSink::create(&dir, "s", false, policy(0)).unwrap();
        let path = sink.current_path().unwrap().to_path_buf();
        let mut snaps = Vec::new();
        write_sink(&mut sink, 30, 10, |_, n| {
            snaps.push((n, std::fs::read(&path).unwrap()))
        });
        let full = std::fs::read(&sink.finish().unwrap()[0].path).unwrap();
        let want = messages(&full);
        let (n, snap) = &snaps[0];
        // The next chunk as the writer streams it (a kill or a full disk cuts it): its
        // length still mcap's placeholder, its last record cut.
        let at = snap.len();
        assert_eq!(full[at], op::CHUNK);
        let len = u64::from_le_bytes(full[at + 1..at + 9].try_into().unwrap()) as usize;
        let mut cut = snap.clone();
        cut.extend_from_slice(&full[at..at + 9 + len - 1]);
        cut[at + 1..at + 9].copy_from_slice(&u64::MAX.to_le_bytes());
        std::fs::write(dir.join("open.mcap"), &cut).unwrap();
        let r = recover_mcap(&dir.join("open.mcap"), &dir.join("out.mcap")).unwrap();
        assert!(!r.complete && !r.had_footer);
        // Its 10 messages but the cut one.
        assert_eq!(r.messages, n + 9, "{r:?}");
        assert!(r.stopped.as_ref().unwrap().contains("salvaged"), "{r:?}");
        let got = messages(&std::fs::read(dir.join("out.mcap")).unwrap());
        assert_eq!(got[..], want[..*n as usize + 9]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn errors_name_the_file() {
        let dir = tmp_dir("errors");
        let out = dir.join("out.mcap");
        std::fs::write(dir.join("text.mcap"), "hello, not an mcap file").unwrap();
        let e = recover_mcap(&dir.join("text.mcap"), &out).unwrap_err();
        assert!(matches!(e, RecoverError::NotMcap { .. }), "{e}");
        assert!(e.to_string().contains("text.mcap"));
        std::fs::write(dir.join("empty.mcap"), "").unwrap();
        let e = recover_mcap(&dir.join("empty.mcap"), &out).unwrap_err();
        assert!(matches!(e, RecoverError::NothingReadable { .. }), "{e}");
        std::fs::write(dir.join("magic.mcap"), mcap::MAGIC).unwrap();
        let e = recover_mcap(&dir.join("magic.mcap"), &out).unwrap_err();
        assert!(matches!(e, RecoverError::NothingReadable { .. }), "{e}");
        let e = recover_mcap(&dir.join("missing.mcap"), &out).unwrap_err();
        assert!(matches!(&e, RecoverError::Io { path, .. } if path.ends_with("missing.mcap")));
        // Nothing half-written is left behind.
        assert!(!out.exists() && !dir.join("out.mcap.recovering").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Recovers `data` into memory: Ok or Err, never a panic; a success is complete.
    fn recover_in_memory(data: &[u8]) -> Option<(RecoverReport, Vec<u8>)> {
        let mut w =
            new_writer(std::io::Cursor::new(Vec::new()), &RecoverOptions::default()).unwrap();
        let r = scan(data, Some(&mut w)).ok()?;
        w.finish().unwrap();
        Some((r, w.into_inner().into_inner()))
    }

    #[test]
    fn fuzz_truncations_and_flips_never_panic() {
        let dir = tmp_dir("fuzz");
        let data = small_file(&dir, 12);
        let want = messages(&data);
        // Every truncation: a prefix of the messages, in a complete file.
        let mut recovered_cuts = 0;
        for cut in (0..data.len()).step_by(3) {
            if let Some((r, out)) = recover_in_memory(&data[..cut]) {
                recovered_cuts += 1;
                let got = messages(&out);
                assert_eq!(got.len() as u64, r.messages);
                assert_eq!(got[..], want[..got.len()], "cut at {cut}");
                assert_eq!(r.readable_bytes + r.unreadable_bytes, cut as u64);
            }
        }
        assert!(recovered_cuts > data.len() / 4, "{recovered_cuts}");
        // Random flips (xorshift: reproducible, no dependency).
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for _ in 0..3000 {
            let mut d = data.clone();
            for _ in 0..1 + next() % 3 {
                let i = (next() % d.len() as u64) as usize;
                d[i] ^= 1 << (next() % 8);
            }
            if next() % 4 == 0 {
                d.truncate((next() % d.len() as u64) as usize);
            }
            if let Some((r, out)) = recover_in_memory(&d) {
                // Whatever was recovered is a readable, complete file.
                assert!(mcap::Summary::read(&out).is_ok_and(|s| s.is_some()));
                assert_eq!(
                    mcap::MessageStream::new(&out).unwrap().count() as u64,
                    r.messages
                );
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_short_attachment_is_invalid_not_a_panic() {
        let dir = tmp_dir("attach");
        let data = small_file(&dir, 2);
        // Magic and header record of a real file.
        let (_, _, header_end) = frame(&data, 8).unwrap();
        let record = |opcode: u8, body: &[u8]| {
            let mut r = vec![opcode];
            r.extend_from_slice(&(body.len() as u64).to_le_bytes());
            r.extend_from_slice(body);
            r
        };
        // log and create time, empty name and media type, data length 0, and no CRC:
        // mcap 0.26's parse_record would slice past its end.
        let mut attachment = vec![0u8; 16];
        attachment.extend_from_slice(&[0; 4 + 4 + 8]);
        let att = record(op::ATTACHMENT, &attachment);
        let mut top = data[..header_end].to_vec();
        top.extend_from_slice(&att);
        // The same inside an uncompressed chunk without CRC.
        let mut chunk = Vec::new();
        for v in [0u64, 0, att.len() as u64] {
            chunk.extend_from_slice(&v.to_le_bytes());
        }
        chunk.extend_from_slice(&[0; 4 + 4]); // CRC 0, compression ""
        chunk.extend_from_slice(&(att.len() as u64).to_le_bytes());
        chunk.extend_from_slice(&att);
        let mut inner = data[..header_end].to_vec();
        inner.extend_from_slice(&record(op::CHUNK, &chunk));
        for bytes in [top, inner] {
            let (r, _) = recover_in_memory(&bytes).unwrap();
            assert_eq!((r.messages, r.readable_bytes), (0, header_end as u64));
            assert!(r.stopped.unwrap().contains("attachment"));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn bag_metadata_is_the_sinks() {
        let dir = tmp_dir("bag");
        let bag = dir.join("bag");
        // Rotation every 600 bytes: more than ten files.
        let mut sink = McapSink::create(&bag, "bag", true, policy(600)).unwrap();
        write_sink(&mut sink, 120, 7, |_, _| {});
        let files = sink.finish().unwrap();
        assert!(files.len() > 10, "{}", files.len());
        let written = std::fs::read_to_string(bag.join("metadata.yaml")).unwrap();
        std::fs::remove_file(bag.join("metadata.yaml")).unwrap();
        let r = recover_bag_dir(&bag).unwrap();
        assert!(r.files.iter().all(|f| f.action == BagFileAction::Complete));
        // `_10` sorts after `_9`, as the sink listed them.
        assert_eq!(
            std::fs::read_to_string(bag.join("metadata.yaml")).unwrap(),
            written
        );
        assert_eq!(r.messages, 120);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn bag_with_a_cut_file_is_recovered_in_place() {
        let dir = tmp_dir("bagcut");
        let bag = dir.join("bag");
        let mut sink = McapSink::create(&bag, "bag", true, policy(4000)).unwrap();
        let mut snap = None;
        write_sink(&mut sink, 100, 10, |s, n| {
            if n == 90 {
                let p = s.current_path().unwrap().to_path_buf();
                snap = Some((p.clone(), std::fs::read(p).unwrap()));
            }
        });
        let files = sink.finish().unwrap();
        let (last, cut) = snap.unwrap();
        assert_eq!(files.last().unwrap().path, last);
        let lost = files.last().unwrap().messages;
        // The last file as a kill -9 after message 90 leaves it, plus junk; a leftover
        // of an interrupted recovery; an empty file the logger had just created.
        let mut cut = cut;
        cut.extend_from_slice(&[0x06, 0xff, 0xff]);
        std::fs::write(&last, &cut).unwrap();
        std::fs::write(bag.join("bag_0.mcap.recovering"), "half").unwrap();
        std::fs::write(bag.join("bag_99.mcap"), "").unwrap();
        let r = recover_bag_dir(&bag).unwrap();
        assert_eq!(r.removed_leftovers, ["bag_0.mcap.recovering"]);
        let f = |name: &str| r.files.iter().find(|f| f.file == name).unwrap();
        let last_name = last.file_name().unwrap().to_str().unwrap();
        assert_eq!(f(last_name).action, BagFileAction::Recovered);
        assert_eq!(f(last_name).report.as_ref().unwrap().unreadable_bytes, 3);
        assert_eq!(f("bag_99.mcap").action, BagFileAction::Skipped);
        assert_eq!(r.messages, 90);
        // The recovered file has a summary now; the metadata lists it and not the empty one.
        let rec = std::fs::read(&last).unwrap();
        assert_eq!(messages(&rec).len() as u64, lost - 10);
        let yaml = std::fs::read_to_string(bag.join("metadata.yaml")).unwrap();
        assert!(
            yaml.contains(&format!("  message_count: {}\n", r.messages)),
            "{yaml}"
        );
        assert!(yaml.contains(&format!("    - {last_name}\n")) && !yaml.contains("bag_99"));
        assert!(!bag.join("bag_0.mcap.recovering").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
