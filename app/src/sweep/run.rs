//! One run of a sweep (the base scenario with the run's values, each selected method in
//! closed loop) and the whole sweep over a thread pool.

use super::draw::{sample, Sample};
use super::keys::KeyPath;
use super::spec::{BaseScenario, SweepError, SweepFile};
use crate::scenarios::{run_one, ScenarioFile};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One row of `sweep.csv`: one method of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// The run's index (from 0).
    pub index: usize,
    /// The run's own seed.
    pub seed: u64,
    /// The base scenario's `[[runs]]` label.
    pub run: String,
    /// The method (`fddp-barrier`, `oampc (linearized)`, ...).
    pub method: String,
    /// The varied values by key.
    pub values: BTreeMap<String, serde_json::Value>,
    /// The run's d_th1 (m; `None` when its scenario could not be made).
    pub d_th1: Option<f64>,
    /// The collected figures by name (`None`: the run has no such figure).
    pub figures: BTreeMap<String, Option<f64>>,
    /// Why the run could not be made or finished (its figures are then empty).
    pub error: Option<String>,
}

/// The base scenario as TOML.
fn base_table(base: &BaseScenario) -> Result<toml::Table, String> {
    base.text
        .parse()
        .map_err(|e: toml::de::Error| e.to_string())
}

/// Reads the base scenario as a scenario file.
pub(super) fn parse_scenario(base: &BaseScenario) -> Result<ScenarioFile, String> {
    ScenarioFile::from_table_in(base_table(base)?, base.dir.as_deref())
        .map_err(|e| crate::error_chain(&e))
}

/// The base scenario with `key` alone set to `value` must be a scenario: a key that does not
/// fit is reported with its name.
pub(super) fn check_one(
    file: &SweepFile,
    key: &str,
    path: &KeyPath,
    value: &toml::Value,
) -> Result<(), SweepError> {
    let fail = |why: String| SweepError::Override {
        index: 0,
        key: key.to_string(),
        why,
    };
    let mut table = base_table(&file.base).map_err(fail)?;
    path.set(&mut table, value).map_err(fail)?;
    ScenarioFile::from_table_in(table, file.base.dir.as_deref())
        .map(|_| ())
        .map_err(|e| fail(crate::error_chain(&e)))
}

/// The scenario of one run: the base with `[set]`, then the run's values.
pub(super) fn scenario_for(file: &SweepFile, s: &Sample) -> Result<ScenarioFile, SweepError> {
    let fail = |key: &str, why: String| SweepError::Override {
        index: s.index,
        key: key.to_string(),
        why,
    };
    let mut table = base_table(&file.base).map_err(|why| SweepError::Scenario {
        index: s.index,
        why,
    })?;
    for (key, path, value) in &file.set {
        path.set(&mut table, value).map_err(|why| fail(key, why))?;
    }
    for (v, value) in file.vary.iter().zip(&s.values) {
        v.path
            .set(&mut table, value)
            .map_err(|why| fail(&v.key, why))?;
    }
    ScenarioFile::from_table_in(table, file.base.dir.as_deref()).map_err(|e| SweepError::Scenario {
        index: s.index,
        why: crate::error_chain(&e),
    })
}

fn json_value(v: &toml::Value) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
}

/// Runs run `index` of the sweep: every selected method of the base scenario with the run's
/// values, one after another on this thread. A run that cannot be set up or fails gives rows
/// with its error; only an index out of range is an `Err`.
pub fn run_sample(file: &SweepFile, index: usize) -> Result<Vec<SweepRow>, SweepError> {
    let s = sample(file, index)?;
    let values: BTreeMap<String, serde_json::Value> = file
        .vary
        .iter()
        .zip(&s.values)
        .map(|(v, x)| (v.key.clone(), json_value(x)))
        .collect();
    let row = |label: &str, method: String, d_th1: Option<f64>, error: Option<String>| SweepRow {
        index,
        seed: s.seed,
        run: label.to_string(),
        method,
        values: values.clone(),
        d_th1,
        figures: file.collect.iter().map(|f| (f.clone(), None)).collect(),
        error,
    };
    let scenario = match scenario_for(file, &s) {
        Ok(scenario) => scenario,
        Err(e) => {
            return Ok(file
                .labels
                .iter()
                .map(|l| row(l, String::new(), None, Some(e.to_string())))
                .collect())
        }
    };
    let d_th1 = Some(scenario.controller.task.avoidance.d_th1);
    let mut rows = Vec::with_capacity(file.methods.len());
    for &m in &file.methods {
        let label = &scenario.runs[m].label;
        match run_one(&scenario, m, None) {
            Ok(record) => {
                let summary = &record.summary;
                let method = match &summary.admm_mode {
                    Some(mode) => format!("{} ({mode})", summary.method),
                    None => summary.method.clone(),
                };
                let all = serde_json::to_value(summary).unwrap_or(serde_json::Value::Null);
                let mut r = row(label, method, d_th1, None);
                for (name, value) in r.figures.iter_mut() {
                    *value = all.get(name).and_then(serde_json::Value::as_f64);
                }
                rows.push(r);
            }
            Err(e) => rows.push(row(
                label,
                String::new(),
                d_th1,
                Some(crate::error_chain(e.as_ref())),
            )),
        }
    }
    Ok(rows)
}

/// Runs the whole sweep over `threads` threads (0: one per core), each run on one thread, and
/// returns the rows in run order; `on_done` is called with each run's rows as it finishes
/// (from the worker threads). The rows do not depend on the thread count: a run's values and
/// its closed loop depend on its index only.
pub fn run_sweep(
    file: &SweepFile,
    threads: usize,
    on_done: &(dyn Fn(&[SweepRow]) + Sync),
) -> Result<Vec<SweepRow>, SweepError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SweepError::Key {
            key: "threads".into(),
            why: e.to_string(),
        })?;
    let runs: Vec<Vec<SweepRow>> = pool.install(|| {
        (0..file.samples)
            .into_par_iter()
            .map(|i| {
                let rows = run_sample(file, i)?;
                on_done(&rows);
                Ok(rows)
            })
            .collect::<Result<_, SweepError>>()
    })?;
    Ok(runs.into_iter().flatten().collect())
}
