//! The figures of a scenario run (`plots`, written beside `summary.json`), one function each.

use super::spec::{ControllerKind, ScenarioFile, TaskSpec};
use super::{slug, smoothness, RunRecord};
use crate::plots::{self, Panel, Series};
use anyhow::Result;
use std::path::Path;

/// What every figure reads: the scenario, its runs, the output folder and each run's times.
struct Figures<'a> {
    file: &'a ScenarioFile,
    records: &'a [RunRecord],
    dir: &'a Path,
    times: Vec<Vec<f64>>,
}

fn column<'a>(r: &'a RunRecord, f: impl Fn(&tompc_mpc::LogRow) -> f64 + 'a) -> Vec<f64> {
    r.log.rows.iter().map(f).collect()
}

/// Writes every figure of the scenario into `dir`.
pub(super) fn write_figures(file: &ScenarioFile, records: &[RunRecord], dir: &Path) -> Result<()> {
    let times = records.iter().map(|r| column(r, |row| row.t)).collect();
    let fig = Figures {
        file,
        records,
        dir,
        times,
    };
    if !file.obstacles.is_empty() {
        distance_figure(&fig)?;
    }
    path_figure(&fig)?;
    position_error_figure(&fig)?;
    if matches!(file.task, TaskSpec::Force { .. } | TaskSpec::Wipe { .. }) {
        force_figures(&fig)?;
    }
    solve_time_figure(&fig)?;
    torque_figure(&fig)?;
    if matches!(file.task, TaskSpec::Wipe { .. }) {
        rainbow_figures(&fig)?;
    }
    Ok(())
}

/// The smallest distance to the obstacles over time, with d_th1.
fn distance_figure(fig: &Figures) -> Result<()> {
    let name = &fig.file.header.name;
    if !fig.file.obstacles.is_empty() {
        let d: Vec<Vec<f64>> = fig
            .records
            .iter()
            .map(|r| {
                column(r, |row| {
                    row.distances.iter().copied().fold(f64::INFINITY, f64::min)
                })
            })
            .collect();
        let series: Vec<Series> = fig
            .records
            .iter()
            .zip(&fig.times)
            .zip(&d)
            .map(|((r, t), d)| Series {
                label: &r.spec.label,
                x: t,
                y: d,
            })
            .collect();
        plots::line_chart(
            &fig.dir.join("distance.png"),
            &format!("{name}: minimum distance to the obstacles"),
            "time [s]",
            "distance [m]",
            &series,
            &[("d_th1", fig.file.controller.task.avoidance.d_th1)],
        )?;
    }
    Ok(())
}

/// The tool path in the X-Y plane against the reference.
fn path_figure(fig: &Figures) -> Result<()> {
    let name = &fig.file.header.name;
    let xs: Vec<Vec<f64>> = fig
        .records
        .iter()
        .map(|r| column(r, |row| row.tool[0]))
        .collect();
    let ys: Vec<Vec<f64>> = fig
        .records
        .iter()
        .map(|r| column(r, |row| row.tool[1]))
        .collect();
    let (rx, ry) = (
        column(&fig.records[0], |row| row.reference[0]),
        column(&fig.records[0], |row| row.reference[1]),
    );
    let mut series = vec![Series {
        label: "reference",
        x: &rx,
        y: &ry,
    }];
    for (r, (x, y)) in fig.records.iter().zip(xs.iter().zip(&ys)) {
        series.push(Series {
            label: &r.spec.label,
            x,
            y,
        });
    }
    plots::xy_path_chart(
        &fig.dir.join("path_xy.png"),
        &format!("{name}: tool path in the X-Y plane"),
        "x [m]",
        "y [m]",
        &series,
        true,
    )?;
    Ok(())
}

/// The tool position error over time.
fn position_error_figure(fig: &Figures) -> Result<()> {
    let name = &fig.file.header.name;
    let errs: Vec<Vec<f64>> = fig
        .records
        .iter()
        .map(|r| {
            column(r, |row| {
                ((row.tool[0] - row.reference[0]).powi(2)
                    + (row.tool[1] - row.reference[1]).powi(2)
                    + if fig.file.controller.task.weights.force[2] > 0.0 {
                        0.0
                    } else {
                        (row.tool[2] - row.reference[2]).powi(2)
                    })
                .sqrt()
            })
        })
        .collect();
    let series: Vec<Series> = fig
        .records
        .iter()
        .zip(&fig.times)
        .zip(&errs)
        .map(|((r, t), e)| Series {
            label: &r.spec.label,
            x: t,
            y: e,
        })
        .collect();
    plots::line_chart(
        &fig.dir.join("position_error.png"),
        &format!("{name}: tool position error"),
        "time [s]",
        "error [m]",
        &series,
        &[],
    )?;
    Ok(())
}

