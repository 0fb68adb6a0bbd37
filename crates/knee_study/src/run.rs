//! Running a study's cases in parallel: one simulation per thread, on up to `jobs`
//! threads (std scoped threads pulling the next case from a shared counter), a progress
//! bar on a terminal, and a failing or panicking case recorded while the others go on.

use std::io::IsTerminal;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::case::{CaseOutput, CaseRunner};
use crate::spec::Study;

/// How a study runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunOptions {
    /// Cases at once (≥ 1). Default: the available cores.
    pub jobs: usize,
    /// Show a progress bar (only ever drawn when stderr is a terminal). Default true.
    pub progress: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            jobs: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
            progress: true,
        }
    }
}

/// The result of one case.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseResult {
    /// Index of the case in [`Study::cases`].
    pub index: usize,
    /// Its output, or why it failed (one line).
    pub outcome: std::result::Result<CaseOutput, String>,
    /// Wall time of the case [s].
    pub wall_time_s: f64,
}

impl CaseResult {
    /// The output when the case succeeded.
    pub fn output(&self) -> Option<&CaseOutput> {
        self.outcome.as_ref().ok()
    }
}

/// Every case's result, in the study's order.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRun {
    /// One per case, same order as [`Study::cases`].
    pub results: Vec<CaseResult>,
    /// Wall time of the whole run [s].
    pub wall_time_s: f64,
    /// Threads used (0: the results were collected, not run).
    pub jobs: usize,
    /// The Slurm job that ran the cases, when they ran as an array (`jobs` is then its
    /// number of tasks).
    pub slurm_job: Option<String>,
}

impl StudyRun {
    /// Failed cases (the unfinished ones among them).
    pub fn failures(&self) -> usize {
        self.results.iter().filter(|r| r.outcome.is_err()).count()
    }

    /// Cases without a result ([`CaseResult::unfinished`]).
    pub fn unfinished(&self) -> usize {
        self.results.iter().filter(|r| r.is_unfinished()).count()
    }

    /// Where and how the cases ran, as a sentence fragment for the report.
    pub fn execution(&self) -> String {
        match (&self.slurm_job, self.jobs) {
            (Some(job), tasks) => format!("as Slurm job {job} ({tasks} array tasks)"),
            (None, 0) => "collected from the stored results".into(),
            (None, 1) => "on 1 thread".into(),
            (None, n) => format!("on {n} threads"),
        }
    }
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".into()
    }
}

impl CaseResult {
    /// A case with no result: it did not run, or its run was stopped before it finished.
    pub fn unfinished(index: usize) -> CaseResult {
        CaseResult {
            index,
            outcome: Err(format!(
                "{UNFINISHED}: no result (its run was stopped, or its Slurm \
                task ended first); run the study again to run it"
            )),
            wall_time_s: 0.0,
        }
    }

    /// True for [`CaseResult::unfinished`].
    pub fn is_unfinished(&self) -> bool {
        matches!(&self.outcome, Err(e) if e.starts_with(UNFINISHED))
    }
}

/// How the error of an unfinished case starts.
pub const UNFINISHED: &str = "not finished";

/// Run every case of `study` with `runner`.
pub fn run_cases(study: &Study, runner: &dyn CaseRunner, opts: &RunOptions) -> StudyRun {
    let n = study.cases.len();
    let todo: Vec<usize> = (0..n).collect();
    run_pending(study, runner, opts, vec![None; n], &todo, None)
}

/// A run from results already at hand: `known` (one per case, in the study's order)
/// with the missing ones [`CaseResult::unfinished`].
pub fn run_from(known: Vec<Option<CaseResult>>, jobs: usize, wall_time_s: f64) -> StudyRun {
    StudyRun {
        results: known
            .into_iter()
            .enumerate()
            .map(|(i, r)| r.unwrap_or_else(|| CaseResult::unfinished(i)))
            .collect(),
        wall_time_s,
        jobs,
        slurm_job: None,
    }
}

/// Where a run puts each case as it starts and ends (the results folder,
/// [`crate::store::Store`]), so that a stopped run loses only the running cases.
pub trait ResultSink: Sync {
    /// Case `index` starts.
    fn started(&self, index: usize) -> knee_io::Result<()>;
    /// A case has ended.
    fn finished(&self, result: &CaseResult) -> knee_io::Result<()>;
}

