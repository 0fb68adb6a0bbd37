//! The recorder: MCAP as rosbag2 writes it, from any thread, without blocking.
//!
//! Callers serialise a message to CDR on their own thread and hand the bytes to a
//! bounded queue ([`std::sync::mpsc::sync_channel`]); one writer thread owns the file
//! and the `mcap` writer. When the queue is full the message is not written: the
//! drop is counted per topic, reported by [`Recorder::dropped`] at any time and in the
//! [`RecordStats`] that [`Recorder::close`] returns.
//!
//! Crash safety: the writer closes the open chunk (and flushes the file) as soon as a
//! message's log time is `chunk_duration` past the first message of the chunk, when no
//! message arrived for `chunk_duration` of wall time, and after new channel definitions.
//! Every closed chunk is complete on disk, so after a `kill -9` at most the messages of
//! the last `chunk_duration` are lost, and `knee_sim info --recover` rewrites the rest.

use std::collections::{BTreeMap, HashMap};
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use mcap::records::MessageHeader;

use super::bag::{self, BagMetadata};
use super::stats::{RecordStats, TopicStats};
use super::{Compression, RecordParams};
use crate::error::{Error, Result};
use crate::msgs::{self, RosMessage};
use crate::qos::Qos;

/// How a [`Recorder`] writes.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordOptions {
    /// Longest span of log time in one chunk, and the idle wall time after which an open
    /// chunk is closed [ns]. Default 1 s.
    pub chunk_duration_ns: u64,
    /// Uncompressed chunk size after which a chunk is closed [bytes]. Default 1 MiB.
    pub chunk_size: u64,
    /// Chunk compression. Default zstd.
    pub compression: Compression,
    /// Messages the queue to the writer thread holds. Default 4096.
    pub queue_capacity: usize,
    /// Write a rosbag2 folder (`metadata.yaml` + `NAME_0.mcap`) at the given path instead
    /// of a single `.mcap` file. Default false.
    pub bag_dir: bool,
}

impl Default for RecordOptions {
    fn default() -> Self {
        RecordOptions::from(&RecordParams::default())
    }
}

impl From<&RecordParams> for RecordOptions {
    fn from(p: &RecordParams) -> Self {
        RecordOptions {
            chunk_duration_ns: (p.chunk_duration * 1e9).round() as u64,
            chunk_size: p.chunk_size,
            compression: p.compression,
            queue_capacity: p.queue_capacity as usize,
            bag_dir: false,
        }
    }
}

impl RecordOptions {
    /// The same options in rosbag2 folder mode.
    pub fn bag_dir(self, bag_dir: bool) -> Self {
        RecordOptions { bag_dir, ..self }
    }
}

/// A channel (topic) of a recording, untyped. Cheap to clone.
#[derive(Debug, Clone)]
pub struct RawChannel {
    id: u16,
    topic: Arc<str>,
    type_name: Arc<str>,
    dropped: Arc<AtomicU64>,
}

impl RawChannel {
    /// Topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// ROS type, `pkg/msg/Name`.
    pub fn type_name(&self) -> &str {
        &self.type_name
    }
}

/// A typed channel: [`Recorder::write`] takes messages of type `T` only.
#[derive(Debug)]
pub struct Channel<T> {
    raw: RawChannel,
    _type: PhantomData<fn(&T)>,
}

impl<T> Clone for Channel<T> {
    fn clone(&self) -> Self {
        Channel {
            raw: self.raw.clone(),
            _type: PhantomData,
        }
    }
}

impl<T> Channel<T> {
    /// The untyped channel.
    pub fn raw(&self) -> &RawChannel {
        &self.raw
    }

    /// Topic name.
    pub fn topic(&self) -> &str {
        &self.raw.topic
    }
}

enum Cmd {
    Channel {
        id: u16,
        topic: String,
        type_name: String,
        definition: String,
        qos_yaml: String,
    },
    Message {
        id: u16,
        log_time: u64,
        publish_time: u64,
        data: Vec<u8>,
    },
    Attachment {
        log_time: u64,
        name: String,
        media_type: String,
        data: Vec<u8>,
        done: SyncSender<std::result::Result<(), String>>,
    },
    Flush,
    Close,
}

struct ChannelEntry {
    raw: RawChannel,
    qos_yaml: String,
}

