//! The paper's scenarios as the main job: scenario files under `configs/scenarios/`, a runner
//! ([`run_scenario`]), and the outputs a user looks at — `summary.json`, one CSV log per run,
//! PNG figures, the 3D replay (`replay.html`, `replay.json`) and the tables in the paper's layout.

#[cfg(feature = "figures")]
mod figures;
mod id;
mod robot;
mod run;
pub mod smoothness;
mod spec;
mod srdf;
mod summary;
pub mod validate;

pub use robot::{
    CollisionKind, Robot, RobotSpec, SelfClearance, SelfCollisionSpec, MAX_URDF_BYTES,
};
pub use run::{
    apply_overrides, panda_model, run_one, run_scenario, tool_start, RunRecord, RunSetup,
};
pub use spec::{
    ControllerKind, ObstacleSpec, RunSpec, ScenarioFile, ScenarioHeader, SpecError, TaskSpec,
};
pub use summary::RunSummaryRecord;

use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::Path;

/// The shipped scenario files (`configs/scenarios/`), compiled into the program so that
/// `tompc` runs from any folder: (file name, text).
pub const SHIPPED: &[(&str, &str)] = &[
    (
        "armature.toml",
        include_str!("../../../configs/scenarios/armature.toml"),
    ),
    (
        "hybrid-wiping.toml",
        include_str!("../../../configs/scenarios/hybrid-wiping.toml"),
    ),
    (
        "interaction.toml",
        include_str!("../../../configs/scenarios/interaction.toml"),
    ),
    (
        "obstacle-avoidance.toml",
        include_str!("../../../configs/scenarios/obstacle-avoidance.toml"),
    ),
    (
        "obstacle-avoidance-latency.toml",
        include_str!("../../../configs/scenarios/obstacle-avoidance-latency.toml"),
    ),
    (
        "obstacle-box.toml",
        include_str!("../../../configs/scenarios/obstacle-box.toml"),
    ),
    (
        "obstacle-capsule.toml",
        include_str!("../../../configs/scenarios/obstacle-capsule.toml"),
    ),
    (
        "obstacle-moving.toml",
        include_str!("../../../configs/scenarios/obstacle-moving.toml"),
    ),
    (
        "obstacle-three-balls.toml",
        include_str!("../../../configs/scenarios/obstacle-three-balls.toml"),
    ),
    (
        "mpc-rate.toml",
        include_str!("../../../configs/scenarios/mpc-rate.toml"),
    ),
    (
        "task-oriented.toml",
        include_str!("../../../configs/scenarios/task-oriented.toml"),
    ),
    (
        "ur5e-obstacle-avoidance.toml",
        include_str!("../../../configs/scenarios/ur5e-obstacle-avoidance.toml"),
    ),
    (
        "ur5e-task-oriented.toml",
        include_str!("../../../configs/scenarios/ur5e-task-oriented.toml"),
    ),
];

/// The shipped scenarios: (name, file name under `configs/scenarios/`, one-line
/// description), sorted by name.
pub fn list_scenarios() -> Result<Vec<(String, String, String)>> {
    let mut out = Vec::new();
    for (file_name, text) in SHIPPED {
        let file = ScenarioFile::from_toml_str(text)
            .with_context(|| format!("in the built-in configs/scenarios/{file_name}"))?;
        out.push((
            file.header.name.clone(),
            format!("configs/scenarios/{file_name}"),
            file.header.description.clone(),
        ));
    }
    out.sort();
    Ok(out)
}

/// The text of the shipped scenario `name` (a copy to edit and pass with `--config`).
pub fn shipped_text(name: &str) -> Result<&'static str> {
    for (file_name, text) in SHIPPED {
        let file = ScenarioFile::from_toml_str(text)
            .with_context(|| format!("in the built-in configs/scenarios/{file_name}"))?;
        if file.header.name == name {
            return Ok(text);
        }
    }
    anyhow::bail!("no scenario `{name}` (see `tompc list`)")
}

/// The shipped scenario `name`, parsed.
pub fn find(name: &str) -> Result<ScenarioFile> {
    ScenarioFile::from_toml_str(shipped_text(name)?)
        .with_context(|| format!("in the built-in scenario `{name}`"))
}

