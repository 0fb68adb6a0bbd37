//! Inputs for `node --gait FILE`: the flexion and load samples of a gait bag (MCAP) or
//! gait CSV, fed into the node at their recorded timing so that it runs with no other
//! ROS software. Kept small and separate so it can be swapped for the gait module's
//! reader.
//!
//! * Bag: `std_msgs/msg/Float64` flexion [rad] and `geometry_msgs/msg/WrenchStamped`
//!   load [N, N·m, frame `tibia`] on the node's input topics (or, when those topics are
//!   absent, on the bag's only topic of each type). Times are the recorded log times.
//! * CSV (INTERFACE.md): header row, columns `time` [s], `flexion` [rad],
//!   `fx fy fz` [N], `mx my mz` [N·m].
//!
//! Times are made relative to the first sample. The gait repeats with the period
//! `last − first + median sample interval`.

use std::path::Path;

use nalgebra::Vector3;

use super::bag::read_bag;
use crate::error::{Error, Result};
use crate::msgs::geometry_msgs::WrenchStamped;
use crate::msgs::std_msgs::Float64;
use crate::msgs::{from_cdr, RosMessage};

/// Gait samples, times relative to the first sample [s].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GaitFeed {
    /// `(t [s], flexion [rad])`.
    pub flexion: Vec<(f64, f64)>,
    /// `(t [s], force [N], moment [N·m])`, frame `tibia`.
    pub load: Vec<(f64, Vector3<f64>, Vector3<f64>)>,
    /// Repeat period [s].
    pub period: f64,
}

fn gait_err(path: &Path, row: usize, column: &str, message: impl Into<String>) -> Error {
    Error::Gait {
        path: path.display().to_string(),
        row,
        column: column.to_string(),
        message: message.into(),
    }
}

/// Read a gait bag or CSV (by extension `.csv`).
pub fn load_gait(path: &Path, flexion_topic: &str, load_topic: &str) -> Result<GaitFeed> {
    let mut feed = if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
    {
        load_csv(path)?
    } else {
        load_bag(path, flexion_topic, load_topic)?
    };
    finish(path, &mut feed)?;
    Ok(feed)
}

fn load_bag(path: &Path, flexion_topic: &str, load_topic: &str) -> Result<GaitFeed> {
    let msgs = read_bag(path)?;
    let pick = |wanted: &str, ty: &str| -> Option<String> {
        if msgs.iter().any(|m| m.topic == wanted && m.type_name == ty) {
            return Some(wanted.to_string());
        }
        let mut topics: Vec<&str> = msgs
            .iter()
            .filter(|m| m.type_name == ty)
            .map(|m| m.topic.as_str())
            .collect();
        topics.sort();
        topics.dedup();
        (topics.len() == 1).then(|| topics[0].to_string())
    };
    let ft = pick(flexion_topic, &Float64::type_name()).ok_or_else(|| {
        gait_err(
            path,
            0,
            flexion_topic,
            "no std_msgs/msg/Float64 flexion topic in the bag",
        )
    })?;
    let lt = pick(load_topic, &WrenchStamped::type_name()).ok_or_else(|| {
        gait_err(
            path,
            0,
            load_topic,
            "no geometry_msgs/msg/WrenchStamped load topic in the bag",
        )
    })?;
    let mut feed = GaitFeed::default();
    for (i, m) in msgs.iter().enumerate() {
        let t = m.log_time_ns as f64 * 1e-9;
        if m.topic == ft {
            let v: Float64 =
                from_cdr(&m.data).map_err(|e| gait_err(path, i + 1, &ft, format!("{e}")))?;
            feed.flexion.push((t, v.data));
        } else if m.topic == lt {
            let w: WrenchStamped =
                from_cdr(&m.data).map_err(|e| gait_err(path, i + 1, &lt, format!("{e}")))?;
            let f = w.wrench.force;
            let q = w.wrench.torque;
            feed.load
                .push((t, Vector3::new(f.x, f.y, f.z), Vector3::new(q.x, q.y, q.z)));
        }
    }
    Ok(feed)
}

fn load_csv(path: &Path) -> Result<GaitFeed> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .ok_or_else(|| gait_err(path, 1, "", "empty file"))?
        .split(',')
        .map(|s| s.trim().to_ascii_lowercase())
        .collect();
    let cols = ["time", "flexion", "fx", "fy", "fz", "mx", "my", "mz"];
    let idx: Vec<usize> = cols
        .iter()
        .map(|c| {
            header.iter().position(|h| h == c).ok_or_else(|| {
                gait_err(
                    path,
                    1,
                    c,
                    format!("missing column (header must name {})", cols.join(", ")),
                )
            })
        })
        .collect::<Result<_>>()?;
    let mut feed = GaitFeed::default();
    for (n, line) in lines.enumerate() {
        let row = n + 2;
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let mut v = [0.0; 8];
        for (k, &i) in idx.iter().enumerate() {
            let cell = cells
                .get(i)
                .ok_or_else(|| gait_err(path, row, cols[k], "missing value"))?;
            v[k] = cell
                .parse::<f64>()
                .map_err(|_| gait_err(path, row, cols[k], format!("`{cell}` is not a number")))?;
        }
        feed.flexion.push((v[0], v[1]));
        feed.load.push((
            v[0],
            Vector3::new(v[2], v[3], v[4]),
            Vector3::new(v[5], v[6], v[7]),
        ));
    }
    Ok(feed)
}

fn finish(path: &Path, feed: &mut GaitFeed) -> Result<()> {
    if feed.flexion.len() < 2 || feed.load.len() < 2 {
        return Err(gait_err(
            path,
            0,
            "",
            "needs at least two flexion and two load samples",
        ));
    }
    let t0 = feed.flexion[0].0.min(feed.load[0].0);
    for s in &mut feed.flexion {
        s.0 -= t0;
    }
    for s in &mut feed.load {
        s.0 -= t0;
    }
    let last = feed
        .flexion
        .last()
        .map(|s| s.0)
        .unwrap_or(0.0)
        .max(feed.load.last().map(|s| s.0).unwrap_or(0.0));
    let mut dts: Vec<f64> = feed.flexion.windows(2).map(|w| w[1].0 - w[0].0).collect();
    dts.sort_by(f64::total_cmp);
    let dt = dts[dts.len() / 2];
    if dt.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(gait_err(path, 0, "time", "times must increase"));
    }
    feed.period = last + dt;
    Ok(())
}
