//! The paper's studies as parameter sweeps (edge module, not physics): a study file
//! ([`Study`]) names cases, a [`CaseRunner`] simulates each (in parallel, one
//! simulation per thread), and [`write_report`] writes `report.md` with the tables in
//! the paper's layouts (Tables 3, 5, 6, 7) and the figures (Figures 4–10), a CSV per
//! table and a PNG per figure.
//!
//! ```no_run
//! # use knee_sim::study::{self, CaseRunner};
//! # fn go(runner: &dyn CaseRunner) -> knee_sim::Result<()> {
//! let s = study::Study::load("params/studies/coulomb_mu.yaml")?;
//! let run = study::run_cases(&s, runner, &study::RunOptions::default());
//! study::write_report(&s, &run, "out/coulomb".as_ref())?;
//! # Ok(()) }
//! ```
//!
//! [`wear_report`] holds the damage outputs `knee_sim wear` shares with the studies.

pub mod case;
pub mod report;
pub mod run;
pub mod sim_case;
pub mod spec;
pub mod wear_report;

pub use case::{
    AccelerationSample, CaseOutput, CaseRequest, CaseRunner, CondyleProbe, ContactProbe,
    CycleRecord, CycleSpec, TrajectorySample,
};
pub use report::{acceleration_spectrum, write_report, ReportFiles, Table};
pub use run::{run_cases, CaseResult, RunOptions, StudyRun};
pub use spec::{Case, FigureSpec, MapQuantity, MapUnit, Method, Study, TableSpec};

use std::path::Path;

use crate::error::Result;

/// Load nothing, run every case of `study` with `runner`, write the report into `dir`.
pub fn run_study(
    study: &Study,
    runner: &dyn CaseRunner,
    dir: &Path,
    opts: &RunOptions,
) -> Result<(StudyRun, ReportFiles)> {
    let run = run_cases(study, runner, opts);
    let files = write_report(study, &run, dir)?;
    Ok((run, files))
}