/// Largest scenario file read (bytes; the shipped ones are ~4 KB; `/dev/zero` is not one).
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// Reads and parses a scenario file (at most [`MAX_FILE_BYTES`]).
pub fn load(path: &Path) -> Result<ScenarioFile> {
    use std::io::Read;
    let mut text = String::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_FILE_BYTES + 1).read_to_string(&mut text))
        .with_context(|| format!("reading {}", path.display()))?;
    anyhow::ensure!(
        text.len() as u64 <= MAX_FILE_BYTES,
        "{} is larger than {MAX_FILE_BYTES} bytes: not a scenario file",
        path.display()
    );
    ScenarioFile::from_toml_str_in(&text, path.parent())
        .with_context(|| format!("in {}", path.display()))
}

fn slug(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect::<String>()
        .split('-')
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join("-")
}

/// Writes `summary.json`, the CSV logs, the replay and the figures of a finished scenario into
/// `dir`.
/// The summary and logs are the results (their failures are errors); a figure that cannot be
/// drawn (e.g. a run too short to have data for it) is reported in the returned warnings and
/// never hides the results or the cause of a failed run.
pub fn write_outputs(
    file: &ScenarioFile,
    records: &[RunRecord],
    dir: &Path,
) -> Result<Vec<String>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let summaries: Vec<&RunSummaryRecord> = records.iter().map(|r| &r.summary).collect();
    std::fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(&summaries)?,
    )?;
    for (k, r) in records.iter().enumerate() {
        let path = dir.join(format!("run-{k}-{}.csv", slug(&r.spec.label)));
        let mut f = std::io::BufWriter::new(std::fs::File::create(&path)?);
        r.log.write_csv(&mut f)?;
    }
    // the 3D replay: its log (full precision, read by `tompc replay`) and its page; like a
    // figure, a page that cannot be made is a warning, never a lost result
    let replay = crate::replay::ReplayLog::from_records(file, records);
    replay.write(&dir.join("replay.json"))?;
    let page = crate::replay::page(&replay, file).and_then(|html| {
        let path = dir.join("replay.html");
        std::fs::write(&path, html).with_context(|| format!("writing {}", path.display()))
    });
    let mut warnings = match page {
        Ok(()) => Vec::new(),
        Err(e) => vec![format!(
            "no replay.html (the summary and logs are written): {e:#}"
        )],
    };
    #[cfg(feature = "figures")]
    if let Err(e) = figures::write_figures(file, records, dir) {
        warnings.push(format!(
            "figures incomplete (the summary and logs are written): {e:#}"
        ));
    }
    #[cfg(not(feature = "figures"))]
    warnings.push("no figures: this build of tompc-app has no `figures` feature".to_string());
    Ok(warnings)
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |x| format!("{x:.digits$}"))
}

/// Table I layout: method, σ or ρ, T, min distance, max and average time.
pub fn table1(records: &[RunRecord]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<22} {:>6} {:>4} {:>12} {:>12} {:>12} {:>12} {:>11} {:>9} {:>7} {:>11}",
        "Method",
        "σ or ρ",
        "T",
        "Min Dist (m)",
        "Max Time (s)",
        "Avg Time (s)",
        "p99 Time (s)",
        "Iters avg/max",
        "Capped",
        "Calls",
        "Cold (s)"
    );
    for r in records {
        let m = &r.summary;
        let param = m.sigma.or(m.rho);
        let _ = writeln!(
            s,
            "{:<22} {:>6} {:>4} {:>12} {:>12.4} {:>12.4} {:>12.4} {:>8.2}/{:<4} {:>9} {:>7} {:>11.4}",
            match &m.admm_mode {
                Some(mode) => format!("{} ({mode})", m.method),
                None => m.method.clone(),
            },
            opt(param, 1),
            m.horizon.map_or("–".into(), |t| t.to_string()),
            opt(m.min_distance_m, 4),
            m.max_solve_time_s,
            m.avg_solve_time_s,
            m.p99_solve_time_s,
            m.avg_iterations,
            m.max_iterations_per_call,
            m.capped_calls,
            m.mpc_calls.saturating_sub(1),
            m.first_solve_time_s
        );
    }
    s
}

/// Table II layout: method, position error mean/RMS, force error mean/RMS, markers reached.
pub fn table2(records: &[RunRecord]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<10} {:>16} {:>15} {:>15} {:>14} {:>9} {:>13}",
        "Method",
        "Pos err mean (m)",
        "Pos err RMS (m)",
        "F err mean (N)",
        "F err RMS (N)",
        "Markers",
        "Min Dist (m)"
    );
    for r in records {
        let m = &r.summary;
        let _ = writeln!(
            s,
            "{:<10} {:>16.4} {:>15.4} {:>15} {:>14} {:>9} {:>13}",
            m.method,
            m.position_error_mean_m,
            m.position_error_rms_m,
            opt(m.force_error_mean_n, 3),
            opt(m.force_error_rms_n, 3),
            match (m.markers_reached, m.markers_total) {
                (Some(a), Some(b)) => format!("{a}/{b}"),
                _ => "–".into(),
            },
            opt(m.min_distance_m, 4)
        );
    }
    s
}

