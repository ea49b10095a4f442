//! [`recover`]: rewrites the complete chunks of an unfinished MCAP file (a
//! recording whose writer was killed) into a new, finished file.
//!
//! A killed writer leaves its last chunk open: the chunk record's length is
//! still the writer's placeholder (`u64::MAX`) and there is no summary or
//! footer. Indexed readers (the Python `mcap` default reader, ours without
//! [`crate::ReadOptions::allow_truncated`]) refuse such a file; a linear read
//! gets every chunk that was closed before the kill. [`recover`] does that
//! linear read and writes what it found — the header's profile, schemas,
//! channels (ids kept), metadata, attachments, and the messages of every
//! complete chunk with their original headers — through the mcap writer, which
//! adds the indexes, statistics and summary.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::{BufWriter, Read, Seek, Write};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Record};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::error::LogError;

/// Options of [`recover`].
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RecoverOptions {
    /// Replace an existing output file. Default false: an existing output is
    /// refused, so nothing already recorded is overwritten by mistake.
    pub force: bool,
}

/// What [`recover`] found and wrote.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RecoverReport {
    /// Complete chunks whose messages were written.
    pub chunks: u64,
    /// Chunks that were complete in length but did not decode (bad
    /// compression or CRC); their messages are not in the output.
    pub bad_chunks: u64,
    /// Messages written, all channels.
    pub messages: u64,
    /// Messages written per topic.
    pub messages_by_topic: BTreeMap<String, u64>,
    /// Schemas written.
    pub schemas: u64,
    /// Channels written.
    pub channels: u64,
    /// Metadata records written.
    pub metadata: u64,
    /// Attachments written.
    pub attachments: u64,
    /// Whether the input already was a finished file (it had a footer).
    pub input_was_finished: bool,
    /// Why reading stopped before a footer (`None`: the input was finished).
    pub stopped: Option<String>,
}

/// Reads `input` linearly up to its first incomplete or damaged record and
/// writes every schema, channel, metadata record, attachment and every
/// message of every complete chunk (and every top-level message) into a new,
/// finished MCAP file at `output` (zstd chunks, indexes, summary).
///
/// The output is written to a temporary file next to `output` and renamed
/// into place when finished, so a failure leaves no half-written `output`.
/// An existing `output` is refused unless [`RecoverOptions::force`]; `output`
/// naming the input itself is always refused.
///
/// A chunk's messages are written only if the whole chunk decodes, so the
/// output holds exactly the complete chunks' messages.
pub fn recover(
    input: impl AsRef<Path>,
    output: impl AsRef<Path>,
    options: &RecoverOptions,
) -> Result<RecoverReport, LogError> {
    let (input, output) = (input.as_ref(), output.as_ref());
    let io = |path: &Path, op: &'static str| {
        let path = path.to_path_buf();
        move |error| LogError::Io { path, op, error }
    };
    let mut source = File::open(input).map_err(io(input, "open"))?;
    let mut magic = [0u8; 8];
    let head = read_some(&mut source, &mut magic).map_err(io(input, "read"))?;
    if magic[..head] != mcap::MAGIC[..] {
        return Err(LogError::NotMcap {
            path: input.to_path_buf(),
            found: magic[..head].to_vec(),
        });
    }
    source.rewind().map_err(io(input, "seek"))?;
    if let (Ok(a), Ok(b)) = (input.canonicalize(), output.canonicalize())
        && a == b
    {
        return Err(LogError::Io {
            path: output.to_path_buf(),
            op: "write the recovered file",
            error: std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "the output is the input file",
            ),
        });
    }
    if !options.force && output.exists() {
        return Err(LogError::Io {
            path: output.to_path_buf(),
            op: "write the recovered file",
            error: std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                "the file exists (pass --force to replace it)",
            ),
        });
    }
    let tmp = temp_path(output);
    let file = File::options()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(io(&tmp, "create"))?;
    let result = copy_complete(&mut source, input, BufWriter::new(file), &tmp);
    let report = match result {
        Ok(report) => report,
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            return Err(e);
        }
    };
    if let Err(e) = std::fs::rename(&tmp, output) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(output, "rename the recovered file into place")(e));
    }
    Ok(report)
}

