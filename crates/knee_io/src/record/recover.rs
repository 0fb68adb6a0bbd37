//! Recovery of damaged recordings: every complete, intact chunk (and every message
//! outside chunks) of the input is rewritten into a new, valid MCAP file with summary and
//! index; what could not be kept is reported.
//!
//! Damage handled: a truncated tail (a killed recorder: the last chunk is incomplete,
//! the summary and footer are missing), a chunk whose bytes are corrupted (bad CRC or
//! compressed stream: skipped, its message count taken from the message indexes that
//! follow it), and corrupted record framing (the reader resynchronises on the next
//! chunk that decodes). Schemas and channels are taken from every intact chunk and from
//! the summary, so a message survives if its channel is defined anywhere in the file.
//!
//! Attachments (the per-cycle wear data, [`super::wear_store`]) are top-level records:
//! every one that is complete and passes its CRC is copied, with its name, media type,
//! times and bytes, in its place among the messages. One whose CRC fails, or that the
//! truncation cut, is counted as dropped. Metadata records (rosbag2's `rosbag2` record,
//! say) are copied the same way, name and key–value pairs.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::Arc;

use mcap::records::{op, MessageHeader, Record};
use serde::Serialize;

use super::reader::{open_scanner, ChannelInfo, Definitions};
use super::scan::{self, ScanError, Scanner};
use super::verify::Crosscheck;
use crate::error::{Error, Result};

/// A part of the input that was not kept.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Dropped {
    /// Byte offset in the input.
    pub offset: u64,
    /// Bytes skipped.
    pub bytes: u64,
    /// What was wrong.
    pub reason: String,
    /// Messages lost there, when the file says (message indexes of a corrupted chunk).
    pub messages: Option<u64>,
}

/// What [`recover`] did.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct RecoverReport {
    pub input_bytes: u64,
    pub output_bytes: u64,
    /// Intact chunks rewritten.
    pub chunks_kept: u64,
    /// Of these, chunks whose record header was damaged, read where the summary's chunk
    /// index places them.
    pub chunks_from_index: u64,
    /// Messages written to the output.
    pub messages_kept: u64,
    /// Messages whose channel definition was lost with a damaged part.
    pub messages_without_channel: u64,
    /// Complete attachments copied to the output.
    pub attachments_kept: u64,
    /// Attachments not copied: a failed CRC or an undecodable record, or the record the
    /// truncated end cut (attachments inside a span skipped while resynchronising cannot
    /// be counted).
    pub attachments_dropped: u64,
    /// Metadata records copied to the output.
    pub metadata_kept: u64,
    /// Metadata records that did not decode (counted in `dropped` too).
    pub metadata_dropped: u64,
    /// Damaged or incomplete parts skipped.
    pub dropped: Vec<Dropped>,
    /// The input ended cleanly (footer and end magic present).
    pub input_complete: bool,
    /// Messages the input's summary statistics count, when it has a summary whose CRC
    /// holds: more than `messages_kept` means messages were lost.
    pub summary_messages: Option<u64>,
    /// The input's summary section failed its CRC (and was not used).
    pub summary_damaged: bool,
    /// The input's data-section CRC did not match (some byte outside the chunks' own
    /// checks changed), read with the whole file in order.
    pub data_crc_mismatch: bool,
}

