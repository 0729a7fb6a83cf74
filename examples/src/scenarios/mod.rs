//! The paper's scenarios as the main job: scenario files under `configs/scenarios/`, a runner
//! ([`run_scenario`]), and the outputs a user looks at — `summary.json`, one CSV log per run,
//! PNG figures and the tables in the paper's layout.

mod id;
mod run;
pub mod smoothness;
mod spec;
pub mod validate;

pub use run::{panda_model, run_scenario, tool_start, RunRecord, RunSetup, RunSummaryRecord};
pub use spec::{
    ControllerKind, ObstacleSpec, RunSpec, ScenarioFile, ScenarioHeader, SpecError, TaskSpec,
};

use crate::plots::{self, Panel, Series};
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
        "task-oriented.toml",
        include_str!("../../../configs/scenarios/task-oriented.toml"),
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

/// Largest scenario file read [bytes] (the shipped ones are ~4 KB; `/dev/zero` is not one).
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
    ScenarioFile::from_toml_str(&text).with_context(|| format!("in {}", path.display()))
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

/// Writes `summary.json`, the CSV logs and the figures of a finished scenario into `dir`.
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
    Ok(match write_figures(file, records, dir) {
        Ok(()) => Vec::new(),
        Err(e) => vec![format!(
            "figures incomplete (the summary and logs are written): {e:#}"
        )],
    })
}

fn column<'a>(r: &'a RunRecord, f: impl Fn(&tompc_mpc::LogRow) -> f64 + 'a) -> Vec<f64> {
    r.log.rows.iter().map(f).collect()
}

fn write_figures(file: &ScenarioFile, records: &[RunRecord], dir: &Path) -> Result<()> {
    let name = &file.header.name;
    let d_th1 = file.controller.task.avoidance.d_th1;
    let times: Vec<Vec<f64>> = records.iter().map(|r| column(r, |row| row.t)).collect();
    // distance to obstacles
    if !file.obstacles.is_empty() {
        let d: Vec<Vec<f64>> = records
            .iter()
            .map(|r| {
                column(r, |row| {
                    row.distances.iter().copied().fold(f64::INFINITY, f64::min)
                })
            })
            .collect();
        let series: Vec<Series> = records
            .iter()
            .zip(&times)
            .zip(&d)
            .map(|((r, t), d)| Series {
                label: &r.spec.label,
                x: t,
                y: d,
            })
            .collect();
        plots::line_chart(
            &dir.join("distance.png"),
            &format!("{name}: minimum distance to the obstacles"),
            "time [s]",
            "distance [m]",
            &series,
            &[("d_th1", d_th1)],
        )?;
    }
    // Cartesian path (X-Y) against the reference
    let xs: Vec<Vec<f64>> = records
        .iter()
        .map(|r| column(r, |row| row.tool[0]))
        .collect();
    let ys: Vec<Vec<f64>> = records
        .iter()
        .map(|r| column(r, |row| row.tool[1]))
        .collect();
    let (rx, ry) = (
        column(&records[0], |row| row.reference[0]),
        column(&records[0], |row| row.reference[1]),
    );
    let mut series = vec![Series {
        label: "reference",
        x: &rx,
        y: &ry,
    }];
    for (r, (x, y)) in records.iter().zip(xs.iter().zip(&ys)) {
        series.push(Series {
            label: &r.spec.label,
            x,
            y,
        });
    }
    plots::xy_path_chart(
        &dir.join("path_xy.png"),
        &format!("{name}: tool path in the X-Y plane"),
        "x [m]",
        "y [m]",
        &series,
        true,
    )?;
    // position error over time
    let errs: Vec<Vec<f64>> = records
        .iter()
        .map(|r| {
            column(r, |row| {
                ((row.tool[0] - row.reference[0]).powi(2)
                    + (row.tool[1] - row.reference[1]).powi(2)
                    + if file.controller.task.weights.force[2] > 0.0 {
                        0.0
                    } else {
                        (row.tool[2] - row.reference[2]).powi(2)
                    })
                .sqrt()
            })
        })
        .collect();
    let series: Vec<Series> = records
        .iter()
        .zip(&times)
        .zip(&errs)
        .map(|((r, t), e)| Series {
            label: &r.spec.label,
            x: t,
            y: e,
        })
        .collect();
    plots::line_chart(
        &dir.join("position_error.png"),
        &format!("{name}: tool position error"),
        "time [s]",
        "error [m]",
        &series,
        &[],
    )?;
    // force against reference: one panel per force reference (frequency), reference first
    let contact = matches!(file.task, TaskSpec::Force { .. } | TaskSpec::Wipe { .. });
    if contact {
        let f: Vec<Vec<f64>> = records
            .iter()
            .map(|r| column(r, |row| row.force[2]))
            .collect();
        let fr: Vec<Vec<f64>> = records
            .iter()
            .map(|r| column(r, |row| row.force_reference[2]))
            .collect();
        let mut groups: Vec<Option<f64>> = Vec::new();
        for r in records {
            if !groups.contains(&r.spec.frequency) {
                groups.push(r.spec.frequency);
            }
        }
        let titles = group_titles("f_z [N]", &groups);
        let panels: Vec<Panel> = groups
            .iter()
            .zip(&titles)
            .map(|(g, title)| {
                let members: Vec<usize> = (0..records.len())
                    .filter(|&k| records[k].spec.frequency == *g)
                    .collect();
                let mut series = vec![Series {
                    label: "reference",
                    x: &times[members[0]],
                    y: &fr[members[0]],
                }];
                for &k in &members {
                    series.push(Series {
                        label: &records[k].spec.label,
                        x: &times[k],
                        y: &f[k],
                    });
                }
                Panel {
                    y_label: title,
                    series,
                    hlines: vec![],
                }
            })
            .collect();
        plots::stacked_panels(
            &dir.join("force.png"),
            &format!("{name}: contact force (simulated contact, no sensor in the loop)"),
            "time [s]",
            &panels,
        )?;
        if matches!(file.task, TaskSpec::Force { .. }) {
            write_ripple_figure(name, records, &times, &f, &groups, dir)?;
        }
    }
    // solve time per MPC call (only the rows right after a call carry a new value)
    let st: Vec<Vec<f64>> = records
        .iter()
        .map(|r| column(r, |row| row.solve_time_s * 1e3))
        .collect();
    let series: Vec<Series> = records
        .iter()
        .zip(&times)
        .zip(&st)
        .filter(|((r, _), _)| r.spec.controller == ControllerKind::Mpc)
        .map(|((r, t), s)| Series {
            label: &r.spec.label,
            x: t,
            y: s,
        })
        .collect();
    if !series.is_empty() {
        plots::line_chart(
            &dir.join("solve_time.png"),
            &format!("{name}: wall-clock time per MPC call"),
            "time [s]",
            "solve time [ms]",
            &series,
            &[],
        )?;
    }
    // joint-2 torques and feed-forward share of the last MPC run (paper Fig. 7)
    if let Some((k, r)) = records
        .iter()
        .enumerate()
        .rev()
        .find(|(_, r)| r.spec.controller == ControllerKind::Mpc)
    {
        let mpc = column(r, |row| row.tau_mpc[1]);
        let des = column(r, |row| row.tau_des[1]);
        let applied = column(r, |row| row.tau_applied[1]);
        let share = column(r, |row| {
            let (a, b) = (row.tau_mpc[1].abs(), row.tau_pd[1].abs());
            if a + b > 1e-9 {
                100.0 * a / (a + b)
            } else {
                f64::NAN
            }
        });
        plots::stacked_panels(
            &dir.join("torque_joint2.png"),
            &format!("{name}: joint 2 torques ({})", r.spec.label),
            "time [s]",
            &[
                Panel {
                    y_label: "torque [N·m]",
                    series: vec![
                        Series {
                            label: "τ_mpc",
                            x: &times[k],
                            y: &mpc,
                        },
                        Series {
                            label: "τ_des (34)",
                            x: &times[k],
                            y: &des,
                        },
                        Series {
                            label: "τ received by the plant",
                            x: &times[k],
                            y: &applied,
                        },
                    ],
                    hlines: vec![],
                },
                Panel {
                    y_label: "feed-forward share [%]",
                    series: vec![Series {
                        label: "|τ_mpc| / (|τ_mpc| + |τ_pd|)",
                        x: &times[k],
                        y: &share,
                    }],
                    hlines: vec![("100 %", 100.0)],
                },
            ],
        )?;
    }
    // wipe: the tool path on the board coloured by the contact force (paper Fig. 10)
    if matches!(file.task, TaskSpec::Wipe { .. }) {
        for (k, r) in records.iter().enumerate() {
            let c = column(r, |row| row.force[2]);
            plots::colored_path_chart(
                &dir.join(format!("rainbow-{k}-{}.png", slug(&r.spec.label))),
                &format!("{name}: tool path on the board ({})", r.spec.label),
                "x [m]",
                "y [m]",
                &xs[k],
                &ys[k],
                &c,
                "contact force f_z [N]",
                &r.markers,
            )?;
        }
    }
    Ok(())
}

