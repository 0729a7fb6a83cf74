//! The constrained Panda reach: every shooting solver × every z-step route (closed-form
//! clamp, or each QP backend) against the reference optima of mim-solvers' CSQP and
//! Crocoddyl's BoxFDDP stored in `problems/tests/fixtures/constrained_reach.json`.
//!
//! ```text
//! cargo run --release -p tompc-examples --example constrained_reach [-- --mode linearized
//!     --variants speed,torque --solvers fddp,ilqr --routes box,dense --tolerance 1e-6
//!     --accuracy 1e-4 --fewest --unseen --cases speed-T50 --timed --no-guess --max-linearizations 6
//!     --write-plan DIR]
//! ```
//!
//! Per combination: status, ADMM iterations and linearisations, cost against the reference,
//! bound violation and dynamics gap, stationarity, active rows, QPs not solved and QPs solved
//! relaxed (the restoration), wall-clock time; then, with `--accuracy 1e-4`, the time
//! of the first solve (tolerances tightened tenfold until it holds) whose cost is within 1e-4
//! of the reference with violation ≤ 1e-4: the figure BENCHMARKS.md sets beside CSQP's.

use anyhow::{anyhow, bail, Result};
use clap::Parser;
use std::sync::Arc;
use tompc_admm::{AdmmMode, AdmmSettings};
use tompc_ddp::ShootingKind;
use tompc_multibody::Model;
use tompc_problems::panda::{
    reference_cost, solve_reach_case_with, unseen_cases, ReachBounds, ReachCase, ReachSolve,
};
use tompc_qp_backends::QpBackendKind;

#[derive(Parser)]
#[command(about = "constrained Panda reach against CSQP / BoxFDDP")]
struct Args {
    /// "interior_point" (the library's default), "linearized" or "paper".
    #[arg(long, default_value = "interior_point")]
    mode: String,
    /// Variants, comma separated (speed, torque, position, mixed).
    #[arg(long, default_value = "speed,torque,position,mixed")]
    variants: String,
    /// Shooting solvers (fddp, ddp, ilqr).
    #[arg(long, default_value = "fddp,ddp,ilqr")]
    solvers: String,
    /// z-step routes: box (closed form), dense, clarabel, osqp.
    #[arg(long, default_value = "box,dense,clarabel,osqp")]
    routes: String,
    /// Primal tolerance (row units) and stationarity tolerance of the certificate.
    #[arg(long, default_value_t = 1e-7)]
    tolerance: f64,
    /// Initial ρ (default: the ADMM default).
    #[arg(long)]
    rho: Option<f64>,
    /// Adaptive ρ (residual balancing).
    #[arg(long)]
    adaptive: bool,
    /// Row window of the linearized mode (default: the ADMM default).
    #[arg(long)]
    row_window: Option<f64>,
    /// ADMM iteration budget.
    #[arg(long, default_value_t = 20000)]
    max_iterations: usize,
    /// Linearisation budget of the solve (`--fewest` sets its own).
    #[arg(long, default_value_t = 500)]
    max_linearizations: usize,
    /// Also measure the time to reach this accuracy (cost and violation).
    #[arg(long)]
    accuracy: Option<f64>,
    /// With --accuracy: the fewest linearisations that reach it (at the accuracy as the
    /// tolerance), as CSQP's side is measured (the fewest SQP iterations), instead of
    /// tightening the tolerance.
    #[arg(long)]
    fewest: bool,
    /// The held-out cases (`problems/tests/fixtures/constrained_reach_unseen.json`) instead
    /// of the fixture's variants.
    #[arg(long)]
    unseen: bool,
    /// With --unseen: only these held-out cases (comma separated names).
    #[arg(long, requires = "unseen")]
    cases: Option<String>,
    /// Also print the fastest of three solves at `--tolerance`.
    #[arg(long)]
    timed: bool,
    /// Linearized mode: no active-set guess of the z-step (every z-step whose input leaves
    /// the set goes through the backend).
    #[arg(long)]
    no_guess: bool,
    /// Write each plan to DIR/<case>-<solver>-<route>.json (`{"xs", "us"}`), e.g. for
    /// `bench/constrained/run.sh --check-plan CASE FILE`.
    #[arg(long, value_name = "DIR")]
    write_plan: Option<std::path::PathBuf>,
}

/// One combination of the sweep: a reach (a fixture variant or a held-out case), a shooting
/// solver and a z-step route (`None`: the closed-form box clamp).
#[derive(Clone, Copy)]
struct Case<'a> {
    name: &'a str,
    reach: &'a ReachCase,
    shooting: ShootingKind,
    route: Option<QpBackendKind>,
    /// The z-step's active-set guess (linearized mode).
    guess: bool,
}

fn solve(model: &Arc<Model>, case: Case, settings: &AdmmSettings) -> Result<ReachSolve> {
    solve_reach_case_with(
        model.clone(),
        case.reach,
        case.shooting,
        case.route,
        *settings,
        case.guess,
    )
    .map_err(|e| anyhow!("{e}"))
}