impl RecoverReport {
    /// One line per fact, for the command line.
    pub fn lines(&self) -> Vec<String> {
        let mut v = vec![format!(
            "kept {} messages from {} intact chunks ({} → {} bytes)",
            self.messages_kept, self.chunks_kept, self.input_bytes, self.output_bytes
        )];
        if self.attachments_kept + self.attachments_dropped > 0 {
            v.push(format!(
                "kept {} attachments, dropped {}",
                self.attachments_kept, self.attachments_dropped
            ));
        }
        if self.metadata_kept + self.metadata_dropped > 0 {
            v.push(format!(
                "kept {} metadata records, dropped {}",
                self.metadata_kept, self.metadata_dropped
            ));
        }
        if self.chunks_from_index > 0 {
            v.push(format!(
                "read {} chunks with a damaged record header from the summary's chunk index",
                self.chunks_from_index
            ));
        }
        for d in &self.dropped {
            v.push(format!(
                "dropped {} bytes at byte {}: {}{}",
                d.bytes,
                d.offset,
                d.reason,
                d.messages
                    .map_or(String::new(), |n| format!(" ({n} messages lost)"))
            ));
        }
        if self.messages_without_channel > 0 {
            v.push(format!(
                "dropped {} messages whose channel definition was lost",
                self.messages_without_channel
            ));
        }
        if let Some(n) = self.summary_messages {
            if n != self.messages_kept {
                v.push(format!(
                    "the input's summary counts {n} messages: {} are not in the output",
                    n.saturating_sub(self.messages_kept)
                ));
            }
        }
        if self.summary_damaged {
            v.push("the input's summary section failed its CRC; summary and index rebuilt".into());
        }
        if self.data_crc_mismatch {
            v.push(
                "the input's data-section CRC did not match: some byte outside the chunks' own \
                 checks was changed"
                    .into(),
            );
        }
        if !self.input_complete {
            v.push("the input was never closed (no footer); summary and index rebuilt".into());
        } else if self.is_clean() {
            v.push("nothing was damaged".into());
        }
        v
    }

    /// Nothing was damaged or lost: no part dropped, the summary's count and both CRCs
    /// hold, nothing read from the index past a damaged header.
    pub fn is_clean(&self) -> bool {
        self.input_complete
            && self.dropped.is_empty()
            && self.chunks_from_index == 0
            && self.messages_without_channel == 0
            && !self.summary_damaged
            && !self.data_crc_mismatch
            && self
                .summary_messages
                .is_none_or(|n| n == self.messages_kept)
    }
}

struct Out {
    w: mcap::Writer<BufWriter<File>>,
    schema_ids: HashMap<u16, u16>,
    channel_ids: HashMap<u16, u16>,
}

impl Out {
    fn channel(&mut self, ch: &ChannelInfo) -> mcap::McapResult<u16> {
        if let Some(&id) = self.channel_ids.get(&ch.id) {
            return Ok(id);
        }
        let schema_id = match &ch.schema {
            None => 0,
            Some(s) => match self.schema_ids.get(&s.id) {
                Some(&id) => id,
                None => {
                    let id = self.w.add_schema(&s.name, &s.encoding, &s.data)?;
                    self.schema_ids.insert(s.id, id);
                    id
                }
            },
        };
        let id = self
            .w
            .add_channel(schema_id, &ch.topic, &ch.message_encoding, &ch.metadata)?;
        self.channel_ids.insert(ch.id, id);
        Ok(id)
    }
}

/// What is written to the output, in file order.
enum Item {
    /// A message of an intact part, with its input channel id.
    Message(MessageHeader, Vec<u8>),
    /// A complete attachment.
    Attachment(mcap::Attachment<'static>),
    /// A metadata record.
    Metadata(mcap::records::Metadata),
}

type Pending = Vec<Item>;

/// Whether `a` and `b` name the same existing file (same device and inode: also through
/// `./`, an absolute path, a symbolic or a hard link).
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (std::fs::metadata(a), std::fs::metadata(b)) {
            (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        }
    }
}

