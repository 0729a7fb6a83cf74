//! Sweeps: one base scenario run many times with varied parameters (plant mismatch, noise,
//! obstacle pose and speed, weights, horizon, MPC rate), on a grid or as a seeded Monte-Carlo
//! set, over the machine's cores (`tompc sweep FILE`, docs/sweep.md) or as Ray tasks from
//! Python (`tompc.sweep`).
//!
//! A run's values depend only on the sweep's seed, the run's index and the key
//! ([`sample`]), and each run is one single-threaded, deterministic closed loop
//! ([`run_sample`]), so every executor gives the same run i: the thread pool of
//! [`run_sweep`], one process per run (`tompc sweep FILE --run I --json`) or a Ray task; only
//! the wall-clock figures ([`TIMING_FIGURES`]) differ between executions.

mod draw;
mod keys;
mod output;
mod run;
mod spec;

pub use draw::{run_seed, sample, Sample};
pub use keys::{KeyPath, Segment};
pub use output::{
    csv, summary, summary_table, write_outputs, Distribution as FigureDistribution, MethodSummary,
    SweepSummary,
};
pub use run::{run_sample, run_sweep, SweepRow};
pub use spec::{
    BaseScenario, Distribution, SweepError, SweepFile, SweepMode, Vary, DEFAULT_COLLECT, FIGURES,
    MAX_RUNS, TIMING_FIGURES,
};
