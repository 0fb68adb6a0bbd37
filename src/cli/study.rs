//! `knee_sim study STUDY.yaml --out DIR`: one of the paper's studies as a sweep of
//! simulations, in parallel, with a Markdown report, CSV tables and PNG figures.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use knee_io::params::ros;
use knee_study::{self, CaseRunner, RunOptions, Study};

use super::{ParamArgs, UsageError};

const AFTER_HELP: &str = "\
A study file names the cases (each a name and parameter overrides, or a sweep: the
cartesian product of lists), the cycles per case (a number, or until the femur
trajectory is steady), and the tables and figures to make. Studies of the paper ship in
params/studies/: friction_models (Table 5, Figures 4-6), coulomb_mu (Table 6, Figures
8-9), stribeck (Table 7, Figures 8, 10), mesh (Table 3), vibration (Figure 7).

Cases run in parallel, one simulation per thread (--jobs, default: the cores); a case that
fails is reported and the others go on. --params-file / -p apply to every case, after the
study's base and overrides and before each case's own parameters.

DIR gets report.md (tables in the paper's layout, figures embedded), one CSV per table,
one PNG per figure, summary.json, and cases/ with per-node wear and trajectories.

Examples:
  knee_sim study params/studies/coulomb_mu.yaml --out out/coulomb
  knee_sim study params/studies/mesh.yaml --out out/mesh --jobs 2
  knee_sim study params/studies/stribeck.yaml --out out/s --dry-run
  knee_sim study params/studies/friction_models.yaml --out out/fm -p contact.mesh_size:=0.0006";

/// Arguments of `knee_sim study`.
#[derive(Debug, Clone, Args)]
#[command(after_help = AFTER_HELP)]
pub struct StudyArgs {
    /// The study file (YAML).
    #[arg(value_name = "STUDY.yaml")]
    pub study: PathBuf,
    /// Output folder (created; existing files of the same names are replaced).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Cases at once (one simulation per thread). Default: the available cores.
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Check the study file and list its cases with their parameters; run nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// No progress bar or per-case lines on stderr.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub params: ParamArgs,
}

/// The simulation behind each case.
fn case_runner() -> anyhow::Result<Box<dyn CaseRunner>> {
    Ok(Box::new(knee_study::sim_case::SimCaseRunner))
}

impl StudyArgs {
    pub fn run(self) -> anyhow::Result<()> {
        if self.jobs == Some(0) {
            return Err(UsageError("--jobs: must be at least 1".into()).into());
        }
        if !self.study.is_file() {
            return Err(UsageError(format!("{}: no such study file", self.study.display())).into());
        }
        let mut extra = Vec::new();
        for f in &self.params.params_file {
            let text = ros::read_param_text(f)?;
            extra.extend(ros::entries_from_yaml(&text, f, ros::NODE_NAME)?);
        }
        for o in &self.params.param {
            extra.push(ros::entry_from_override(o)?);
        }
        let s = Study::load_with(&self.study, extra)?;
        if self.dry_run {
            println!(
                "{}: {} cases, {} tables, {} figures",
                s.title,
                s.cases.len(),
                s.tables.len(),
                s.figures.len()
            );
            for c in &s.cases {
                let o: Vec<String> = c
                    .overrides
                    .iter()
                    .map(|(k, v)| format!("{k}={}", knee_study::spec::value_text(v)))
                    .collect();
                println!("  {}: {}", c.name, o.join(", "));
            }
            return Ok(());
        }
        let runner = case_runner()?;
        let opts = RunOptions {
            jobs: self.jobs.unwrap_or(RunOptions::default().jobs),
            progress: !self.quiet,
        };
        let (run, files) = knee_study::run_study(&s, runner.as_ref(), &self.out, &opts)
            .with_context(|| format!("writing the report into {}", self.out.display()))?;
        for e in &files.figure_errors {
            eprintln!("warning: figure {e}");
        }
        println!(
            "{} cases ({} failed) in {:.1} s; wrote {}",
            run.results.len(),
            run.failures(),
            run.wall_time_s,
            files.report.display()
        );
        if run.failures() == run.results.len() {
            anyhow::bail!("every case failed; see {}", files.report.display());
        }
        Ok(())
    }
}
