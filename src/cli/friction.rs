//! `knee_sim friction`. Stub.

use clap::Args;

use super::ParamArgs;

/// Arguments of `knee_sim friction`.
#[derive(Debug, Clone, Args)]
#[command(after_help = "Example:\n  knee_sim friction --help")]
pub struct FrictionArgs {
    #[command(flatten)]
    pub params: ParamArgs,
}

impl FrictionArgs {
    pub fn run(self) -> anyhow::Result<()> {
        let _ = self.params.load()?;
        anyhow::bail!("`knee_sim friction` is not in this build yet")
    }
}
