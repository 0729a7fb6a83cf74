//! The sweep file: a base scenario, the keys to vary and how, the figures to collect.

use super::keys::KeyPath;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// How the runs of a sweep are made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SweepMode {
    /// Every combination of the `values` lists (the last `[[vary]]` changes fastest).
    Grid,
    /// `runs` draws, run i's values from a generator seeded by (seed, i, key) only.
    MonteCarlo,
}

/// Where one varied value comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Uniform on [lo, hi].
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// Normal with this mean and standard deviation.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (≥ 0).
        std: f64,
    },
    /// A uniform integer in lo..=hi.
    Integers {
        /// Smallest value.
        lo: i64,
        /// Largest value.
        hi: i64,
    },
    /// One of these values: in a grid every one in turn, in a Monte-Carlo set one drawn
    /// uniformly.
    Values(Vec<toml::Value>),
    /// A 32-bit seed drawn for the run (for a noise generator's `seed`).
    Seed,
}

/// One `[[vary]]` entry.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// The key as written (`plant.mismatch.mass_scale`): the CSV column's name.
    pub key: String,
    /// The key, parsed.
    pub path: KeyPath,
    /// The distribution.
    pub distribution: Distribution,
    /// Draw a list of this many independent values (a per-joint list) instead of one.
    pub size: Option<usize>,
}

/// The figures a sweep can collect: numeric fields of a run's `summary.json` row.
pub const FIGURES: &[&str] = &[
    "min_distance_m",
    "position_error_mean_m",
    "position_error_rms_m",
    "final_position_error_m",
    "force_error_mean_n",
    "force_error_rms_n",
    "max_constraint_violation",
    "max_converged_plan_violation",
    "avg_solve_time_s",
    "max_solve_time_s",
    "p99_solve_time_s",
    "first_solve_time_s",
    "avg_iterations",
    "max_iterations_per_call",
    "capped_calls",
    "mpc_calls",
    "solver_errors",
    "deadline_calls",
    "markers_reached",
    "mpc_rate_hz",
];

/// The figures measured on the wall clock: they differ between two executions of the same
/// run; every other figure is the same to the bit.
pub const TIMING_FIGURES: &[&str] = &[
    "avg_solve_time_s",
    "max_solve_time_s",
    "p99_solve_time_s",
    "first_solve_time_s",
];

/// What `collect` is when the file does not say.
pub const DEFAULT_COLLECT: &[&str] = &[
    "min_distance_m",
    "position_error_mean_m",
    "position_error_rms_m",
    "avg_solve_time_s",
    "max_solve_time_s",
    "capped_calls",
    "solver_errors",
];

/// Largest number of runs a sweep may have (a typo such as `runs = 2e9` is refused).
pub const MAX_RUNS: usize = 1_000_000;

/// The base scenario's text and where it came from.
#[derive(Debug, Clone)]
pub struct BaseScenario {
    /// The scenario document.
    pub text: String,
    /// The folder its relative paths start from (`None`: a shipped scenario).
    pub dir: Option<PathBuf>,
    /// `built-in scenario NAME` or the file's path, for messages.
    pub origin: String,
}

/// A parsed sweep file.
#[derive(Debug, Clone)]
pub struct SweepFile {
    /// The sweep's name (output folder, figure titles).
    pub name: String,
    /// The base scenario.
    pub base: BaseScenario,
    /// Grid or Monte-Carlo.
    pub mode: SweepMode,
    /// Number of samples (a grid: the product of its lists' lengths).
    pub samples: usize,
    /// The Monte-Carlo seed (in a grid, only `seed = true` entries use it).
    pub seed: u64,
    /// The base scenario's `[[runs]]` that each sample runs (indices, in the file's order).
    pub methods: Vec<usize>,
    /// Their labels, in the same order.
    pub labels: Vec<String>,
    /// Fixed overrides of `[set]`, in the file's order.
    pub set: Vec<(String, KeyPath, toml::Value)>,
    /// The varied keys.
    pub vary: Vec<Vary>,
    /// The figures collected per run.
    pub collect: Vec<String>,
}

