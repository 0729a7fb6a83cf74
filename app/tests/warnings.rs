//! The warnings for values that are legal but almost surely a mistake (`tompc_app::warnings`):
//! every shipped scenario and solver config is clean, and each rule fires on a file edited to
//! break it, naming its key.

use tompc_app::scenarios::{ScenarioFile, SHIPPED};
use tompc_app::warnings;

const SCENARIO_1: &str = include_str!("../../configs/scenarios/obstacle-avoidance.toml");
const UR5E: &str = include_str!("../../configs/scenarios/ur5e-task-oriented.toml");
const WIPING: &str = include_str!("../../configs/scenarios/hybrid-wiping.toml");
const SWAP_BACKENDS: &str = include_str!("../../configs/swap_backends.toml");

fn edited(base: &str, from: &str, to: &str) -> ScenarioFile {
    assert!(base.contains(from), "the base file has no {from:?}");
    ScenarioFile::from_toml_str(&base.replacen(from, to, 1))
        .unwrap_or_else(|e| panic!("{to:?} was refused: {e}"))
}

/// `file` warns about `key` (and only that rule's key is asked for: other warnings may come).
fn warns(file: &ScenarioFile, key: &str, why: &str) {
    assert!(
        file.warnings
            .iter()
            .any(|w| w.starts_with(key) && w.contains(why)),
        "no warning on {key:?} saying {why:?}: {:?}",
        file.warnings
    );
}

