//! What the top-level scan ([`super::scan`]) and the chunk decoder
//! ([`super::chunk`]) share: the open file with its options (`Ctx`), the
//! catalog of schemas and channels found so far, record names for messages,
//! and the little-endian field readers. It sits below both so that neither
//! depends on the other's internals (the scan decodes chunks of files without
//! a summary; the decoder needs the file context and the catalog).

use std::collections::BTreeMap;
use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::Path;
use std::sync::Arc;

use mcap::records::{Record, op};

use super::{ChannelInfo, ReadOptions};
use crate::error::{LogError, RecordLocation};

pub(super) fn record_name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        _ => "unknown",
    }
}

pub(super) struct Ctx<'a> {
    pub file: &'a File,
    pub path: &'a Path,
    pub file_len: u64,
    pub options: &'a ReadOptions,
}

impl Ctx<'_> {
    pub fn read_at(&self, buf: &mut [u8], offset: u64) -> Result<(), LogError> {
        self.file
            .read_exact_at(buf, offset)
            .map_err(|error| LogError::Io {
                path: self.path.to_path_buf(),
                op: "read",
                error,
            })
    }

    pub fn corrupt(&self, offset: u64, detail: String) -> LogError {
        LogError::Corrupt {
            path: self.path.to_path_buf(),
            location: RecordLocation {
                offset,
                in_chunk: None,
            },
            detail,
        }
    }

    pub fn too_large(&self, offset: u64, opcode: u8, what: &'static str, len: u64) -> LogError {
        LogError::RecordTooLarge {
            path: self.path.to_path_buf(),
            offset,
            record: record_name(opcode),
            what,
            len,
            limit: self.options.max_record_bytes,
        }
    }
}

pub(super) fn u16_at(b: &[u8], at: usize) -> u16 {
    let mut a = [0; 2];
    a.copy_from_slice(&b[at..at + 2]);
    u16::from_le_bytes(a)
}

pub(super) fn u32_at(b: &[u8], at: usize) -> u32 {
    let mut a = [0; 4];
    a.copy_from_slice(&b[at..at + 4]);
    u32::from_le_bytes(a)
}

pub(super) fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut a = [0; 8];
    a.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(a)
}

/// Schemas and channels as they are found.
#[derive(Default)]
pub(super) struct Catalog {
    schemas: BTreeMap<u16, (String, String)>,
    pub channels: BTreeMap<u16, mcap::records::Channel>,
    counts: BTreeMap<u16, u64>,
}

impl Catalog {
    /// Takes in a schema, channel or statistics record; ignores anything else.
    pub fn add(
        &mut self,
        ctx: &Ctx<'_>,
        location: RecordLocation,
        opcode: u8,
        body: &[u8],
    ) -> Result<(), LogError> {
        if !matches!(opcode, op::SCHEMA | op::CHANNEL | op::STATISTICS) {
            return Ok(());
        }
        let record = mcap::parse_record(opcode, body).map_err(|e| LogError::Corrupt {
            path: ctx.path.to_path_buf(),
            location,
            detail: format!("malformed {} record: {e}", record_name(opcode)),
        })?;
        match record {
            Record::Schema { header, .. } => {
                self.schemas
                    .insert(header.id, (header.name, header.encoding));
            }
            Record::Channel(channel) => {
                self.channels.insert(channel.id, channel);
            }
            Record::Statistics(stats) => self.counts = stats.channel_message_counts,
            _ => {}
        }
        Ok(())
    }

    pub fn finish(self) -> BTreeMap<u16, Arc<ChannelInfo>> {
        self.channels
            .into_values()
            .map(|c| {
                let (schema_name, schema_encoding) =
                    self.schemas.get(&c.schema_id).cloned().unwrap_or_default();
                let info = ChannelInfo {
                    id: c.id,
                    topic: c.topic,
                    message_encoding: c.message_encoding,
                    schema_name,
                    schema_encoding,
                    message_count: self.counts.get(&c.id).copied(),
                };
                (c.id, Arc::new(info))
            })
            .collect()
    }
}
