//! Decoding one segment (a chunk, or a top-level message) into its messages.

use mcap::records::op;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::context::{Catalog, Ctx, u64_at};
use super::{Segment, SegmentKind};
use crate::error::{LogError, RecordLocation};

/// One message of a decoded segment; its bytes are `data[start..start + len]`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Entry {
    pub log_time: u64,
    pub publish_time: u64,
    pub sequence: u32,
    pub channel_id: u16,
    pub start: usize,
    pub len: usize,
    /// Offset of the message record inside the chunk's uncompressed records.
    pub in_chunk: Option<u64>,
}

/// The messages of one segment, sorted by log time (file order among equal times).
#[derive(Debug, Default)]
pub(super) struct DecodedSegment {
    pub offset: u64,
    pub data: Vec<u8>,
    pub entries: Vec<Entry>,
    pub next: usize,
}

impl DecodedSegment {
    fn clear(&mut self, offset: u64) {
        self.offset = offset;
        self.data.clear();
        self.entries.clear();
        self.next = 0;
    }

    fn push(
        &mut self,
        body: &[u8],
        in_chunk: Option<u64>,
        wanted: Option<&[u16]>,
    ) -> Result<(), String> {
        if body.len() < 22 {
            return Err(format!(
                "message record of {} bytes, needs at least 22",
                body.len()
            ));
        }
        let channel_id = u16::from_le_bytes([body[0], body[1]]);
        if wanted.is_some_and(|w| !w.contains(&channel_id)) {
            return Ok(());
        }
        let start = self.data.len();
        self.data.extend_from_slice(&body[22..]);
        self.entries.push(Entry {
            log_time: u64_at(body, 6),
            publish_time: u64_at(body, 14),
            sequence: u32::from_le_bytes([body[2], body[3], body[4], body[5]]),
            channel_id,
            start,
            len: body.len() - 22,
            in_chunk,
        });
        Ok(())
    }
}

/// Reads and decodes `seg` into `out`, keeping messages of `wanted` channels
/// (all when `None`); schema and channel records go to `catalog` when given.
pub(super) fn decode_segment(
    ctx: &Ctx<'_>,
    seg: &Segment,
    wanted: Option<&[u16]>,
    out: &mut DecodedSegment,
    mut catalog: Option<&mut Catalog>,
) -> Result<(), LogError> {
    out.clear(seg.offset);
    let total = usize::try_from(seg.record_len).map_err(|_| {
        ctx.corrupt(
            seg.offset,
            format!("record of {} bytes does not fit memory", seg.record_len),
        )
    })?;
    if seg.kind == SegmentKind::Message {
        let mut record = vec![0u8; total];
        ctx.read_at(&mut record, seg.offset)?;
        return out
            .push(&record[9..], None, wanted)
            .map_err(|detail| ctx.corrupt(seg.offset, detail));
    }
    // Let mcap's sans-io reader decompress the chunk and check its CRC: feed it
    // exactly this one chunk record, without magic, then end of input.
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(
                usize::try_from(ctx.options.max_record_bytes).unwrap_or(usize::MAX),
            ),
    );
    ctx.read_at(reader.insert(total), seg.offset)?;
    reader.notify_read(total);
    let mut in_chunk = 0u64;
    let corrupt = |in_chunk: Option<u64>, detail: String| LogError::Corrupt {
        path: ctx.path.to_path_buf(),
        location: RecordLocation {
            offset: seg.offset,
            in_chunk,
        },
        detail,
    };
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| corrupt(None, format!("chunk does not decode: {e}")))? {
            LinearReadEvent::ReadRequest(_) => reader.notify_read(0),
            LinearReadEvent::Record { opcode, data } => {
                let at = in_chunk;
                in_chunk += 9 + data.len() as u64;
                match opcode {
                    op::MESSAGE => out
                        .push(data, Some(at), wanted)
                        .map_err(|detail| corrupt(Some(at), detail))?,
                    op::SCHEMA | op::CHANNEL => {
                        if let Some(catalog) = catalog.as_deref_mut() {
                            let location = RecordLocation {
                                offset: seg.offset,
                                in_chunk: Some(at),
                            };
                            catalog.add(ctx, location, opcode, data)?;
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    if !out.entries.is_sorted_by_key(|e| e.log_time) {
        out.entries.sort_by_key(|e| e.log_time);
    }
    Ok(())
}
