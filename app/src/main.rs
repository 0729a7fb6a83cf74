//! `tompc`: the command-line program of the tompc framework.
//!
//! The main job: the paper's scenarios in simulation (`tompc scenario NAME`, `tompc table1`,
//! `tompc table2`, `tompc list`; `tompc replay` for a run's 3D page), and sweeps of a scenario over many runs (`tompc sweep`). Also: the small built-in problems with any shooting solver
//! (`tompc solve`) and URDF inspection (`tompc inspect-urdf`).

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use std::ops::ControlFlow;
use std::time::Instant;
use tompc_core::{Dynamics, Iteration, Problem, ShootingSettings, ShootingSolver, Trajectory};
use tompc_ddp::{Shooting, ShootingKind};
use tompc_toy_problems::{cartpole_swing_up, pendulum_swing_up, CartPole, Pendulum};

#[derive(Parser)]
#[command(
    name = "tompc",
    version,
    about = "Constrained optimal control and MPC for robots"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// `--collision` of `inspect-urdf`.
#[derive(Clone, Copy, ValueEnum)]
enum CollisionArg {
    /// Meshes skipped with a warning.
    Primitives,
    /// Each mesh as its convex hull.
    Convex,
    /// Each mesh as the capsule fitted around its hull.
    Capsules,
}