/// Records ROS 2 messages into an MCAP file (or rosbag2 folder) as rosbag2 does:
/// profile `ros2`, one `ros2msg` schema per type, `cdr` channels with
/// `offered_qos_profiles`, zstd chunks, message indexes, summary and statistics.
///
/// ```no_run
/// use knee_io::msgs::geometry_msgs::PoseStamped;
/// use knee_io::qos::Qos;
/// use knee_io::record::{RecordOptions, Recorder};
/// let rec = Recorder::create("run.mcap", RecordOptions::default())?;
/// let pose = rec.channel::<PoseStamped>("/knee/femur_pose", Qos::ros_default())?;
/// rec.write(&pose, 1_000_000, &PoseStamped::default())?;
/// let stats = rec.close()?;
/// println!("{stats}");
/// # Ok::<(), knee_io::Error>(())
/// ```
pub struct Recorder {
    tx: Option<SyncSender<Cmd>>,
    thread: Option<JoinHandle<Result<WriterSummary>>>,
    channels: Mutex<HashMap<String, ChannelEntry>>,
    next_id: Mutex<u16>,
    failure: Arc<Mutex<Option<String>>>,
    file: PathBuf,
    bag_dir: Option<PathBuf>,
}

struct WriterSummary {
    messages: u64,
    chunks: u64,
    start_ns: Option<u64>,
    end_ns: Option<u64>,
    per_channel: BTreeMap<u16, u64>,
}

/// What an `mcap` write error means: the operating system's own message for an I/O
/// error (the `mcap` crate's text, "I/O error from writing, or reading a compression
/// stream", hides it), with what to do when the disk is full.
fn mcap_message(e: &mcap::McapError) -> String {
    match e {
        mcap::McapError::Io(io) => io_message(io),
        other => other.to_string(),
    }
}

fn io_message(io: &std::io::Error) -> String {
    if io.kind() == std::io::ErrorKind::StorageFull {
        format!(
            "{io}: the disk is full; the chunks written before are on disk (`knee_sim info \
             --recover FILE --out NEW` saves them once there is space); free space or record \
             to another disk"
        )
    } else {
        io.to_string()
    }
}

fn record_err(path: &Path, message: impl Into<String>) -> Error {
    Error::Record {
        path: path.display().to_string(),
        message: message.into(),
    }
}

