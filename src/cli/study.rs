//! `knee_sim study STUDY.yaml --out DIR`: one of the paper's studies as a sweep of
//! simulations, in parallel, with a Markdown report, CSV tables and PNG figures.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;
use clap::Args;
use knee_io::params::ros;
use knee_study::store::Store;
use knee_study::{self, slurm, CaseResult, CaseRunner, RunOptions, Study, StudyRun};

use super::{ParamArgs, UsageError};

const AFTER_HELP: &str = "\
A study file names the cases (each a name and parameter overrides, or a sweep: the
cartesian product of lists), the cycles per case (a number, or until the femur
trajectory is steady), and the tables and figures to make. Studies of the paper ship in
params/studies/: friction_models (Table 5, Figures 4-6), coulomb_mu (Table 6, Figures
8-9), stribeck (Table 7, Figures 8, 10), mesh (Table 3), vibration (Figure 7), and
iso14243 and uncertainty beyond the paper.

Cases run in parallel, one simulation per thread (--jobs, default: the cores); when fewer
cases than jobs are left, the running ones take the free cores as second threads
(bit-identical results). A case that fails is reported and the others go on. --params-file / -p apply to every case, after the
study's base and overrides and before each case's own parameters.

A case entry can also `sample:` N cases: parameters drawn from uniform, normal or
log-normal distributions (Latin hypercube or random, a fixed seed); the tables
`uncertainty` and `sensitivity` and the figures `distributions`, `sensitivity` and
`scatter` give each output's percentiles and its standardised regression coefficients on
the parameters (params/studies/uncertainty.yaml).

Resuming: every case's result is written to DIR/results/ the moment it finishes. Run the
same command again after a stop (Ctrl-C, kill, a crash, a Slurm cancel or time limit) and
the finished cases are skipped; only the others run. Failed cases count as finished
(--retry-failed runs them again). DIR/results/study.json records the study's identity
(every case's parameters and cycles, and the knee_sim version): results of another study
are never mixed in; such a DIR is refused unless --restart deletes its results.

Slurm: --slurm submits the cases still to run as one job array (sbatch --array; one case
per task, or --cases-per-task N; at most 1000 tasks by default), waits with a progress
line (cases done / failed, tasks running / pending) and writes the same report as a
local run. DIR must be on a filesystem every node mounts, and this knee_sim binary must
be at the same path on every node (the tasks run it). --slurm-arg passes an option to
sbatch (partition, time limit, account, CPUs). --no-wait submits and returns; --collect
writes the report from the results there so far. Run the --slurm command again to
submit the cases whose tasks were cancelled, failed or timed out.

DIR gets report.md (tables in the paper's layout, figures embedded), one CSV per table,
one PNG per figure, summary.json, and cases/ with per-node wear and trajectories.

Examples:
  knee_sim study params/studies/coulomb_mu.yaml --out out/coulomb
  knee_sim study params/studies/mesh.yaml --out out/mesh --jobs 2
  knee_sim study params/studies/stribeck.yaml --out out/s --dry-run
  knee_sim study params/studies/friction_models.yaml --out out/fm -p contact.mesh_size:=0.0006
  knee_sim study params/studies/uncertainty.yaml --out /shared/unc --slurm
  knee_sim study params/studies/uncertainty.yaml --out /shared/unc --collect";

/// Arguments of `knee_sim study`.
#[derive(Debug, Clone, Args)]
#[command(after_help = AFTER_HELP)]
pub struct StudyArgs {
    /// The study file (YAML).
    #[arg(value_name = "STUDY.yaml")]
    pub study: PathBuf,
    /// Output folder (created; existing files of the same names are replaced; finished
    /// cases of the same study there are kept and skipped).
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
    /// Delete the results already in DIR (of this or another study) and run every case.
    #[arg(long)]
    pub restart: bool,
    /// Run the failed cases again (by default a failed case is finished: its error is
    /// reported and it is skipped on a rerun).
    #[arg(long)]
    pub retry_failed: bool,
    /// Run the cases as a Slurm job array (sbatch) and wait for them.
    #[arg(long, conflicts_with = "dry_run")]
    pub slurm: bool,
    /// An option for sbatch, repeatable: --slurm-arg=--partition=short
    /// --slurm-arg=--time=02:00:00 --slurm-arg=--cpus-per-task=1.
    #[arg(
        long = "slurm-arg",
        value_name = "ARG",
        allow_hyphen_values = true,
        requires = "slurm"
    )]
    pub slurm_arg: Vec<String>,
    /// Cases per array task, run one after another. Default: 1, or as many as keep the
    /// array at 1000 tasks (Slurm's default MaxArraySize is 1001).
    #[arg(long, value_name = "N", requires = "slurm")]
    pub cases_per_task: Option<usize>,
    /// With --slurm: submit and return (collect later with --collect).
    #[arg(long, requires = "slurm")]
    pub no_wait: bool,
    /// Write the report from the results in DIR so far; run nothing.
    #[arg(long, conflicts_with_all = ["slurm", "dry_run", "restart"])]
    pub collect: bool,
    /// (Used by the tasks --slurm submits.) Run the cases of line
    /// $SLURM_ARRAY_TASK_ID of this task list into DIR/results.
    #[arg(long, value_name = "LIST", hide = true)]
    pub slurm_task: Option<PathBuf>,
    #[command(flatten)]
    pub params: ParamArgs,
}

