//! `knee_sim info`: describe a recording like `ros2 bag info`, or recover a damaged one.

use std::path::PathBuf;

use clap::Args;

use super::UsageError;

/// Arguments of `knee_sim info`.
#[derive(Debug, Clone, Args)]
#[command(after_help = "\
Examples:
  knee_sim info run.mcap
  knee_sim info bags/walking/ --json
  knee_sim info --recover killed.mcap --out killed.recovered.mcap

Every chunk and attachment is read and checked; attachments (such as the per-cycle wear
data) are listed after the topics. A truncated file (a recorder that was killed), a
corrupted chunk or a file that is not MCAP is reported in one line (exit status 2);
--recover then rewrites every intact chunk and complete attachment into a valid file and
says what it dropped.")]
pub struct InfoArgs {
    /// The recording: an .mcap file or a rosbag2 folder (metadata.yaml + .mcap files).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Rewrite the readable part of a damaged FILE (an .mcap file) into --out.
    #[arg(long)]
    pub recover: bool,
    /// Output of --recover [default: FILE's name with .recovered.mcap]. Never FILE
    /// itself (under any name or link); an existing file only with --force.
    #[arg(long, value_name = "GOOD.mcap", requires = "recover")]
    pub out: Option<PathBuf>,
    /// Let --recover replace an existing --out file.
    #[arg(long, requires = "recover")]
    pub force: bool,
}

impl InfoArgs {
    pub fn run(self) -> anyhow::Result<()> {
        if !self.file.exists() {
            return Err(
                UsageError(format!("{}: no such file or folder", self.file.display())).into(),
            );
        }
        if self.recover {
            return self.run_recover();
        }
        let info = knee_io::record::info(&self.file)?;
        if self.json {
            println!("{}", serde_json::to_string_pretty(&info)?);
        } else {
            print!("{}", info.to_text());
        }
        Ok(())
    }

    fn run_recover(&self) -> anyhow::Result<()> {
        if self.file.is_dir() {
            return Err(UsageError(format!(
                "{}: --recover takes one .mcap file of the folder, not the folder",
                self.file.display()
            ))
            .into());
        }
        let out = self.out.clone().unwrap_or_else(|| {
            let stem = self
                .file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "recovered".into());
            self.file.with_file_name(format!("{stem}.recovered.mcap"))
        });
        if out == self.file || knee_io::record::same_file(&out, &self.file) {
            return Err(UsageError(format!(
                "--out {} is the damaged input {} itself; give another file",
                out.display(),
                self.file.display()
            ))
            .into());
        }
        if out.exists() && !self.force {
            return Err(UsageError(format!(
                "--out {} exists; pass --force to replace it",
                out.display()
            ))
            .into());
        }
        let report = knee_io::record::recover(&self.file, &out)?;
        if self.json {
            println!("{}", serde_json::to_string_pretty(&report)?);
        } else {
            println!("recovered {} -> {}", self.file.display(), out.display());
            for line in report.lines() {
                println!("  {line}");
            }
        }
        Ok(())
    }
}