impl Recorder {
    /// Start a recording at `path`: a `.mcap` file, or with `opts.bag_dir` a rosbag2
    /// folder `path/` holding `NAME_0.mcap` (NAME = the folder's name) and, at close,
    /// `metadata.yaml`. An existing file is replaced; an existing non-empty folder is an
    /// error, as with `ros2 bag record`.
    pub fn create(path: impl AsRef<Path>, opts: RecordOptions) -> Result<Recorder> {
        let path = path.as_ref();
        let (file, bag_dir) = if opts.bag_dir {
            if path.is_dir()
                && fs::read_dir(path)
                    .map_err(|e| Error::io(path, e))?
                    .next()
                    .is_some()
            {
                return Err(record_err(path, "the bag folder exists and is not empty"));
            }
            fs::create_dir_all(path).map_err(|e| Error::io(path, e))?;
            let name = path
                .file_name()
                .and_then(|n| n.to_str())
                .filter(|n| !n.is_empty())
                .ok_or_else(|| record_err(path, "a bag folder needs a name"))?;
            (
                path.join(format!("{name}_0.mcap")),
                Some(path.to_path_buf()),
            )
        } else {
            if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
                fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
            }
            (path.to_path_buf(), None)
        };
        let out = File::create(&file).map_err(|e| Error::io(&file, e))?;
        let options = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!("knee_sim {}", env!("CARGO_PKG_VERSION")))
            .compression(match opts.compression {
                Compression::Zstd => Some(mcap::Compression::Zstd),
                Compression::None => None,
            })
            .chunk_size(Some(opts.chunk_size))
            // Compress on the writer thread only; the physics keeps the other core.
            .compression_threads(0);
        let writer = options
            .create(BufWriter::with_capacity(1 << 20, out))
            .map_err(|e| record_err(&file, mcap_message(&e)))?;
        let (tx, rx) = mpsc::sync_channel(opts.queue_capacity.max(1));
        let failure = Arc::new(Mutex::new(None));
        let thread = {
            let failure = failure.clone();
            let thread_file = file.clone();
            let opts = opts.clone();
            std::thread::Builder::new()
                .name("knee_sim-record".into())
                .spawn(move || {
                    let r = writer_thread(writer, rx, &opts, &thread_file);
                    if let Err(e) = &r {
                        // what went wrong, without the "recording FILE:" prefix that
                        // `stopped` adds again
                        let why = match e {
                            Error::Record { message, .. } => message.clone(),
                            other => other.to_string(),
                        };
                        *failure.lock().unwrap_or_else(|p| p.into_inner()) = Some(why);
                    }
                    r
                })
                .map_err(|e| Error::io(&file, e))?
        };
        Ok(Recorder {
            tx: Some(tx),
            thread: Some(thread),
            channels: Mutex::new(HashMap::new()),
            next_id: Mutex::new(1),
            failure,
            file,
            bag_dir,
        })
    }

    /// The MCAP file being written.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// Declare a topic of message type `T` with the publisher's QoS. Declaring the same
    /// topic again with the same type returns the same channel; with another type it is
    /// an error.
    pub fn channel<T: RosMessage>(&self, topic: &str, qos: Qos) -> Result<Channel<T>> {
        let raw = self.raw_channel(topic, &T::type_name(), &T::full_definition(), qos)?;
        Ok(Channel {
            raw,
            _type: PhantomData,
        })
    }

    /// The channel of a topic of the table under its default name and QoS.
    pub fn topic_channel<T: RosMessage>(
        &self,
        topic: &crate::topics::Topic<T>,
    ) -> Result<Channel<T>> {
        self.channel(topic.name, topic.qos)
    }

    /// Declare a topic by type name (`pkg/msg/Name`) and complete `ros2msg` definition,
    /// for messages that arrive already serialised.
    pub fn raw_channel(
        &self,
        topic: &str,
        type_name: &str,
        definition: &str,
        qos: Qos,
    ) -> Result<RawChannel> {
        let mut channels = self.channels.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(c) = channels.get(topic) {
            if &*c.raw.type_name == type_name {
                return Ok(c.raw.clone());
            }
            return Err(record_err(
                &self.file,
                format!(
                    "topic {topic} is already recorded as {}, not {type_name}",
                    c.raw.type_name
                ),
            ));
        }
        let id = {
            let mut next = self.next_id.lock().unwrap_or_else(|p| p.into_inner());
            let id = *next;
            *next = next
                .checked_add(1)
                .ok_or_else(|| record_err(&self.file, "too many channels"))?;
            id
        };
        let qos_yaml = qos.offered_qos_profiles();
        let cmd = Cmd::Channel {
            id,
            topic: topic.to_string(),
            type_name: type_name.to_string(),
            definition: definition.to_string(),
            qos_yaml: qos_yaml.clone(),
        };
        // Declaring a channel is rare (start-up): it waits for room rather than drop.
        self.sender()?.send(cmd).map_err(|_| self.stopped())?;
        let raw = RawChannel {
            id,
            topic: topic.into(),
            type_name: type_name.into(),
            dropped: Arc::new(AtomicU64::new(0)),
        };
        channels.insert(
            topic.to_string(),
            ChannelEntry {
                raw: raw.clone(),
                qos_yaml,
            },
        );
        Ok(raw)
    }

    /// Record `msg` with log time = publish time = `log_time_ns` [ns]. Never blocks:
    /// `Ok(true)` when queued, `Ok(false)` when the queue was full and the message was
    /// dropped (and counted). Errors if the message cannot be serialised or the writer
    /// has failed (disk full, ...).
    pub fn write<T: RosMessage>(&self, ch: &Channel<T>, log_time_ns: u64, msg: &T) -> Result<bool> {
        self.write_with_publish_time(ch, log_time_ns, log_time_ns, msg)
    }

    /// Like [`Recorder::write`] with a separate publish time [ns].
    pub fn write_with_publish_time<T: RosMessage>(
        &self,
        ch: &Channel<T>,
        log_time_ns: u64,
        publish_time_ns: u64,
        msg: &T,
    ) -> Result<bool> {
        let data = msgs::to_cdr(msg).map_err(|e| {
            record_err(
                &self.file,
                format!("{}: cannot serialise: {e}", ch.raw.topic),
            )
        })?;
        self.write_raw(&ch.raw, log_time_ns, publish_time_ns, data)
    }

    /// Record an already serialised CDR payload (encapsulation header included).
    pub fn write_raw(
        &self,
        ch: &RawChannel,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: Vec<u8>,
    ) -> Result<bool> {
        let cmd = Cmd::Message {
            id: ch.id,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
            data: cdr,
        };
        match self.sender()?.try_send(cmd) {
            Ok(()) => Ok(true),
            Err(TrySendError::Full(_)) => {
                ch.dropped.fetch_add(1, Ordering::Relaxed);
                Ok(false)
            }
            Err(TrySendError::Disconnected(_)) => Err(self.stopped()),
        }
    }

    /// Store a file inside the recording as an MCAP attachment (`name`, `media_type`,
    /// log and create time `log_time_ns`), written between chunks. Unlike messages it is
    /// never dropped: the call waits until the writer has written it, and fails if the
    /// writer cannot. Used for data that is not a ROS message (per-cycle wear data).
    pub fn attach(
        &self,
        log_time_ns: u64,
        name: &str,
        media_type: &str,
        data: Vec<u8>,
    ) -> Result<()> {
        let (done, wait) = mpsc::sync_channel(1);
        let cmd = Cmd::Attachment {
            log_time: log_time_ns,
            name: name.to_string(),
            media_type: media_type.to_string(),
            data,
            done,
        };
        self.sender()?.send(cmd).map_err(|_| self.stopped())?;
        match wait.recv() {
            Ok(Ok(())) => Ok(()),
            Ok(Err(why)) => Err(record_err(&self.file, format!("attachment {name}: {why}"))),
            Err(_) => Err(self.stopped()),
        }
    }

    /// Ask the writer to close the open chunk now (it stays non-blocking: if the queue
    /// is full the request is skipped).
    pub fn flush(&self) -> Result<()> {
        match self.sender()?.try_send(Cmd::Flush) {
            Ok(()) | Err(TrySendError::Full(_)) => Ok(()),
            Err(TrySendError::Disconnected(_)) => Err(self.stopped()),
        }
    }

    /// Messages dropped so far because the queue was full, all topics.
    pub fn dropped(&self) -> u64 {
        let channels = self.channels.lock().unwrap_or_else(|p| p.into_inner());
        channels
            .values()
            .map(|c| c.raw.dropped.load(Ordering::Relaxed))
            .sum()
    }

    fn sender(&self) -> Result<&SyncSender<Cmd>> {
        self.tx
            .as_ref()
            .ok_or_else(|| record_err(&self.file, "the recording is closed"))
    }

    fn stopped(&self) -> Error {
        let why = self
            .failure
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
            .unwrap_or_else(|| "the writer thread stopped".into());
        record_err(&self.file, format!("recording stopped: {why}"))
    }

    /// Write everything queued, the summary and index, close the file (and write
    /// `metadata.yaml` in folder mode); the figures of the recording.
    pub fn close(mut self) -> Result<RecordStats> {
        self.finish()
    }

    fn finish(&mut self) -> Result<RecordStats> {
        let Some(tx) = self.tx.take() else {
            return Err(record_err(&self.file, "the recording is closed"));
        };
        // A blocking send: the queue drains, so this waits only for the writer.
        let _ = tx.send(Cmd::Close);
        drop(tx);
        let summary = match self.thread.take().map(|t| t.join()) {
            Some(Ok(r)) => r?,
            Some(Err(_)) => return Err(record_err(&self.file, "the writer thread panicked")),
            None => return Err(record_err(&self.file, "the recording is closed")),
        };
        let channels = self.channels.lock().unwrap_or_else(|p| p.into_inner());
        let mut entries: Vec<&ChannelEntry> = channels.values().collect();
        entries.sort_by_key(|c| c.raw.id);
        let topics: Vec<TopicStats> = entries
            .iter()
            .map(|c| TopicStats {
                topic: c.raw.topic.to_string(),
                type_name: c.raw.type_name.to_string(),
                messages: summary.per_channel.get(&c.raw.id).copied().unwrap_or(0),
                dropped: c.raw.dropped.load(Ordering::Relaxed),
            })
            .collect();
        let bytes = fs::metadata(&self.file)
            .map_err(|e| Error::io(&self.file, e))?
            .len();
        let stats = RecordStats {
            file: self.file.clone(),
            bag_dir: self.bag_dir.clone(),
            messages: summary.messages,
            dropped: topics.iter().map(|t| t.dropped).sum(),
            bytes,
            chunks: summary.chunks,
            start_ns: summary.start_ns,
            end_ns: summary.end_ns,
            topics,
        };
        if let Some(dir) = &self.bag_dir {
            let qos: Vec<&str> = entries.iter().map(|c| c.qos_yaml.as_str()).collect();
            bag::write_metadata(dir, &BagMetadata::for_recording(&stats, &qos))?;
        }
        Ok(stats)
    }
}

