//! Opening a file: the top-level record scan, the summary section, and
//! channel discovery for files without a summary.
//!
//! We frame top-level records ourselves (opcode, u64 length, body) rather
//! than through a library reader, so that every error names the record's file
//! offset and every length is checked against the limit before any
//! allocation. Chunk bodies are only peeked at here (their header); they are
//! decompressed when read, by [`super::chunk::decode_segment`].

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use mcap::records::op;

use super::chunk::{DecodedSegment, decode_segment};
use super::context::{Catalog, Ctx, record_name, u16_at, u32_at, u64_at};
use super::{ChannelInfo, Segment, SegmentKind};
use crate::error::{LogError, RecordLocation};

/// Footer record (1 + 8 + 20 bytes) plus end magic.
const FOOTER_AND_MAGIC: u64 = 29 + 8;

/// What opening found.
pub(super) struct Scan {
    pub channels: BTreeMap<u16, Arc<ChannelInfo>>,
    /// In file order.
    pub segments: Vec<Segment>,
    /// Why the file is incomplete, when it is.
    pub truncation: Option<Truncation>,
    pub has_summary: bool,
}

/// Where and how a file ends early.
#[derive(Debug, Clone)]
pub(super) struct Truncation {
    pub offset: u64,
    pub record: &'static str,
    pub needed: u64,
    pub file_len: u64,
    pub complete_chunks: usize,
}

impl Truncation {
    pub fn to_error(&self, path: &Path) -> LogError {
        LogError::Truncated {
            path: path.to_path_buf(),
            offset: self.offset,
            record: self.record,
            needed: self.needed,
            file_len: self.file_len,
            complete_chunks: self.complete_chunks,
        }
    }
}

/// Reads the footer; `Some(summary_start)` (0: no summary) when the file ends
/// with a well-formed footer and the end magic.
fn footer(ctx: &Ctx<'_>) -> Result<Option<u64>, LogError> {
    if ctx.file_len < 8 + FOOTER_AND_MAGIC {
        return Ok(None);
    }
    let at = ctx.file_len - FOOTER_AND_MAGIC;
    let mut buf = [0u8; FOOTER_AND_MAGIC as usize];
    ctx.read_at(&mut buf, at)?;
    if &buf[29..] != mcap::MAGIC || buf[0] != op::FOOTER || u64_at(&buf, 1) != 20 {
        return Ok(None);
    }
    let summary_start = u64_at(&buf, 9);
    if summary_start != 0 && !(8..=at).contains(&summary_start) {
        return Err(ctx.corrupt(
            at,
            format!("footer points the summary at {summary_start}, outside 8..={at}"),
        ));
    }
    Ok(Some(summary_start))
}

pub(super) fn scan(ctx: &Ctx<'_>) -> Result<Scan, LogError> {
    let mut magic = [0u8; 8];
    let head = (ctx.file_len.min(8)) as usize;
    ctx.read_at(&mut magic[..head], 0)?;
    if magic[..head] != mcap::MAGIC[..head] || head == 0 {
        return Err(LogError::NotMcap {
            path: ctx.path.to_path_buf(),
            found: magic[..head].to_vec(),
        });
    }
    let footer = if head == 8 { footer(ctx)? } else { None };
    let data_limit = match footer {
        Some(0) | None => ctx.file_len - footer.map_or(0, |_| FOOTER_AND_MAGIC),
        Some(start) => start,
    };
    let mut catalog = Catalog::default();
    let mut segments: Vec<Segment> = Vec::new();
    let mut truncation = None;
    let mut pos = head as u64;
    let truncated = |offset: u64, opcode: u8, needed: u64, chunks: usize| Truncation {
        offset,
        record: if opcode == op::CHUNK && needed == u64::MAX {
            "unfinished chunk"
        } else {
            record_name(opcode)
        },
        needed,
        file_len: ctx.file_len,
        complete_chunks: chunks,
    };
    let mut saw_data_end = false;
    while head == 8 && pos != data_limit {
        if pos + 9 > data_limit {
            if footer.is_some() {
                return Err(ctx.corrupt(
                    pos,
                    format!(
                        "data section ends {} bytes into a record header",
                        data_limit - pos
                    ),
                ));
            }
            truncation = Some(truncated(pos, 0, 9, segments.len()));
            break;
        }
        let mut rec = [0u8; 9];
        ctx.read_at(&mut rec, pos)?;
        let (opcode, len) = (rec[0], u64_at(&rec, 1));
        if opcode == op::CHUNK && len == u64::MAX && footer.is_none() {
            // The mcap writer's placeholder while a chunk is being written.
            truncation = Some(truncated(pos, opcode, u64::MAX, segments.len()));
            break;
        }
        if len > ctx.options.max_record_bytes {
            return Err(ctx.too_large(pos, opcode, "length", len));
        }
        let end = pos.saturating_add(9).saturating_add(len);
        if end > data_limit {
            if footer.is_some() {
                return Err(ctx.corrupt(
                    pos,
                    format!(
                        "{} record of {len} bytes runs past the end of the data section at {data_limit}",
                        record_name(opcode)
                    ),
                ));
            }
            truncation = Some(truncated(pos, opcode, 9 + len, segments.len()));
            break;
        }
        let body_at = pos + 9;
        let location = RecordLocation {
            offset: pos,
            in_chunk: None,
        };
        match opcode {
            op::SCHEMA | op::CHANNEL => {
                let mut body = vec![0u8; len as usize];
                ctx.read_at(&mut body, body_at)?;
                catalog.add(ctx, location, opcode, &body)?;
            }
            op::MESSAGE => {
                if len < 22 {
                    return Err(ctx.corrupt(
                        pos,
                        format!("message record of {len} bytes, needs at least 22"),
                    ));
                }
                let mut h = [0u8; 22];
                ctx.read_at(&mut h, body_at)?;
                let log_time = u64_at(&h, 6);
                segments.push(Segment {
                    offset: pos,
                    record_len: 9 + len,
                    kind: SegmentKind::Message,
                    start_time: log_time,
                    end_time: log_time,
                    channels: Some(vec![u16_at(&h, 0)]),
                });
            }
            op::CHUNK => segments.push(chunk_segment(ctx, pos, len)?),
            op::MESSAGE_INDEX if len >= 2 => {
                let mut h = [0u8; 2];
                ctx.read_at(&mut h, body_at)?;
                if let Some(seg) = segments.last_mut()
                    && seg.kind != SegmentKind::Message
                {
                    seg.channels
                        .get_or_insert_with(Vec::new)
                        .push(u16::from_le_bytes(h));
                }
            }
            op::DATA_END => {
                saw_data_end = true;
                break;
            }
            op::FOOTER => break,
            _ => {}
        }
        pos = end;
    }
    if footer.is_none() && truncation.is_none() {
        // Every record is whole but the summary and footer are missing.
        let needed = if saw_data_end {
            FOOTER_AND_MAGIC
        } else {
            9 + 4 + FOOTER_AND_MAGIC
        };
        truncation = Some(Truncation {
            offset: ctx.file_len,
            record: if saw_data_end { "footer" } else { "data end" },
            needed,
            file_len: ctx.file_len,
            complete_chunks: segments.len(),
        });
    }
    let has_summary = matches!(footer, Some(s) if s != 0);
    if let Some(summary_start) = footer.filter(|s| *s != 0) {
        read_summary(
            ctx,
            summary_start,
            ctx.file_len - FOOTER_AND_MAGIC,
            &mut catalog,
        )?;
    }
    if catalog.channels.is_empty() {
        // Without a summary (or one that does not repeat them) the channels
        // may sit inside chunks, where the mcap writer puts them: decode every
        // chunk once to find them.
        for seg in &segments {
            if seg.kind != SegmentKind::Message {
                let mut out = DecodedSegment::default();
                decode_segment(ctx, seg, None, &mut out, Some(&mut catalog))?;
            }
        }
    }
    Ok(Scan {
        channels: catalog.finish(),
        segments,
        truncation,
        has_summary,
    })
}

