//! `knee_sim geometry`. Stub.

use clap::Args;

use super::ParamArgs;

/// Arguments of `knee_sim geometry`.
#[derive(Debug, Clone, Args)]
#[command(after_help = "Example:\n  knee_sim geometry --help")]
pub struct GeometryArgs {
    #[command(flatten)]
    pub params: ParamArgs,
}

impl GeometryArgs {
    pub fn run(self) -> anyhow::Result<()> {
        let _ = self.params.load()?;
        anyhow::bail!("`knee_sim geometry` is not in this build yet")
    }
}
