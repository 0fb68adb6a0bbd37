//! What `knee_sim info` reports about a recording, like `ros2 bag info`: files, size,
//! duration, start and end, message count, compression, and per topic the type, count,
//! rate and serialization format; then the attachments (name, media type, size, log
//! time), such as the per-cycle wear data.
//!
//! The figures come from reading every record (not from the summary), so that every
//! chunk is decoded and its CRC checked: a truncated or damaged file is reported as such
//! instead of being described from an index that no longer matches the data.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use mcap::records::{op, Record};
use serde::Serialize;

use super::bag;
use super::reader::{bad, damage_message, open_scanner, recover_hint, Definitions};
use super::scan;
use super::verify::Crosscheck;
use crate::error::Result;

/// Per-topic figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TopicInfo {
    pub name: String,
    #[serde(rename = "type")]
    pub type_name: String,
    pub count: u64,
    /// Mean message rate, `(count − 1)/(last − first)` [Hz]; `None` for fewer than two
    /// messages or a zero span.
    pub rate_hz: Option<f64>,
    pub serialization_format: String,
    /// Log time of the first and last message [ns].
    pub first_ns: Option<u64>,
    pub last_ns: Option<u64>,
    /// `offered_qos_profiles` channel metadata (YAML), empty if absent.
    pub offered_qos_profiles: String,
}

/// One attachment (a file stored in the recording, e.g. a cycle's wear data).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AttachmentInfo {
    pub name: String,
    pub media_type: String,
    /// Size of the attached data [bytes].
    pub size_bytes: u64,
    /// Log and create time [ns].
    pub log_time_ns: u64,
    pub create_time_ns: u64,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BagInfo {
    /// The MCAP files read.
    pub files: Vec<PathBuf>,
    /// Total size [bytes] (of the files; plus `metadata.yaml` for a folder).
    pub size_bytes: u64,
    pub storage_id: String,
    /// MCAP header profile (`ros2`) and writing library, of the first file.
    pub profile: String,
    pub library: String,
    /// Log time span [ns] and in seconds.
    pub start_ns: Option<u64>,
    pub end_ns: Option<u64>,
    pub duration_s: f64,
    pub message_count: u64,
    /// Chunk compressions found (`zstd`, `lz4`, `none`).
    pub compression: Vec<String>,
    pub chunk_count: u64,
    pub topics: Vec<TopicInfo>,
    /// In file order.
    pub attachments: Vec<AttachmentInfo>,
}

#[derive(Default)]
struct TopicAcc {
    type_name: String,
    format: String,
    qos: String,
    count: u64,
    first: Option<u64>,
    last: Option<u64>,
}