/// The contact force against its reference, one panel per reference (frequency); the ripple figure of the force scenario.
fn force_figures(fig: &Figures) -> Result<()> {
    let name = &fig.file.header.name;
    let contact = matches!(
        fig.file.task,
        TaskSpec::Force { .. } | TaskSpec::Wipe { .. }
    );
    if contact {
        let f: Vec<Vec<f64>> = fig
            .records
            .iter()
            .map(|r| column(r, |row| row.force[2]))
            .collect();
        let fr: Vec<Vec<f64>> = fig
            .records
            .iter()
            .map(|r| column(r, |row| row.force_reference[2]))
            .collect();
        let mut groups: Vec<Option<f64>> = Vec::new();
        for r in fig.records {
            if !groups.contains(&r.spec.frequency) {
                groups.push(r.spec.frequency);
            }
        }
        let titles = group_titles("f_z [N]", &groups);
        let panels: Vec<Panel> = groups
            .iter()
            .zip(&titles)
            .map(|(g, title)| {
                let members: Vec<usize> = (0..fig.records.len())
                    .filter(|&k| fig.records[k].spec.frequency == *g)
                    .collect();
                let mut series = vec![Series {
                    label: "reference",
                    x: &fig.times[members[0]],
                    y: &fr[members[0]],
                }];
                for &k in &members {
                    series.push(Series {
                        label: &fig.records[k].spec.label,
                        x: &fig.times[k],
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
            &fig.dir.join("force.png"),
            &format!("{name}: contact force (simulated contact, no sensor in the loop)"),
            "time [s]",
            &panels,
        )?;
        if matches!(fig.file.task, TaskSpec::Force { .. }) {
            write_ripple_figure(name, fig.records, &fig.times, &f, &groups, fig.dir)?;
        }
    }
    Ok(())
}

/// The wall-clock time of every MPC call.
fn solve_time_figure(fig: &Figures) -> Result<()> {
    let name = &fig.file.header.name;
    let st: Vec<Vec<f64>> = fig
        .records
        .iter()
        .map(|r| column(r, |row| row.solve_time_s * 1e3))
        .collect();
    let series: Vec<Series> = fig
        .records
        .iter()
        .zip(&fig.times)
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
            &fig.dir.join("solve_time.png"),
            &format!("{name}: wall-clock time per MPC call"),
            "time [s]",
            "solve time [ms]",
            &series,
            &[],
        )?;
    }
    Ok(())
}

/// Joint 2's torques and the feed-forward share of the last MPC run (paper Fig. 7).
fn torque_figure(fig: &Figures) -> Result<()> {
    let name = &fig.file.header.name;
    if let Some((k, r)) = fig
        .records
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
            &fig.dir.join("torque_joint2.png"),
            &format!("{name}: joint 2 torques ({})", r.spec.label),
            "time [s]",
            &[
                Panel {
                    y_label: "torque [N·m]",
                    series: vec![
                        Series {
                            label: "τ_mpc",
                            x: &fig.times[k],
                            y: &mpc,
                        },
                        Series {
                            label: "τ_des (34)",
                            x: &fig.times[k],
                            y: &des,
                        },
                        Series {
                            label: "τ received by the plant",
                            x: &fig.times[k],
                            y: &applied,
                        },
                    ],
                    hlines: vec![],
                },
                Panel {
                    y_label: "feed-forward share [%]",
                    series: vec![Series {
                        label: "|τ_mpc| / (|τ_mpc| + |τ_pd|)",
                        x: &fig.times[k],
                        y: &share,
                    }],
                    hlines: vec![("100 %", 100.0)],
                },
            ],
        )?;
    }
    Ok(())
}

/// The wipe's tool path on the board coloured by the contact force (paper Fig. 10).
fn rainbow_figures(fig: &Figures) -> Result<()> {
    let name = &fig.file.header.name;
    if matches!(fig.file.task, TaskSpec::Wipe { .. }) {
        for (k, r) in fig.records.iter().enumerate() {
            let c = column(r, |row| row.force[2]);
            let (x, y) = (column(r, |row| row.tool[0]), column(r, |row| row.tool[1]));
            plots::colored_path_chart(
                &fig.dir
                    .join(format!("rainbow-{k}-{}.png", slug(&r.spec.label))),
                &format!("{name}: tool path on the board ({})", r.spec.label),
                "x [m]",
                "y [m]",
                &x,
                &y,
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
