//! The recorder, reader, `info` and recovery, checked with the crate's own reader and
//! with the `mcap` crate's summary reader (chunk indexes, statistics). The independent
//! Python readers are in `record_python.rs`.

mod support;

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use knee_io::msgs::geometry_msgs::PoseStamped;
use knee_io::msgs::sensor_msgs::PointCloud2;
use knee_io::msgs::std_msgs::Float64;
use knee_io::qos::Qos;
use knee_io::record::{self, RecordOptions, Recorder};
use knee_io::Error;
use support::knee_sim_status;
use support::messages::*;

fn mcap_summary(path: &Path) -> mcap::Summary {
    let bytes = std::fs::read(path).unwrap();
    mcap::Summary::read(&bytes).unwrap().expect("a summary")
}

#[test]
fn every_type_round_trips_through_the_reader() {
    let dir = record_scratch("roundtrip");
    let file = dir.join("all.mcap");
    let exp = record_every_type(&file, false, 3);
    assert_eq!(exp.len(), 3 * TYPE_COUNT);
    let got: Vec<record::RawMessage> = record::Reader::open(&file)
        .unwrap()
        .collect::<knee_io::Result<_>>()
        .unwrap();
    assert_eq!(got.len(), exp.len());
    for (g, e) in got.iter().zip(&exp) {
        assert_eq!(g.topic(), e.topic);
        assert_eq!(g.type_name(), e.type_name);
        assert_eq!(g.log_time, e.log_time);
        assert_eq!(g.publish_time, e.publish_time);
        let hex: String = g.data.iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(hex, e.cdr_hex, "{}", e.topic);
        assert_eq!(g.channel.message_encoding, "cdr");
        let schema = g.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "ros2msg");
        assert_eq!(
            g.channel
                .metadata
                .get("offered_qos_profiles")
                .map(String::as_str),
            Some(Qos::ros_default().offered_qos_profiles().as_str())
        );
    }
    // Typed decoding, and the type check.
    let pose_msg = got
        .iter()
        .find(|m| m.topic() == "/sample/geometry_msgs/PoseStamped")
        .unwrap();
    let p: PoseStamped = pose_msg.decode().unwrap();
    assert_eq!(p.header, header(0));
    assert_eq!(p.pose, pose(0));
    assert!(pose_msg.decode::<Float64>().is_err());
    let cloud_msg = got
        .iter()
        .find(|m| m.topic() == "/sample/sensor_msgs/PointCloud2")
        .unwrap()
        .decode::<PointCloud2>()
        .unwrap();
    assert_eq!(cloud_msg, cloud(0));

    // The header and summary as the mcap crate reads them.
    let bytes = std::fs::read(&file).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(stats.message_count as usize, exp.len());
    assert_eq!(summary.channels.len(), TYPE_COUNT);
    assert_eq!(summary.schemas.len(), TYPE_COUNT);
    assert!(summary
        .chunk_indexes
        .iter()
        .all(|c| c.compression == "zstd"));
    let profile = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .find_map(|r| match r.unwrap() {
            mcap::records::Record::Header(h) => Some(h.profile),
            _ => None,
        });
    assert_eq!(profile.as_deref(), Some("ros2"));
}

