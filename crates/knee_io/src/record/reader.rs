//! Reading recordings: every message of an MCAP file or rosbag2 folder, in file order,
//! with its topic, type, times and raw CDR payload, decodable into the known types.
//!
//! The reader is strict: a file that is not MCAP, ends early or holds a damaged chunk
//! gives an [`Error::BadRecording`] saying where, and pointing at
//! `knee_sim info --recover`, rather than silently returning part of the data.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{op, Record};

use super::bag;
use super::scan::{self, OpenError, ScanError, Scanner};
use super::verify::Crosscheck;
use crate::error::{Error, Result};
use crate::msgs::{self, CdrError, RosMessage};

/// A schema of a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SchemaInfo {
    pub id: u16,
    /// The ROS type, `pkg/msg/Name`.
    pub name: String,
    /// `ros2msg` for rosbag2 recordings.
    pub encoding: String,
    /// The complete message definition.
    pub data: Vec<u8>,
}

/// A channel (topic) of a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    pub id: u16,
    pub topic: String,
    /// `cdr` for ROS 2.
    pub message_encoding: String,
    /// `offered_qos_profiles`, ...
    pub metadata: BTreeMap<String, String>,
    pub schema: Option<Arc<SchemaInfo>>,
}

impl ChannelInfo {
    /// The ROS type name (the schema name), empty without a schema.
    pub fn type_name(&self) -> &str {
        self.schema.as_ref().map_or("", |s| s.name.as_str())
    }
}

/// One recorded message.
#[derive(Debug, Clone)]
pub struct RawMessage {
    pub channel: Arc<ChannelInfo>,
    pub sequence: u32,
    /// Log (receive) time [ns].
    pub log_time: u64,
    /// Publish time [ns].
    pub publish_time: u64,
    /// The payload: for `cdr` channels the encapsulation header and the CDR body.
    pub data: Vec<u8>,
}

impl RawMessage {
    /// Topic name.
    pub fn topic(&self) -> &str {
        &self.channel.topic
    }

    /// ROS type, `pkg/msg/Name`.
    pub fn type_name(&self) -> &str {
        self.channel.type_name()
    }

    /// True when the message is of type `T` (`pkg/msg/Name` or `pkg/Name` spelling).
    pub fn is<T: RosMessage>(&self) -> bool {
        msgs::split_type_name(self.type_name()) == Some((T::PACKAGE, T::NAME))
    }

    /// Decode as `T`; an error if the recorded type is another one or the payload does
    /// not decode.
    pub fn decode<T: RosMessage>(&self) -> std::result::Result<T, CdrError> {
        if !self.is::<T>() || self.channel.message_encoding != "cdr" {
            return Err(CdrError::WrongType {
                expected: T::type_name(),
                found: format!("{} ({})", self.type_name(), self.channel.message_encoding),
            });
        }
        msgs::from_cdr(&self.data)
    }
}

/// The command that rewrites a damaged file, for error messages.
pub(crate) fn recover_hint(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recovered".into());
    format!(
        "`knee_sim info --recover {} --out {}`",
        path.display(),
        path.with_file_name(format!("{stem}.recovered.mcap"))
            .display()
    )
}

/// The one-line description of damage found at `offset` of a file of `len` bytes.
pub(crate) fn damage_message(e: &ScanError, len: u64, path: &Path) -> String {
    let hint = recover_hint(path);
    match e {
        ScanError::Truncated { offset } => format!(
            "truncated: the file ends inside the record at byte {offset} of {len} (a recording \
             that was killed, or an incomplete copy); {hint} keeps every complete chunk"
        ),
        ScanError::BadRecord { offset, opcode } => format!(
            "damaged: no valid record at byte {offset} (opcode 0x{opcode:02x}); {hint} skips \
             the damage and keeps every intact chunk"
        ),
        ScanError::Oversized { offset, len: n } => format!(
            "damaged: the record at byte {offset} claims {n} bytes, more than the {} limit \
             for {}; {hint} skips it and keeps every intact chunk",
            knee_core::limits::human(knee_core::limits::MCAP_RECORD.bytes),
            knee_core::limits::MCAP_RECORD.what
        ),
        ScanError::Io(e) => format!("read error: {e}"),
    }
}

pub(crate) fn bad(path: &Path, message: impl Into<String>) -> Error {
    Error::BadRecording {
        path: path.display().to_string(),
        message: message.into(),
    }
}

/// Open a file for record-level reading, mapping "not MCAP" to a one-line error.
pub(crate) fn open_scanner(path: &Path) -> Result<Scanner> {
    match Scanner::open(path) {
        Ok(s) => Ok(s),
        Err(OpenError::Io(e)) => Err(Error::io(path, e)),
        Err(OpenError::NotMcap(what)) => Err(bad(
            path,
            format!("not an MCAP file ({what}, not the MCAP magic \\x89MCAP0\\r\\n)"),
        )),
    }
}

/// Schemas and channels of one file, as they are read.
#[derive(Default)]
pub(crate) struct Definitions {
    pub schemas: HashMap<u16, Arc<SchemaInfo>>,
    pub channels: HashMap<u16, Arc<ChannelInfo>>,
}