/// Why a sweep file was rejected, or one of its runs could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// Not valid TOML, an unknown key or a value of the wrong type in the sweep file.
    #[error("sweep file: {section}: {source}")]
    Toml {
        /// The section (`[sweep]`, `[[vary]] 2`, ...).
        section: String,
        /// What the TOML reader reported.
        source: toml::de::Error,
    },
    /// A key of the sweep file has a bad value; `key` names it as the file writes it.
    #[error("sweep file: {key}: {why}")]
    Key {
        /// The key (`[sweep] runs`, `[[vary]] plant.mismatch.mass_scale`, ...).
        key: String,
        /// What is wrong.
        why: String,
    },
    /// The base scenario could not be found or read.
    #[error("sweep file: [sweep] base: {0}")]
    Base(String),
    /// A varied or set key does not lead to a value the scenario accepts.
    #[error("sweep run {index}: key `{key}`: {why}")]
    Override {
        /// The run.
        index: usize,
        /// The key of `[set]` or `[[vary]]`.
        key: String,
        /// What is wrong (the scenario reader's message).
        why: String,
    },
    /// The scenario with a run's values is not a valid scenario.
    #[error("sweep run {index}: {why}")]
    Scenario {
        /// The run.
        index: usize,
        /// The scenario reader's message.
        why: String,
    },
    /// The index is not one of the sweep's runs.
    #[error("sweep `{name}` has {samples} runs (0 to {last}), no run {index}", last = samples.saturating_sub(1))]
    NoSuchRun {
        /// The sweep.
        name: String,
        /// Its run count.
        samples: usize,
        /// The index asked for.
        index: usize,
    },
}

