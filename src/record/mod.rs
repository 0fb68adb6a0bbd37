//! MCAP recording as rosbag2 writes it (profile `ros2`, `ros2msg` schemas, `cdr`).
//! Stub: filled in by the recording work.