/// Reads a chunk's header (not its records) and checks its sizes.
fn chunk_segment(ctx: &Ctx<'_>, pos: u64, len: u64) -> Result<Segment, LogError> {
    // message_start_time, message_end_time, uncompressed_size (u64 each),
    // uncompressed_crc (u32), compression (u32 length + bytes), compressed_size (u64).
    let mut h = [0u8; 32];
    if len < 32 + 8 {
        return Err(ctx.corrupt(
            pos,
            format!("chunk record of {len} bytes is shorter than a chunk header"),
        ));
    }
    ctx.read_at(&mut h, pos + 9)?;
    let (start_time, end_time, uncompressed) = (u64_at(&h, 0), u64_at(&h, 8), u64_at(&h, 16));
    let name_len = u64::from(u32_at(&h, 28));
    if name_len > 64 || 40 + name_len > len {
        return Err(ctx.corrupt(
            pos,
            format!("chunk compression name of {name_len} bytes does not fit"),
        ));
    }
    let mut tail = vec![0u8; name_len as usize + 8];
    ctx.read_at(&mut tail, pos + 9 + 32)?;
    let compression = String::from_utf8_lossy(&tail[..name_len as usize]).into_owned();
    let compressed = u64_at(&tail, name_len as usize);
    if compressed > len - 40 - name_len {
        return Err(ctx.corrupt(
            pos,
            format!("chunk claims {compressed} compressed bytes but the record has {len}"),
        ));
    }
    if uncompressed > ctx.options.max_record_bytes {
        return Err(ctx.too_large(pos, op::CHUNK, "uncompressed size", uncompressed));
    }
    if start_time > end_time {
        return Err(ctx.corrupt(
            pos,
            format!("chunk message times run backwards: {start_time} > {end_time}"),
        ));
    }
    Ok(Segment {
        offset: pos,
        record_len: 9 + len,
        kind: SegmentKind::Chunk { compression },
        start_time,
        end_time,
        channels: None,
    })
}

fn read_summary(
    ctx: &Ctx<'_>,
    start: u64,
    end: u64,
    catalog: &mut Catalog,
) -> Result<(), LogError> {
    let mut pos = start;
    while pos < end {
        if pos + 9 > end {
            return Err(ctx.corrupt(
                pos,
                "summary section ends inside a record header".to_string(),
            ));
        }
        let mut rec = [0u8; 9];
        ctx.read_at(&mut rec, pos)?;
        let (opcode, len) = (rec[0], u64_at(&rec, 1));
        if len > ctx.options.max_record_bytes {
            return Err(ctx.too_large(pos, opcode, "length", len));
        }
        if pos.saturating_add(9).saturating_add(len) > end {
            return Err(ctx.corrupt(
                pos,
                format!(
                    "{} record of {len} bytes runs past the summary section's end at {end}",
                    record_name(opcode)
                ),
            ));
        }
        if matches!(opcode, op::SCHEMA | op::CHANNEL | op::STATISTICS) {
            let mut body = vec![0u8; len as usize];
            ctx.read_at(&mut body, pos + 9)?;
            catalog.add(
                ctx,
                RecordLocation {
                    offset: pos,
                    in_chunk: None,
                },
                opcode,
                &body,
            )?;
        }
        pos += 9 + len;
    }
    Ok(())
}
