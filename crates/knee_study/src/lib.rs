//! # knee_study
//!
//! The paper's studies as parameter sweeps (edge crate, not physics): a study file
//! ([`Study`]) names cases, a [`CaseRunner`] simulates each (in parallel, one
//! simulation per thread), and [`write_report`] writes `report.md` with the tables in
//! the paper's layouts (Tables 3, 5, 6, 7) and the figures (Figures 4–10), a CSV per
//! table and a PNG per figure.
//!
//! ```no_run
//! use knee_study::{sim_case::SimCaseRunner, CaseRunner, RunOptions, Study};
//! # fn go() -> knee_io::Result<()> {
//! let s = Study::load("params/studies/coulomb_mu.yaml")?;
//! let run = knee_study::run_cases(&s, &SimCaseRunner::new(), &RunOptions::default());
//! knee_study::write_report(&s, &run, "out/coulomb".as_ref())?;
//! # Ok(()) }
//! ```
//!
//! [`sim_case::SimCaseRunner`] runs each case on the physics of `knee_core`;
//! [`wear_report`] holds the damage outputs `knee_sim wear` shares with the studies, and
//! [`plot`] the PNG figures. Tables put the reference values a study file gives
//! (`paper:`, see [`spec`]) under each case with the ratio, and mark the cases that
//! did not reach steady state ([`compare`]).

pub mod case;
pub mod compare;
pub mod evolve;
pub mod outputs;
pub mod plot;
pub mod report;
pub mod run;
pub mod sample;
pub mod sim_case;
pub mod slurm;
pub mod spec;
pub mod store;
pub mod table;
pub mod uncertainty;
pub mod wear_report;

pub use case::{
    AccelerationSample, CaseOutput, CaseRequest, CaseRunner, ContactProbe, CycleSpec,
    TrajectorySample,
};
pub use compare::Steady;
pub use knee_core::contact::CondyleSummary;
pub use knee_core::sim::CycleSummary;
pub use knee_core::wear::WearMethod;
pub use report::{acceleration_spectrum, write_report, ReportFiles, Table};
pub use run::{run_cases, run_from, run_pending, CaseResult, RunOptions, StudyRun};
pub use spec::{Case, FigureSpec, MapQuantity, MapUnit, Study, TableSpec};

use std::path::Path;

use knee_io::Result;

/// Run every case of `study` with `runner` (nothing is loaded: the study is resolved
/// already), then write the report into `dir`.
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
