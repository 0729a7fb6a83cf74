//! A finished sweep's outputs: `sweep.csv` (one row per run and method), `summary.json` (the
//! distribution of each figure per method) and the distribution figures.

use super::run::SweepRow;
use super::spec::SweepFile;
use anyhow::{Context, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

fn cell(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// A varied value as a CSV cell: a number as Rust writes it (it reads back to the same bits),
/// a list as `a;b;c`.
fn value_cell(v: Option<&serde_json::Value>) -> String {
    match v {
        None | Some(serde_json::Value::Null) => String::new(),
        Some(serde_json::Value::Array(items)) => items
            .iter()
            .map(|x| value_cell(Some(x)))
            .collect::<Vec<_>>()
            .join(";"),
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(serde_json::Value::Number(n)) => match n.as_i64() {
            Some(i) => i.to_string(),
            None => n.as_f64().map_or_else(|| n.to_string(), |x| x.to_string()),
        },
        Some(other) => other.to_string(),
    }
}

/// `sweep.csv`: `index, seed, run, method`, every varied key, `d_th1`, every collected figure,
/// `error`.
pub fn csv(file: &SweepFile, rows: &[SweepRow]) -> String {
    let mut s = String::new();
    let mut header = vec![
        "index".to_string(),
        "seed".into(),
        "run".into(),
        "method".into(),
    ];
    header.extend(file.vary.iter().map(|v| v.key.clone()));
    header.push("d_th1".into());
    header.extend(file.collect.iter().cloned());
    header.push("error".into());
    let _ = writeln!(
        s,
        "{}",
        header.iter().map(|h| cell(h)).collect::<Vec<_>>().join(",")
    );
    for r in rows {
        let mut line = vec![
            r.index.to_string(),
            r.seed.to_string(),
            cell(&r.run),
            cell(&r.method),
        ];
        line.extend(
            file.vary
                .iter()
                .map(|v| cell(&value_cell(r.values.get(&v.key)))),
        );
        line.push(r.d_th1.map_or(String::new(), |d| d.to_string()));
        line.extend(file.collect.iter().map(|f| {
            r.figures
                .get(f)
                .copied()
                .flatten()
                .map_or(String::new(), |x| x.to_string())
        }));
        line.push(cell(r.error.as_deref().unwrap_or("")));
        let _ = writeln!(s, "{}", line.join(","));
    }
    s
}

/// The distribution of one figure over the runs of one method.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Distribution {
    /// Runs with a value.
    pub count: usize,
    /// Smallest.
    pub min: f64,
    /// 5th percentile (nearest rank).
    pub p5: f64,
    /// Median (nearest rank).
    pub median: f64,
    /// 95th percentile (nearest rank).
    pub p95: f64,
    /// Largest.
    pub max: f64,
    /// Mean.
    pub mean: f64,
}

/// The value at quantile `q` of sorted values (nearest rank).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let k = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

fn distribution(values: &[f64]) -> Option<Distribution> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(Distribution {
        count: v.len(),
        min: v[0],
        p5: quantile(&v, 0.05),
        median: quantile(&v, 0.5),
        p95: quantile(&v, 0.95),
        max: v[v.len() - 1],
        mean: v.iter().sum::<f64>() / v.len() as f64,
    })
}

/// One method's share of `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct MethodSummary {
    /// The base scenario's run label.
    pub run: String,
    /// The method.
    pub method: String,
    /// Runs of this method.
    pub runs: usize,
    /// Runs that could not be made or finished.
    pub errors: usize,
    /// Runs whose smallest distance stayed at or above their d_th1.
    pub runs_min_distance_at_least_d_th1: usize,
    /// Their share of the runs with a distance (None: no obstacle or `min_distance_m` not
    /// collected).
    pub fraction_min_distance_at_least_d_th1: Option<f64>,
    /// Runs with no capped call (None: `capped_calls` not collected).
    pub fraction_no_capped_calls: Option<f64>,
    /// Each collected figure's distribution.
    pub figures: BTreeMap<String, Option<Distribution>>,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct SweepSummary {
    /// The sweep's name.
    pub sweep: String,
    /// The base scenario.
    pub base: String,
    /// `grid` or `monte_carlo`.
    pub mode: String,
    /// Runs (each with every method).
    pub runs: usize,
    /// The sweep's seed.
    pub seed: u64,
    /// The varied keys.
    pub varied: Vec<String>,
    /// Per method, in the base scenario's order.
    pub methods: Vec<MethodSummary>,
}

