//! The 3D replay of a run: a log format on disk (`replay.json`, [`ReplayLog`]) and the page
//! made from it (`replay.html`, [`page`]), one self-contained HTML file that a browser opens
//! from disk without a server or a network.
//!
//! The log keeps what the plant did (time, joint positions, obstacle poses, force, solve time)
//! and the plans the MPC made; everything the page draws from the robot is computed here from
//! the logged joint positions with the scenario's model: the placements of the collision
//! geometries, the tool path, and the closest robot–obstacle pair with its witness points. So
//! the page shows exactly the forward kinematics of the log, whoever wrote it (our simulation,
//! the MuJoCo example, any plant speaking the protocol).

mod page;

pub use page::{page, PageError};

use crate::scenarios::{RunRecord, RunSetup, ScenarioFile};
use anyhow::{bail, Context, Result};
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use tompc_mpc::PlanPath;
use tompc_multibody::{forward_kinematics, Model, Se3};

/// The format tag of a [`ReplayLog`].
pub const FORMAT: &str = "tompc-replay/1";

/// A replay log: the runs of one scenario, each as the rows the plant logged. Written beside a
/// scenario's outputs as `replay.json`; `tompc replay` turns it into a page.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayLog {
    /// Always [`FORMAT`].
    pub format: String,
    /// The scenario's name (a shipped one, or the `[scenario] name` of the file given to
    /// `tompc replay --config`): it gives the robot, the obstacles' shapes, d_th1 and the
    /// reference.
    pub scenario: String,
    /// Who made the log (`simulation`, `mujoco`, ...), shown in the page's title.
    #[serde(default)]
    pub source: String,
    /// The runs, in the order the page lists them.
    pub runs: Vec<ReplayRun>,
}

/// One run of a replay log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayRun {
    /// The `[[runs]]` index in the scenario file (its overrides, obstacles and surface).
    pub run: usize,
    /// The label shown (the run's own label by default).
    #[serde(default)]
    pub label: String,
    /// The rows, by increasing time.
    pub rows: Vec<ReplayRow>,
    /// The MPC's plans as predicted tool paths (none: no plan is drawn).
    #[serde(default)]
    pub plans: Vec<PlanPath>,
}

/// One logged instant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayRow {
    /// Time (s).
    pub t: f64,
    /// Joint positions (rad), the model's joints in order.
    pub q: Vec<f64>,
    /// Every obstacle's world pose: position (m) and unit quaternion (w, x, y, z); absent: the
    /// scenario's obstacles at time t (their start poses moved at their velocities).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub obstacles: Option<Vec<[f64; 7]>>,
    /// Contact force on the robot (world, N).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force: Option<[f64; 3]>,
    /// Wall-clock time of the last MPC call (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solve_time_s: Option<f64>,
}

impl ReplayLog {
    /// The log of a finished scenario run by [`crate::scenarios::run_scenario`].
    pub fn from_records(file: &ScenarioFile, records: &[RunRecord]) -> Self {
        let runs = records
            .iter()
            .enumerate()
            .map(|(k, r)| ReplayRun {
                run: k,
                label: r.spec.label.clone(),
                rows: r
                    .log
                    .rows
                    .iter()
                    .enumerate()
                    .map(|(i, row)| ReplayRow {
                        t: row.t,
                        q: row.q.clone(),
                        obstacles: r.log.replay.obstacles.get(i).cloned(),
                        force: Some(row.force),
                        solve_time_s: Some(row.solve_time_s),
                    })
                    .collect(),
                plans: r.log.replay.plans.clone(),
            })
            .collect();
        Self {
            format: FORMAT.into(),
            scenario: file.header.name.clone(),
            source: "simulation".into(),
            runs,
        }
    }

    /// Reads a log written by [`ReplayLog::write`] (or by another plant in that format).
    pub fn read(path: &std::path::Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let log: Self = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a replay log", path.display()))?;
        if log.format != FORMAT {
            bail!(
                "{}: format {}, this tompc reads {FORMAT}",
                path.display(),
                crate::quoted(&log.format)
            );
        }
        Ok(log)
    }

    /// Writes the log as JSON.
    pub fn write(&self, path: &std::path::Path) -> Result<()> {
        let f =
            std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
        serde_json::to_writer(std::io::BufWriter::new(f), self)
            .with_context(|| format!("writing {}", path.display()))
    }

