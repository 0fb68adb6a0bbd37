//! Record-level reading of MCAP files: the framing (`opcode u8, length u64, body`) of the
//! top-level records, with byte offsets, chunk decoding, and resynchronisation after
//! damage. Used by the [`Reader`](super::Reader), `info` and recovery, so that all
//! three agree on what is damaged and where.

use std::fs::File;
use std::io::{self, BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use mcap::records::{op, ChunkHeader, Record};

/// The 8 bytes that open and close every MCAP file.
pub const MAGIC: [u8; 8] = *b"\x89MCAP0\r\n";

/// One top-level record.
#[derive(Debug)]
pub struct RawRecord {
    /// Byte offset of the opcode in the file.
    pub offset: u64,
    pub opcode: u8,
    pub body: Vec<u8>,
}

/// Why the record stream stopped.
#[derive(Debug)]
pub enum ScanError {
    /// The file ends inside the record that starts at `offset` (or before the end magic).
    Truncated { offset: u64 },
    /// The bytes at `offset` are not a record: a reserved opcode, or a footer without the
    /// end magic.
    BadRecord { offset: u64, opcode: u8 },
    /// The record at `offset` claims `len` bytes, more than
    /// [`knee_core::limits::MCAP_RECORD`] (a damaged length field, most likely).
    Oversized { offset: u64, len: u64 },
    /// Reading failed.
    Io(io::Error),
}

impl From<io::Error> for ScanError {
    fn from(e: io::Error) -> Self {
        ScanError::Io(e)
    }
}

/// What the first bytes of a file that is not MCAP look like (for error messages).
pub fn describe_start(bytes: &[u8]) -> String {
    if bytes.is_empty() {
        return "it is empty".into();
    }
    let printable = bytes
        .iter()
        .take(8)
        .all(|b| b.is_ascii_graphic() || *b == b' ' || *b == b'\n' || *b == b'\r');
    if printable {
        let s: String = String::from_utf8_lossy(&bytes[..bytes.len().min(8)])
            .chars()
            .map(|c| if c.is_control() { ' ' } else { c })
            .collect();
        format!("it starts with the text {:?}", s.trim_end())
    } else {
        let hex: Vec<String> = bytes.iter().take(8).map(|b| format!("{b:02x}")).collect();
        format!("it starts with bytes {}", hex.join(" "))
    }
}

/// Opcodes the MCAP specification defines, plus the private range.
fn opcode_is_valid(opcode: u8) -> bool {
    (op::HEADER..=op::DATA_END).contains(&opcode) || opcode >= 0x80
}

/// Sequential reader of top-level records.
pub struct Scanner {
    file: BufReader<File>,
    pos: u64,
    len: u64,
    footer_seen: bool,
    /// CRC-32 of the bytes read so far in file order (the magic and every record before
    /// the DataEnd record); `None` once the reader has jumped.
    data_hasher: Option<crc32fast::Hasher>,
    data_crc: DataCrc,
}

/// The data section's CRC (the DataEnd record's `data_section_crc`, over every byte from
/// the leading magic up to that record), as far as the scan has got.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DataCrc {
    /// Not (yet) known: no DataEnd record read, the writer stored 0 (no CRC), or the scan
    /// jumped over part of the file.
    Unchecked,
    /// The stored CRC matches the bytes read.
    Matches,
    /// It does not: some byte of the data section changed.
    Mismatch { stored: u32, computed: u32 },
}

/// What the summary section says, when the footer is intact.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    pub chunk_indexes: Vec<mcap::records::ChunkIndex>,
    pub statistics: Option<mcap::records::Statistics>,
    /// `Some(false)` when the footer's `summary_crc` is set and does not match the summary
    /// section (its figures are then not to be trusted); `None` when no CRC is stored.
    pub crc_ok: Option<bool>,
}

/// Opening failed: I/O, or the file is not MCAP (with a description of its start).
#[derive(Debug)]
pub enum OpenError {
    Io(io::Error),
    NotMcap(String),
}

impl Scanner {
    /// Open a file and check the leading magic.
    pub fn open(path: &Path) -> Result<Scanner, OpenError> {
        let file = File::open(path).map_err(OpenError::Io)?;
        let len = file.metadata().map_err(OpenError::Io)?.len();
        let mut file = BufReader::with_capacity(1 << 16, file);
        let mut head = vec![0u8; len.min(8) as usize];
        file.read_exact(&mut head).map_err(OpenError::Io)?;
        if head != MAGIC {
            return Err(OpenError::NotMcap(describe_start(&head)));
        }
        let mut data_hasher = crc32fast::Hasher::new();
        data_hasher.update(&MAGIC);
        Ok(Scanner {
            file,
            pos: 8,
            len,
            footer_seen: false,
            data_hasher: Some(data_hasher),
            data_crc: DataCrc::Unchecked,
        })
    }

    /// File size [bytes].
    pub fn len(&self) -> u64 {
        self.len
    }

