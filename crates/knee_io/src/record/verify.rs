//! Cross-checks of a recording against itself, beyond each chunk's own CRC: a bit flip in
//! a record's opcode or length can turn a chunk into a record that readers skip (a chunk
//! whose opcode 0x06 became 0x07 reads as a message index), and nothing inside the chunk
//! then fails. Three checks catch that, each against what the writer stored:
//!
//! 1. every offset the summary's chunk indexes name holds a chunk record;
//! 2. the summary's statistics (messages in all and per channel, chunks, attachments)
//!    equal what the data section holds;
//! 3. the data section's CRC (the DataEnd record's `data_section_crc`, over every byte
//!    from the leading magic to that record) matches, when the writer stored one and
//!    every chunk has a CRC of its own: the `mcap` crate (0.26) leaves the chunk bodies
//!    out of the data-section CRC when it writes chunks without CRCs, so a file of such
//!    chunks would always fail it.
//!
//! The summary is trusted only when its own CRC (the footer's `summary_crc`) holds or
//! was not stored; a summary that fails it is itself reported as damaged.

use std::collections::{BTreeMap, HashMap};

use mcap::records::{op, Statistics};

use super::scan::{DataCrc, RawRecord, Scanner};

/// The checks of one file, fed record by record as the file is read.
#[derive(Debug, Default)]
pub struct Crosscheck {
    /// Chunk offsets [bytes] the summary indexes, with their record lengths.
    chunks: HashMap<u64, u64>,
    stats: Option<Statistics>,
    summary_damaged: bool,
    seen_chunks: u64,
    chunk_without_crc: bool,
    seen_attachments: u64,
    seen_messages: BTreeMap<u16, u64>,
}

impl Crosscheck {
    /// Read the summary of the file `s` is scanning (the scan position is kept).
    pub fn new(s: &mut Scanner) -> Crosscheck {
        let summary = s.summary();
        let damaged = summary.crc_ok == Some(false);
        Crosscheck {
            chunks: if damaged {
                HashMap::new()
            } else {
                summary
                    .chunk_indexes
                    .iter()
                    .map(|c| (c.chunk_start_offset, c.chunk_length))
                    .collect()
            },
            stats: if damaged { None } else { summary.statistics },
            summary_damaged: damaged,
            ..Crosscheck::default()
        }
    }

    /// A record where the summary indexes a chunk must be that chunk.
    pub fn check_record(&self, rec: &RawRecord) -> Result<(), String> {
        if rec.opcode != op::CHUNK && self.chunks.contains_key(&rec.offset) {
            return Err(format!(
                "damaged: the summary indexes a chunk at byte {}, but the record there has \
                 opcode 0x{:02x} (a chunk's is 0x06): its header was changed, and the chunk \
                 would be skipped",
                rec.offset, rec.opcode
            ));
        }
        Ok(())
    }

    /// Count a chunk record that decoded, with its header's `uncompressed_crc`.
    pub fn chunk(&mut self, crc: u32) {
        self.seen_chunks += 1;
        self.chunk_without_crc |= crc == 0;
    }

    /// Whether a data-section CRC that does not match means damage (see the module
    /// docs: not when a chunk had no CRC of its own).
    pub fn data_crc_failed(&self, s: &Scanner) -> bool {
        !self.chunk_without_crc && matches!(s.data_crc(), DataCrc::Mismatch { .. })
    }

    /// Count a message on `channel`.
    pub fn message(&mut self, channel: u16) {
        *self.seen_messages.entry(channel).or_default() += 1;
    }

    /// Count an attachment that decoded.
    pub fn attachment(&mut self) {
        self.seen_attachments += 1;
    }

    /// Messages counted so far.
    pub fn messages(&self) -> u64 {
        self.seen_messages.values().sum()
    }

    /// After the whole file: the summary's figures against what was read, then the data
    /// section's CRC. `topic` names a channel for the message.
    pub fn finish(&self, s: &Scanner, topic: impl Fn(u16) -> Option<String>) -> Result<(), String> {
        if self.summary_damaged {
            return Err(
                "damaged: the summary section fails its CRC (footer summary_crc), so \
                        its index and counts cannot be trusted"
                    .into(),
            );
        }
        if let Some(st) = &self.stats {
            let read = self.messages();
            if st.message_count != read {
                let mut worst: Vec<String> = st
                    .channel_message_counts
                    .iter()
                    .filter_map(|(ch, &n)| {
                        let got = self.seen_messages.get(ch).copied().unwrap_or(0);
                        (got != n).then(|| {
                            let name = topic(*ch).unwrap_or_else(|| format!("channel {ch}"));
                            format!("{name}: {got} of {n}")
                        })
                    })
                    .collect();
                worst.truncate(4);
                return Err(format!(
                    "damaged: the summary counts {} messages, the data section holds {read}{}",
                    st.message_count,
                    if worst.is_empty() {
                        String::new()
                    } else {
                        format!(" ({})", worst.join(", "))
                    }
                ));
            }
            if u64::from(st.chunk_count) != self.seen_chunks {
                return Err(format!(
                    "damaged: the summary counts {} chunks, the data section holds {}",
                    st.chunk_count, self.seen_chunks
                ));
            }
            if u64::from(st.attachment_count) != self.seen_attachments {
                return Err(format!(
                    "damaged: the summary counts {} attachments, the data section holds {}",
                    st.attachment_count, self.seen_attachments
                ));
            }
        }
        if let (false, DataCrc::Mismatch { stored, computed }) =
            (self.chunk_without_crc, s.data_crc())
        {
            return Err(format!(
                "damaged: the data section's CRC is 0x{computed:08x}, the file says \
                 0x{stored:08x}: a byte outside every chunk's own check changed"
            ));
        }
        Ok(())
    }
}