/// One y label per force reference: the quantity, and the reference's frequency if any.
fn group_titles(quantity: &str, groups: &[Option<f64>]) -> Vec<String> {
    groups
        .iter()
        .map(|g| match g {
            Some(w) => format!("{quantity}, w = {w}"),
            None => quantity.to_string(),
        })
        .collect()
}

/// The force's ripple (what `smoothness::roughness` measures), one panel per reference.
fn write_ripple_figure(
    name: &str,
    records: &[RunRecord],
    times: &[Vec<f64>],
    forces: &[Vec<f64>],
    groups: &[Option<f64>],
    dir: &Path,
) -> Result<()> {
    let ripples: Vec<Vec<f64>> = times
        .iter()
        .zip(forces)
        .map(|(t, f)| {
            let dt = if t.len() > 1 { t[1] - t[0] } else { 0.0 };
            smoothness::ripple(f, dt).unwrap_or_else(|| vec![f64::NAN; f.len()])
        })
        .collect();
    let titles = group_titles("ripple [N]", groups);
    let panels: Vec<Panel> = groups
        .iter()
        .zip(&titles)
        .map(|(g, title)| Panel {
            y_label: title,
            series: (0..records.len())
                .filter(|&k| records[k].spec.frequency == *g)
                .map(|k| Series {
                    label: &records[k].spec.label,
                    x: &times[k],
                    y: &ripples[k],
                })
                .collect(),
            hlines: vec![],
        })
        .collect();
    plots::stacked_panels(
        &dir.join("force_ripple.png"),
        &format!("{name}: force minus its local quadratic fit over 0.2 s"),
        "time [s]",
        &panels,
    )?;
    Ok(())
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
            (c.iter().sum::<usize>() > 0).then(|| format!("  {}: {:?}", r.spec.label, c))
        })
        .collect();
    if !clamped.is_empty() {
        let _ = writeln!(
            s,
            "\nPlant steps with the torque command clamped at its limit, per joint\n{}",
            clamped.join("\n")
        );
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