    /// Offset of the next record.
    pub fn position(&self) -> u64 {
        self.pos
    }

    /// True once the footer and the end magic have been read.
    pub fn footer_seen(&self) -> bool {
        self.footer_seen
    }

    /// The data section's CRC check, once the DataEnd record has been read.
    pub fn data_crc(&self) -> DataCrc {
        self.data_crc
    }

    /// Continue reading at `pos` (the data section's CRC is then no longer followed).
    pub fn seek(&mut self, pos: u64) -> io::Result<()> {
        self.file.seek(SeekFrom::Start(pos))?;
        self.pos = pos;
        self.data_hasher = None;
        Ok(())
    }

    /// The next top-level record, `None` at the end of the file (check
    /// [`Scanner::footer_seen`] to know whether the end was clean) or after the footer.
    pub fn next_record(&mut self) -> Result<Option<RawRecord>, ScanError> {
        if self.footer_seen || self.pos == self.len {
            return Ok(None);
        }
        let offset = self.pos;
        if self.len - offset < 9 {
            return Err(ScanError::Truncated { offset });
        }
        let mut head = [0u8; 9];
        self.file.read_exact(&mut head)?;
        let opcode = head[0];
        let len = u64::from_le_bytes(head[1..9].try_into().expect("8 bytes"));
        if !opcode_is_valid(opcode) {
            self.file.seek(SeekFrom::Start(offset))?;
            return Err(ScanError::BadRecord { offset, opcode });
        }
        if len > self.len - offset - 9 {
            self.file.seek(SeekFrom::Start(offset))?;
            return Err(ScanError::Truncated { offset });
        }
        if len > knee_core::limits::MCAP_RECORD.bytes {
            self.file.seek(SeekFrom::Start(offset))?;
            return Err(ScanError::Oversized { offset, len });
        }
        let mut body = vec![0u8; len as usize];
        self.file.read_exact(&mut body)?;
        self.pos = offset + 9 + len;
        if opcode == op::DATA_END {
            if let (Some(h), Some(stored)) = (self.data_hasher.take(), body.get(..4)) {
                let stored = u32::from_le_bytes(stored.try_into().expect("4 bytes"));
                let computed = h.finalize();
                self.data_crc = if stored == 0 {
                    DataCrc::Unchecked
                } else if stored == computed {
                    DataCrc::Matches
                } else {
                    DataCrc::Mismatch { stored, computed }
                };
            }
        } else if let Some(h) = self.data_hasher.as_mut() {
            h.update(&head);
            h.update(&body);
        }
        if opcode == op::FOOTER {
            if self.len - self.pos < 8 {
                return Err(ScanError::Truncated { offset });
            }
            let mut magic = [0u8; 8];
            self.file.read_exact(&mut magic)?;
            if magic != MAGIC {
                return Err(ScanError::BadRecord { offset, opcode });
            }
            self.pos += 8;
            self.footer_seen = true;
        }
        Ok(Some(RawRecord {
            offset,
            opcode,
            body,
        }))
    }

    /// The offset of the next plausible chunk record at or after `from`: opcode 0x06, a
    /// length inside the file, and a chunk header whose fields add up to that length
    /// (compression name of at most 32 bytes). The caller confirms by decoding it.
    pub fn find_chunk_from(&mut self, from: u64) -> io::Result<Option<u64>> {
        const WINDOW: usize = 1 << 20;
        const OVERLAP: usize = 128; // > 9 + 32 + 4 + 32 + 8 header bytes examined
        let mut base = from;
        let mut buf = vec![0u8; WINDOW];
        while base < self.len {
            self.file.seek(SeekFrom::Start(base))?;
            let want = ((self.len - base) as usize).min(WINDOW);
            self.file.read_exact(&mut buf[..want])?;
            let at_eof = base + want as u64 == self.len;
            let limit = if at_eof { want } else { want - OVERLAP };
            for i in 0..limit {
                if buf[i] != op::CHUNK {
                    continue;
                }
                let h = &buf[i..want];
                if h.len() < 9 + 36 {
                    continue;
                }
                let len = u64::from_le_bytes(h[1..9].try_into().expect("8 bytes"));
                let offset = base + i as u64;
                if len < 40 || len > self.len - offset - 9 {
                    continue;
                }
                let b = &h[9..];
                let clen = u32::from_le_bytes(b[28..32].try_into().expect("4 bytes")) as usize;
                if clen > 32 || b.len() < 32 + clen + 8 {
                    continue;
                }
                let name = &b[32..32 + clen];
                if !name.iter().all(|c| c.is_ascii_alphanumeric()) {
                    continue;
                }
                let records_len =
                    u64::from_le_bytes(b[32 + clen..40 + clen].try_into().expect("8 bytes"));
                if Some(len) == records_len.checked_add(40 + clen as u64) {
                    self.seek(offset)?;
                    return Ok(Some(offset));
                }
            }
            if at_eof {
                break;
            }
            base += limit as u64;
        }
        Ok(None)
    }
}