impl Definitions {
    /// Take a schema or channel record; other records are ignored. Channels whose
    /// schema is unknown keep `schema: None`.
    pub fn add(&mut self, record: &Record<'_>) {
        match record {
            Record::Schema { header, data } => {
                self.schemas.entry(header.id).or_insert_with(|| {
                    Arc::new(SchemaInfo {
                        id: header.id,
                        name: header.name.clone(),
                        encoding: header.encoding.clone(),
                        data: data.to_vec(),
                    })
                });
            }
            Record::Channel(c) => {
                let schema = self.schemas.get(&c.schema_id).cloned();
                let entry = self.channels.entry(c.id).or_insert_with(|| {
                    Arc::new(ChannelInfo {
                        id: c.id,
                        topic: c.topic.clone(),
                        message_encoding: c.message_encoding.clone(),
                        metadata: c.metadata.clone(),
                        schema: None,
                    })
                });
                if entry.schema.is_none() && schema.is_some() {
                    let mut updated = (**entry).clone();
                    updated.schema = schema;
                    *entry = Arc::new(updated);
                }
            }
            _ => {}
        }
    }
}

/// Iterates over the messages of a recording (an `.mcap` file or a rosbag2 folder) in
/// file order.
///
/// ```no_run
/// use knee_io::msgs::std_msgs::Float64;
/// for m in knee_io::record::Reader::open("walking.mcap")? {
///     let m = m?;
///     if m.topic() == "/knee/flexion_angle" {
///         let flexion: Float64 = m.decode().expect("a Float64");
///         println!("{} ns: {} rad", m.log_time, flexion.data);
///     }
/// }
/// # Ok::<(), knee_io::Error>(())
/// ```
pub struct Reader {
    files: VecDeque<PathBuf>,
    current: Option<(PathBuf, Scanner)>,
    defs: Definitions,
    /// The current file's checks against its summary and data CRC.
    xc: Crosscheck,
    pending: VecDeque<RawMessage>,
    failed: bool,
}

impl Reader {
    /// Open an `.mcap` file or a rosbag2 folder.
    pub fn open(path: impl AsRef<Path>) -> Result<Reader> {
        let path = path.as_ref();
        let files: VecDeque<PathBuf> = if path.is_dir() {
            bag::bag_files(path)?.into()
        } else {
            VecDeque::from([path.to_path_buf()])
        };
        let mut r = Reader {
            files,
            current: None,
            defs: Definitions::default(),
            xc: Crosscheck::default(),
            pending: VecDeque::new(),
            failed: false,
        };
        r.open_next()?;
        Ok(r)
    }

    fn open_next(&mut self) -> Result<bool> {
        match self.files.pop_front() {
            Some(p) => {
                let mut s = open_scanner(&p)?;
                self.xc = Crosscheck::new(&mut s);
                self.current = Some((p, s));
                self.defs = Definitions::default();
                Ok(true)
            }
            None => {
                self.current = None;
                Ok(false)
            }
        }
    }

    fn take(&mut self, record: Record<'static>, path: &Path) -> Result<()> {
        match record {
            Record::Message { header, data } => {
                self.xc.message(header.channel_id);
                let channel = self
                    .defs
                    .channels
                    .get(&header.channel_id)
                    .cloned()
                    .ok_or_else(|| {
                        bad(
                            path,
                            format!(
                                "damaged: a message on channel {} that the file never defines",
                                header.channel_id
                            ),
                        )
                    })?;
                self.pending.push_back(RawMessage {
                    channel,
                    sequence: header.sequence,
                    log_time: header.log_time,
                    publish_time: header.publish_time,
                    data: data.into_owned(),
                });
            }
            r => self.defs.add(&r),
        }
        Ok(())
    }

    /// Read until at least one message is pending or the recording ends.
    fn fill(&mut self) -> Result<()> {
        while self.pending.is_empty() {
            let Some((path, scanner)) = self.current.as_mut() else {
                return Ok(());
            };
            let path = path.clone();
            let len = scanner.len();
            let rec = scanner
                .next_record()
                .map_err(|e| bad(&path, damage_message(&e, len, &path)))?;
            let Some(rec) = rec else {
                if !scanner.footer_seen() {
                    return Err(bad(
                        &path,
                        format!(
                            "truncated: the file ends at byte {len} without the MCAP footer (the \
                             recording was not closed); {} rewrites it",
                            recover_hint(&path)
                        ),
                    ));
                }
                let defs = &self.defs;
                self.xc
                    .finish(scanner, |ch| {
                        defs.channels.get(&ch).map(|c| c.topic.clone())
                    })
                    .map_err(|m| {
                        bad(
                            &path,
                            format!("{m}; {} keeps what is intact", recover_hint(&path)),
                        )
                    })?;
                self.open_next()?;
                continue;
            };
            self.xc.check_record(&rec).map_err(|m| {
                bad(
                    &path,
                    format!("{m}; {} reads it from the index", recover_hint(&path)),
                )
            })?;
            match rec.opcode {
                op::CHUNK => {
                    let (header, records) = scan::decode_chunk(&rec.body).map_err(|why| {
                        bad(
                            &path,
                            format!(
                                "damaged: the chunk at byte {} does not decode ({why}); {} skips \
                                 it and keeps the rest",
                                rec.offset,
                                recover_hint(&path)
                            ),
                        )
                    })?;
                    self.xc.chunk(header.uncompressed_crc);
                    for r in records {
                        self.take(r, &path)?;
                    }
                }
                op::ATTACHMENT => {
                    if let Ok(Record::Attachment { .. }) = mcap::parse_record(rec.opcode, &rec.body)
                    {
                        self.xc.attachment();
                    }
                }
                op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                    let r = mcap::parse_record(rec.opcode, &rec.body)
                        .map_err(|e| {
                            bad(&path, format!("damaged record at byte {}: {e}", rec.offset))
                        })?
                        .into_owned();
                    self.take(r, &path)?;
                }
                _ => {}
            }
        }
        Ok(())
    }
}

impl Iterator for Reader {
    type Item = Result<RawMessage>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        if let Err(e) = self.fill() {
            self.failed = true;
            return Some(Err(e));
        }
        self.pending.pop_front().map(Ok)
    }
}
