//! Size limits on input files, checked while reading: a file is read up to its limit and
//! refused beyond it, so that `/dev/zero`, a wrong path or a runaway generator cannot
//! exhaust memory. The limits are far above any real input of each kind.

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};

/// One kind of input and its limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limit {
    /// What the file is, for the message ("a params file").
    pub what: &'static str,
    /// Largest accepted size [bytes].
    pub bytes: u64,
    /// What to do instead, for the message.
    pub hint: &'static str,
}

/// ROS 2 params YAML, study specs, strand tables: 4 MiB (a full parameter tree is
/// about 10 kB).
pub const PARAMS: Limit = Limit {
    what: "a parameter or study file",
    bytes: 4 << 20,
    hint: "is it the right file?",
};

/// STL meshes: 512 MiB (a binary STL of about 10 million facets; the GC6 contact
/// meshes are 1–9 MB).
pub const STL: Limit = Limit {
    what: "an STL mesh",
    bytes: 512 << 20,
    hint: "decimate the mesh (contact needs about 0.2 mm facets, a few hundred thousand)",
};

/// Gait CSV and OpenSim .sto/.mot tables: 256 MiB (100 Hz for ten hours is about 30 MB).
pub const GAIT_TABLE: Limit = Limit {
    what: "a gait table",
    bytes: 256 << 20,
    hint: "is the time column in seconds? (SI; ms or µs stamps make huge files)",
};

/// One MCAP record (a chunk, an attachment), and a chunk's uncompressed records: 256 MiB
/// (knee_sim writes chunks of about 1 MiB, rosbag2 of 4 MiB).
pub const MCAP_RECORD: Limit = Limit {
    what: "one MCAP record",
    bytes: 256 << 20,
    hint: "the length field is probably damaged; `knee_sim info --recover` skips it",
};

/// `1 MiB`, `512 MiB`, `3.2 GiB`.
pub fn human(bytes: u64) -> String {
    const UNITS: [&str; 4] = ["B", "KiB", "MiB", "GiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if v.fract() == 0.0 {
        format!("{v:.0} {}", UNITS[u])
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

impl Limit {
    /// The error for `path` being over this limit.
    pub fn error(&self, path: &Path) -> Error {
        Error::TooLarge {
            path: path.to_path_buf(),
            what: self.what.into(),
            limit: self.bytes,
            limit_human: human(self.bytes),
            hint: self.hint.into(),
        }
    }

    /// Read all of `path`, refusing it once more than the limit has been read (files
    /// whose size the file system does not report, such as devices and pipes, too).
    pub fn read(&self, path: &Path) -> Result<Vec<u8>> {
        let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        if f.metadata()
            .is_ok_and(|m| m.is_file() && m.len() > self.bytes)
        {
            return Err(self.error(path));
        }
        let mut buf = Vec::new();
        f.take(self.bytes + 1)
            .read_to_end(&mut buf)
            .map_err(|e| Error::io(path, e))?;
        if buf.len() as u64 > self.bytes {
            return Err(self.error(path));
        }
        Ok(buf)
    }

    /// [`Limit::read`] as UTF-8 text (an I/O error of kind `InvalidData` otherwise, as
    /// `std::fs::read_to_string` gives).
    pub fn read_text(&self, path: &Path) -> Result<String> {
        String::from_utf8(self.read(path)?).map_err(|_| {
            Error::io(
                path,
                std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    "stream did not contain valid UTF-8",
                ),
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_endless_device_is_refused_at_the_limit() {
        let small = Limit {
            what: "a test file",
            bytes: 1000,
            hint: "hint",
        };
        let e = small.read(Path::new("/dev/zero")).unwrap_err();
        assert!(e.is_user_error());
        let m = e.to_string();
        assert!(
            m.contains("larger than 1000 bytes") && m.contains("a test file"),
            "{m}"
        );
        assert_eq!(human(4 << 20), "4 MiB");
        assert_eq!(human(1536), "1.5 KiB");
    }

    #[test]
    fn a_file_at_the_limit_is_read_and_one_byte_more_is_not() {
        let dir = std::env::temp_dir().join(format!("knee_limits_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let l = Limit {
            what: "a test file",
            bytes: 64,
            hint: "",
        };
        let at = dir.join("at");
        std::fs::write(&at, [b'a'; 64]).unwrap();
        assert_eq!(l.read_text(&at).unwrap().len(), 64);
        let over = dir.join("over");
        std::fs::write(&over, [b'a'; 65]).unwrap();
        assert!(matches!(
            l.read(&over),
            Err(Error::TooLarge { limit: 64, .. })
        ));
        std::fs::remove_dir_all(&dir).ok();
    }
}