/// Run the cases `todo` (indices into [`Study::cases`]) of `study` with `runner`; the
/// others keep their result from `known` (one entry per case, `None` = unfinished).
/// With a `store`, each case is reported to it when it starts and the moment it ends.
pub fn run_pending(
    study: &Study,
    runner: &dyn CaseRunner,
    opts: &RunOptions,
    known: Vec<Option<CaseResult>>,
    todo: &[usize],
    store: Option<&dyn ResultSink>,
) -> StudyRun {
    let n = study.cases.len();
    // nothing to run: 0 jobs, and the report says the results were collected
    let jobs = if todo.is_empty() {
        0
    } else {
        opts.jobs.clamp(1, todo.len())
    };
    let request = study.request();
    let t0 = Instant::now();
    let bar = if opts.progress && std::io::stderr().is_terminal() {
        let b = ProgressBar::with_draw_target(
            Some(1000 * todo.len() as u64),
            ProgressDrawTarget::stderr(),
        );
        if let Ok(style) = ProgressStyle::default_bar()
            .template("{elapsed_precise} [{bar:40}] {percent:>3}% (eta {eta}) {msg}")
        {
            b.set_style(style.progress_chars("=> "));
        }
        b
    } else {
        ProgressBar::hidden()
    };
    let fractions = Mutex::new(vec![0.0f64; n]);
    let running = Mutex::new(Vec::<usize>::new());
    let results: Mutex<Vec<Option<CaseResult>>> = Mutex::new(known);
    let next = AtomicUsize::new(0);
    let warned = Mutex::new(std::collections::HashSet::<String>::new());
    let lock = |m: &Mutex<Vec<f64>>| {
        let g = m.lock().unwrap_or_else(|p| p.into_inner());
        g.iter().sum::<f64>()
    };
    let set_message = |running: &Vec<usize>| {
        let names: Vec<&str> = running
            .iter()
            .map(|&i| study.cases[i].name.as_str())
            .collect();
        bar.set_message(names.join(", "));
    };
    // cores asked for but without a case (fewer cases than jobs), and the core of each
    // thread that finds no case left: the running cases take them as second threads
    let spare = knee_core::parallel::CoreBudget::new(opts.jobs.saturating_sub(jobs.max(1)));
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(&i) = todo.get(k) else {
                    spare.release(1);
                    break;
                };
                if let Some(st) = store {
                    if let Err(e) = st.started(i) {
                        eprintln!("warning: {e}");
                    }
                }
                {
                    let mut r = running.lock().unwrap_or_else(|p| p.into_inner());
                    r.push(i);
                    set_message(&r);
                }
                let case = &study.cases[i];
                let progress = |f: f64| {
                    let f = if f.is_finite() {
                        f.clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    {
                        let mut g = fractions.lock().unwrap_or_else(|p| p.into_inner());
                        g[i] = f;
                    }
                    bar.set_position((lock(&fractions) * 1000.0) as u64);
                };
                let start = Instant::now();
                let outcome = match catch_unwind(AssertUnwindSafe(|| {
                    runner.run_sharing(&case.params, &request, &progress, &spare)
                })) {
                    Ok(Ok(out)) => Ok(out),
                    Ok(Err(e)) => Err(e.to_string()),
                    Err(p) => Err(format!("panicked: {}", panic_text(p.as_ref()))),
                };
                let wall = start.elapsed().as_secs_f64();
                let line = match &outcome {
                    Ok(o) => format!(
                        "case {}: done, {} cycles in {:.1} s",
                        case.name,
                        o.cycles.len(),
                        wall
                    ),
                    Err(e) => format!("case {}: FAILED: {e}", case.name),
                };
                let mut lines = Vec::new();
                if let Ok(o) = &outcome {
                    let mut seen = warned.lock().unwrap_or_else(|p| p.into_inner());
                    for w in &o.warnings {
                        if seen.insert(w.clone()) {
                            lines.push(format!("warning: case {}: {w}", case.name));
                        }
                    }
                }
                lines.push(line);
                for line in lines {
                    if bar.is_hidden() {
                        // warnings always; the progress lines when asked
                        if opts.progress || line.starts_with("warning:") {
                            eprintln!("{line}");
                        }
                    } else {
                        bar.println(line);
                    }
                }
                progress(1.0);
                {
                    let mut r = running.lock().unwrap_or_else(|p| p.into_inner());
                    r.retain(|&k| k != i);
                    set_message(&r);
                }
                let result = CaseResult {
                    index: i,
                    outcome,
                    wall_time_s: wall,
                };
                if let Some(st) = store {
                    if let Err(e) = st.finished(&result) {
                        eprintln!("warning: case {}: its result was not saved: {e}", case.name);
                    }
                }
                results.lock().unwrap_or_else(|p| p.into_inner())[i] = Some(result);
            });
        }
    });
    bar.finish_and_clear();
    let results = results.into_inner().unwrap_or_else(|p| p.into_inner());
    debug_assert_eq!(results.len(), n);
    run_from(results, jobs, t0.elapsed().as_secs_f64())
}
