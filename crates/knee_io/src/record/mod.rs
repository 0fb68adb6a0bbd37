//! Recording: MCAP files as rosbag2 writes them, and reading them back.
//!
//! - [`Recorder`]: one writer for `node --record`, `simulate --out` and `gait`. Profile
//!   `ros2`; one schema per type, encoding `ros2msg` (the complete `.msg` definition,
//!   see [`crate::msgs::full_definition`]); channels with message encoding `cdr` and
//!   metadata `offered_qos_profiles` ([`crate::qos::Qos`]); log and publish times in ns; zstd chunks
//!   no longer than [`RecordParams::chunk_duration`] of log time; message indexes,
//!   summary and statistics at close. The caller never blocks (bounded queue, drops
//!   counted). With [`RecordOptions::bag_dir`] a rosbag2 folder (`metadata.yaml`,
//!   `NAME_0.mcap`).
//! - [`Reader`]: the messages of a file or folder (topic, type, times, CDR bytes),
//!   [`RawMessage::decode`] into the [`crate::msgs`] types.
//! - [`info()`]: what `knee_sim info` prints, like `ros2 bag info`.
//! - [`recover()`]: `knee_sim info --recover`: the intact part of a damaged file.
//! - [`WearWriter`] / [`read_wear_cycles`]: per-cycle wear data (grid nodes and
//!   accumulators) as MCAP attachments, for `knee_sim wear`.

mod bag;
pub mod gait_bag;
mod info;
mod reader;
mod recover;
mod scan;
mod stats;
mod table;
mod verify;
mod wear_store;
mod writer;

use serde::{Deserialize, Serialize};

pub use bag::{
    bag_files, read_metadata, write_metadata, BagMetadata, FileEntry, Nanoseconds, SinceEpoch,
    TopicMetadata, TopicWithCount, METADATA_VERSION,
};
pub use info::{format_time, human_size, info, AttachmentInfo, BagInfo, TopicInfo};
pub use reader::{ChannelInfo, RawMessage, Reader, SchemaInfo};
pub use recover::{recover, same_file, Dropped, RecoverReport};
pub use scan::MAGIC;
pub use stats::{RecordStats, TopicStats};
pub use table::TableRecorder;
pub use wear_store::{
    decode_wear_cycle, decode_wear_cycle_v1, decode_wear_grid, encode_wear_cycle, encode_wear_grid,
    read_wear_cycles, wear_attachment_name, WearCycle, WearEncoding, WearGrid, WearRecording,
    WearWriter, WEAR_ATTACHMENT_PREFIX, WEAR_COLUMNS, WEAR_FORMAT, WEAR_FORMAT_VERSION,
    WEAR_GRID_ATTACHMENT, WEAR_GRID_FORMAT, WEAR_MEDIA_TYPE,
};
pub use writer::{Channel, RawChannel, RecordOptions, Recorder};

use knee_core::params::{check, Section};

/// Chunk compression of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Compression {
    /// zstd (what `ros2 bag record --storage-preset-profile zstd_fast` uses).
    #[default]
    Zstd,
    /// Uncompressed chunks.
    None,
}

/// Recording parameters (`record.*`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecordParams {
    /// Longest span of log time one chunk covers, and the idle wall time after which an
    /// open chunk is written out [s]. After a crash at most this much recording is lost.
    /// Default 1.0.
    pub chunk_duration: f64,
    /// Uncompressed size at which a chunk is closed earlier [bytes]. Default 1048576.
    pub chunk_size: u64,
    /// Chunk compression: `zstd` or `none`. Default `zstd`.
    pub compression: Compression,
    /// Messages the queue to the writer thread holds; when it is full new messages are
    /// dropped and counted. Default 4096.
    pub queue_capacity: u64,
    /// How each cycle's wear accumulators are stored (the attachments `knee_sim wear`
    /// reads): `quantized` (integers on a step of 2⁻²⁰ × each column's largest value,
    /// so within 4.8·10⁻⁷ of it; ≈ 90 kB per cycle at h = 0.4 mm) or `exact` (the
    /// `f64` values; ≈ 340 kB). Default `quantized`.
    pub wear_encoding: WearEncoding,
}

impl Default for RecordParams {
    fn default() -> Self {
        RecordParams {
            chunk_duration: 1.0,
            chunk_size: 1 << 20,
            compression: Compression::Zstd,
            queue_capacity: 4096,
            wear_encoding: WearEncoding::Quantized,
        }
    }
}

impl Section for RecordParams {
    fn validate(&self, p: &str) -> knee_core::Result<()> {
        check::in_range(
            &check::key(p, "chunk_duration"),
            self.chunk_duration,
            1e-3,
            3600.0,
        )?;
        check::in_range(
            &check::key(p, "chunk_size"),
            self.chunk_size as f64,
            1024.0,
            (1u64 << 30) as f64,
        )?;
        check::in_range(
            &check::key(p, "queue_capacity"),
            self.queue_capacity as f64,
            1.0,
            1e7,
        )
    }
}