/// A generic table of every summary field that matters for any scenario.
pub fn summary_table(records: &[RunRecord]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<22} {:<13} {:>4} {:>9} {:>10} {:>10} {:>10} {:>10} {:>9} {:>10} {:>6} {:>7} {:>7}",
        "Run",
        "Method",
        "T",
        "Min d (m)",
        "Pos mean",
        "Pos RMS",
        "F RMS (N)",
        "Avg t (s)",
        "FF share",
        "Iters avg",
        "max",
        "Capped",
        "Refused"
    );
    for r in records {
        let m = &r.summary;
        let _ = writeln!(
            s,
            "{:<22} {:<13} {:>4} {:>9} {:>10.4} {:>10.4} {:>10} {:>10.4} {:>9} {:>10.1} {:>6} {:>7} {:>7}",
            r.spec.label,
            m.method,
            m.horizon.map_or("–".into(), |t| t.to_string()),
            opt(m.min_distance_m, 4),
            m.position_error_mean_m,
            m.position_error_rms_m,
            opt(m.force_error_rms_n, 3),
            m.avg_solve_time_s,
            opt(m.feedforward_share_joint2, 3),
            m.avg_iterations,
            m.max_iterations_per_call,
            m.capped_calls,
            m.solver_errors
        );
    }
    let clamped: Vec<String> = records
        .iter()
        .filter_map(|r| {
            let c = r.summary.torque_clamps.as_ref()?;
            let counts: Vec<String> = c.iter().map(usize::to_string).collect();
            (c.iter().sum::<usize>() > 0)
                .then(|| format!("  {}: [{}]", r.spec.label, counts.join(", ")))
        })
        .collect();
    if !clamped.is_empty() {
        let _ = writeln!(
            s,
            "\nPlant steps with the torque command clamped at its limit, per joint\n{}",
            clamped.join("\n")
        );
    }
    if records.iter().any(|r| {
        r.summary
            .latency
            .is_some_and(|l| l != tompc_mpc::Latency::None)
            || r.summary.mpc_period_s != records[0].summary.mpc_period_s
    }) {
        s.push_str(&timing_table(records));
    }
    if records
        .iter()
        .any(|r| r.summary.force_roughness_n.is_some())
    {
        let _ = writeln!(
            s,
            "\nForce smoothness (lower is smoother)\n{:<22} {:>10} {:>10}",
            "Run", "TV (N/s)", "HF RMS (N)"
        );
        for r in records {
            let m = &r.summary;
            let _ = writeln!(
                s,
                "{:<22} {:>10} {:>10}",
                r.spec.label,
                opt(m.force_total_variation_n_per_s, 2),
                opt(m.force_roughness_n, 4)
            );
        }
    }
    s
}

/// When the plans took effect: MPC period, latency model, compensation, the latencies and plan
/// ages measured, calls that reached their deadline.
fn timing_table(records: &[RunRecord]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nTiming\n{:<38} {:>10} {:>9} {:>5} {:>13} {:>12} {:>13} {:>9}",
        "Run",
        "Period (s)",
        "Latency",
        "Comp",
        "Lat mean (ms)",
        "Lat max (ms)",
        "Age mean (ms)",
        "Deadline"
    );
    for r in records {
        let m = &r.summary;
        let latency = match m.latency {
            None => "–".to_string(),
            Some(tompc_mpc::Latency::None) => "none".into(),
            Some(tompc_mpc::Latency::Measured) => "measured".into(),
            Some(tompc_mpc::Latency::Fixed(l)) => format!("{:.0} ms", l * 1e3),
        };
        let ms = |v: Option<f64>| opt(v.map(|x| x * 1e3), 1);
        let _ = writeln!(
            s,
            "{:<38} {:>10} {:>9} {:>5} {:>13} {:>12} {:>13} {:>9}",
            r.spec.label,
            opt(m.mpc_period_s, 3),
            latency,
            m.latency_compensation
                .map_or("–", |c| if c { "on" } else { "off" }),
            ms(m.latency_mean_s),
            ms(m.latency_max_s),
            ms(m.plan_age_mean_s),
            m.deadline_calls.map_or("–".into(), |d| d.to_string())
        );
    }
    s
}