/// Rewrite the readable part of `input` into a valid MCAP file `output` (replaced if it
/// exists; refused if it is `input` itself under any name, see [`same_file`]).
pub fn recover(input: impl AsRef<Path>, output: impl AsRef<Path>) -> Result<RecoverReport> {
    let input = input.as_ref();
    let output = output.as_ref();
    if input == output || same_file(input, output) {
        return Err(Error::Record {
            path: output.display().to_string(),
            message: format!(
                "is the damaged input {} itself; --out must be another file",
                input.display()
            ),
        });
    }
    let mut s = open_scanner(input)?;
    // Only its record of the chunks' own CRCs is used here (whether the data-section CRC
    // can be trusted); the index and the statistics are read below.
    let mut xc = Crosscheck::default();
    let mut report = RecoverReport {
        input_bytes: s.len(),
        ..RecoverReport::default()
    };
    let werr = |e: mcap::McapError| Error::Record {
        path: output.display().to_string(),
        message: e.to_string(),
    };
    let mut profile = String::from("ros2");
    let mut defs = Definitions::default();
    // Messages wait here until their channel is known (it may be defined later, in the
    // summary); everything is written at the end, in file order.
    let mut messages: Pending = Vec::new();
    let mut last_dropped_chunk: Option<usize> = None;
    // Where the summary says chunks are: a chunk whose record header is damaged can
    // still be read from there.
    let summary = s.summary();
    report.summary_damaged = summary.crc_ok == Some(false);
    let index: HashMap<u64, u64> = summary
        .chunk_indexes
        .into_iter()
        .map(|c| (c.chunk_start_offset, c.chunk_length))
        .collect();
    if !report.summary_damaged {
        report.summary_messages = summary.statistics.map(|st| st.message_count);
    }

    loop {
        let err = match s.next_record() {
            Ok(Some(r)) => Ok(r),
            Ok(None) => break,
            Err(ScanError::Io(e)) => return Err(Error::io(input, e)),
            Err(e) => Err(e),
        };
        let rec = match err {
            Ok(r) => r,
            Err(e) => {
                let (offset, why) = match e {
                    // Either the file really ends here, or a length field is corrupt and
                    // an intact chunk follows.
                    ScanError::Truncated { offset } => (
                        offset,
                        (
                            "corrupt record length".to_string(),
                            "incomplete record at the end (truncated file)".to_string(),
                        ),
                    ),
                    ScanError::BadRecord { offset, opcode } => {
                        let why = format!("not a record (opcode 0x{opcode:02x})");
                        (
                            offset,
                            (why.clone(), format!("{why}; nothing intact follows")),
                        )
                    }
                    ScanError::Oversized { offset, len } => {
                        let why = format!("a record claiming {len} bytes (damaged length)");
                        (
                            offset,
                            (why.clone(), format!("{why}; nothing intact follows")),
                        )
                    }
                    ScanError::Io(e) => return Err(Error::io(input, e)),
                };
                // A chunk the summary knows: its body may be intact behind the damage.
                if let Some(&length) = index.get(&offset) {
                    if read_indexed(
                        &mut s,
                        offset,
                        length,
                        &mut defs,
                        &mut messages,
                        &mut report,
                    )
                    .map_err(|e| Error::io(input, e))?
                    {
                        last_dropped_chunk = None;
                        continue;
                    }
                }
                // The record the damage starts at is an attachment: it is lost.
                if s.read_at(offset, 1).ok().as_deref() == Some(&[op::ATTACHMENT]) {
                    report.attachments_dropped += 1;
                }
                if resync(&mut s, offset, why, &mut report)? {
                    continue;
                }
                break;
            }
        };
        // Where the summary indexes a chunk but the record's opcode says otherwise (a
        // flipped bit), the chunk is read from the index.
        if rec.opcode != op::CHUNK {
            if let Some(&length) = index.get(&rec.offset) {
                if read_indexed(
                    &mut s,
                    rec.offset,
                    length,
                    &mut defs,
                    &mut messages,
                    &mut report,
                )
                .map_err(|e| Error::io(input, e))?
                {
                    last_dropped_chunk = None;
                    continue;
                }
            }
        }
        match rec.opcode {
            op::HEADER => {
                if let Ok(Record::Header(h)) = mcap::parse_record(rec.opcode, &rec.body) {
                    profile = h.profile;
                }
                last_dropped_chunk = None;
            }
            op::CHUNK => match scan::decode_chunk(&rec.body) {
                Ok((header, records)) => {
                    xc.chunk(header.uncompressed_crc);
                    report.chunks_kept += 1;
                    for r in records {
                        take(r, &mut defs, &mut messages);
                    }
                    last_dropped_chunk = None;
                }
                Err(why) => {
                    report.dropped.push(Dropped {
                        offset: rec.offset,
                        bytes: 9 + rec.body.len() as u64,
                        reason: format!("corrupt chunk ({why})"),
                        messages: None,
                    });
                    last_dropped_chunk = Some(report.dropped.len() - 1);
                }
            },
            op::MESSAGE_INDEX => {
                // The indexes after a dropped chunk count what it held.
                if let Some(i) = last_dropped_chunk {
                    if let Ok(Record::MessageIndex(mi)) = mcap::parse_record(rec.opcode, &rec.body)
                    {
                        *report.dropped[i].messages.get_or_insert(0) += mi.records.len() as u64;
                    }
                }
            }
            op::ATTACHMENT => {
                match mcap::parse_record(rec.opcode, &rec.body) {
                    Ok(Record::Attachment { header, data, .. }) => {
                        messages.push(Item::Attachment(mcap::Attachment {
                            log_time: header.log_time,
                            create_time: header.create_time,
                            name: header.name,
                            media_type: header.media_type,
                            data: std::borrow::Cow::Owned(data.into_owned()),
                        }));
                        report.attachments_kept += 1;
                    }
                    other => {
                        report
                            .dropped
                            .push(corrupt(&rec, "attachment", other.err()));
                        report.attachments_dropped += 1;
                    }
                }
                last_dropped_chunk = None;
            }
            op::METADATA => {
                match mcap::parse_record(rec.opcode, &rec.body) {
                    Ok(Record::Metadata(m)) => {
                        messages.push(Item::Metadata(m));
                        report.metadata_kept += 1;
                    }
                    other => {
                        report.dropped.push(corrupt(&rec, "metadata", other.err()));
                        report.metadata_dropped += 1;
                    }
                }
                last_dropped_chunk = None;
            }
            op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                if let Ok(r) = mcap::parse_record(rec.opcode, &rec.body) {
                    take(r.into_owned(), &mut defs, &mut messages);
                }
                last_dropped_chunk = None;
            }
            _ => last_dropped_chunk = None,
        }
    }
    report.input_complete = s.footer_seen();
    report.data_crc_mismatch = xc.data_crc_failed(&s);
    if !report.input_complete {
        let at = s.position();
        let tail = s.len() - at;
        if tail > 0 && !report.dropped.iter().any(|d| d.offset + d.bytes >= s.len()) {
            report.dropped.push(Dropped {
                offset: at,
                bytes: tail,
                reason: "incomplete record at the end (truncated file)".into(),
                messages: None,
            });
        }
    }

    let file = File::create(output).map_err(|e| Error::io(output, e))?;
    let w = mcap::WriteOptions::new()
        .profile(profile)
        .library(format!(
            "knee_sim {} (recovered)",
            env!("CARGO_PKG_VERSION")
        ))
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .create(BufWriter::with_capacity(1 << 20, file))
        .map_err(werr)?;
    let mut out = Out {
        w,
        schema_ids: HashMap::new(),
        channel_ids: HashMap::new(),
    };
    // Channels in id order first, so that the output lists them as the input did.
    let mut chans: BTreeMap<u16, Arc<ChannelInfo>> = BTreeMap::new();
    for (id, c) in &defs.channels {
        chans.insert(*id, c.clone());
    }
    for c in chans.values() {
        out.channel(c).map_err(werr)?;
    }
    for item in messages {
        match item {
            Item::Message(mut header, data) => {
                let Some(&id) = out.channel_ids.get(&header.channel_id) else {
                    report.messages_without_channel += 1;
                    continue;
                };
                header.channel_id = id;
                out.w.write_to_known_channel(&header, &data).map_err(werr)?;
                report.messages_kept += 1;
            }
            Item::Attachment(a) => out.w.attach(&a).map_err(werr)?,
            Item::Metadata(m) => out.w.write_metadata(&m).map_err(werr)?,
        }
    }
    out.w.finish().map_err(werr)?;
    let mut f = out.w.into_inner();
    f.flush().map_err(|e| Error::io(output, e))?;
    drop(f);
    report.output_bytes = std::fs::metadata(output)
        .map_err(|e| Error::io(output, e))?
        .len();
    Ok(report)
}

