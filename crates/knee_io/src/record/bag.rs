//! rosbag2 folders: `metadata.yaml` (`rosbag2_bagfile_information`, version 5 — the
//! layout Humble writes and Humble, Jazzy and rosbags read) next to the `.mcap` files.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::stats::RecordStats;
use crate::error::{Error, Result};

/// The metadata version written: 5 (Humble). Jazzy reads it (and reads the integer QoS
/// enums of versions ≤ 8).
pub const METADATA_VERSION: u32 = 5;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct MetadataFile {
    rosbag2_bagfile_information: BagMetadata,
}

/// `{nanoseconds: N}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Nanoseconds {
    pub nanoseconds: u64,
}

/// `{nanoseconds_since_epoch: N}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SinceEpoch {
    pub nanoseconds_since_epoch: u64,
}

/// `topic_metadata` of one topic.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TopicMetadata {
    pub name: String,
    #[serde(rename = "type")]
    pub type_name: String,
    pub serialization_format: String,
    /// YAML text (a list of QoS profiles), as in the MCAP channel metadata. Read from
    /// either form rosbag2 writes: that text as a string (versions up to 8) or the list
    /// itself (version 9, and rosbags 0.11), which is kept as its YAML text.
    #[serde(default, deserialize_with = "qos_text")]
    pub offered_qos_profiles: String,
}

/// `offered_qos_profiles` as YAML text, from a string or from a YAML list or map.
fn qos_text<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<String, D::Error> {
    use serde::de::Error as _;
    match serde_yaml_ng::Value::deserialize(d)? {
        serde_yaml_ng::Value::String(s) => Ok(s),
        serde_yaml_ng::Value::Null => Ok(String::new()),
        v @ (serde_yaml_ng::Value::Sequence(_) | serde_yaml_ng::Value::Mapping(_)) => {
            serde_yaml_ng::to_string(&v).map_err(D::Error::custom)
        }
        other => Err(D::Error::custom(format!(
            "offered_qos_profiles must be YAML text or a list of profiles, got {other:?}"
        ))),
    }
}

/// One entry of `topics_with_message_count`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TopicWithCount {
    pub topic_metadata: TopicMetadata,
    pub message_count: u64,
}

/// One entry of `files`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FileEntry {
    pub path: String,
    pub starting_time: SinceEpoch,
    pub duration: Nanoseconds,
    pub message_count: u64,
}

/// `rosbag2_bagfile_information`. Unknown keys of newer versions are ignored on read.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct BagMetadata {
    pub version: u32,
    pub storage_identifier: String,
    pub duration: Nanoseconds,
    pub starting_time: SinceEpoch,
    pub message_count: u64,
    pub topics_with_message_count: Vec<TopicWithCount>,
    #[serde(default)]
    pub compression_format: String,
    #[serde(default)]
    pub compression_mode: String,
    pub relative_file_paths: Vec<String>,
    #[serde(default)]
    pub files: Vec<FileEntry>,
}

/// The metadata file of a bag folder.
pub fn metadata_path(dir: &Path) -> PathBuf {
    dir.join("metadata.yaml")
}

impl BagMetadata {
    /// The metadata of a finished single-file recording; `qos` holds the
    /// `offered_qos_profiles` text of each of `stats.topics`, in order.
    pub fn for_recording(stats: &RecordStats, qos: &[&str]) -> BagMetadata {
        let start = stats.start_ns.unwrap_or(0);
        let duration = stats.end_ns.unwrap_or(start) - start;
        let file = stats
            .file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        BagMetadata {
            version: METADATA_VERSION,
            storage_identifier: "mcap".into(),
            duration: Nanoseconds {
                nanoseconds: duration,
            },
            starting_time: SinceEpoch {
                nanoseconds_since_epoch: start,
            },
            message_count: stats.messages,
            topics_with_message_count: stats
                .topics
                .iter()
                .zip(qos.iter().copied().chain(std::iter::repeat("")))
                .map(|(t, q)| TopicWithCount {
                    topic_metadata: TopicMetadata {
                        name: t.topic.clone(),
                        type_name: t.type_name.clone(),
                        serialization_format: "cdr".into(),
                        offered_qos_profiles: q.to_string(),
                    },
                    message_count: t.messages,
                })
                .collect(),
            // rosbag2's own file/message compression: none (MCAP compresses its chunks).
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: vec![file.clone()],
            files: vec![FileEntry {
                path: file,
                starting_time: SinceEpoch {
                    nanoseconds_since_epoch: start,
                },
                duration: Nanoseconds {
                    nanoseconds: duration,
                },
                message_count: stats.messages,
            }],
        }
    }
}

/// Write `dir/metadata.yaml`.
pub fn write_metadata(dir: &Path, meta: &BagMetadata) -> Result<()> {
    let text = serde_yaml_ng::to_string(&MetadataFile {
        rosbag2_bagfile_information: meta.clone(),
    })
    .map_err(|e| Error::Record {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let path = metadata_path(dir);
    std::fs::write(&path, text).map_err(|e| Error::io(&path, e))
}

/// Read `dir/metadata.yaml`.
pub fn read_metadata(dir: &Path) -> Result<BagMetadata> {
    let path = metadata_path(dir);
    let text = knee_core::limits::PARAMS.read_text(&path)?;
    let file: MetadataFile = serde_yaml_ng::from_str(&text).map_err(|e| Error::BadRecording {
        path: path.display().to_string(),
        message: format!("not a rosbag2 metadata file: {e}"),
    })?;
    Ok(file.rosbag2_bagfile_information)
}

/// The MCAP files of a bag folder, in order: from `metadata.yaml`, or every `*.mcap` in
/// the folder (sorted) when it has none.
pub fn bag_files(dir: &Path) -> Result<Vec<PathBuf>> {
    if metadata_path(dir).exists() {
        let meta = read_metadata(dir)?;
        return Ok(meta
            .relative_file_paths
            .iter()
            .map(|p| dir.join(p))
            .collect());
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Error::BadRecording {
            path: dir.display().to_string(),
            message: "a folder with neither metadata.yaml nor .mcap files".into(),
        });
    }
    Ok(files)
}
