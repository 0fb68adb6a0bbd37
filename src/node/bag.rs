//! The node's own, deliberately small access to rosbag2-style MCAP files: reading every
//! message of a bag (for `node --gait` and `replay`) and recording topics (for
//! `node --record`).
//!
//! Isolated here so that it can be swapped for the `record` module's reader and
//! `Recorder` when they land: the node only uses [`read_bag`], [`BagMessage`] and the
//! [`RecordSink`] trait.
//!
//! Written as rosbag2 writes MCAP (ROS_NOTES): profile `ros2`, schema encoding
//! `ros2msg` with the complete message definition, message encoding `cdr`, channel
//! metadata `offered_qos_profiles`, log and publish times in ns.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// One recorded message.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMessage {
    /// Topic name, e.g. `/knee/femur_load`.
    pub topic: String,
    /// ROS type, `pkg/msg/Name` (the channel's schema name).
    pub type_name: String,
    /// The schema's message definition (`ros2msg` text), if any.
    pub definition: String,
    /// The channel's `offered_qos_profiles` metadata, if recorded.
    pub qos_yaml: Option<String>,
    /// Log time [ns] (receive time for rosbag2).
    pub log_time_ns: u64,
    /// CDR payload with its 4-byte encapsulation header.
    pub data: Vec<u8>,
}

fn rec_err(path: &Path, message: impl Into<String>) -> Error {
    Error::Record {
        path: path.display().to_string(),
        message: message.into(),
    }
}

/// The `.mcap` files of a bag: the file itself, or for a rosbag2 folder
/// (`metadata.yaml` + `NAME_0.mcap`, …) its `.mcap` files in name order.
pub fn bag_files(path: &Path) -> Result<Vec<PathBuf>> {
    if path.is_dir() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(path)
            .map_err(|e| Error::io(path, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(rec_err(path, "folder has no .mcap file"));
        }
        Ok(files)
    } else {
        Ok(vec![path.to_path_buf()])
    }
}

/// Every message of a bag in log-time order (stable for equal times).
pub fn read_bag(path: &Path) -> Result<Vec<BagMessage>> {
    let mut out = Vec::new();
    for file in bag_files(path)? {
        let bytes = std::fs::read(&file).map_err(|e| Error::io(&file, e))?;
        let stream = mcap::MessageStream::new(&bytes)
            .map_err(|e| rec_err(&file, format!("not an MCAP file: {e}")))?;
        for m in stream {
            let m = m.map_err(|e| rec_err(&file, format!("{e}")))?;
            let (type_name, definition) = match &m.channel.schema {
                Some(s) => (
                    s.name.clone(),
                    String::from_utf8_lossy(&s.data).into_owned(),
                ),
                None => (String::new(), String::new()),
            };
            if m.channel.message_encoding != "cdr" {
                return Err(rec_err(
                    &file,
                    format!(
                        "topic {}: message encoding `{}` (only cdr is supported)",
                        m.channel.topic, m.channel.message_encoding
                    ),
                ));
            }
            out.push(BagMessage {
                topic: m.channel.topic.clone(),
                type_name,
                definition,
                qos_yaml: m.channel.metadata.get("offered_qos_profiles").cloned(),
                log_time_ns: m.log_time,
                data: m.data.into_owned(),
            });
        }
    }
    out.sort_by_key(|m| m.log_time_ns);
    Ok(out)
}

/// Where the node records what it publishes and receives.
pub trait RecordSink: Send {
    /// Record one message: topic, ROS type `pkg/msg/Name`, its complete `ros2msg`
    /// definition, the QoS YAML it was offered with, log time [ns], CDR payload.
    fn write(
        &mut self,
        topic: &str,
        type_name: &str,
        definition: &str,
        qos_yaml: &str,
        log_time_ns: u64,
        cdr: &[u8],
    ) -> Result<()>;

    /// Finish the file (summary and footer); the file is complete only after this.
    fn finish(&mut self) -> Result<()>;
}

/// A rosbag2-style MCAP file (uncompressed chunks).
pub struct McapSink {
    path: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    channels: HashMap<String, u16>,
    sequence: u32,
}

impl McapSink {
    /// Create (truncate) `path`.
    pub fn create(path: &Path) -> Result<McapSink> {
        let file = File::create(path).map_err(|e| Error::io(path, e))?;
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(None)
            .create(BufWriter::new(file))
            .map_err(|e| rec_err(path, format!("{e}")))?;
        Ok(McapSink {
            path: path.to_path_buf(),
            writer: Some(writer),
            channels: HashMap::new(),
            sequence: 0,
        })
    }
}

impl RecordSink for McapSink {
    fn write(
        &mut self,
        topic: &str,
        type_name: &str,
        definition: &str,
        qos_yaml: &str,
        log_time_ns: u64,
        cdr: &[u8],
    ) -> Result<()> {
        let path = self.path.clone();
        let Some(w) = self.writer.as_mut() else {
            return Err(rec_err(&path, "already finished"));
        };
        let id = match self.channels.get(topic) {
            Some(&id) => id,
            None => {
                let schema = w
                    .add_schema(type_name, "ros2msg", definition.as_bytes())
                    .map_err(|e| rec_err(&path, format!("{e}")))?;
                let mut meta = BTreeMap::new();
                meta.insert("offered_qos_profiles".to_string(), qos_yaml.to_string());
                let id = w
                    .add_channel(schema, topic, "cdr", &meta)
                    .map_err(|e| rec_err(&path, format!("{e}")))?;
                self.channels.insert(topic.to_string(), id);
                id
            }
        };
        self.sequence = self.sequence.wrapping_add(1);
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: id,
                sequence: self.sequence,
                log_time: log_time_ns,
                publish_time: log_time_ns,
            },
            cdr,
        )
        .map_err(|e| rec_err(&path, format!("{e}")))
    }

    fn finish(&mut self) -> Result<()> {
        if let Some(mut w) = self.writer.take() {
            w.finish()
                .map_err(|e| rec_err(&self.path, format!("{e}")))?;
        }
        Ok(())
    }
}

impl Drop for McapSink {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}