fn figure(r: &SweepRow, name: &str) -> Option<f64> {
    r.figures.get(name).copied().flatten()
}

/// The distributions per method.
pub fn summary(file: &SweepFile, rows: &[SweepRow]) -> SweepSummary {
    let methods = file
        .labels
        .iter()
        .map(|label| {
            let mine: Vec<&SweepRow> = rows.iter().filter(|r| &r.run == label).collect();
            let method = mine
                .iter()
                .find(|r| !r.method.is_empty())
                .map_or(String::new(), |r| r.method.clone());
            let with_distance: Vec<(f64, f64)> = mine
                .iter()
                .filter_map(|r| figure(r, "min_distance_m").zip(r.d_th1))
                .collect();
            let safe = with_distance.iter().filter(|(d, th)| d >= th).count();
            let finished: Vec<&&SweepRow> = mine.iter().filter(|r| r.error.is_none()).collect();
            let no_capped = file.collect.iter().any(|c| c == "capped_calls").then(|| {
                let n = finished
                    .iter()
                    .filter(|r| figure(r, "capped_calls") == Some(0.0))
                    .count();
                n as f64 / finished.len().max(1) as f64
            });
            MethodSummary {
                run: label.clone(),
                method,
                runs: mine.len(),
                errors: mine.len() - finished.len(),
                runs_min_distance_at_least_d_th1: safe,
                fraction_min_distance_at_least_d_th1: (!with_distance.is_empty())
                    .then(|| safe as f64 / with_distance.len() as f64),
                fraction_no_capped_calls: no_capped,
                figures: file
                    .collect
                    .iter()
                    .map(|f| {
                        let v: Vec<f64> = mine.iter().filter_map(|r| figure(r, f)).collect();
                        (f.clone(), distribution(&v))
                    })
                    .collect(),
            }
        })
        .collect();
    SweepSummary {
        sweep: file.name.clone(),
        base: file.base.origin.clone(),
        mode: match file.mode {
            super::SweepMode::Grid => "grid".into(),
            super::SweepMode::MonteCarlo => "monte_carlo".into(),
        },
        runs: file.samples,
        seed: file.seed,
        varied: file.vary.iter().map(|v| v.key.clone()).collect(),
        methods,
    }
}

/// The summary as a text table: per method, the median and 5-95 % range of the distance,
/// tracking error and solve time, and the share of runs with d ≥ d_th1.
pub fn summary_table(s: &SweepSummary) -> String {
    let mut out = String::new();
    let range = |m: &MethodSummary, f: &str, scale: f64| -> String {
        match m.figures.get(f) {
            Some(Some(d)) => format!(
                "{:.2} [{:.2}, {:.2}]",
                d.median * scale,
                d.p5 * scale,
                d.p95 * scale
            ),
            _ => "–".into(),
        }
    };
    let _ = writeln!(
        out,
        "{:<24} {:>5} {:>10} {:>24} {:>24} {:>24} {:>6}",
        "Run",
        "runs",
        "d ≥ d_th1",
        "min dist mm p50 [p5,p95]",
        "pos err RMS mm",
        "avg solve ms",
        "errors"
    );
    for m in &s.methods {
        let _ = writeln!(
            out,
            "{:<24} {:>5} {:>10} {:>24} {:>24} {:>24} {:>6}",
            m.run,
            m.runs,
            m.fraction_min_distance_at_least_d_th1
                .map_or("–".into(), |f| format!("{:.1} %", 100.0 * f)),
            range(m, "min_distance_m", 1e3),
            range(m, "position_error_rms_m", 1e3),
            range(m, "avg_solve_time_s", 1e3),
            m.errors
        );
    }
    out
}