#[test]
fn info_reports_topics_counts_rates() {
    let dir = record_scratch("info");
    let file = dir.join("rates.mcap");
    let rec = Recorder::create(&file, RecordOptions::default()).unwrap();
    let pose = rec
        .channel::<PoseStamped>("/knee/femur_pose", Qos::ros_default())
        .unwrap();
    let flex = rec
        .channel::<Float64>("/knee/flexion_angle", Qos::ros_default())
        .unwrap();
    let _unused = rec
        .channel::<Float64>("/knee/never", Qos::ros_default().transient_local())
        .unwrap();
    // 2 s at 200 Hz and 50 Hz, starting at 5 s.
    for i in 0..=400u64 {
        let t = 5_000_000_000 + i * 5_000_000;
        rec.write(&pose, t, &PoseStamped::default()).unwrap();
        if i % 4 == 0 {
            rec.write(&flex, t, &Float64 { data: i as f64 }).unwrap();
        }
    }
    // Two attachments, between chunks and at the end.
    let notes = b"gait: level walking\n".to_vec();
    let blob: Vec<u8> = (0..5000u32).map(|i| (i * 7 % 251) as u8).collect();
    rec.attach(6_000_000_000, "notes/run.txt", "text/plain", notes.clone())
        .unwrap();
    rec.attach(
        7_500_000_000,
        "knee_sim/wear/cycle_000000.json",
        "application/json",
        blob.clone(),
    )
    .unwrap();
    let stats = rec.close().unwrap();
    assert_eq!(stats.messages, 401 + 101);
    let info = record::info(&file).unwrap();
    assert_eq!(info.message_count, 502);
    // Attachments: what was attached, in file order; not counted as messages.
    let att: Vec<(&str, &str, u64, u64, u64)> = info
        .attachments
        .iter()
        .map(|a| {
            (
                a.name.as_str(),
                a.media_type.as_str(),
                a.size_bytes,
                a.log_time_ns,
                a.create_time_ns,
            )
        })
        .collect();
    assert_eq!(
        att,
        [
            (
                "notes/run.txt",
                "text/plain",
                notes.len() as u64,
                6_000_000_000,
                6_000_000_000
            ),
            (
                "knee_sim/wear/cycle_000000.json",
                "application/json",
                5000,
                7_500_000_000,
                7_500_000_000
            ),
        ]
    );
    // the `mcap` crate's summary index lists the same
    let idx = mcap_summary(&file).attachment_indexes;
    assert_eq!(idx.len(), 2);
    for (a, i) in info.attachments.iter().zip(&idx) {
        assert_eq!(
            (&a.name, a.size_bytes, a.log_time_ns),
            (&i.name, i.data_size, i.log_time)
        );
    }
    assert_eq!(info.start_ns, Some(5_000_000_000));
    assert_eq!(info.end_ns, Some(7_000_000_000));
    assert!((info.duration_s - 2.0).abs() < 1e-12);
    assert_eq!(info.compression, ["zstd"]);
    assert_eq!(info.profile, "ros2");
    let by: BTreeMap<&str, &record::TopicInfo> =
        info.topics.iter().map(|t| (t.name.as_str(), t)).collect();
    let p = by["/knee/femur_pose"];
    assert_eq!(p.type_name, "geometry_msgs/msg/PoseStamped");
    assert_eq!(p.count, 401);
    assert!((p.rate_hz.unwrap() - 200.0).abs() < 1e-9);
    assert_eq!(p.serialization_format, "cdr");
    assert!((by["/knee/flexion_angle"].rate_hz.unwrap() - 50.0).abs() < 1e-9);
    let never = by["/knee/never"];
    assert_eq!((never.count, never.rate_hz), (0, None));
    assert_eq!(never.type_name, "std_msgs/msg/Float64");
    let text = info.to_text();
    assert!(text.contains("Messages:          502"), "{text}");
    assert!(text.contains("Duration:          2.000s"), "{text}");
    assert!(text.contains("Topic: /knee/femur_pose"), "{text}");
    assert!(text.contains("Serialization Format: cdr"), "{text}");
    assert!(text.contains("Attachments:       2 (4.9 KiB)"), "{text}");
    let line = text
        .lines()
        .find(|l| l.contains("Attachment: knee_sim/wear/cycle_000000.json"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(line.contains("Media type: application/json"), "{line}");
    assert!(line.contains("Size:    4.9 KiB"), "{line}");
    // 7.5 s after the epoch
    assert!(
        line.contains("Log time: Jan  1 1970 00:00:07.500"),
        "{line}"
    );
    assert!(text.contains("Attachment: notes/run.txt"), "{text}");
}

#[test]
fn chunks_span_at_most_chunk_duration_of_log_time() {
    let dir = record_scratch("chunks");
    let file = dir.join("chunks.mcap");
    let opts = RecordOptions {
        chunk_duration_ns: 250_000_000,
        ..RecordOptions::default()
    };
    let rec = Recorder::create(&file, opts).unwrap();
    let ch = rec
        .channel::<Float64>("/knee/flexion_angle", Qos::ros_default())
        .unwrap();
    // 3 s at 1 kHz: tiny messages, far below the 1 MiB size limit.
    for i in 0..3000u64 {
        rec.write(&ch, i * 1_000_000, &Float64 { data: i as f64 })
            .unwrap();
    }
    let stats = rec.close().unwrap();
    let summary = mcap_summary(&file);
    let data_chunks: Vec<_> = summary
        .chunk_indexes
        .iter()
        .filter(|c| c.message_index_offsets.values().len() > 0)
        .collect();
    // 3 s in 0.25 s spans: 12 chunks of messages.
    assert_eq!(data_chunks.len(), 12, "{:?}", summary.chunk_indexes);
    for c in &data_chunks {
        assert!(c.message_end_time - c.message_start_time < 250_000_000);
    }
    assert_eq!(stats.chunks as usize, summary.chunk_indexes.len());
}

#[test]
fn a_full_queue_drops_and_counts_without_blocking() {
    let dir = record_scratch("queue");
    let file = dir.join("queue.mcap");
    let opts = RecordOptions {
        queue_capacity: 2,
        ..RecordOptions::default()
    };
    let rec = Recorder::create(&file, opts).unwrap();
    let ch = rec
        .channel::<PointCloud2>("/knee/contact_pressure", Qos::ros_default())
        .unwrap();
    let big = {
        let mut b = knee_io::msgs::sensor_msgs::PointCloud2Builder::new(
            header(0),
            &[("pressure", knee_io::msgs::sensor_msgs::FieldType::Float32)],
        );
        for i in 0..20_000 {
            b.push([i as f64, 0.0, 0.0], &[1.0]).unwrap();
        }
        b.build()
    };
    let cdr = knee_io::msgs::to_cdr(&big).unwrap();
    let mut queued = 0u64;
    let n = 300u64;
    for i in 0..n {
        if rec.write_raw(ch.raw(), i, i, cdr.clone()).unwrap() {
            queued += 1;
        }
    }
    let dropped_live = rec.dropped();
    let stats = rec.close().unwrap();
    assert!(stats.dropped > 0, "a 2-deep queue must overflow: {stats}");
    assert_eq!(stats.dropped, dropped_live);
    assert_eq!(stats.messages, queued);
    assert_eq!(stats.messages + stats.dropped, n);
    assert_eq!(stats.topics[0].dropped, stats.dropped);
    assert!(stats.to_string().contains("DROPPED"), "{stats}");
    assert_eq!(record::info(&file).unwrap().message_count, queued);
}

#[test]
fn same_topic_twice() {
    let dir = record_scratch("twice");
    let rec = Recorder::create(dir.join("t.mcap"), RecordOptions::default()).unwrap();
    let a = rec.channel::<Float64>("/a", Qos::ros_default()).unwrap();
    let b = rec.channel::<Float64>("/a", Qos::ros_default()).unwrap();
    assert_eq!(a.raw().topic(), b.raw().topic());
    assert!(rec
        .channel::<PoseStamped>("/a", Qos::ros_default())
        .is_err());
    rec.write(&a, 1, &Float64 { data: 1.0 }).unwrap();
    rec.write(&b, 2, &Float64 { data: 2.0 }).unwrap();
    let stats = rec.close().unwrap();
    assert_eq!(stats.topics.len(), 1);
    assert_eq!(stats.topics[0].messages, 2);
}

#[test]
fn bag_folder_has_metadata_and_reads_back() {
    let dir = record_scratch("bagdir");
    let bag = dir.join("walk");
    let exp = record_every_type(&bag, true, 2);
    assert!(bag.join("walk_0.mcap").is_file());
    let meta = record::read_metadata(&bag).unwrap();
    assert_eq!(meta.version, 5);
    assert_eq!(meta.storage_identifier, "mcap");
    assert_eq!(meta.relative_file_paths, ["walk_0.mcap"]);
    assert_eq!(meta.message_count as usize, exp.len());
    let t0 = exp.iter().map(|e| e.log_time).min().unwrap();
    let t1 = exp.iter().map(|e| e.log_time).max().unwrap();
    assert_eq!(meta.starting_time.nanoseconds_since_epoch, t0);
    assert_eq!(meta.duration.nanoseconds, t1 - t0);
    assert_eq!(meta.files[0].message_count as usize, exp.len());
    assert_eq!(meta.topics_with_message_count.len(), TYPE_COUNT);
    for t in &meta.topics_with_message_count {
        assert_eq!(t.message_count, 2);
        assert_eq!(t.topic_metadata.serialization_format, "cdr");
        assert_eq!(
            Qos::parse_offered(&t.topic_metadata.offered_qos_profiles),
            Some(Qos::ros_default())
        );
    }
    let n = record::Reader::open(&bag).unwrap().count();
    assert_eq!(n, exp.len());
    let info = record::info(&bag).unwrap();
    assert_eq!(info.message_count as usize, exp.len());
    assert_eq!(info.files, [bag.join("walk_0.mcap")]);
    // A non-empty folder is refused, as ros2 bag record does.
    assert!(Recorder::create(&bag, RecordOptions::default().bag_dir(true)).is_err());
}

/// Records `secs` seconds of /knee/flexion_angle at 100 Hz (t = 0, 10 ms, ...).
fn record_flexion(path: &Path, secs: u64) -> u64 {
    let rec = Recorder::create(path, RecordOptions::default()).unwrap();
    let ch = rec
        .channel::<Float64>("/knee/flexion_angle", Qos::ros_default())
        .unwrap();
    let n = secs * 100;
    for i in 0..n {
        rec.write(&ch, i * 10_000_000, &Float64 { data: i as f64 })
            .unwrap();
    }
    rec.close().unwrap();
    n
}

fn bad_message(e: Error) -> String {
    assert!(e.is_user_error(), "{e}");
    match e {
        Error::BadRecording { message, .. } => message,
        other => panic!("not BadRecording: {other}"),
    }
}

fn data_values(path: &Path) -> Vec<f64> {
    record::Reader::open(path)
        .unwrap()
        .map(|m| m.unwrap().decode::<Float64>().unwrap().data)
        .collect()
}

#[test]
fn truncated_file_is_reported_and_recovered() {
    let dir = record_scratch("truncate");
    let good = dir.join("good.mcap");
    let n = record_flexion(&good, 5);
    let bytes = std::fs::read(&good).unwrap();
    let summary = mcap_summary(&good);
    let chunks = &summary.chunk_indexes;
    assert!(chunks.len() >= 5);
    // Cut in the middle of the 4th chunk: chunks 1–3 survive whole.
    let c = &chunks[3];
    let cut = (c.chunk_start_offset + c.chunk_length / 2) as usize;
    let bad = dir.join("cut.mcap");
    std::fs::write(&bad, &bytes[..cut]).unwrap();
    let msg = bad_message(record::info(&bad).unwrap_err());
    assert!(msg.starts_with("truncated"), "{msg}");
    assert!(msg.contains("--recover"), "{msg}");
    assert!(!msg.contains('\n'));
    let err = record::Reader::open(&bad)
        .unwrap()
        .find_map(|m| m.err())
        .unwrap();
    assert!(bad_message(err).contains("--recover"));

    let out = dir.join("cut.recovered.mcap");
    let report = record::recover(&bad, &out).unwrap();
    assert!(!report.input_complete);
    assert_eq!(report.dropped.len(), 1, "{report:?}");
    // What survives: every message of the complete chunks, in order.
    let kept: u64 = chunks[..3]
        .iter()
        .filter(|c| !c.message_index_offsets.is_empty())
        .map(|c| {
            summary
                .read_message_indexes(&bytes, c)
                .unwrap()
                .values()
                .map(|v| v.len() as u64)
                .sum::<u64>()
        })
        .sum();
    assert_eq!(report.messages_kept, kept);
    assert!(kept > 0 && kept < n);
    let vals = data_values(&out);
    assert_eq!(vals.len() as u64, kept);
    assert!(vals.iter().enumerate().all(|(i, v)| *v == i as f64));
    let info = record::info(&out).unwrap();
    assert_eq!(info.message_count, kept);
    assert_eq!(info.topics[0].type_name, "std_msgs/msg/Float64");

    // Cut exactly after a record: no footer, nothing incomplete.
    let at_boundary = dir.join("boundary.mcap");
    let end = (chunks[2].chunk_start_offset + chunks[2].chunk_length) as usize;
    std::fs::write(&at_boundary, &bytes[..end]).unwrap();
    let msg = bad_message(record::info(&at_boundary).unwrap_err());
    assert!(msg.contains("without the MCAP footer"), "{msg}");
    let r = record::recover(&at_boundary, dir.join("b.out.mcap")).unwrap();
    assert!(r.dropped.is_empty());
    assert!(r.lines().iter().any(|l| l.contains("never closed")));

    // A complete file recovers to itself, message for message.
    let same = record::recover(&good, dir.join("same.mcap")).unwrap();
    assert!(same.input_complete && same.dropped.is_empty());
    assert_eq!(same.messages_kept, n);
}

#[test]
fn corrupted_chunk_is_reported_skipped_and_counted() {
    let dir = record_scratch("corrupt");
    let good = dir.join("good.mcap");
    let n = record_flexion(&good, 5);
    let mut bytes = std::fs::read(&good).unwrap();
    let summary = mcap_summary(&good);
    let c = summary
        .chunk_indexes
        .iter()
        .filter(|c| !c.message_index_offsets.is_empty())
        .nth(1)
        .unwrap()
        .clone();
    let in_chunk: u64 = summary
        .read_message_indexes(&bytes, &c)
        .unwrap()
        .values()
        .map(|v| v.len() as u64)
        .sum();
    // Flip bytes in the compressed records of that chunk.
    let mid = (c.chunk_start_offset + c.chunk_length * 2 / 3) as usize;
    for b in &mut bytes[mid..mid + 16] {
        *b ^= 0x5a;
    }
    let bad = dir.join("flipped.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let msg = bad_message(record::info(&bad).unwrap_err());
    assert!(
        msg.contains(&format!("chunk at byte {}", c.chunk_start_offset)),
        "{msg}"
    );
    assert!(msg.contains("--recover"), "{msg}");

    let out = dir.join("flipped.recovered.mcap");
    let report = record::recover(&bad, &out).unwrap();
    assert!(report.input_complete);
    assert_eq!(report.dropped.len(), 1, "{report:?}");
    assert_eq!(report.dropped[0].offset, c.chunk_start_offset);
    assert_eq!(report.dropped[0].messages, Some(in_chunk));
    assert_eq!(report.messages_kept, n - in_chunk);
    assert_eq!(record::info(&out).unwrap().message_count, n - in_chunk);

    // Damage to the record framing itself (the chunk's opcode and length). With the
    // summary intact, the chunk index says where the chunk is: nothing is lost.
    let mut bytes = std::fs::read(&good).unwrap();
    let at = c.chunk_start_offset as usize;
    bytes[at] = 0x33;
    bytes[at + 1..at + 9].copy_from_slice(&u64::MAX.to_le_bytes());
    let framing = dir.join("framing.mcap");
    std::fs::write(&framing, &bytes).unwrap();
    let msg = bad_message(record::info(&framing).unwrap_err());
    assert!(msg.starts_with("damaged"), "{msg}");
    let report = record::recover(&framing, dir.join("framing.out.mcap")).unwrap();
    assert_eq!(report.messages_kept, n, "{report:?}");
    assert_eq!(report.chunks_from_index, 1);
    assert!(report.dropped.is_empty());
    // Without a summary (also truncated), the recovery resynchronises on the next
    // chunk and drops only the damaged one.
    let end = summary.chunk_indexes.last().unwrap();
    let cut = (end.chunk_start_offset + end.chunk_length / 2) as usize;
    let both = dir.join("framing_cut.mcap");
    std::fs::write(&both, &bytes[..cut]).unwrap();
    let report = record::recover(&both, dir.join("framing_cut.out.mcap")).unwrap();
    assert_eq!(report.chunks_from_index, 0);
    assert_eq!(report.dropped.len(), 2, "{report:?}");
    assert_eq!(report.dropped[0].offset, c.chunk_start_offset);
    assert!(
        report.dropped[0].reason.starts_with("not a record"),
        "{report:?}"
    );
    let last: u64 = summary
        .read_message_indexes(&std::fs::read(&good).unwrap(), end)
        .unwrap()
        .values()
        .map(|v| v.len() as u64)
        .sum();
    assert_eq!(report.messages_kept, n - in_chunk - last, "{report:?}");
}

/// Messages in the chunk of index `c`, from its message indexes.
fn messages_in(summary: &mcap::Summary, bytes: &[u8], c: &mcap::records::ChunkIndex) -> u64 {
    if c.message_index_offsets.is_empty() {
        return 0;
    }
    summary
        .read_message_indexes(bytes, c)
        .unwrap()
        .values()
        .map(|v| v.len() as u64)
        .sum()
}

#[test]
fn one_flipped_bit_in_a_chunk_opcode_is_caught_by_every_reader() {
    let dir = record_scratch("opcode");
    let good = dir.join("good.mcap");
    let n = record_flexion(&good, 5);
    let clean = record::recover(&good, dir.join("clean.mcap")).unwrap();
    assert!(clean.is_clean(), "{clean:?}");
    let bytes = std::fs::read(&good).unwrap();
    let summary = mcap_summary(&good);
    let c = summary.chunk_indexes[1].clone();
    let lost = messages_in(&summary, &bytes, &c);
    assert!(lost > 0);
    // Chunk 2's opcode 0x06 → 0x07 (a message index): no chunk CRC sees it.
    let mut flipped = bytes.clone();
    let at = c.chunk_start_offset as usize;
    assert_eq!(flipped[at], 0x06);
    flipped[at] ^= 0x01;
    let bad = dir.join("opcode.mcap");
    std::fs::write(&bad, &flipped).unwrap();
    let msg = bad_message(record::info(&bad).unwrap_err());
    assert!(
        msg.contains(&format!("indexes a chunk at byte {at}")) && msg.contains("0x07"),
        "{msg}"
    );
    assert!(msg.contains("--recover"), "{msg}");
    // The reader (replay, simulate --gait) stops there too, having given only chunk 1.
    let mut read = 0u64;
    let err = record::Reader::open(&bad)
        .unwrap()
        .find_map(|m| match m {
            Ok(_) => {
                read += 1;
                None
            }
            Err(e) => Some(e),
        })
        .expect("an error");
    assert!(bad_message(err).contains("indexes a chunk"));
    assert_eq!(
        read,
        messages_in(&summary, &bytes, &summary.chunk_indexes[0])
    );
    // Recovery reads the chunk where the index puts it: nothing lost, but not "clean".
    let r = record::recover(&bad, dir.join("opcode.out.mcap")).unwrap();
    assert_eq!(r.messages_kept, n, "{r:?}");
    assert_eq!(r.chunks_from_index, 1);
    assert!(!r.is_clean());
    assert!(!r.lines().iter().any(|l| l.contains("nothing was damaged")));

    // The same flip with the chunk's index entry damaged as well (the summary CRC
    // cleared, as a writer that stores none would leave it): the statistics still
    // count the messages the data section no longer holds.
    let s_start = u64::from_le_bytes(
        flipped[flipped.len() - 28..flipped.len() - 20]
            .try_into()
            .unwrap(),
    ) as usize;
    let pat = c.chunk_start_offset.to_le_bytes();
    let pos = s_start
        + flipped[s_start..]
            .windows(8)
            .position(|w| w == pat)
            .expect("the chunk index entry");
    flipped[pos] ^= 0x01;
    let crc_at = flipped.len() - 12;
    flipped[crc_at..crc_at + 4].copy_from_slice(&[0; 4]);
    let bad2 = dir.join("opcode_index.mcap");
    std::fs::write(&bad2, &flipped).unwrap();
    let msg = bad_message(record::info(&bad2).unwrap_err());
    assert!(
        msg.contains(&format!(
            "summary counts {n} messages, the data section holds {}",
            n - lost
        )),
        "{msg}"
    );
    assert!(
        msg.contains(&format!("/knee/flexion_angle: {} of {n}", n - lost)),
        "{msg}"
    );
    let r = record::recover(&bad2, dir.join("opcode_index.out.mcap")).unwrap();
    assert_eq!(r.summary_messages, Some(n));
    assert_eq!(r.messages_kept, n - lost);
    assert!(
        r.lines()
            .iter()
            .any(|l| l.contains(&format!("summary counts {n} messages: {lost} are not"))),
        "{:?}",
        r.lines()
    );

    // A flipped byte outside every chunk (in a message index) fails the data section's
    // CRC only.
    let mut mi = bytes.clone();
    let (_, &mi_at) = c.message_index_offsets.iter().next().expect("an index");
    mi[mi_at as usize + 20] ^= 0x10;
    let bad3 = dir.join("index_byte.mcap");
    std::fs::write(&bad3, &mi).unwrap();
    let msg = bad_message(record::info(&bad3).unwrap_err());
    assert!(msg.contains("data section's CRC"), "{msg}");
    assert!(record::Reader::open(&bad3).unwrap().any(|m| m.is_err()));
    let r = record::recover(&bad3, dir.join("index_byte.out.mcap")).unwrap();
    assert!(r.data_crc_mismatch && !r.is_clean(), "{r:?}");
    assert_eq!(r.messages_kept, n);
}

/// Found by tests/fuzz_parsers.rs: inside a chunk, a record length of about 2^56 made
/// the `mcap` crate's chunk reader reserve that much (an abort, out of memory). The
/// hand-made uncompressed case, and the fuzzer's own zstd case.
#[test]
fn a_huge_record_length_inside_a_chunk_is_damage_not_an_abort() {
    let dir = record_scratch("chunk_len");
    let path = dir.join("nocrc.mcap");
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .calculate_chunk_crcs(false)
        .profile("ros2")
        .create(std::io::BufWriter::new(
            std::fs::File::create(&path).unwrap(),
        ))
        .unwrap();
    let cid = w
        .add_channel(0, "/knee/flexion_angle", "cdr", &Default::default())
        .unwrap();
    for i in 0..20u64 {
        let header = mcap::records::MessageHeader {
            channel_id: cid,
            sequence: 0,
            log_time: i,
            publish_time: i,
        };
        w.write_to_known_channel(&header, &[0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0])
            .unwrap();
    }
    w.finish().unwrap();
    drop(w);
    let mut bytes = std::fs::read(&path).unwrap();
    let c = mcap_summary(&path).chunk_indexes[0].clone();
    // The first record inside the chunk: after the chunk's opcode, length and header
    // (times, sizes, CRC 0, empty compression name, records length).
    let inner = c.chunk_start_offset as usize + 9 + 8 + 8 + 8 + 4 + 4 + 8;
    bytes[inner + 1..inner + 9].copy_from_slice(&(1u64 << 56).to_le_bytes());
    let bad = dir.join("huge.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let msg = bad_message(record::info(&bad).unwrap_err());
    assert!(
        msg.contains(&format!("chunk at byte {}", c.chunk_start_offset)),
        "{msg}"
    );
    assert!(record::Reader::open(&bad).unwrap().any(|m| m.is_err()));
    let r = record::recover(&bad, dir.join("huge.out.mcap")).unwrap();
    assert_eq!(r.dropped.len(), 1, "{r:?}");
    // The case the fuzzer found (a zstd chunk), kept as it was: an abort before.
    let found =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz/chunk_inner_length_oom.mcap");
    let msg = bad_message(record::info(&found).unwrap_err());
    assert!(msg.starts_with("damaged"), "{msg}");
    assert!(record::Reader::open(&found).unwrap().any(|m| m.is_err()));
    record::recover(&found, dir.join("found.out.mcap")).unwrap();
}

/// Found by tests/fuzz_parsers.rs: a summary record whose length field is u64::MAX
/// made the summary walk overflow (a panic in `info`, the reader and recovery).
#[test]
fn a_summary_record_length_of_u64_max_is_damage_not_a_panic() {
    let dir = record_scratch("summary_len");
    let good = dir.join("good.mcap");
    let n = record_flexion(&good, 2);
    let mut bytes = std::fs::read(&good).unwrap();
    let len = bytes.len();
    let s_start = u64::from_le_bytes(bytes[len - 28..len - 20].try_into().unwrap()) as usize;
    bytes[s_start + 1..s_start + 9].copy_from_slice(&u64::MAX.to_le_bytes());
    let bad = dir.join("bad.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    // The sequential scan meets the record first: it runs past the end of the file.
    let msg = bad_message(record::info(&bad).unwrap_err());
    assert!(
        msg.contains(&format!("inside the record at byte {s_start}")),
        "{msg}"
    );
    assert!(record::Reader::open(&bad).unwrap().any(|m| m.is_err()));
    let r = record::recover(&bad, dir.join("bad.out.mcap")).unwrap();
    assert_eq!(r.messages_kept, n);
    assert!(!r.is_clean(), "{r:?}");
}

#[test]
fn corrupted_attachment_is_reported_and_recovery_keeps_the_others() {
    let dir = record_scratch("attach");
    let good = dir.join("good.mcap");
    let rec = Recorder::create(&good, RecordOptions::default()).unwrap();
    let ch = rec
        .channel::<Float64>("/knee/flexion_angle", Qos::ros_default())
        .unwrap();
    let bodies: Vec<Vec<u8>> = (0..3u8)
        .map(|k| vec![b'a' + k; 1000 + k as usize])
        .collect();
    for i in 0..300u64 {
        rec.write(&ch, i * 10_000_000, &Float64 { data: i as f64 })
            .unwrap();
        if i % 100 == 99 {
            let k = (i / 100) as usize;
            rec.attach(
                i * 10_000_000,
                &format!("a{k}.bin"),
                "application/octet-stream",
                bodies[k].clone(),
            )
            .unwrap();
        }
    }
    rec.close().unwrap();
    let idx = mcap_summary(&good).attachment_indexes;
    assert_eq!(idx.len(), 3);
    // Flip a byte of the second attachment's data: its CRC fails.
    let mut bytes = std::fs::read(&good).unwrap();
    let at = (idx[1].offset + idx[1].length / 2) as usize;
    bytes[at] ^= 0xff;
    let bad = dir.join("bad.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let msg = bad_message(record::info(&bad).unwrap_err());
    assert!(
        msg.contains(&format!("attachment at byte {}", idx[1].offset)),
        "{msg}"
    );
    assert!(msg.contains("--recover"), "{msg}");
    let out = dir.join("bad.recovered.mcap");
    let r = record::recover(&bad, &out).unwrap();
    assert_eq!((r.attachments_kept, r.attachments_dropped), (2, 1), "{r:?}");
    assert_eq!(r.messages_kept, 300);
    assert_eq!(r.dropped.len(), 1, "{r:?}");
    assert_eq!(r.dropped[0].offset, idx[1].offset);
    assert_eq!(r.dropped[0].bytes, idx[1].length);
    assert!(
        r.dropped[0].reason.starts_with("corrupt attachment"),
        "{r:?}"
    );
    // The survivors, read back by the `mcap` crate through the new summary index.
    let out_bytes = std::fs::read(&out).unwrap();
    let s = mcap::Summary::read(&out_bytes).unwrap().expect("a summary");
    let kept: Vec<(String, Vec<u8>, u64)> = s
        .attachment_indexes
        .iter()
        .map(|i| {
            let a = mcap::read::attachment(&out_bytes, i).unwrap();
            (a.name, a.data.into_owned(), a.log_time)
        })
        .collect();
    assert_eq!(
        kept,
        [
            ("a0.bin".to_string(), bodies[0].clone(), 990_000_000),
            ("a2.bin".to_string(), bodies[2].clone(), 2_990_000_000),
        ]
    );
    assert_eq!(record::info(&out).unwrap().attachments.len(), 2);
    // A complete file keeps all of them.
    let r = record::recover(&good, dir.join("same.mcap")).unwrap();
    assert_eq!((r.attachments_kept, r.attachments_dropped), (3, 0));
}

#[test]
fn not_mcap_files_are_one_line_errors() {
    let dir = record_scratch("notmcap");
    for (name, content) in [
        ("text.mcap", b"time,flexion\n0,0.1\n".to_vec()),
        ("empty.mcap", vec![]),
        ("binary.mcap", vec![0u8, 1, 2, 3, 4, 5, 6, 7, 8, 9]),
    ] {
        let p = dir.join(name);
        std::fs::write(&p, &content).unwrap();
        let msg = bad_message(record::info(&p).unwrap_err());
        assert!(msg.starts_with("not an MCAP file"), "{name}: {msg}");
        assert!(!msg.contains('\n'));
        assert!(record::recover(&p, dir.join("x.mcap")).is_err());
        assert!(record::Reader::open(&p).is_err());
    }
}

#[test]
fn info_command() {
    let dir = record_scratch("cli");
    let good = dir.join("good.mcap");
    let n = record_flexion(&good, 3);
    let g = good.to_str().unwrap();
    let (code, out, _) = knee_sim_status(&["info", g]);
    assert_eq!(code, 0);
    assert!(out.contains("/knee/flexion_angle"), "{out}");
    assert!(out.contains(&format!("Messages:          {n}")), "{out}");
    let (code, out, _) = knee_sim_status(&["info", g, "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["message_count"], n);
    assert_eq!(v["topics"][0]["type"], "std_msgs/msg/Float64");
    assert_eq!(v["topics"][0]["serialization_format"], "cdr");
    assert!((v["topics"][0]["rate_hz"].as_f64().unwrap() - 100.0).abs() < 1e-9);
    assert_eq!(v["attachments"], serde_json::json!([]));

    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let c = cut.to_str().unwrap();
    let (code, _, err) = knee_sim_status(&["info", c]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("--recover"), "{err}");
    let fixed = dir.join("fixed.mcap");
    let (code, out, err) =
        knee_sim_status(&["info", "--recover", c, "--out", fixed.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("kept") && out.contains("dropped"), "{out}");
    let (code, _, _) = knee_sim_status(&["info", fixed.to_str().unwrap()]);
    assert_eq!(code, 0);
    // an existing --out is kept unless --force
    let before = std::fs::read(&fixed).unwrap();
    let (code, _, err) =
        knee_sim_status(&["info", "--recover", c, "--out", fixed.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("exists") && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read(&fixed).unwrap(), before);
    let (code, _, err) = knee_sim_status(&[
        "info",
        "--recover",
        c,
        "--out",
        fixed.to_str().unwrap(),
        "--force",
    ]);
    assert_eq!(code, 0, "{err}");
    // --out never names the damaged input, under any name: ./, absolute, symbolic and
    // hard links (even with --force); the input is left as it was
    let cut_bytes = std::fs::read(&cut).unwrap();
    let sym = dir.join("sym.mcap");
    let hard = dir.join("hard.mcap");
    std::os::unix::fs::symlink(&cut, &sym).unwrap();
    std::fs::hard_link(&cut, &hard).unwrap();
    let dotted = dir.join(".").join("cut.mcap");
    let absolute = std::fs::canonicalize(&cut).unwrap();
    for alias in [&sym, &hard, &dotted, &absolute] {
        let (code, _, err) = knee_sim_status(&[
            "info",
            "--recover",
            c,
            "--out",
            alias.to_str().unwrap(),
            "--force",
        ]);
        assert_eq!(code, 2, "{alias:?}: {err}");
        assert!(err.contains("is the damaged input"), "{err}");
        assert_eq!(std::fs::read(&cut).unwrap(), cut_bytes, "{alias:?}");
    }
    // and the library refuses it too
    assert!(record::recover(&cut, &hard).is_err());
    assert_eq!(std::fs::read(&cut).unwrap(), cut_bytes);

    let text = dir.join("gait.csv");
    std::fs::write(&text, "time,flexion\n").unwrap();
    let (code, _, err) = knee_sim_status(&["info", text.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("not an MCAP file"), "{err}");
    let (code, _, err) = knee_sim_status(&["info", dir.join("missing.mcap").to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
}

/// The child of `kill_9_loses_at_most_the_open_chunk`: records, says so, and waits to
/// be killed. Does nothing in a normal test run.
#[test]
#[ignore = "run by kill_9_loses_at_most_the_open_chunk"]
fn crash_child() {
    let Some(path) = std::env::var_os("KNEE_SIM_CRASH_CHILD") else {
        return;
    };
    let rec = Recorder::create(&path, RecordOptions::default()).unwrap();
    let ch = rec
        .channel::<Float64>("/knee/flexion_angle", Qos::ros_default())
        .unwrap();
    // 3.5 s of log time at 100 Hz: chunks close at 1, 2 and 3 s; [3, 3.5) stays open.
    for i in 0..350u64 {
        rec.write(&ch, i * 10_000_000, &Float64 { data: i as f64 })
            .unwrap();
    }
    println!("written");
    std::thread::sleep(Duration::from_secs(60));
}

#[test]
fn kill_9_loses_at_most_the_open_chunk() {
    let dir = record_scratch("kill9");
    let file = dir.join("killed.mcap");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "crash_child",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("KNEE_SIM_CRASH_CHILD", &file)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    assert!(lines.any(|l| l.unwrap().contains("written")));
    // Let the writer thread drain its queue: wait until the file stops growing. (Should
    // the 1 s idle flush come first, the open chunk is on disk too: still within the
    // bounds checked below.)
    let size = || std::fs::metadata(&file).map(|m| m.len()).unwrap_or(0);
    let mut last = (0, 0);
    for _ in 0..50 {
        std::thread::sleep(Duration::from_millis(100));
        let now = size();
        last = if now == last.0 {
            (now, last.1 + 1)
        } else {
            (now, 0)
        };
        if last.1 >= 2 && now > 0 {
            break;
        }
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();

    let msg = bad_message(record::info(&file).unwrap_err());
    assert!(msg.contains("--recover"), "{msg}");
    let out = dir.join("killed.recovered.mcap");
    let report = record::recover(&file, &out).unwrap();
    let vals = data_values(&out);
    // Everything before the last chunk boundary (t < 3 s) survives, in order; at most
    // the open chunk's 0.5 s is lost.
    assert!(
        vals.len() >= 300 && vals.len() <= 350,
        "{} kept; {report:?}",
        vals.len()
    );
    assert!(vals.iter().enumerate().all(|(i, v)| *v == i as f64));
}

#[test]
fn recorder_is_shareable_across_threads() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Recorder>();
    assert_send_sync::<record::Channel<PoseStamped>>();
    let dir = record_scratch("threads");
    let file = dir.join("threads.mcap");
    let rec = Recorder::create(&file, RecordOptions::default()).unwrap();
    std::thread::scope(|s| {
        for k in 0..4u64 {
            let rec = &rec;
            s.spawn(move || {
                let ch = rec
                    .channel::<Float64>(&format!("/t{k}"), Qos::ros_default())
                    .unwrap();
                for i in 0..250u64 {
                    rec.write(&ch, i * 1000 + k, &Float64 { data: i as f64 })
                        .unwrap();
                }
            });
        }
    });
    let stats = rec.close().unwrap();
    assert_eq!(stats.messages + stats.dropped, 1000);
    assert_eq!(record::info(&file).unwrap().message_count, stats.messages);
}

/// Files as other writers make them (rosbag2's defaults: uncompressed chunks without
/// CRCs; lz4; no chunks at all) read back through the same reader.
#[test]
fn reads_files_of_other_writer_settings() {
    use knee_io::msgs::RosMessage;
    let dir = record_scratch("others");
    for (name, opts) in [
        (
            "rosbag2_default.mcap",
            mcap::WriteOptions::new()
                .compression(None)
                .calculate_chunk_crcs(false),
        ),
        (
            "lz4.mcap",
            mcap::WriteOptions::new().compression(Some(mcap::Compression::Lz4)),
        ),
        (
            "unchunked.mcap",
            mcap::WriteOptions::new().use_chunks(false),
        ),
    ] {
        let path = dir.join(name);
        let mut w = opts
            .profile("ros2")
            .create(std::io::BufWriter::new(
                std::fs::File::create(&path).unwrap(),
            ))
            .unwrap();
        let sid = w
            .add_schema(
                &Float64::type_name(),
                "ros2msg",
                Float64::full_definition().as_bytes(),
            )
            .unwrap();
        let cid = w
            .add_channel(sid, "/knee/flexion_angle", "cdr", &Default::default())
            .unwrap();
        for i in 0..50u32 {
            let data = knee_io::msgs::to_cdr(&Float64 { data: i as f64 }).unwrap();
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: cid,
                    sequence: 0,
                    log_time: i as u64 * 1000,
                    publish_time: i as u64 * 1000,
                },
                &data,
            )
            .unwrap();
        }
        w.finish().unwrap();
        drop(w);
        assert_eq!(
            data_values(&path),
            (0..50).map(f64::from).collect::<Vec<_>>(),
            "{name}"
        );
        let info = record::info(&path).unwrap();
        assert_eq!(info.message_count, 50, "{name}");
        let r = record::recover(&path, dir.join(format!("re_{name}"))).unwrap();
        assert_eq!(r.messages_kept, 50, "{name}");
        assert!(r.dropped.is_empty(), "{name}");
    }
}