/// A top-level record of kind `what` that did not decode (`why`, when the parser said).
fn corrupt(rec: &scan::RawRecord, what: &str, why: Option<mcap::McapError>) -> Dropped {
    let why = why.map_or_else(|| "decoded as another kind".into(), |e| e.to_string());
    Dropped {
        offset: rec.offset,
        bytes: 9 + rec.body.len() as u64,
        reason: format!("corrupt {what} ({why})"),
        messages: None,
    }
}

/// Keep the chunk the summary places at `offset` (`length` bytes) if its body decodes,
/// and continue after it; false (nothing changed) if it does not.
fn read_indexed(
    s: &mut Scanner,
    offset: u64,
    length: u64,
    defs: &mut Definitions,
    messages: &mut Pending,
    report: &mut RecoverReport,
) -> std::io::Result<bool> {
    let Some(records) = indexed_chunk(s, offset, length) else {
        return Ok(false);
    };
    report.chunks_kept += 1;
    report.chunks_from_index += 1;
    for r in records {
        take(r, defs, messages);
    }
    s.seek(offset + length)?;
    Ok(true)
}

/// The records of the chunk the summary places at `offset` with `length` bytes, read
/// past its (damaged) record header; `None` if its body does not decode either.
fn indexed_chunk(s: &mut Scanner, offset: u64, length: u64) -> Option<Vec<Record<'static>>> {
    let body = s.read_at(offset + 9, length.checked_sub(9)?).ok()?;
    scan::decode_chunk(&body).ok().map(|(_, records)| records)
}