/// Writes `sweep.csv`, `summary.json` and (with the `figures` feature) the distribution
/// figures into `dir`; a figure that cannot be drawn is a returned warning, not an error.
pub fn write_outputs(file: &SweepFile, rows: &[SweepRow], dir: &Path) -> Result<Vec<String>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    std::fs::write(dir.join("sweep.csv"), csv(file, rows))
        .with_context(|| format!("writing {}", dir.join("sweep.csv").display()))?;
    std::fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(&summary(file, rows))?,
    )?;
    #[cfg(feature = "figures")]
    let warnings = figures(file, rows, dir);
    #[cfg(not(feature = "figures"))]
    let warnings = vec!["no figures: this build of tompc-app has no `figures` feature".to_string()];
    Ok(warnings)
}

/// Quantile plots (the inverse CDF: a figure's sorted values against the fraction of runs),
/// one curve per method: the minimum distance with d_th1, the tracking error, the solve time.
#[cfg(feature = "figures")]
fn figures(file: &SweepFile, rows: &[SweepRow], dir: &Path) -> Vec<String> {
    use crate::plots::{line_chart, Series};
    let curves = |name: &str, scale: f64| -> Vec<(String, Vec<f64>, Vec<f64>)> {
        file.labels
            .iter()
            .filter_map(|label| {
                let mut v: Vec<f64> = rows
                    .iter()
                    .filter(|r| &r.run == label)
                    .filter_map(|r| figure(r, name))
                    .filter(|x| x.is_finite())
                    .map(|x| x * scale)
                    .collect();
                if v.is_empty() {
                    return None;
                }
                v.sort_by(f64::total_cmp);
                let n = v.len();
                let x = (0..n).map(|k| (k as f64 + 0.5) / n as f64).collect();
                Some((label.clone(), x, v))
            })
            .collect()
    };
    let d_th1: Vec<f64> = rows.iter().filter_map(|r| r.d_th1).collect();
    let same_d_th1 = d_th1
        .first()
        .filter(|d| d_th1.iter().all(|e| e == *d))
        .copied();
    let plots: [(&str, &str, &str, f64, &str); 4] = [
        (
            "min_distance_m",
            "min_distance.png",
            "smallest distance [mm]",
            1e3,
            "Smallest distance per run",
        ),
        (
            "position_error_rms_m",
            "tracking_error.png",
            "tool position error RMS [mm]",
            1e3,
            "Tracking error per run",
        ),
        (
            "avg_solve_time_s",
            "solve_time.png",
            "mean solve time per call [ms]",
            1e3,
            "Solve time per run",
        ),
        (
            "max_solve_time_s",
            "solve_time_max.png",
            "largest solve time per call [ms]",
            1e3,
            "Largest solve time per run",
        ),
    ];
    let mut warnings = Vec::new();
    for (name, png, y_label, scale, title) in plots {
        if !file.collect.iter().any(|c| c == name) {
            continue;
        }
        let c = curves(name, scale);
        if c.is_empty() {
            continue;
        }
        let series: Vec<Series> = c
            .iter()
            .map(|(l, x, y)| Series { label: l, x, y })
            .collect();
        let label = same_d_th1.map(|d| format!("d_th1 = {} mm", d * 1e3));
        let hlines: Vec<(&str, f64)> = match (&label, name, same_d_th1) {
            (Some(l), "min_distance_m", Some(d)) => vec![(l.as_str(), d * 1e3)],
            _ => Vec::new(),
        };
        let title = format!("{title}, {} ({} runs)", file.name, file.samples);
        if let Err(e) = line_chart(
            &dir.join(png),
            &title,
            "fraction of runs (sorted)",
            y_label,
            &series,
            &hlines,
        ) {
            warnings.push(format!("{png}: {e}"));
        }
    }
    warnings
}