fn key_error(key: impl Into<String>, why: impl Into<String>) -> SweepError {
    SweepError::Key {
        key: key.into(),
        why: why.into(),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    name: Option<String>,
    base: String,
    mode: SweepMode,
    runs: Option<usize>,
    #[serde(default)]
    seed: u64,
    methods: Option<Vec<String>>,
    collect: Option<Vec<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NormalSpec {
    mean: f64,
    std: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVary {
    key: String,
    uniform: Option<[f64; 2]>,
    normal: Option<NormalSpec>,
    integers: Option<[i64; 2]>,
    values: Option<Vec<toml::Value>>,
    seed: Option<bool>,
    size: Option<usize>,
}

impl RawVary {
    fn distribution(self, section: &str) -> Result<Vary, SweepError> {
        let key = format!("{section} {}", self.key);
        let path = KeyPath::parse(&self.key).map_err(|why| key_error(&key, why))?;
        let mut found = Vec::new();
        if let Some([lo, hi]) = self.uniform {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(key_error(
                    &key,
                    format!("uniform = [{lo}, {hi}] needs finite lo ≤ hi"),
                ));
            }
            found.push(Distribution::Uniform { lo, hi });
        }
        if let Some(NormalSpec { mean, std }) = self.normal {
            if !(mean.is_finite() && std.is_finite() && std >= 0.0) {
                return Err(key_error(
                    &key,
                    format!(
                        "normal = {{mean = {mean}, std = {std}}} needs a finite mean and std ≥ 0"
                    ),
                ));
            }
            found.push(Distribution::Normal { mean, std });
        }
        if let Some([lo, hi]) = self.integers {
            if lo > hi {
                return Err(key_error(
                    &key,
                    format!("integers = [{lo}, {hi}] needs lo ≤ hi"),
                ));
            }
            found.push(Distribution::Integers { lo, hi });
        }
        if let Some(values) = self.values {
            if values.is_empty() {
                return Err(key_error(&key, "values = [] has nothing to choose from"));
            }
            found.push(Distribution::Values(values));
        }
        match self.seed {
            Some(true) => found.push(Distribution::Seed),
            Some(false) => return Err(key_error(&key, "seed = false: leave the key out")),
            None => {}
        }
        if self.size == Some(0) {
            return Err(key_error(
                &key,
                "size = 0: give at least 1 (or leave it out for one value)",
            ));
        }
        match found.len() {
            1 => Ok(Vary {
                key: self.key,
                path,
                distribution: found.remove(0),
                size: self.size,
            }),
            0 => Err(key_error(
                &key,
                "give one of uniform = [lo, hi], normal = {mean, std}, integers = [lo, hi], \
                 values = [...] or seed = true",
            )),
            _ => Err(key_error(&key, "give only one distribution")),
        }
    }
}

fn take<T: for<'de> Deserialize<'de>>(
    table: &mut toml::Table,
    key: &str,
) -> Result<Option<T>, SweepError> {
    table
        .remove(key)
        .map(|v| {
            v.try_into().map_err(|source| SweepError::Toml {
                section: format!("[{key}]"),
                source,
            })
        })
        .transpose()
}

impl SweepFile {
    /// Reads a sweep file; a relative `base` path is taken from the file's folder.
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        use std::io::Read;
        let mut text = String::new();
        std::fs::File::open(path)
            .and_then(|f| {
                f.take(crate::scenarios::MAX_FILE_BYTES + 1)
                    .read_to_string(&mut text)
            })
            .map_err(|e| key_error("sweep file", format!("reading {}: {e}", path.display())))?;
        if text.len() as u64 > crate::scenarios::MAX_FILE_BYTES {
            return Err(key_error(
                "sweep file",
                format!(
                    "{} is larger than {} bytes",
                    path.display(),
                    crate::scenarios::MAX_FILE_BYTES
                ),
            ));
        }
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "sweep".into());
        Self::from_toml_str_in(&text, path.parent(), &stem)
    }

    /// Parses a sweep document; `dir` is where a relative `base` path starts, `default_name`
    /// its name when `[sweep]` gives none. The base scenario is read and checked here, and so
    /// is every key of `[set]` and `[[vary]]` (on the first run's values and, for `values`
    /// lists, on each value), so a bad key fails before any run starts.
    pub fn from_toml_str_in(
        text: &str,
        dir: Option<&Path>,
        default_name: &str,
    ) -> Result<Self, SweepError> {
        let mut table: toml::Table = text.parse().map_err(|source| SweepError::Toml {
            section: "document".into(),
            source,
        })?;
        let header: Header = take(&mut table, "sweep")?
            .ok_or_else(|| key_error("[sweep]", "missing (base, mode, runs, seed)"))?;
        let set: toml::Table = take(&mut table, "set")?.unwrap_or_default();
        let raw_vary = match table.remove("vary") {
            None => Vec::new(),
            Some(toml::Value::Array(items)) => items,
            Some(_) => return Err(key_error("[[vary]]", "must be an array of tables")),
        };
        if let Some(key) = table.keys().next() {
            return Err(key_error(
                format!("`{key}`"),
                "unknown section (a sweep file has [sweep], [set] and [[vary]])",
            ));
        }
        let mut vary = Vec::with_capacity(raw_vary.len());
        for (k, item) in raw_vary.into_iter().enumerate() {
            let section = format!("[[vary]] {k}");
            let raw: RawVary = item.try_into().map_err(|source| SweepError::Toml {
                section: section.clone(),
                source,
            })?;
            vary.push(raw.distribution("[[vary]]")?);
        }
        for (k, v) in vary.iter().enumerate() {
            if vary[..k].iter().any(|w| w.key == v.key) || set.contains_key(&v.key) {
                return Err(key_error(format!("[[vary]] {}", v.key), "given twice"));
            }
        }
        let set = set
            .into_iter()
            .map(|(key, value)| {
                let path =
                    KeyPath::parse(&key).map_err(|why| key_error(format!("[set] {key}"), why))?;
                Ok((key, path, value))
            })
            .collect::<Result<Vec<_>, SweepError>>()?;
        let samples = match header.mode {
            SweepMode::MonteCarlo => {
                let n = header.runs.ok_or_else(|| {
                    key_error(
                        "[sweep] runs",
                        "missing: a Monte-Carlo sweep needs its number of runs",
                    )
                })?;
                if n == 0 || n > MAX_RUNS {
                    return Err(key_error(
                        "[sweep] runs",
                        format!("{n} must be in 1..={MAX_RUNS}"),
                    ));
                }
                n
            }
            SweepMode::Grid => grid_size(&vary, header.runs)?,
        };
        let collect = match header.collect {
            None => DEFAULT_COLLECT.iter().map(|s| s.to_string()).collect(),
            Some(list) => {
                if list.is_empty() {
                    return Err(key_error(
                        "[sweep] collect",
                        "empty: name at least one figure",
                    ));
                }
                for name in &list {
                    if !FIGURES.contains(&name.as_str()) {
                        return Err(key_error(
                            "[sweep] collect",
                            format!("unknown figure `{name}` (one of: {})", FIGURES.join(", ")),
                        ));
                    }
                }
                list
            }
        };
        let base = base_scenario(&header.base, dir)?;
        let scenario = super::run::parse_scenario(&base)
            .map_err(|why| SweepError::Base(format!("{}: {why}", base.origin)))?;
        let methods: Vec<usize> = match header.methods {
            None => (0..scenario.runs.len()).collect(),
            Some(labels) => {
                if labels.is_empty() {
                    return Err(key_error("[sweep] methods", "empty: name at least one run"));
                }
                labels
                    .iter()
                    .map(|l| {
                        scenario
                            .runs
                            .iter()
                            .position(|r| &r.label == l)
                            .ok_or_else(|| {
                                let known: Vec<String> = scenario
                                    .runs
                                    .iter()
                                    .map(|r| crate::quoted(&r.label))
                                    .collect();
                                key_error(
                                    "[sweep] methods",
                                    format!(
                                        "{} is not a run of {} (its runs: {})",
                                        crate::quoted(l),
                                        base.origin,
                                        known.join(", ")
                                    ),
                                )
                            })
                    })
                    .collect::<Result<_, _>>()?
            }
        };
        let labels = methods
            .iter()
            .map(|&m: &usize| scenario.runs[m].label.clone())
            .collect();
        let file = Self {
            labels,
            name: header.name.unwrap_or_else(|| default_name.to_string()),
            base,
            mode: header.mode,
            samples,
            seed: header.seed,
            methods,
            set,
            vary,
            collect,
        };
        if file.mode == SweepMode::Grid {
            for v in &file.vary {
                if !matches!(v.distribution, Distribution::Values(_) | Distribution::Seed) {
                    return Err(key_error(
                        format!("[[vary]] {}", v.key),
                        "a grid takes values = [...] (or seed = true); uniform, normal and \
                         integers are for mode = \"monte_carlo\"",
                    ));
                }
            }
        }
        file.check_keys()?;
        Ok(file)
    }

    /// Applies each key alone, then the first run's values together, to the base scenario:
    /// a key that does not fit names itself.
    fn check_keys(&self) -> Result<(), SweepError> {
        let first = super::draw::sample(self, 0)?;
        for (key, path, value) in &self.set {
            super::run::check_one(self, key, path, value)?;
        }
        for (v, value) in self.vary.iter().zip(&first.values) {
            match &v.distribution {
                Distribution::Values(values) if v.size.is_none() => {
                    for value in values.iter().take(64) {
                        super::run::check_one(self, &v.key, &v.path, value)?;
                    }
                }
                _ => super::run::check_one(self, &v.key, &v.path, value)?,
            }
        }
        super::run::scenario_for(self, &first).map(|_| ())
    }

    /// The value lists of the grid's axes (empty for a Monte-Carlo sweep).
    pub(super) fn grid_axes(&self) -> Vec<usize> {
        self.vary
            .iter()
            .map(|v| match &v.distribution {
                Distribution::Values(values) => values.len(),
                _ => 1,
            })
            .collect()
    }
}