impl Drop for Recorder {
    /// A recorder dropped without [`Recorder::close`] still finishes its file.
    fn drop(&mut self) {
        if self.tx.is_some() {
            let _ = self.finish();
        }
    }
}

type McapWriter = mcap::Writer<BufWriter<File>>;

fn writer_thread(
    mut w: McapWriter,
    rx: Receiver<Cmd>,
    opts: &RecordOptions,
    file: &Path,
) -> Result<WriterSummary> {
    let err = |e: mcap::McapError| record_err(file, mcap_message(&e));
    let mut ids: HashMap<u16, u16> = HashMap::new();
    let mut schemas: HashMap<String, u16> = HashMap::new();
    let mut sequence: HashMap<u16, u32> = HashMap::new();
    let mut s = WriterSummary {
        messages: 0,
        chunks: 0,
        start_ns: None,
        end_ns: None,
        per_channel: BTreeMap::new(),
    };
    // Log time of the first message of the open chunk; None when no chunk is open.
    let mut chunk_start: Option<u64> = None;
    let mut definitions_pending = false;
    let idle = Duration::from_nanos(opts.chunk_duration_ns.max(1_000_000));
    loop {
        let cmd = match rx.recv_timeout(idle) {
            Ok(c) => c,
            Err(RecvTimeoutError::Timeout) => {
                if chunk_start.is_some() || definitions_pending {
                    w.flush().map_err(err)?;
                    chunk_start = None;
                    definitions_pending = false;
                }
                continue;
            }
            // Every sender is gone without Close (cannot happen through Recorder).
            Err(RecvTimeoutError::Disconnected) => break,
        };
        match cmd {
            Cmd::Channel {
                id,
                topic,
                type_name,
                definition,
                qos_yaml,
            } => {
                let schema_id = match schemas.get(&type_name) {
                    Some(&sid) => sid,
                    None => {
                        let sid = w
                            .add_schema(&type_name, "ros2msg", definition.as_bytes())
                            .map_err(err)?;
                        schemas.insert(type_name.clone(), sid);
                        sid
                    }
                };
                let mut metadata = BTreeMap::new();
                metadata.insert("offered_qos_profiles".to_string(), qos_yaml);
                let cid = w
                    .add_channel(schema_id, &topic, "cdr", &metadata)
                    .map_err(err)?;
                ids.insert(id, cid);
                definitions_pending = true;
            }
            Cmd::Message {
                id,
                log_time,
                publish_time,
                data,
            } => {
                let Some(&cid) = ids.get(&id) else {
                    continue;
                };
                // Definitions go into a chunk of their own, closed before the messages
                // that need them, so that damage to a data chunk never loses a channel.
                let due = chunk_start
                    .is_some_and(|t0| log_time.saturating_sub(t0) >= opts.chunk_duration_ns);
                if definitions_pending || due {
                    w.flush().map_err(err)?;
                    chunk_start = None;
                    definitions_pending = false;
                }
                let seq = sequence.entry(cid).or_insert(0);
                *seq = seq.wrapping_add(1);
                w.write_to_known_channel(
                    &MessageHeader {
                        channel_id: cid,
                        sequence: *seq,
                        log_time,
                        publish_time,
                    },
                    &data,
                )
                .map_err(err)?;
                chunk_start.get_or_insert(log_time);
                s.messages += 1;
                *s.per_channel.entry(id).or_insert(0) += 1;
                s.start_ns = Some(s.start_ns.map_or(log_time, |t| t.min(log_time)));
                s.end_ns = Some(s.end_ns.map_or(log_time, |t| t.max(log_time)));
            }
            Cmd::Attachment {
                log_time,
                name,
                media_type,
                data,
                done,
            } => {
                // `attach` closes the open chunk first; the attachment is a top-level
                // record, so a crash after it never loses it.
                let r = w.attach(&mcap::Attachment {
                    log_time,
                    create_time: log_time,
                    name,
                    media_type,
                    data: std::borrow::Cow::Owned(data),
                });
                // and on disk before the caller goes on
                let r = r.and_then(|()| w.flush());
                chunk_start = None;
                definitions_pending = false;
                let failed = r.as_ref().err().map(mcap_message);
                let _ = done.send(r.map_err(|e| mcap_message(&e)));
                if let Some(why) = failed {
                    return Err(record_err(file, why));
                }
            }
            Cmd::Flush => {
                w.flush().map_err(err)?;
                chunk_start = None;
                definitions_pending = false;
            }
            Cmd::Close => break,
        }
    }
    let summary = w.finish().map_err(err)?;
    s.chunks = summary.chunk_indexes.len() as u64;
    let mut out = w.into_inner();
    out.flush().map_err(|e| record_err(file, io_message(&e)))?;
    out.get_ref()
        .sync_all()
        .map_err(|e| record_err(file, io_message(&e)))?;
    Ok(s)
}