/// Read a recording (`.mcap` file or rosbag2 folder) completely and describe it.
/// Damage gives an [`Error::BadRecording`](crate::Error::BadRecording) with one line
/// saying what and where, and how to recover.
pub fn info(path: impl AsRef<Path>) -> Result<BagInfo> {
    let path = path.as_ref();
    let (files, mut size) = if path.is_dir() {
        let meta = bag::metadata_path(path);
        let extra = std::fs::metadata(&meta).map(|m| m.len()).unwrap_or(0);
        (bag::bag_files(path)?, extra)
    } else {
        (vec![path.to_path_buf()], 0)
    };
    let mut topics: BTreeMap<String, TopicAcc> = BTreeMap::new();
    let mut compression = BTreeSet::new();
    let mut chunks = 0u64;
    let mut profile = String::new();
    let mut library = String::new();
    let mut attachments = Vec::new();
    for (i, file) in files.iter().enumerate() {
        let mut s = open_scanner(file)?;
        size += s.len();
        let mut defs = Definitions::default();
        let mut xc = Crosscheck::new(&mut s);
        let mut count = |defs: &Definitions, xc: &mut Crosscheck, r: &Record<'_>| -> Result<()> {
            if let Record::Message { header, .. } = r {
                xc.message(header.channel_id);
                let ch = defs.channels.get(&header.channel_id).ok_or_else(|| {
                    bad(
                        file,
                        format!(
                            "damaged: a message on channel {} that the file never defines",
                            header.channel_id
                        ),
                    )
                })?;
                let t = topics.entry(ch.topic.clone()).or_default();
                if t.count == 0 {
                    t.type_name = ch.type_name().to_string();
                    t.format = ch.message_encoding.clone();
                    t.qos = ch
                        .metadata
                        .get("offered_qos_profiles")
                        .cloned()
                        .unwrap_or_default();
                }
                t.count += 1;
                let lt = header.log_time;
                t.first = Some(t.first.map_or(lt, |x| x.min(lt)));
                t.last = Some(t.last.map_or(lt, |x| x.max(lt)));
            } else {
                // Channels without messages are listed too, with count 0.
                if let Record::Channel(c) = r {
                    topics.entry(c.topic.clone()).or_default();
                }
            }
            Ok(())
        };
        loop {
            let len = s.len();
            let rec = s
                .next_record()
                .map_err(|e| bad(file, damage_message(&e, len, file)))?;
            let Some(rec) = rec else { break };
            xc.check_record(&rec).map_err(|m| {
                bad(
                    file,
                    format!("{m}; {} reads it from the index", recover_hint(file)),
                )
            })?;
            match rec.opcode {
                op::HEADER if i == 0 => {
                    if let Ok(Record::Header(h)) = mcap::parse_record(rec.opcode, &rec.body) {
                        profile = h.profile;
                        library = h.library;
                    }
                }
                op::CHUNK => {
                    let (header, records) = scan::decode_chunk(&rec.body).map_err(|why| {
                        bad(
                            file,
                            format!(
                                "damaged: the chunk at byte {} does not decode ({why}); {} skips \
                                 it and keeps the rest",
                                rec.offset,
                                recover_hint(file)
                            ),
                        )
                    })?;
                    chunks += 1;
                    xc.chunk(header.uncompressed_crc);
                    compression.insert(if header.compression.is_empty() {
                        "none".to_string()
                    } else {
                        header.compression.clone()
                    });
                    for r in &records {
                        defs.add(r);
                        count(&defs, &mut xc, r)?;
                    }
                }
                op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                    let r = mcap::parse_record(rec.opcode, &rec.body).map_err(|e| {
                        bad(file, format!("damaged record at byte {}: {e}", rec.offset))
                    })?;
                    defs.add(&r);
                    count(&defs, &mut xc, &r)?;
                }
                op::ATTACHMENT => match mcap::parse_record(rec.opcode, &rec.body) {
                    Ok(Record::Attachment { header, data, .. }) => {
                        xc.attachment();
                        attachments.push(AttachmentInfo {
                            name: header.name,
                            media_type: header.media_type,
                            size_bytes: data.len() as u64,
                            log_time_ns: header.log_time,
                            create_time_ns: header.create_time,
                        })
                    }
                    other => {
                        let why = other
                            .err()
                            .map_or("not an attachment".into(), |e| e.to_string());
                        return Err(bad(
                            file,
                            format!(
                                "damaged: the attachment at byte {} does not read ({why}); {} \
                                 skips it and keeps the rest",
                                rec.offset,
                                recover_hint(file)
                            ),
                        ));
                    }
                },
                _ => {}
            }
        }
        if !s.footer_seen() {
            return Err(bad(
                file,
                format!(
                    "truncated: the file ends at byte {} without the MCAP footer (the recording \
                     was not closed); {} rewrites it",
                    s.len(),
                    recover_hint(file)
                ),
            ));
        }
        xc.finish(&s, |ch| defs.channels.get(&ch).map(|c| c.topic.clone()))
            .map_err(|m| {
                bad(
                    file,
                    format!("{m}; {} keeps what is intact", recover_hint(file)),
                )
            })?;
        // Channels declared but never used get their type from the definitions.
        for ch in defs.channels.values() {
            if let Some(t) = topics.get_mut(&ch.topic) {
                if t.count == 0 && t.type_name.is_empty() {
                    t.type_name = ch.type_name().to_string();
                    t.format = ch.message_encoding.clone();
                    t.qos = ch
                        .metadata
                        .get("offered_qos_profiles")
                        .cloned()
                        .unwrap_or_default();
                }
            }
        }
    }
    let start = topics.values().filter_map(|t| t.first).min();
    let end = topics.values().filter_map(|t| t.last).max();
    let topics: Vec<TopicInfo> = topics
        .into_iter()
        .map(|(name, t)| {
            let rate_hz = match (t.first, t.last) {
                (Some(a), Some(b)) if t.count >= 2 && b > a => {
                    Some((t.count - 1) as f64 / ((b - a) as f64 * 1e-9))
                }
                _ => None,
            };
            TopicInfo {
                name,
                type_name: t.type_name,
                count: t.count,
                rate_hz,
                serialization_format: t.format,
                first_ns: t.first,
                last_ns: t.last,
                offered_qos_profiles: t.qos,
            }
        })
        .collect();
    Ok(BagInfo {
        files,
        size_bytes: size,
        storage_id: "mcap".into(),
        profile,
        library,
        start_ns: start,
        end_ns: end,
        duration_s: match (start, end) {
            (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
            _ => 0.0,
        },
        message_count: topics.iter().map(|t| t.count).sum(),
        compression: compression.into_iter().collect(),
        chunk_count: chunks,
        topics,
        attachments,
    })
}

/// `1.5 KiB`, `12.3 MiB`, as `ros2 bag info` prints sizes.
pub fn human_size(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// Civil date (UTC) of a day count since 1970-01-01 (Howard Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (if m <= 2 { y + 1 } else { y }, m, d)
}

