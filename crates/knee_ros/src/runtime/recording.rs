//! The recording of a run (`node --record`), shared by the threads that write to it
//! (publishing, input subscriptions, gait feeder).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use knee_io::msgs::RosMessage;
use knee_io::qos::Qos;
use knee_io::record::{Channel, Recorder};
use ros2_client::log::LogLevel;

use super::log::Logger;
use super::NodeError;

/// Writing never blocks: a full queue drops the message (counted by the [`Recorder`],
/// warned about at most once a second); a failed writer (disk full, ...) is reported
/// once and recording stops.
pub(crate) struct Recording {
    pub rec: Recorder,
    pub log: Arc<Logger>,
    pub failed: AtomicBool,
}

impl Recording {
    /// The channel of a topic under its resolved `name` and the QoS the node offers.
    pub fn channel<M: RosMessage>(&self, name: &str, qos: Qos) -> Result<Channel<M>, NodeError> {
        Ok(self.rec.channel::<M>(name, qos)?)
    }

    /// Record `msg` with receive (log) time `log_ns` and publish time `publish_ns`.
    pub fn write<M: RosMessage>(&self, ch: &Channel<M>, log_ns: i64, publish_ns: i64, msg: &M) {
        if self.failed.load(Ordering::Relaxed) {
            return;
        }
        let (log_ns, publish_ns) = (log_ns.max(0) as u64, publish_ns.max(0) as u64);
        match self
            .rec
            .write_with_publish_time(ch, log_ns, publish_ns, msg)
        {
            Ok(true) => {}
            Ok(false) => {
                let dropped = self.rec.dropped();
                self.log.limited(
                    LogLevel::Warn,
                    "recording-queue",
                    &format!(
                        "recording queue full: {} message not recorded ({dropped} dropped so far)",
                        ch.topic()
                    ),
                );
            }
            Err(e) => {
                if !self.failed.swap(true, Ordering::Relaxed) {
                    self.log.error(&format!("recording stopped: {e}"));
                }
            }
        }
    }

    /// Close the file and log what it holds, with the drops per topic. A recording
    /// that dropped messages is an error (the node's exit status says so), after the
    /// file is complete with everything that reached it.
    pub fn close(self) -> Result<(), NodeError> {
        let stats = self.rec.close()?;
        if stats.dropped > 0 {
            self.log.warn(&stats.to_string());
            return Err(NodeError::Lib(knee_io::Error::Record {
                path: stats
                    .bag_dir
                    .as_ref()
                    .unwrap_or(&stats.file)
                    .display()
                    .to_string(),
                message: format!(
                    "incomplete: {} of {} messages were dropped because the writer's queue \
                     (record.queue_capacity) was full; the file holds the rest; raise \
                     record.queue_capacity or record fewer topics",
                    stats.dropped,
                    stats.messages + stats.dropped
                ),
            }));
        }
        self.log.info(&stats.to_string());
        Ok(())
    }
}