/// How the cases stand, in one line.
fn tally_line(n: usize, t: &knee_study::store::Tally) -> String {
    format!(
        "{} of {n} cases done, {} failed, {} without a result",
        t.done.len(),
        t.failed.len(),
        n - t.finished()
    )
}

impl StudyArgs {
    pub fn run(self) -> anyhow::Result<()> {
        if self.jobs == Some(0) {
            return Err(UsageError("--jobs: must be at least 1".into()).into());
        }
        if self.cases_per_task == Some(0) {
            return Err(UsageError("--cases-per-task: must be at least 1".into()).into());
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
        if let Some(list) = &self.slurm_task {
            return self.run_task(&s, list);
        }
        if self.collect {
            let store = Store::open_existing(&self.out, &s)?;
            let t = store.tally();
            let run = knee_study::run_from(store.load(), 0, 0.0);
            let files = self.report(&s, &run)?;
            println!(
                "{}; wrote {}",
                tally_line(s.cases.len(), &t),
                files.display()
            );
            return Ok(());
        }
        let store = Store::open(&self.out, &s, self.restart)?;
        let mut known = store.load();
        if self.retry_failed {
            for k in known.iter_mut() {
                if k.as_ref().is_some_and(|r| r.outcome.is_err()) {
                    *k = None;
                }
            }
        }
        let todo: Vec<usize> = (0..s.cases.len()).filter(|&i| known[i].is_none()).collect();
        let have = s.cases.len() - todo.len();
        if have > 0 && !self.quiet {
            eprintln!(
                "{have} of {} cases have results in {} already (skipped); {} to run",
                s.cases.len(),
                store.dir().display(),
                todo.len()
            );
        }
        let run = if self.slurm {
            match self.run_slurm(&s, &store, &todo)? {
                Some(run) => run,
                None => return Ok(()),
            }
        } else {
            let runner = case_runner()?;
            let opts = RunOptions {
                jobs: self.jobs.unwrap_or(RunOptions::default().jobs),
                progress: !self.quiet,
            };
            knee_study::run_pending(&s, runner.as_ref(), &opts, known, &todo, Some(&store))
        };
        let report = self.report(&s, &run)?;
        let unfinished = run.unfinished();
        println!(
            "{} cases ({} failed{}) in {:.1} s; wrote {}",
            run.results.len(),
            run.failures() - unfinished,
            if unfinished > 0 {
                format!(", {unfinished} without a result")
            } else {
                String::new()
            },
            run.wall_time_s,
            report.display()
        );
        if unfinished > 0 {
            anyhow::bail!(
                "{unfinished} cases did not finish (their tasks were cancelled, failed or ran \
                 out of time: see {}); run the same command again to run them",
                self.out.join("slurm").display()
            );
        }
        if run.failures() == run.results.len() {
            anyhow::bail!("every case failed; see {}", report.display());
        }
        Ok(())
    }

    /// Write the report; the path of report.md.
    fn report(&self, s: &Study, run: &StudyRun) -> anyhow::Result<PathBuf> {
        let files = knee_study::write_report(s, run, &self.out)
            .with_context(|| format!("writing the report into {}", self.out.display()))?;
        for e in &files.figure_errors {
            eprintln!("warning: figure {e}");
        }
        Ok(files.report)
    }

    /// The command line of the array tasks: this binary, this study and these
    /// parameters, with absolute paths.
    fn worker_command(&self) -> anyhow::Result<Vec<String>> {
        let abs = |p: &Path| -> anyhow::Result<String> {
            Ok(std::path::absolute(p)
                .with_context(|| format!("{}: cannot make the path absolute", p.display()))?
                .to_string_lossy()
                .into_owned())
        };
        let exe = std::env::current_exe().context("finding this knee_sim binary")?;
        let mut cmd = vec![
            exe.to_string_lossy().into_owned(),
            "study".into(),
            abs(&self.study)?,
            "--out".into(),
            abs(&self.out)?,
            "--quiet".into(),
        ];
        for f in &self.params.params_file {
            cmd.push("--params-file".into());
            cmd.push(abs(f)?);
        }
        for p in &self.params.param {
            cmd.push("-p".into());
            cmd.push(p.clone());
        }
        if self.retry_failed {
            cmd.push("--retry-failed".into());
        }
        Ok(cmd)
    }

    /// Submit `todo` as a job array and wait (unless --no-wait: `None`).
    fn run_slurm(
        &self,
        s: &Study,
        store: &Store,
        todo: &[usize],
    ) -> anyhow::Result<Option<StudyRun>> {
        let n = s.cases.len();
        let t0 = std::time::Instant::now();
        if todo.is_empty() {
            return Ok(Some(knee_study::run_from(store.load(), 0, 0.0)));
        }
        let batches = slurm::tasks_for(todo, self.cases_per_task);
        let sub = slurm::submit(
            &self.out,
            &s.title,
            &batches,
            &self.worker_command()?,
            &self.slurm_arg,
        )?;
        eprintln!(
            "submitted Slurm job {}: {} cases in {} array tasks (logs: {})",
            sub.job_id,
            sub.cases,
            sub.tasks,
            self.out.join("slurm").display()
        );
        if self.no_wait {
            println!(
                "job {} submitted; when it has run: knee_sim study {} --out {} --collect",
                sub.job_id,
                self.study.display(),
                self.out.display()
            );
            return Ok(None);
        }
        let bar = if !self.quiet && std::io::stderr().is_terminal() {
            let b = indicatif::ProgressBar::new(n as u64);
            if let Ok(style) = indicatif::ProgressStyle::default_bar()
                .template("{elapsed_precise} [{bar:40}] {pos}/{len} {msg}")
            {
                b.set_style(style.progress_chars("=> "));
            }
            Some(b)
        } else {
            None
        };
        let mut last_line = String::new();
        let mut last_print = std::time::Instant::now();
        slurm::wait(&sub, store, Duration::from_millis(500), &mut |p| {
            let line = format!(
                "{}; {} running; tasks: {} running, {} pending",
                tally_line(n, &p.tally),
                p.tally.running.len(),
                p.tasks.1,
                p.tasks.0 + p.tasks.2
            );
            if let Some(b) = &bar {
                b.set_position(p.tally.finished() as u64);
                b.set_message(line);
            } else if !self.quiet
                && line != last_line
                && (last_print.elapsed() >= Duration::from_secs(10) || last_line.is_empty())
            {
                eprintln!("{line}");
                last_line = line;
                last_print = std::time::Instant::now();
            }
        })?;
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        let mut run = knee_study::run_from(store.load(), sub.tasks, t0.elapsed().as_secs_f64());
        run.slurm_job = Some(sub.job_id.clone());
        Ok(Some(run))
    }

    /// One array task: its cases from the list, results into DIR/results.
    fn run_task(&self, s: &Study, list: &Path) -> anyhow::Result<()> {
        let store = Store::open_existing(&self.out, s)?;
        let task = slurm::array_task_id()?;
        let cases = slurm::task_cases(list, task, s.cases.len())?;
        let mut known: Vec<Option<CaseResult>> = vec![None; s.cases.len()];
        let mut todo = Vec::new();
        for i in cases {
            match store.read(i) {
                Some(r) if r.outcome.is_ok() || !self.retry_failed => known[i] = Some(r),
                _ => todo.push(i),
            }
        }
        let jobs = std::env::var("SLURM_CPUS_PER_TASK")
            .ok()
            .and_then(|v| v.trim().parse::<usize>().ok())
            .unwrap_or(1);
        let runner = case_runner()?;
        let opts = RunOptions {
            jobs: self.jobs.unwrap_or(jobs),
            progress: true,
        };
        eprintln!(
            "task {task}: {} cases to run: {}",
            todo.len(),
            todo.iter()
                .map(|&i| s.cases[i].name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
        let run = knee_study::run_pending(s, runner.as_ref(), &opts, known, &todo, Some(&store));
        let failed = todo
            .iter()
            .filter(|&&i| run.results[i].outcome.is_err())
            .count();
        eprintln!(
            "task {task}: {} cases done, {failed} failed, in {:.1} s",
            todo.len() - failed,
            run.wall_time_s
        );
        Ok(())
    }
}

/// The simulation behind each case.
fn case_runner() -> anyhow::Result<Box<dyn CaseRunner>> {
    Ok(Box::new(knee_study::sim_case::SimCaseRunner::new()))
}