#[test]
fn every_shipped_scenario_is_clean() {
    for (name, text) in SHIPPED {
        let f = ScenarioFile::from_toml_str(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(f.warnings.is_empty(), "{name}: {:?}", f.warnings);
        assert!(warnings::scenario(&f).is_empty(), "{name}");
    }
}

#[test]
fn the_shipped_solver_config_is_clean() {
    let c = tompc_solvers::SolverConfig::from_toml_str(SWAP_BACKENDS).expect("valid");
    for needs_qp in [false, true] {
        let w = warnings::solver_config("", &c, needs_qp);
        assert!(w.is_empty(), "{w:?}");
    }
}

#[test]
fn a_goal_beyond_the_arms_reach() {
    // the Panda reaches about 1.2 m from its shoulder; 2 m sideways is out of reach
    let f = edited(
        SCENARIO_1,
        "goal_offset = [0.0, 0.3, -0.1]",
        "goal_offset = [0.0, 2.0, -0.1]",
    );
    warns(&f, "[task] goal_offset", "beyond its reach");
    // a reach computed from the chain, not per robot: the UR5e's is its own
    let model = &f.robot.model;
    let frame = model.frame_id("panda_tcp").expect("tool frame");
    let (_, panda) = warnings::arm_reach(model, frame).expect("a reach");
    assert!((1.0..1.5).contains(&panda), "{panda}");
    let ur5e = ScenarioFile::from_toml_str(UR5E).expect("valid");
    let frame = ur5e
        .robot
        .model
        .frame_id(&ur5e.controller.task.tool_frame)
        .expect("tool frame");
    let (_, reach) = warnings::arm_reach(&ur5e.robot.model, frame).expect("a reach");
    // an upper bound (the offsets' norms summed): the UR5e's 0.85 m is within it
    assert!((0.85..1.5).contains(&reach) && reach != panda, "{reach}");
    // a wiping circle wider than the arm
    let f = edited(WIPING, "radius = 0.12", "radius = 1.5");
    warns(&f, "[task] radius", "beyond its reach");
}

#[test]
fn pd_gains_absurd_or_unstable_at_1_khz() {
    let f = edited(
        SCENARIO_1,
        "[controller]\n",
        "[controller]\npd = { kp = [2e6], kd = [10.0] }\n",
    );
    warns(&f, "[controller.pd] kp", "above");
    // legal numbers that make the 1 kHz loop unstable on the Panda's wrist
    let f = edited(
        SCENARIO_1,
        "[controller]\n",
        "[controller]\npd = { kp = [100.0], kd = [500.0] }\n",
    );
    warns(&f, "[controller.pd]", "unstable");
    assert!(
        !f.warnings.iter().any(|w| w.contains("above")),
        "{:?}",
        f.warnings
    );
    // the rule reads the plant's inertia: the UR5e's wrist (2.6e-4 kg·m² in its URDF) is
    // stable at K_d = 2 only with the rotor armature the shipped file gives the plant
    let f = edited(
        UR5E,
        "armature = [0.1]              # the gearboxes'",
        "# no armature: the gearboxes'",
    );
    warns(&f, "[controller.pd]", "wrist_3_joint");
}

#[test]
fn huge_iteration_caps_and_odd_deadlines() {
    let f = edited(
        SCENARIO_1,
        "[controller.admm]\n",
        "[controller.admm]\nmax_linearizations = 1000000000\ndeadline_ms = 0.0\n",
    );
    warns(&f, "[controller.admm] max_linearizations", "no cap");
    warns(&f, "[controller.admm] deadline_ms", "budget of 0");
    let f = edited(
        SCENARIO_1,
        "[controller.admm]\n",
        &format!(
            "[controller.shooting]\nmax_iterations = {}\n\n[controller.admm]\n",
            i64::MAX
        ),
    );
    warns(&f, "[controller.shooting] max_iterations", "no cap");
    let f = edited(
        SCENARIO_1,
        "[controller.admm]\n",
        "[controller.qp]\nmax_iterations = 4000000000\n\n[controller.admm]\n",
    );
    warns(&f, "[controller.qp] max_iterations", "no cap");
    let f = edited(
        SCENARIO_1,
        "mpc_period = 0.05\n",
        "mpc_period = 0.05\ndeadline = 1e5\n",
    );
    warns(&f, "[scenario] deadline", "bounds nothing");
    let w = warnings::solve_command(usize::MAX, Some(0.0));
    assert_eq!(w.len(), 2, "{w:?}");
    assert_eq!(w[0].key, "--max-iterations");
    assert_eq!(w[1].key, "--deadline-ms");
    assert!(warnings::solve_command(200, Some(50.0)).is_empty());
}

#[test]
fn knot_step_against_the_plant_and_the_duration() {
    // a knot step finer than the 1 ms plant step: the MPC runs faster than the plant
    let f = edited(SCENARIO_1, "dt = 0.05\n", "dt = 0.0005\n");
    warns(&f, "[controller] dt", "finer than the plant step");
    // one knot step longer than the whole run
    let text = SCENARIO_1
        .replacen("duration = 3.0", "duration = 0.5", 1)
        .replacen("dt = 0.05\n", "dt = 0.8\n", 1);
    let f = ScenarioFile::from_toml_str(&text).unwrap_or_else(|e| panic!("refused: {e}"));
    warns(&f, "[controller] dt", "longer than the scenario's duration");
}

#[test]
fn a_qp_backend_this_build_lacks() {
    let osqp = tompc_qp_backends::QpBackendKind::Osqp;
    if osqp.is_available() {
        assert!(warnings::qp_backend_missing("k", osqp, false).is_none());
        return;
    }
    // the box form (the linearized default) never calls the backend: a warning, not an error
    let f = edited(
        SCENARIO_1,
        "[controller.admm]\n",
        "[controller.admm]\nqp_backend = \"osqp\"\n",
    );
    warns(&f, "[controller.admm] qp_backend", "has no effect");
    // the paper mode's polytope form needs it: that run fails to build, as before
    let run = f
        .runs
        .iter()
        .position(|r| r.admm_mode == Some(tompc_admm::AdmmMode::Paper))
        .expect("a paper-mode run");
    warns(
        &f,
        "[controller.admm] qp_backend",
        "building its ADMM fails",
    );
    let setup = tompc_app::scenarios::RunSetup::new(&f, run).expect("setup");
    let e = setup
        .controller()
        .err()
        .expect("an ADMM on polytopes without its backend is an error");
    assert!(format!("{e:#}").contains("osqp"), "{e:#}");
}

#[test]
fn summary_json_records_the_warnings() {
    // one short ADMM run with a goal out of reach and a huge cap
    let mut f = edited(
        SCENARIO_1,
        "goal_offset = [0.0, 0.3, -0.1]",
        "goal_offset = [0.0, 2.0, -0.1]",
    );
    let keep = f
        .runs
        .iter()
        .position(|r| r.label == "ADMM ρ=2 T=10")
        .expect("the run");
    f.runs = vec![f.runs[keep].clone()];
    let records = tompc_app::scenarios::run_scenario(&f, Some(0.1), |_| {}).expect("runs");
    let dir = std::env::temp_dir().join(format!("tompc-warnings-{}", std::process::id()));
    tompc_app::scenarios::write_outputs(&f, &records, &dir).expect("written");
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    let _ = std::fs::remove_dir_all(&dir);
    let json: serde_json::Value = serde_json::from_str(&text).expect("json");
    let warnings = json[0]["warnings"].as_array().expect("a warnings array");
    assert!(
        warnings.iter().any(|w| w
            .as_str()
            .is_some_and(|w| w.starts_with("[task] goal_offset"))),
        "{warnings:?}"
    );
    // a clean file records an empty list, not a missing key
    let mut clean = ScenarioFile::from_toml_str(SCENARIO_1).expect("valid");
    clean.runs = vec![clean.runs[keep].clone()];
    let records = tompc_app::scenarios::run_scenario(&clean, Some(0.1), |_| {}).expect("runs");
    assert!(records[0].summary.warnings.is_empty());
}
