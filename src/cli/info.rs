//! `knee_sim info`. Stub.

use clap::Args;

use super::ParamArgs;

/// Arguments of `knee_sim info`.
#[derive(Debug, Clone, Args)]
#[command(after_help = "Example:\n  knee_sim info --help")]
pub struct InfoArgs {
    #[command(flatten)]
    pub params: ParamArgs,
}

impl InfoArgs {
    pub fn run(self) -> anyhow::Result<()> {
        let _ = self.params.load()?;
        anyhow::bail!("`knee_sim info` is not in this build yet")
    }
}