/// `<output>.recover-<pid>.tmp`, next to `output`.
fn temp_path(output: &Path) -> PathBuf {
    let mut name = output.file_name().unwrap_or_default().to_os_string();
    name.push(format!(".recover-{}.tmp", std::process::id()));
    output.with_file_name(name)
}

/// Read size per request: a killed writer's open chunk claims `u64::MAX`
/// bytes, so requests are capped rather than trusted.
const READ_STEP: usize = 1 << 20;

/// Largest non-chunk record accepted (a corrupt length fails, not allocates).
const RECORD_LIMIT: usize = 256 << 20;

/// Converts an mcap error on `path`.
fn mcap_err<'p>(path: &'p Path, op: &'static str) -> impl Fn(mcap::McapError) -> LogError + 'p {
    move |e| LogError::Mcap {
        path: path.to_path_buf(),
        op,
        detail: e.to_string(),
    }
}

/// The output writer, created at the input's header (for its profile).
struct Out {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    sink: Option<BufWriter<File>>,
    /// Schema ids written (the summary section repeats them).
    schemas: BTreeSet<u16>,
}

fn copy_complete(
    source: &mut File,
    input: &Path,
    sink: BufWriter<File>,
    out_path: &Path,
) -> Result<RecoverReport, LogError> {
    let mut report = RecoverReport::default();
    let mut out = Out {
        writer: None,
        sink: Some(sink),
        schemas: BTreeSet::new(),
    };
    let mut topics: BTreeMap<u16, String> = BTreeMap::new();
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(false)
            .with_emit_chunks(true)
            .with_record_length_limit(RECORD_LIMIT),
    );
    let mut pending: Vec<(MessageHeader, Vec<u8>)> = Vec::new();
    loop {
        let event = match reader.next_event() {
            None => {
                report.input_was_finished = report.stopped.is_none();
                break;
            }
            Some(Err(e)) => {
                report.stopped = Some(match e {
                    mcap::McapError::UnexpectedEof => "the file ends inside a record".to_string(),
                    e => e.to_string(),
                });
                break;
            }
            Some(Ok(event)) => event,
        };
        let (opcode, data) = match event {
            LinearReadEvent::ReadRequest(n) => {
                let buf = reader.insert(n.clamp(1, READ_STEP));
                let got = read_some(source, buf).map_err(|error| LogError::Io {
                    path: input.to_path_buf(),
                    op: "read",
                    error,
                })?;
                reader.notify_read(got);
                continue;
            }
            LinearReadEvent::Record { opcode, data } => (opcode, data),
        };
        let record = match mcap::parse_record(opcode, data) {
            Ok(r) => r,
            Err(e) => {
                report.stopped = Some(format!("record with opcode {opcode:#04x}: {e}"));
                break;
            }
        };
        match record {
            Record::Header(h) => {
                out.start(&h.profile, out_path)?;
            }
            Record::Chunk { header, data } => {
                pending.clear();
                let mut ok = true;
                match mcap::read::ChunkReader::new(header, &data) {
                    Ok(records) => {
                        for r in records {
                            match r {
                                Ok(Record::Message { header, data }) => {
                                    pending.push((header, data.into_owned()));
                                }
                                Ok(r) => {
                                    out.definition(&r, out_path, &mut report, &mut topics)?;
                                }
                                Err(_) => {
                                    ok = false;
                                    break;
                                }
                            }
                        }
                    }
                    Err(_) => ok = false,
                }
                if !ok {
                    report.bad_chunks += 1;
                    continue;
                }
                report.chunks += 1;
                for (header, data) in &pending {
                    out.message(header, data, out_path, &mut report, &topics)?;
                }
            }
            Record::Message { header, data } => {
                out.message(&header, &data, out_path, &mut report, &topics)?;
            }
            Record::DataEnd(_) | Record::Footer(_) => {}
            r => out.definition(&r, out_path, &mut report, &mut topics)?,
        }
    }
    out.finish(out_path)?;
    Ok(report)
}