fn parse_list<T>(s: &str, f: impl Fn(&str) -> Result<T>) -> Result<Vec<T>> {
    s.split(',').map(|p| f(p.trim())).collect()
}

fn main() -> std::process::ExitCode {
    tompc_app::exit_code(run())
}

/// The parsed command-line lists and mode.
struct Choices {
    mode: AdmmMode,
    variants: Vec<ReachBounds>,
    solvers: Vec<ShootingKind>,
    routes: Vec<Option<QpBackendKind>>,
}

impl Choices {
    fn parse(args: &Args) -> Result<Self> {
        let mode = match args.mode.as_str() {
            "linearized" => AdmmMode::Linearized,
            "paper" => AdmmMode::Paper,
            "interior_point" | "ipm" => AdmmMode::InteriorPoint,
            m => bail!("unknown mode '{m}' (linearized, paper, interior_point)"),
        };
        let variants = parse_list(&args.variants, |s| {
            ReachBounds::ALL
                .into_iter()
                .find(|v| v.name() == s)
                .ok_or_else(|| anyhow!("unknown variant '{s}'"))
        })?;
        let solvers = parse_list(&args.solvers, |s| match s {
            "fddp" => Ok(ShootingKind::Fddp),
            "ddp" => Ok(ShootingKind::Ddp),
            "ilqr" => Ok(ShootingKind::Ilqr),
            _ => bail!("unknown solver '{s}' (fddp, ddp, ilqr)"),
        })?;
        let routes = parse_list(&args.routes, |s| match s {
            "box" => Ok(None),
            _ => QpBackendKind::ALL
                .into_iter()
                .find(|k| k.name() == s)
                .map(Some)
                .ok_or_else(|| anyhow!("unknown route '{s}'")),
        })?;
        Ok(Self {
            mode,
            variants,
            solvers,
            routes,
        })
    }
}

/// The ADMM settings of the command line at tolerance `tol`.
fn admm_settings(args: &Args, mode: AdmmMode, tol: f64) -> AdmmSettings {
    let mut s = AdmmSettings {
        mode,
        max_iterations: args.max_iterations,
        max_linearizations: args.max_linearizations,
        primal_tolerance: tol,
        dual_tolerance: tol,
        stationarity_tolerance: tol,
        adaptive_rho: args.adaptive,
        ..AdmmSettings::paper()
    };
    if let Some(r) = args.rho {
        s.rho = r;
    }
    if let Some(w) = args.row_window {
        s.row_window = w;
    }
    s
}

fn print_header() {
    println!(
        "{:<13} {:<5} {:<9} {:<13} {:>6} {:>4} {:>10} {:>9} {:>9} {:>9} {:>9} {:>7} {:>7} {:>10}",
        "variant",
        "solv",
        "route",
        "status",
        "iter",
        "lin",
        "cost rel",
        "viol",
        "gap",
        "stat",
        "active",
        "qp fail",
        "relaxed",
        "ms"
    );
}

/// The plan of `o` as `{"xs": [...], "us": [...]}` in `dir`.
fn write_plan(dir: &std::path::Path, case: Case, o: &ReachSolve) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| anyhow!("--write-plan {}: {e}", dir.display()))?;
    let route = case.route.map_or("box", |k| k.name());
    let path = dir.join(format!("{}-{}-{route}.json", case.name, case.shooting));
    let json = serde_json::json!({"xs": o.plan.xs, "us": o.plan.us});
    std::fs::write(&path, json.to_string())
        .map_err(|e| anyhow!("--write-plan {}: {e}", path.display()))?;
    println!("    plan written to {}", path.display());
    Ok(())
}

/// One table row: the case, its solve and its cost relative to the reference.
fn print_row(case: Case, o: &ReachSolve, rel: f64) {
    println!(
        "{:<13} {:<5} {:<9} {:<13} {:>6} {:>4} {:>10.2e} {:>9.1e} {:>9.1e} {:>9.1e} {:>9} {:>7} {:>7} {:>10.1}",
        case.name,
        case.shooting,
        case.route.map_or("box", |k| k.name()),
        o.report.status,
        o.report.iterations,
        o.report.linearizations,
        rel,
        o.violation,
        o.gap,
        o.report.kkt.map_or(f64::NAN, |k| k.stationarity),
        o.report.kkt.map_or(0, |k| k.active_rows),
        o.report.z_step_failures,
        o.report.relaxed_qps,
        o.seconds * 1e3
    );
}