    /// Checks every run against `file`: the run exists, rows are ordered in time, joint
    /// vectors fit the model and obstacle lists the scene.
    pub fn check(&self, file: &ScenarioFile) -> Result<()> {
        let nq = file.robot.model.nq();
        for (k, run) in self.runs.iter().enumerate() {
            let setup = RunSetup::new(file, run.run).with_context(|| format!("replay run {k}"))?;
            anyhow::ensure!(!run.rows.is_empty(), "replay run {k} has no rows");
            for (i, row) in run.rows.iter().enumerate() {
                anyhow::ensure!(
                    row.q.len() == nq && row.q.iter().all(|x| x.is_finite()) && row.t.is_finite(),
                    "replay run {k}, row {i}: q needs {nq} finite numbers (got {}) and t a finite time",
                    row.q.len()
                );
                if i > 0 {
                    anyhow::ensure!(
                        row.t > run.rows[i - 1].t,
                        "replay run {k}, row {i}: times must increase"
                    );
                }
                if let Some(o) = &row.obstacles {
                    anyhow::ensure!(
                        o.len() == setup.obstacles.len(),
                        "replay run {k}, row {i}: {} obstacle poses, the scenario has {} obstacles",
                        o.len(),
                        setup.obstacles.len()
                    );
                }
            }
        }
        Ok(())
    }
}

/// The scenario a log names: the file at `config` (which must be that scenario), or the
/// shipped one.
pub fn scenario_of(log: &ReplayLog, config: Option<&Path>) -> Result<ScenarioFile> {
    let file = match config {
        Some(path) => crate::scenarios::load(path)?,
        None => crate::scenarios::find(&log.scenario).with_context(|| {
            format!(
                "the log is of the scenario {}: give its file with --config",
                crate::quoted(&log.scenario)
            )
        })?,
    };
    anyhow::ensure!(
        file.header.name == log.scenario,
        "the log is of the scenario {}, the file is {}",
        crate::quoted(&log.scenario),
        crate::quoted(&file.header.name)
    );
    Ok(file)
}

/// Reads the replay log at `log_path` and writes its page to `out` (default: `replay.html`
/// beside the log); `config` is the scenario file when it is not a shipped one. Returns the
/// page's path.
pub fn write_page(log_path: &Path, config: Option<&Path>, out: Option<&Path>) -> Result<PathBuf> {
    let log = ReplayLog::read(log_path)?;
    let file = scenario_of(&log, config)?;
    let out = match out {
        Some(p) => p.to_path_buf(),
        None => log_path.with_file_name("replay.html"),
    };
    std::fs::write(&out, page(&log, &file)?)
        .with_context(|| format!("writing {}", out.display()))?;
    Ok(out)
}

/// The world placement of every collision geometry of `model` at `q` (the model's geometry
/// order), as the page poses them.
pub fn geometry_placements(model: &Model, q: &[f64]) -> Result<Vec<Se3>> {
    let mut data = model.create_data();
    forward_kinematics(model, &mut data, q)?;
    Ok(model
        .geometries()
        .iter()
        .map(|g| {
            g.parent
                .map_or(Se3::identity(), |j| data.omi[j])
                .compose(&g.placement)
        })
        .collect())
}

/// The forward kinematics of the rows of run `run` of `log` nearest to each of `times`, for a
/// check of the page against the model: `[{t, row, geometries: [{name, position, rotation}]}]`,
/// rotation row by row.
pub fn fk_check(
    log: &ReplayLog,
    file: &ScenarioFile,
    run: usize,
    times: &[f64],
) -> Result<serde_json::Value> {
    let Some(r) = log.runs.get(run) else {
        bail!("the log has {} runs, no run {run}", log.runs.len());
    };
    let model = &file.robot.model;
    let mut out = Vec::new();
    for &t in times {
        let (i, row) = r
            .rows
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1.t - t).abs().total_cmp(&(b.1.t - t).abs()))
            .context("a run without rows")?;
        let geoms: Vec<serde_json::Value> = model
            .geometries()
            .iter()
            .zip(geometry_placements(model, &row.q)?)
            .map(|(g, x)| {
                serde_json::json!({
                    "name": g.name,
                    "position": [x.t.x, x.t.y, x.t.z],
                    "rotation": (0..3).flat_map(|a| (0..3).map(move |b| (a, b)))
                        .map(|(a, b)| x.r[(a, b)]).collect::<Vec<f64>>(),
                })
            })
            .collect();
        out.push(serde_json::json!({ "t": row.t, "row": i, "geometries": geoms }));
    }
    Ok(serde_json::Value::Array(out))
}

/// Position and quaternion (w, x, y, z) of a placement.
pub(crate) fn pose7(x: &Se3) -> [f64; 7] {
    let q = UnitQuaternion::from_matrix(&x.r);
    [x.t.x, x.t.y, x.t.z, q.w, q.i, q.j, q.k]
}

/// The placement of a position and quaternion (w, x, y, z), the quaternion normalised.
pub(crate) fn se3_of(p: &[f64; 7]) -> Se3 {
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(p[3], p[4], p[5], p[6]));
    Se3::new(
        q.to_rotation_matrix().into_inner(),
        Vector3::new(p[0], p[1], p[2]),
    )
}

#[cfg(test)]
mod tests;