/// Reads into `buf` until it is full or the file ends; returns the bytes read.
fn read_some(source: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match source.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

impl Out {
    fn start(&mut self, profile: &str, path: &Path) -> Result<(), LogError> {
        let Some(sink) = self.sink.take() else {
            return Ok(());
        };
        let writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .profile(profile)
            .library(concat!(
                "terrain-log/",
                env!("CARGO_PKG_VERSION"),
                " recover"
            ))
            .create(sink)
            .map_err(mcap_err(path, "create writer"))?;
        self.writer = Some(writer);
        Ok(())
    }

    fn writer(&mut self, path: &Path) -> Result<&mut mcap::Writer<BufWriter<File>>, LogError> {
        if self.writer.is_none() {
            // A header always comes first; if it did not parse, use no profile.
            self.start("", path)?;
        }
        self.writer.as_mut().ok_or_else(|| LogError::Mcap {
            path: path.to_path_buf(),
            op: "create writer",
            detail: "no writer".to_string(),
        })
    }

    /// Writes a schema, channel, metadata record or attachment; skips index
    /// and summary records (the writer makes its own).
    fn definition(
        &mut self,
        record: &Record<'_>,
        path: &Path,
        report: &mut RecoverReport,
        topics: &mut BTreeMap<u16, String>,
    ) -> Result<(), LogError> {
        let mut schemas = std::mem::take(&mut self.schemas);
        let result = self.write_definition(record, path, report, topics, &mut schemas);
        self.schemas = schemas;
        result
    }

    fn write_definition(
        &mut self,
        record: &Record<'_>,
        path: &Path,
        report: &mut RecoverReport,
        topics: &mut BTreeMap<u16, String>,
        schemas: &mut BTreeSet<u16>,
    ) -> Result<(), LogError> {
        let w = self.writer(path)?;
        match record {
            // Schema id 0 means "no schema" and is never written.
            Record::Schema { header, data } if header.id != 0 && !schemas.contains(&header.id) => {
                w.add_schema_with_id(header.id, &header.name, &header.encoding, data)
                    .map_err(mcap_err(path, "add schema"))?;
                schemas.insert(header.id);
                report.schemas += 1;
            }
            Record::Channel(c) => {
                if let std::collections::btree_map::Entry::Vacant(slot) = topics.entry(c.id) {
                    w.add_channel_with_id(
                        c.id,
                        c.schema_id,
                        &c.topic,
                        &c.message_encoding,
                        &c.metadata,
                    )
                    .map_err(mcap_err(path, "add channel"))?;
                    slot.insert(c.topic.clone());
                    report.channels += 1;
                }
            }
            Record::Metadata(m) => {
                w.write_metadata(m)
                    .map_err(mcap_err(path, "write metadata"))?;
                report.metadata += 1;
            }
            Record::Attachment { header, data, .. } => {
                w.attach(&mcap::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name.clone(),
                    media_type: header.media_type.clone(),
                    data: std::borrow::Cow::Borrowed(data),
                })
                .map_err(mcap_err(path, "write attachment"))?;
                report.attachments += 1;
            }
            _ => {}
        }
        Ok(())
    }

    fn message(
        &mut self,
        header: &MessageHeader,
        data: &[u8],
        path: &Path,
        report: &mut RecoverReport,
        topics: &BTreeMap<u16, String>,
    ) -> Result<(), LogError> {
        let Some(topic) = topics.get(&header.channel_id) else {
            return Err(LogError::Mcap {
                path: path.to_path_buf(),
                op: "write message",
                detail: format!(
                    "message on channel id {}, which no channel record before it defines",
                    header.channel_id
                ),
            });
        };
        *report.messages_by_topic.entry(topic.clone()).or_default() += 1;
        self.writer(path)?
            .write_to_known_channel(header, data)
            .map_err(mcap_err(path, "write message"))?;
        report.messages += 1;
        Ok(())
    }

    fn finish(mut self, path: &Path) -> Result<(), LogError> {
        self.writer(path)?;
        let Some(mut w) = self.writer.take() else {
            return Ok(());
        };
        w.finish().map_err(mcap_err(path, "finish"))?;
        let mut file = w.into_inner();
        file.flush()
            .and_then(|()| file.get_ref().sync_all())
            .map_err(|error| LogError::Io {
                path: path.to_path_buf(),
                op: "flush and sync",
                error,
            })
    }
}
