//! The node's logger: stderr (`[LEVEL] [t] [node]: message`, as rclcpp prints) and
//! `/rosout`, with a rate limit per key for messages that could repeat at input rate.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use ros2_client::log::LogLevel;
use ros2_client::rosout::RosoutRaw;
use ros2_client::NodeLoggingHandle;

use crate::clock::{self, NodeClock};

/// Logs to stderr and `/rosout`.
pub(crate) struct Logger {
    pub handle: Option<NodeLoggingHandle>,
    pub name: String,
    pub clock: Arc<NodeClock>,
    pub stdout: bool,
    pub min: u8,
    pub limited: Mutex<HashMap<String, (Instant, u64)>>,
}

/// The module of a source file, as `/rosout`'s `function` field of a record logged there
/// (`crates/knee_ros/src/runtime/inputs.rs` → `knee_ros::runtime::inputs`): Rust gives a
/// caller's file and line ([`std::panic::Location`]) but not its function's name.
fn module_of(file: &str) -> String {
    let path = file.trim_end_matches(".rs").replace('\\', "/");
    let mut parts: Vec<&str> = path.split('/').filter(|p| !p.is_empty()).collect();
    if let Some(i) = parts.iter().rposition(|p| *p == "src") {
        let krate = if i > 0 { parts[i - 1] } else { "knee_sim" };
        let mut m = vec![krate];
        m.extend(parts.drain(i + 1..).filter(|p| *p != "mod" && *p != "lib"));
        return m.join("::");
    }
    path
}

impl Logger {
    /// Log `msg` at `level`; `/rosout` gets the file and line of the caller.
    #[track_caller]
    pub fn log(&self, level: LogLevel, msg: &str) {
        let at = std::panic::Location::caller();
        if (level as u8) < self.min {
            return;
        }
        let ns = self.clock.now_ns().unwrap_or_else(clock::wall_now_ns);
        if self.stdout {
            let tag = match level {
                LogLevel::Fatal => "FATAL",
                LogLevel::Error => "ERROR",
                LogLevel::Warn => "WARN",
                LogLevel::Info => "INFO",
                LogLevel::Debug => "DEBUG",
            };
            eprintln!("[{tag}] [{:.6}] [{}]: {msg}", ns as f64 * 1e-9, self.name);
        }
        if let Some(h) = &self.handle {
            h.rosout_raw(
                ros2_client::builtin_interfaces::Time::from_nanos(ns),
                level,
                &self.name,
                msg,
                at.file(),
                &module_of(at.file()),
                at.line(),
            );
        }
    }
    #[track_caller]
    pub fn info(&self, msg: &str) {
        self.log(LogLevel::Info, msg)
    }
    #[track_caller]
    pub fn warn(&self, msg: &str) {
        self.log(LogLevel::Warn, msg)
    }
    #[track_caller]
    pub fn error(&self, msg: &str) {
        self.log(LogLevel::Error, msg)
    }
    /// At most once a second per key; says how many were suppressed.
    #[track_caller]
    pub fn limited(&self, level: LogLevel, key: &str, msg: &str) {
        let mut map = self.limited.lock().unwrap_or_else(|e| e.into_inner());
        let now = Instant::now();
        let e = map
            .entry(key.to_string())
            .or_insert((now - Duration::from_secs(10), 0));
        if now.duration_since(e.0) >= Duration::from_secs(1) {
            let extra = if e.1 > 0 {
                format!(" ({} more like this in the last second)", e.1)
            } else {
                String::new()
            };
            *e = (now, 0);
            drop(map);
            self.log(level, &format!("{msg}{extra}"));
        } else {
            e.1 += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::module_of;

    #[test]
    fn a_source_file_names_its_module() {
        assert_eq!(
            module_of("crates/knee_ros/src/runtime/inputs.rs"),
            "knee_ros::runtime::inputs"
        );
        assert_eq!(
            module_of("crates/knee_ros/src/runtime/mod.rs"),
            "knee_ros::runtime"
        );
        assert_eq!(module_of("src/main.rs"), "knee_sim::main");
        assert_eq!(module_of("elsewhere.rs"), "elsewhere");
    }
}