fn grid_size(vary: &[Vary], runs: Option<usize>) -> Result<usize, SweepError> {
    let mut n: usize = 1;
    for v in vary {
        if let (Distribution::Values(values), None) = (&v.distribution, v.size) {
            n = n
                .checked_mul(values.len())
                .filter(|&n| n <= MAX_RUNS)
                .ok_or_else(|| {
                    key_error(
                        "[[vary]]",
                        format!("the grid has more than {MAX_RUNS} runs"),
                    )
                })?;
        } else if let (Distribution::Values(_), Some(_)) = (&v.distribution, v.size) {
            return Err(key_error(
                format!("[[vary]] {}", v.key),
                "a grid axis is one list of values: size is for Monte-Carlo draws",
            ));
        }
    }
    match runs {
        Some(r) if r != n => Err(key_error(
            "[sweep] runs",
            format!("{r}, but the grid's lists make {n} combinations (leave runs out in a grid)"),
        )),
        _ => Ok(n),
    }
}

/// `base`: a shipped scenario's name, or a path to a scenario file (relative to the sweep
/// file's folder).
fn base_scenario(base: &str, dir: Option<&Path>) -> Result<BaseScenario, SweepError> {
    if let Ok(text) = crate::scenarios::shipped_text(base) {
        return Ok(BaseScenario {
            text: text.to_string(),
            dir: None,
            origin: format!("built-in scenario `{base}`"),
        });
    }
    let path = match dir {
        Some(d) if Path::new(base).is_relative() => d.join(base),
        _ => PathBuf::from(base),
    };
    if !path.is_file() {
        return Err(SweepError::Base(format!(
            "{} is neither a shipped scenario (`tompc list`) nor a file ({} not found)",
            crate::quoted(base),
            path.display()
        )));
    }
    let text = std::fs::read_to_string(&path)
        .map_err(|e| SweepError::Base(format!("reading {}: {e}", path.display())))?;
    Ok(BaseScenario {
        text,
        dir: path.parent().map(Path::to_path_buf),
        origin: path.display().to_string(),
    })
}