/// A chunk record decoded: its header and the records inside, all checked (the CRC of the
/// uncompressed records when the writer stored one, before any record is returned).
///
/// Decoded with the `mcap` crate's linear reader fed this one record, so that the
/// records inside are bounded by [`knee_core::limits::MCAP_RECORD`]: the crate's
/// `ChunkReader` has no such limit, and a damaged length field inside a chunk made it
/// reserve 7.2e16 bytes (found by tests/fuzz_parsers.rs).
pub fn decode_chunk(body: &[u8]) -> Result<(ChunkHeader, Vec<Record<'static>>), String> {
    use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let header = match mcap::parse_record(op::CHUNK, body).map_err(|e| e.to_string())? {
        Record::Chunk { header, .. } => header,
        _ => return Err("not a chunk".into()),
    };
    let limit = knee_core::limits::MCAP_RECORD.bytes;
    if header.uncompressed_size > limit {
        return Err(format!(
            "it claims {} bytes uncompressed, more than the {} limit for {}",
            header.uncompressed_size,
            knee_core::limits::human(limit),
            knee_core::limits::MCAP_RECORD.what
        ));
    }
    let mut framed = Vec::with_capacity(9 + body.len());
    framed.push(op::CHUNK);
    framed.extend_from_slice(&(body.len() as u64).to_le_bytes());
    framed.extend_from_slice(body);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(limit as usize),
    );
    let mut fed = 0usize;
    let mut records = Vec::new();
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| e.to_string())? {
            LinearReadEvent::ReadRequest(n) => {
                let n = n.min(framed.len() - fed);
                reader.insert(n).copy_from_slice(&framed[fed..fed + n]);
                reader.notify_read(n);
                fed += n;
            }
            LinearReadEvent::Record { data, opcode } => records.push(
                mcap::parse_record(opcode, data)
                    .map_err(|e| e.to_string())?
                    .into_owned(),
            ),
        }
    }
    Ok((header, records))
}

impl Scanner {
    /// `len` bytes at `offset` (restoring nothing: seek afterwards).
    pub fn read_at(&mut self, offset: u64, len: u64) -> io::Result<Vec<u8>> {
        if offset.checked_add(len).is_none_or(|end| end > self.len) {
            return Err(io::Error::new(io::ErrorKind::UnexpectedEof, "past the end"));
        }
        self.file.seek(SeekFrom::Start(offset))?;
        let mut buf = vec![0u8; len as usize];
        self.file.read_exact(&mut buf)?;
        self.file.seek(SeekFrom::Start(self.pos))?;
        Ok(buf)
    }

    /// The summary section's chunk indexes and statistics, and whether its CRC holds;
    /// empty when the file has no intact footer pointing at a summary. The chunk indexes
    /// let recovery read a chunk whose record header (opcode, length) is damaged but
    /// whose body is intact.
    pub fn summary(&mut self) -> Summary {
        self.try_summary().unwrap_or_default()
    }

    fn try_summary(&mut self) -> Option<Summary> {
        // Footer record (1 + 8 + 20 bytes) then the end magic.
        const FOOTER: u64 = 1 + 8 + 20;
        let end = self.len.checked_sub(FOOTER + 8)?;
        let tail = self.read_at(end, FOOTER + 8).ok()?;
        if tail[FOOTER as usize..] != MAGIC || tail[0] != op::FOOTER {
            return None;
        }
        let footer = match mcap::parse_record(op::FOOTER, &tail[9..FOOTER as usize]).ok()? {
            Record::Footer(f) => f,
            _ => return None,
        };
        if footer.summary_start == 0 || footer.summary_start >= end {
            return None;
        }
        let summary = self
            .read_at(footer.summary_start, end - footer.summary_start)
            .ok()?;
        let mut out = Summary::default();
        if footer.summary_crc != 0 {
            // Over the summary section and the footer up to its CRC field.
            let mut h = crc32fast::Hasher::new();
            h.update(&summary);
            h.update(&tail[..FOOTER as usize - 4]);
            out.crc_ok = Some(h.finalize() == footer.summary_crc);
        }
        let mut at = 0usize;
        while at + 9 <= summary.len() {
            let opcode = summary[at];
            let len = u64::from_le_bytes(summary[at + 1..at + 9].try_into().ok()?);
            // A damaged length can be anything up to u64::MAX.
            let end = at.checked_add(9)?.checked_add(usize::try_from(len).ok()?)?;
            let body = summary.get(at + 9..end)?;
            match mcap::parse_record(opcode, body) {
                Ok(Record::ChunkIndex(ci)) if opcode == op::CHUNK_INDEX => {
                    out.chunk_indexes.push(ci)
                }
                Ok(Record::Statistics(st)) if opcode == op::STATISTICS => out.statistics = Some(st),
                _ => {}
            }
            at = end;
        }
        Some(out)
    }
}