/// `Jan  1 1970 00:00:00.000 (0.000000000)`: a log time [ns] as `ros2 bag info` prints
/// it (UTC), with the seconds since the epoch.
pub fn format_time(ns: u64) -> String {
    const MONTHS: [&str; 12] = [
        "Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec",
    ];
    let secs = ns / 1_000_000_000;
    let frac = ns % 1_000_000_000;
    let (y, m, d) = civil_from_days((secs / 86_400) as i64);
    let sod = secs % 86_400;
    format!(
        "{} {:>2} {} {:02}:{:02}:{:02}.{:03} ({}.{:09})",
        MONTHS[(m - 1) as usize],
        d,
        y,
        sod / 3600,
        sod / 60 % 60,
        sod % 60,
        frac / 1_000_000,
        secs,
        frac
    )
}

impl BagInfo {
    /// The report as `ros2 bag info` lays it out.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let label = |s: &mut String, l: &str| {
            let _ = write!(s, "{:<19}", format!("{l}:"));
        };
        label(&mut s, "Files");
        for (i, f) in self.files.iter().enumerate() {
            if i > 0 {
                s.push_str(&" ".repeat(19));
            }
            let _ = writeln!(s, "{}", f.display());
        }
        label(&mut s, "Bag size");
        let _ = writeln!(s, "{}", human_size(self.size_bytes));
        label(&mut s, "Storage id");
        let _ = writeln!(
            s,
            "{} (profile {:?}, written by {:?})",
            self.storage_id, self.profile, self.library
        );
        label(&mut s, "Duration");
        let _ = writeln!(s, "{:.3}s", self.duration_s);
        label(&mut s, "Start");
        let _ = writeln!(s, "{}", self.start_ns.map_or("-".into(), format_time));
        label(&mut s, "End");
        let _ = writeln!(s, "{}", self.end_ns.map_or("-".into(), format_time));
        label(&mut s, "Messages");
        let _ = writeln!(s, "{}", self.message_count);
        label(&mut s, "Compression");
        let _ = writeln!(
            s,
            "{} ({} chunk{})",
            if self.compression.is_empty() {
                "none".to_string()
            } else {
                self.compression.join(", ")
            },
            self.chunk_count,
            if self.chunk_count == 1 { "" } else { "s" }
        );
        label(&mut s, "Topic information");
        if self.topics.is_empty() {
            s.push('\n');
        }
        let w = self.topics.iter().map(|t| t.name.len()).max().unwrap_or(0);
        let wt = self
            .topics
            .iter()
            .map(|t| t.type_name.len())
            .max()
            .unwrap_or(0);
        let wc = self
            .topics
            .iter()
            .map(|t| t.count.to_string().len())
            .max()
            .unwrap_or(0);
        for (i, t) in self.topics.iter().enumerate() {
            if i > 0 {
                s.push_str(&" ".repeat(19));
            }
            let rate = t.rate_hz.map_or("-".to_string(), |r| format!("{r:.2} Hz"));
            let _ = writeln!(
                s,
                "Topic: {:<w$} | Type: {:<wt$} | Count: {:>wc$} | Rate: {:>10} | Serialization Format: {}",
                t.name, t.type_name, t.count, rate, t.serialization_format
            );
        }
        label(&mut s, "Attachments");
        let total: u64 = self.attachments.iter().map(|a| a.size_bytes).sum();
        let _ = writeln!(
            s,
            "{}{}",
            self.attachments.len(),
            if self.attachments.is_empty() {
                String::new()
            } else {
                format!(" ({})", human_size(total))
            }
        );
        let wn = self
            .attachments
            .iter()
            .map(|a| a.name.len())
            .max()
            .unwrap_or(0);
        let wm = self
            .attachments
            .iter()
            .map(|a| a.media_type.len())
            .max()
            .unwrap_or(0);
        for a in &self.attachments {
            let _ = writeln!(
                s,
                "{}Attachment: {:<wn$} | Media type: {:<wm$} | Size: {:>10} | Log time: {}",
                " ".repeat(19),
                a.name,
                a.media_type,
                human_size(a.size_bytes),
                format_time(a.log_time_ns)
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_as_ros2_bag_info_prints_them() {
        assert_eq!(format_time(0), "Jan  1 1970 00:00:00.000 (0.000000000)");
        // 2023-01-31 15:09:56.476 UTC = 1675177796.476 s (19388 days + 54596.476 s).
        assert_eq!(
            format_time(1_675_177_796_476_000_000),
            "Jan 31 2023 15:09:56.476 (1675177796.476000000)"
        );
        // A leap day: 2024-02-29 00:00:00 = 19782 days.
        assert_eq!(
            format_time(19_782 * 86_400 * 1_000_000_000),
            "Feb 29 2024 00:00:00.000 (1709164800.000000000)"
        );
    }

    #[test]
    fn sizes() {
        assert_eq!(human_size(512), "512 B");
        assert_eq!(human_size(1536), "1.5 KiB");
        assert_eq!(human_size(3 << 20), "3.0 MiB");
    }
}