fn take(r: Record<'static>, defs: &mut Definitions, messages: &mut Pending) {
    match r {
        Record::Message { header, data } => messages.push(Item::Message(header, data.into_owned())),
        r => defs.add(&r),
    }
}

/// After damage at `offset`, find the next chunk that decodes, record the skipped span
/// (reason `why.0`) and continue there. False when nothing intact follows: the rest is
/// dropped (reason `why.1`).
fn resync(
    s: &mut Scanner,
    offset: u64,
    why: (String, String),
    report: &mut RecoverReport,
) -> Result<bool> {
    let mut from = offset + 1;
    loop {
        let found = s.find_chunk_from(from).map_err(|e| Error::Record {
            path: String::new(),
            message: e.to_string(),
        })?;
        let Some(at) = found else {
            report.dropped.push(Dropped {
                offset,
                bytes: s.len() - offset,
                reason: why.1,
                messages: None,
            });
            s.seek(s.len()).map_err(|e| Error::Record {
                path: String::new(),
                message: e.to_string(),
            })?;
            return Ok(false);
        };
        // Confirm: the candidate must read as a record and decode as a chunk.
        let ok = matches!(s.next_record(), Ok(Some(ref r)) if scan::decode_chunk(&r.body).is_ok());
        s.seek(at).map_err(|e| Error::Record {
            path: String::new(),
            message: e.to_string(),
        })?;
        if ok {
            report.dropped.push(Dropped {
                offset,
                bytes: at - offset,
                reason: why.0,
                messages: None,
            });
            return Ok(true);
        }
        from = at + 1;
    }
}