impl CollisionArg {
    fn mode(self) -> tompc_multibody::CollisionMode {
        match self {
            CollisionArg::Primitives => tompc_multibody::CollisionMode::Primitives,
            CollisionArg::Convex => tompc_multibody::CollisionMode::Convex,
            CollisionArg::Capsules => tompc_multibody::CollisionMode::Capsules,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Solve a built-in swing-up problem and print the per-iteration log.
    Solve {
        /// Which problem.
        #[arg(long, value_enum, default_value_t = DemoProblem::Cartpole)]
        problem: DemoProblem,
        /// Which shooting solver.
        #[arg(long, value_enum, default_value_t = Solver::Fddp)]
        solver: Solver,
        /// Number of knots T (Δt = 0.05 s).
        #[arg(long, default_value_t = 60)]
        horizon: usize,
        /// Iteration budget.
        #[arg(long, default_value_t = 200)]
        max_iterations: usize,
        /// Wall-clock budget of the solve (ms): it then ends with status `deadline`.
        #[arg(long)]
        deadline_ms: Option<f64>,
    },
    /// Print a URDF's joint tree, masses, limits, collision geometry (with each mesh's hull and
    /// capsule fit) and warnings.
    InspectUrdf {
        /// Path of the URDF file.
        file: std::path::PathBuf,
        /// What `<mesh>` collisions become: skipped (primitives), convex hulls, or capsules
        /// fitted around the hulls.
        #[arg(long, value_enum, default_value_t = CollisionArg::Convex)]
        collision: CollisionArg,
        /// A directory holding ROS packages, searched for `package://NAME/...` before
        /// ROS_PACKAGE_PATH (repeatable).
        #[arg(long = "package-path", value_name = "DIR")]
        package_paths: Vec<std::path::PathBuf>,
    },
    /// Runs one of the paper's scenarios (see `tompc list`) and writes summary.json, CSV logs
    /// and PNG figures.
    Scenario {
        /// Scenario name (`tompc list`).
        name: String,
        /// A scenario file to use instead of the shipped one (copy and edit one of
        /// configs/scenarios/*.toml).
        #[arg(long)]
        config: Option<std::path::PathBuf>,
        /// Output folder (default: out/NAME/).
        #[arg(long)]
        out: Option<std::path::PathBuf>,
        /// Simulated seconds per run instead of the file's duration (quick looks).
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
    },
    /// Scenario 1 (obstacle avoidance): FDDP-barrier against ADMM, printed as Table I.
    Table1 {
        /// Output folder (default: out/obstacle-avoidance/).
        #[arg(long)]
        out: Option<std::path::PathBuf>,
        /// Simulated seconds per run instead of the file's duration.
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
    },
    /// Scenario 4 (hybrid motion-force wiping): oaMPC against ToMPC, printed as Table II.
    Table2 {
        /// Output folder (default: out/hybrid-wiping/).
        #[arg(long)]
        out: Option<std::path::PathBuf>,
        /// Simulated seconds per run instead of the file's duration.
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
    },
    /// Runs a sweep file (docs/sweep.md): a base scenario many times with varied parameters
    /// (grid or seeded Monte-Carlo), over the machine's cores; writes sweep.csv (one row per
    /// run and method), summary.json (distributions per method) and distribution figures.
    Sweep {
        /// The sweep file (e.g. configs/sweeps/scenario1_monte_carlo.toml).
        file: std::path::PathBuf,
        /// Output folder (default: out/sweeps/NAME/).
        #[arg(long)]
        out: Option<std::path::PathBuf>,
        /// Threads running runs at once (default: one per core); the rows do not depend on it.
        #[arg(long, short = 'j', default_value_t = 0)]
        threads: usize,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Run only run I (from 0) and print its rows, writing nothing (with --json: as JSON,
        /// one array).
        #[arg(long, value_name = "I")]
        run: Option<usize>,
        /// With --run: print the rows as JSON.
        #[arg(long, requires = "run")]
        json: bool,
    },
    /// Lists the shipped scenarios.
    List,
    /// Writes the 3D replay page of a replay log (`replay.json`, as `tompc scenario` writes
    /// beside its outputs, or from another plant), or prints the log's forward kinematics.
    Replay {
        /// The replay log.
        log: std::path::PathBuf,
        /// The scenario file, when the log's scenario is not a shipped one.
        #[arg(long)]
        config: Option<std::path::PathBuf>,
        /// The page to write (default: replay.html beside the log).
        #[arg(long)]
        out: Option<std::path::PathBuf>,
        /// Instead of a page, print as JSON the placements of every collision geometry at
        /// the rows nearest these times (s, comma-separated), from the model's kinematics.
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        fk_check: Option<Vec<f64>>,
        /// The run (of the log, from 0) of --fk-check.
        #[arg(long, default_value_t = 0)]
        run: usize,
    },
    /// The controller of one scenario run as a process for any plant: state lines in on
    /// stdin, command lines out on stdout (line JSON, docs/protocol.md); logs go to stderr.
    #[command(group(clap::ArgGroup::new("source").required(true).args(["scenario", "config"])))]
    Control {
        /// A shipped scenario (`tompc list`).
        #[arg(long)]
        scenario: Option<String>,
        /// A scenario file instead of a shipped one.
        #[arg(long)]
        config: Option<std::path::PathBuf>,
        /// Which `[[runs]]` entry, from 0 (default: the first MPC run).
        #[arg(long)]
        run: Option<usize>,
        /// Write a summary line after the last command (at end of input).
        #[arg(long)]
        summary: bool,
        #[command(flatten)]
        timing: ControlTiming,
    },
}

/// How `tompc control` runs the MPC against the plant's clock.
#[derive(clap::Args, Debug, Clone)]
struct ControlTiming {
    /// Run the MPC in a worker thread: every state line is answered at once (PD around the
    /// newest plan), plans arrive when they are done (docs/protocol.md, "Real time").
    #[arg(long)]
    realtime: bool,
    /// Time between MPC calls (s), 0 = as fast as the worker can (default: the scenario's).
    #[arg(long, allow_negative_numbers = true)]
    mpc_period: Option<f64>,
    /// Wall-clock budget of each warm MPC call (s; default with --realtime: 0.8 × the MPC
    /// period, or of the knot step at period 0; synchronous: the solver's own).
    #[arg(long, allow_negative_numbers = true)]
    deadline: Option<f64>,
    /// Plan from the measured state, not from the state predicted at the time the plan takes
    /// effect (real time only; prediction is on by default there).
    #[arg(long)]
    no_latency_compensation: bool,
    /// Run the serving thread under SCHED_FIFO at this priority (1-99; needs root or
    /// CAP_SYS_NICE); the MPC worker keeps the ordinary policy.
    #[arg(long)]
    rt_priority: Option<i32>,
}

impl ControlTiming {
    /// The run's plant-rate settings with these flags applied.
    fn apply(&self, mut rate: tompc_mpc::ControllerSettings) -> tompc_mpc::ControllerSettings {
        if self.realtime {
            rate.execution = tompc_mpc::Execution::Realtime;
            rate.latency_compensation = !self.no_latency_compensation;
        }
        if let Some(p) = self.mpc_period {
            rate.mpc_period = p;
        }
        if let Some(d) = self.deadline {
            rate.deadline = tompc_mpc::Deadline::Seconds(d);
        }
        rate
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum DemoProblem {
    Pendulum,
    Cartpole,
}

#[derive(Clone, Copy, ValueEnum)]
enum Solver {
    Fddp,
    Ddp,
    Ilqr,
}

impl From<Solver> for ShootingKind {
    fn from(s: Solver) -> Self {
        match s {
            Solver::Fddp => ShootingKind::Fddp,
            Solver::Ddp => ShootingKind::Ddp,
            Solver::Ilqr => ShootingKind::Ilqr,
        }
    }
}

fn run_solve<D: Dynamics>(
    mut problem: Problem<D>,
    solver: Solver,
    max_iterations: usize,
    deadline_ms: Option<f64>,
) -> Result<()> {
    let settings = ShootingSettings {
        max_iterations,
        deadline_ms,
        ..ShootingSettings::default()
    };
    settings.validate()?;
    for w in tompc_app::warnings::solve_command(max_iterations, deadline_ms) {
        eprintln!("warning: {w}");
    }
    let mut solver = Shooting::new(solver.into(), settings);
    let u0 = vec![0.0; problem.nu()];
    let mut traj = Trajectory::constant(problem.x0(), &u0, problem.horizon());
    println!(
        "{:>5} {:>14} {:>10} {:>10} {:>8} {:>9}",
        "iter", "cost", "gap", "stop", "step", "reg"
    );
    // each iteration is printed as it ends (the solver's observer)
    let mut progress = |it: Iteration<'_>| {
        if let Iteration::Shooting(l) = it {
            println!(
                "{:>5} {:>14.6e} {:>10.2e} {:>10.2e} {:>8.4} {:>9.1e}",
                l.iteration, l.cost, l.gap, l.stop, l.step, l.regularization
            );
        }
        ControlFlow::Continue(())
    };
    let start = Instant::now();
    let report = solver
        .solve_with(&mut problem, None, &mut traj, &settings, &mut progress)?
        .report;
    let elapsed = start.elapsed();
    println!(
        "{}: {} after {} iterations, cost {:.6e}, {:.3} ms",
        solver.name(),
        report.status,
        report.iterations,
        report.cost,
        elapsed.as_secs_f64() * 1e3
    );
    if let Some(x) = traj.xs.last() {
        let x: Vec<String> = x.iter().map(|v| format!("{v:.4}")).collect();
        println!("final state: [{}]", x.join(", "));
    }
    Ok(())
}

/// Runs a scenario file with a progress bar, writes its outputs and returns the records. The
/// file must be the scenario `name` (a `--config` runs under its own name only).
fn run_scenario_cli(
    name: &str,
    config: Option<&std::path::Path>,
    out: Option<std::path::PathBuf>,
    duration: Option<f64>,
) -> Result<(
    tompc_app::scenarios::ScenarioFile,
    Vec<tompc_app::scenarios::RunRecord>,
    std::path::PathBuf,
)> {
    use tompc_app::scenarios;
    let (file, origin) = match config {
        Some(path) => (scenarios::load(path)?, path.display().to_string()),
        None => (
            scenarios::find(name)?,
            format!("built-in scenario `{name}`"),
        ),
    };
    let named = &file.header.name;
    anyhow::ensure!(
        named == name,
        "{origin} is the scenario `{named}`, not `{name}`: run `tompc scenario {named} --config \
         {origin}` (or rename it in its [scenario] name)"
    );
    for w in &file.warnings {
        eprintln!("warning: {origin}: {w}");
    }
    let dir = out.unwrap_or_else(|| std::path::Path::new("out").join(&file.header.name));
    let bar = tompc_app::plots::progress_bar(file.runs.len() as u64, &file.header.name);
    let records = scenarios::run_scenario(&file, duration, |r| {
        bar.set_message(format!("{}: {} done", file.header.name, r.spec.label));
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    for w in scenarios::write_outputs(&file, &records, &dir)? {
        eprintln!("warning: {w}");
    }
    Ok((file, records, dir))
}

/// Prints every run's first error; fails if a run never produced a plan (every MPC call
/// refused: an input problem such as an obstacle inside a link at the start). A run whose
/// solver failed on some calls only (a baseline that ends in collision) is reported, not failed:
/// its table row and files show how far it got.
fn failed_runs(records: &[tompc_app::scenarios::RunRecord]) -> Result<()> {
    let mut dead = 0;
    for r in records {
        let s = &r.summary;
        if let Some(e) = &s.first_error {
            eprintln!(
                "error in run {} ({} of {} MPC calls failed), first: {e}",
                tompc_app::quoted(&r.spec.label),
                s.solver_errors,
                s.mpc_calls
            );
            dead += usize::from(s.solver_errors >= s.mpc_calls);
        }
    }
    anyhow::ensure!(
        dead == 0,
        "{dead} of {} runs never produced a plan (their first errors are above)",
        records.len()
    );
    Ok(())
}

/// `tompc sweep`: the whole sweep with a progress bar and its outputs, or one run's rows.
fn run_sweep_cli(
    path: &std::path::Path,
    out: Option<std::path::PathBuf>,
    threads: usize,
    quiet: bool,
    run: Option<usize>,
    json: bool,
) -> Result<()> {
    use tompc_app::sweep;
    let file = sweep::SweepFile::load(path)?;
    if let Some(index) = run {
        let rows = sweep::run_sample(&file, index)?;
        if json {
            println!("{}", serde_json::to_string(&rows)?);
        } else {
            print!("{}", sweep::csv(&file, &rows));
        }
        return Ok(());
    }
    let dir = out.unwrap_or_else(|| std::path::Path::new("out/sweeps").join(&file.name));
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        tompc_app::plots::progress_bar(file.samples as u64, &file.name)
    };
    let start = Instant::now();
    let rows = sweep::run_sweep(&file, threads, &|_| bar.inc(1))?;
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();
    for w in sweep::write_outputs(&file, &rows, &dir)? {
        eprintln!("warning: {w}");
    }
    let summary = sweep::summary(&file, &rows);
    println!(
        "sweep {}: {} runs of {} ({} methods each) in {elapsed:.1} s",
        file.name,
        file.samples,
        file.base.origin,
        file.methods.len()
    );
    print!("{}", sweep::summary_table(&summary));
    println!("outputs in {}", dir.display());
    let errors: usize = summary.methods.iter().map(|m| m.errors).sum();
    if let Some(r) = rows.iter().find(|r| r.error.is_some()) {
        eprintln!(
            "{errors} of {} rows failed; the first (run {}, {}): {}",
            rows.len(),
            r.index,
            tompc_app::quoted(&r.run),
            r.error.as_deref().unwrap_or("")
        );
    }
    anyhow::ensure!(
        errors < rows.len(),
        "every run failed (the first error is above)"
    );
    Ok(())
}

/// `tompc control`: builds the run's controller and serves the protocol on stdin/stdout.
fn run_control(
    scenario: Option<String>,
    config: Option<std::path::PathBuf>,
    run: Option<usize>,
    summary: bool,
    timing: ControlTiming,
) -> Result<()> {
    use tompc_app::{control, scenarios};
    let (file, origin) = match (&scenario, &config) {
        (_, Some(path)) => (scenarios::load(path)?, path.display().to_string()),
        (Some(name), None) => (
            scenarios::find(name)?,
            format!("built-in scenario `{name}`"),
        ),
        (None, None) => anyhow::bail!("give --scenario NAME or --config FILE"),
    };
    for w in &file.warnings {
        eprintln!("warning: {origin}: {w}");
    }
    let index = match run {
        Some(i) => i,
        None => file
            .runs
            .iter()
            .position(|r| r.controller == scenarios::ControllerKind::Mpc)
            .with_context(|| format!("{origin} has no MPC run"))?,
    };
    let setup =
        scenarios::RunSetup::new(&file, index).with_context(|| format!("{origin}, run {index}"))?;
    if let Some(p) = timing.rt_priority {
        if let Err(e) = tompc_mpc::realtime::set_realtime_priority(p) {
            eprintln!("warning: tompc control: {e}; serving under the ordinary policy");
        }
    }
    let rate = timing.apply(setup.rate.clone());
    let mut controller = setup
        .controller_with(rate.clone())
        .with_context(|| format!("{origin}, run {index}"))?;
    let motion = setup.obstacle_motion();
    let hello = control::hello(&setup, &rate, &file.header.name, index, file.plant.dt);
    eprintln!(
        "tompc control: {} run {index} ({}), {} joints, {} MPC, every {} s; reading states on stdin",
        file.header.name,
        setup.spec.label,
        hello.joints.len(),
        hello.execution,
        rate.mpc_period
    );
    let stdin = std::io::stdin().lock();
    let stdout = std::io::BufWriter::new(std::io::stdout().lock());
    let served = control::serve(
        &mut controller,
        motion.as_ref(),
        &hello,
        stdin,
        stdout,
        summary,
    )?;
    eprintln!(
        "tompc control: end of input after {} commands and {} error lines",
        served.commands, served.errors
    );
    Ok(())
}

fn main() -> std::process::ExitCode {
    tompc_app::exit_code(run())
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Solve {
            problem,
            solver,
            horizon,
            max_iterations,
            deadline_ms,
        } => {
            anyhow::ensure!(horizon > 0, "the horizon must be at least 1");
            match problem {
                DemoProblem::Pendulum => run_solve(
                    pendulum_swing_up(Pendulum::default(), horizon)?,
                    solver,
                    max_iterations,
                    deadline_ms,
                ),
                DemoProblem::Cartpole => run_solve(
                    cartpole_swing_up(CartPole::default(), horizon)?,
                    solver,
                    max_iterations,
                    deadline_ms,
                ),
            }
        }
        Command::List => {
            for (name, file, description) in tompc_app::scenarios::list_scenarios()? {
                println!("{name:<24} {description}  ({file})");
            }
            Ok(())
        }
        Command::Scenario {
            name,
            config,
            out,
            duration,
        } => {
            let (file, records, dir) = run_scenario_cli(&name, config.as_deref(), out, duration)?;
            println!("{}: {}", file.header.name, file.header.description);
            match file.header.table.as_deref() {
                Some("table1") => print!("{}", tompc_app::scenarios::table1(&records)),
                Some("table2") => print!("{}", tompc_app::scenarios::table2(&records)),
                _ => {}
            }
            print!("{}", tompc_app::scenarios::summary_table(&records));
            println!("outputs in {}", dir.display());
            failed_runs(&records)
        }
        Command::Table1 { out, duration } => {
            let (_, records, dir) = run_scenario_cli("obstacle-avoidance", None, out, duration)?;
            println!("Table I: minimum distance and computation time, Scenario 1 (closed loop, simulated)");
            print!("{}", tompc_app::scenarios::table1(&records));
            println!("outputs in {}", dir.display());
            failed_runs(&records)
        }
        Command::Table2 { out, duration } => {
            let (_, records, dir) = run_scenario_cli("hybrid-wiping", None, out, duration)?;
            println!("Table II: hybrid motion-force wiping, Scenario 4 (closed loop, simulated)");
            print!("{}", tompc_app::scenarios::table2(&records));
            println!("outputs in {}", dir.display());
            failed_runs(&records)
        }
        Command::Sweep {
            file,
            out,
            threads,
            quiet,
            run,
            json,
        } => run_sweep_cli(&file, out, threads, quiet, run, json),
        Command::Control {
            scenario,
            config,
            run,
            summary,
            timing,
        } => run_control(scenario, config, run, summary, timing),
        Command::InspectUrdf {
            file,
            collision,
            package_paths,
        } => inspect_urdf(&file, collision, package_paths),
        Command::Replay {
            log,
            config,
            out,
            fk_check,
            run,
        } => match fk_check {
            Some(times) => {
                use tompc_app::replay;
                let log_data = replay::ReplayLog::read(&log)?;
                let file = replay::scenario_of(&log_data, config.as_deref())?;
                let fk = replay::fk_check(&log_data, &file, run, &times)?;
                println!("{}", serde_json::to_string(&fk)?);
                Ok(())
            }
            None => {
                let page = tompc_app::replay::write_page(&log, config.as_deref(), out.as_deref())?;
                println!("{}", page.display());
                Ok(())
            }
        },
    }
}

/// `tompc inspect-urdf`: the model's summary, meshes read as `collision` says.
fn inspect_urdf(
    file: &std::path::Path,
    collision: CollisionArg,
    package_paths: Vec<std::path::PathBuf>,
) -> Result<()> {
    let options = tompc_multibody::UrdfOptions {
        collision: collision.mode(),
        package_paths,
        ..Default::default()
    };
    let model = tompc_multibody::Model::from_urdf_file_with(file, &options)
        .with_context(|| format!("reading {}", file.display()))?;
    print!("{}", model.summary());
    Ok(())
}