/// Tightens the tolerance tenfold (five times at most) until a solve is within `acc` of the
/// reference cost with violation and gap ≤ `acc`, and prints the fastest of three solves there.
fn time_to_accuracy(
    model: &Arc<Model>,
    case: Case,
    reference: f64,
    acc: f64,
    settings: impl Fn(f64) -> AdmmSettings,
) -> Result<()> {
    let mut tol = acc;
    let mut found = None;
    for _ in 0..5 {
        let o = solve(model, case, &settings(tol))?;
        let ok = ((o.cost - reference) / reference).abs() <= acc && o.violation.max(o.gap) <= acc;
        if ok {
            // the fastest of three solves at this tolerance
            let best = (0..3)
                .map(|_| solve(model, case, &settings(tol)))
                .collect::<Result<Vec<_>>>()?
                .into_iter()
                .map(|o| o.seconds)
                .fold(f64::INFINITY, f64::min);
            found = Some((tol, best));
            break;
        }
        tol *= 0.1;
    }
    match found {
        Some((tol, s)) => {
            println!("    to {acc:e}: {:.1} ms (tolerance {tol:e})", s * 1e3)
        }
        None => println!("    to {acc:e}: not reached down to tolerance {tol:e}"),
    }
    Ok(())
}

/// The fewest linearisations (1, 2, …, 200) after which a solve is within `acc` of the
/// reference cost with violation and gap ≤ `acc`; prints the fastest of three such solves.
fn fewest_to_accuracy(
    model: &Arc<Model>,
    case: Case,
    reference: f64,
    acc: f64,
    settings: impl Fn(usize) -> AdmmSettings,
) -> Result<()> {
    for n in 1..=200 {
        let o = solve(model, case, &settings(n))?;
        let ok = ((o.cost - reference) / reference).abs() <= acc && o.violation.max(o.gap) <= acc;
        if ok {
            let best = (0..3)
                .map(|_| solve(model, case, &settings(n)))
                .collect::<Result<Vec<_>>>()?
                .into_iter()
                .map(|o| o.seconds)
                .fold(f64::INFINITY, f64::min);
            println!("    to {acc:e}: {:.2} ms ({n} linearisations)", best * 1e3);
            return Ok(());
        }
    }
    println!("    to {acc:e}: not reached in 200 linearisations");
    Ok(())
}

fn run() -> Result<()> {
    let args = Args::parse();
    let model = Arc::new(Model::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../problems/assets/panda.urdf"
    ))?);
    let choices = Choices::parse(&args)?;
    let settings = |tol: f64| admm_settings(&args, choices.mode, tol);
    print_header();
    // the fixture's variants at T = 30, or the held-out cases with their CSQP optima
    let reaches: Vec<(String, ReachCase, f64)> = if args.unseen {
        let cases = unseen_cases().map_err(|e| anyhow!("{e}"))?;
        let wanted: Option<Vec<&str>> = args
            .cases
            .as_deref()
            .map(|names| names.split(',').map(str::trim).collect());
        if let Some(unknown) = wanted
            .iter()
            .flatten()
            .find(|n| !cases.iter().any(|c| c.name == **n))
        {
            let known: Vec<&str> = cases.iter().map(|c| c.name.as_str()).collect();
            bail!(
                "--cases: no held-out case `{unknown}` (known: {})",
                known.join(", ")
            );
        }
        cases
            .into_iter()
            .filter(|c| wanted.as_ref().is_none_or(|w| w.contains(&c.name.as_str())))
            .map(|c| (c.name, c.case, c.csqp_cost))
            .collect()
    } else {
        choices
            .variants
            .iter()
            .map(|v| {
                Ok((
                    v.name().to_string(),
                    v.case(30),
                    reference_cost(*v).map_err(|e| anyhow!("{e}"))?,
                ))
            })
            .collect::<Result<_>>()?
    };
    for (name, reach, reference) in &reaches {
        for &shooting in &choices.solvers {
            for &route in &choices.routes {
                if route.is_some_and(|k| !k.is_available()) {
                    continue;
                }
                let case = Case {
                    name,
                    reach,
                    shooting,
                    route,
                    guess: !args.no_guess,
                };
                let o = solve(&model, case, &settings(args.tolerance))?;
                let rel = (o.cost - reference) / reference;
                print_row(case, &o, rel);
                if let Some(dir) = &args.write_plan {
                    write_plan(dir, case, &o)?;
                }
                if args.timed {
                    let best = (0..3)
                        .map(|_| solve(&model, case, &settings(args.tolerance)))
                        .collect::<Result<Vec<_>>>()?
                        .into_iter()
                        .map(|o| o.seconds)
                        .fold(f64::INFINITY, f64::min);
                    println!(
                        "    at tolerance {:e}: {:.2} ms (fastest of 3)",
                        args.tolerance,
                        best * 1e3
                    );
                }
                if let Some(acc) = args.accuracy {
                    if args.fewest {
                        fewest_to_accuracy(&model, case, *reference, acc, |n| AdmmSettings {
                            max_linearizations: n,
                            ..settings(acc)
                        })?;
                    } else {
                        time_to_accuracy(&model, case, *reference, acc, settings)?;
                    }
                }
            }
        }
    }
    Ok(())
}
