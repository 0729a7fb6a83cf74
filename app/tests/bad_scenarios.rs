//! Bad scenario files are refused before anything runs, with the key path and the
//! value in the message; fields without effect come back as warnings. Each case edits the
//! shipped Scenario 1 file by one replacement.

use tompc_app::scenarios::ScenarioFile;

const BASE: &str = include_str!("../../configs/scenarios/obstacle-avoidance.toml");

fn edited(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "the base file has no {from:?}");
    BASE.replacen(from, to, 1)
}

fn refused(from: &str, to: &str, key: &str) {
    match ScenarioFile::from_toml_str(&edited(from, to)) {
        Ok(_) => panic!("{to:?} was accepted"),
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains(key),
                "{to:?}: the message does not name {key:?}: {msg}"
            );
        }
    }
}

#[test]
fn the_base_file_is_clean() {
    let f = ScenarioFile::from_toml_str(BASE).unwrap();
    assert!(f.warnings.is_empty(), "{:?}", f.warnings);
}

#[test]
fn obstacles_need_a_size_their_shape_uses() {
    let ball = "radius = 0.05";
    refused(ball, "radius = 0.0", "[[obstacles]] #1 (\"ball\") radius");
    refused(ball, "radius = -0.05", "radius");
    refused(ball, "radius = nan", "radius");
    refused(ball, "", "radius");
    refused(ball, "radius = 0.05\nshape_typo = 1", "shape_typo");
    let as_box = |extra: &str| {
        edited(
            "shape = \"sphere\"\nradius = 0.05",
            &format!("shape = \"box\"\n{extra}"),
        )
    };
    for extra in [
        "",
        "half_extents = [0.1, -0.1, 0.1]",
        "half_extents = [0.1, nan, 0.1]",
    ] {
        let e = ScenarioFile::from_toml_str(&as_box(extra))
            .unwrap_err()
            .to_string();
        assert!(e.contains("half_extents"), "{extra}: {e}");
    }
    let ok = ScenarioFile::from_toml_str(&as_box("half_extents = [0.1, 0.1, 0.1]\nradius = 0.2"))
        .unwrap();
    assert!(
        ok.warnings
            .iter()
            .any(|w| w.contains("`radius` has no effect")),
        "{:?}",
        ok.warnings
    );
    let capsule = edited(
        "shape = \"sphere\"",
        "shape = \"capsule\"\nhalf_length = -1.0",
    );
    let e = ScenarioFile::from_toml_str(&capsule)
        .unwrap_err()
        .to_string();
    assert!(e.contains("half_length"), "{e}");
    refused("shape = \"sphere\"", "shape = \"cone\"", "shape");
    refused(
        "offset = [0.1, 0.25, 0.1]",
        "offset = [inf, 0.25, 0.1]",
        "offset",
    );
}

#[test]
fn header_values_and_relations() {
    refused("duration = 3.0", "duration = inf", "[scenario] duration");
    refused("duration = 3.0", "duration = 1e9", "limit");
    refused("duration = 3.0", "duration = -1.0", "duration");
    refused("mpc_period = 0.05", "mpc_period = inf", "mpc_period");
    refused("mpc_period = 0.05", "mpc_period = 0.0005", "whole multiple");
    refused("mpc_period = 0.05", "mpc_period = 0.0505", "whole multiple");
    refused(
        "mpc_period = 0.05",
        "mpc_period = 5.0",
        "longer than the duration",
    );
    refused("dt = 0.001", "dt = 10.0", "mpc_period");
    refused(
        "table = \"table1\"",
        "table = \"table9\"",
        "[scenario] table",
    );
    refused(
        "name = \"obstacle-avoidance\"",
        "name = \"../../escape\"",
        "[scenario] name",
    );
    refused(
        "name = \"obstacle-avoidance\"",
        "name = \"/tmp/escape\"",
        "plain name",
    );
    refused(
        "name = \"obstacle-avoidance\"",
        "name = \".hidden\"",
        "plain name",
    );
    refused(
        "goal_offset = [0.0, 0.3, -0.1]",
        "goal_offset = [nan, 0.3, -0.1]",
        "goal_offset",
    );
}

/// The model keys of the MPC, the plant and a run (armature, damping) and the back-off.
#[test]
fn model_keys_and_back_off() {
    let run = "horizon = 10\nsigma = 2.0";
    refused(
        run,
        "horizon = 10\nsigma = 2.0\narmature = [0.1, 0.1]",
        "armature",
    );
    refused(
        run,
        "horizon = 10\nsigma = 2.0\njoint_damping = [-1.0]",
        "joint_damping[0]",
    );
    let iterations = "barrier_iterations = 10";
    refused(
        iterations,
        "barrier_iterations = 10\narmature = [-0.1]",
        "armature",
    );
    refused(
        iterations,
        "barrier_iterations = 10\njoint_damping = [nan]",
        "joint_damping",
    );
    refused(
        "coulomb_friction = [0.3]",
        "coulomb_friction = [0.3]\narmature = [nan]",
        "mismatch.armature",
    );
    refused(
        "[controller.admm]",
        "[controller.admm]\nback_off = 20.0",
        "back_off",
    );
}

/// The controller's distance, knot spacing and horizon, and a run's solver keys.
#[test]
fn controller_and_runs() {
    refused("d_th1 = 0.02", "d_th1 = -0.5", "d_th1");
    refused("dt = 0.05\n# Both", "dt = 100.0\n# Both", "[controller] dt");
    refused("dt = 0.05\n# Both", "dt = 1e-300\n# Both", "1e-300");
    refused(
        "horizon = 30\ndt",
        "horizon = 100000\ndt",
        "[controller] horizon",
    );
    refused("[controller.admm]", "[controller.admmm]", "admmm");
    refused(
        "horizon = 10\nsigma = 2.0",
        "horizon = 0\nsigma = 2.0",
        "horizon",
    );
    refused("sigma = 2.0", "sigma = -2.0", "sigma");
    refused(
        "label = \"ADMM ρ=2 T=30\"\nvariant = \"oampc\"\nhorizon = 30\nrho = 2.0",
        "label = \"x\"\nvariant = \"oampc\"\nhorizon = 30\nrho = nan",
        "rho",
    );
    refused(
        "max_iterations = 20\n",
        "max_iterations = 0\n",
        "max_iterations",
    );
    refused(
        "primal_tolerance = 1e-3",
        "primal_tolerance = inf",
        "primal_tolerance",
    );
}

/// A key that does nothing where it stands is a warning.
#[test]
fn keys_without_effect_are_warnings() {
    let f = ScenarioFile::from_toml_str(&edited("sigma = 2.0", "sigma = 2.0\nrho = 5.0")).unwrap();
    assert!(
        f.warnings.iter().any(|w| w.contains("`rho` has no effect")),
        "{:?}",
        f.warnings
    );
    let f = ScenarioFile::from_toml_str(&edited(
        "rho = 2.0\n\n# The",
        "rho = 2.0\nfrequency = 3.0\n\n# The",
    ))
    .unwrap();
    assert!(
        f.warnings.iter().any(|w| w.contains("`frequency`")),
        "{:?}",
        f.warnings
    );
}

/// The timing keys: an MPC period of 0 (as fast as possible) or a whole number of plant steps,
/// a latency that is "none", "measured" or seconds ≥ 0, a positive deadline, a boolean
/// compensation; per run as in `[scenario]`.
#[test]
fn timing_keys_are_checked() {
    let header = "mpc_period = 0.05\ntable";
    let with = |keys: &str| format!("mpc_period = 0.05\n{keys}\ntable");
    ScenarioFile::from_toml_str(&edited(header, "mpc_period = 0.0\ntable")).unwrap();
    refused(
        header,
        "mpc_period = 0.0015\ntable",
        "[scenario] mpc_period",
    );
    refused(header, "mpc_period = -0.05\ntable", "[scenario] mpc_period");
    let ok = with("latency = \"measured\"\nlatency_compensation = false\ndeadline = 0.01");
    ScenarioFile::from_toml_str(&edited(header, &ok)).unwrap();
    ScenarioFile::from_toml_str(&edited(header, &with("latency = 0.02"))).unwrap();
    refused(header, &with("latency = \"late\""), "latency");
    refused(header, &with("latency = -0.02"), "latency");
    refused(
        header,
        &with("latency_compensation = 1"),
        "latency_compensation",
    );
    refused(header, &with("deadline = 0.0"), "[scenario] deadline");
    refused(header, &with("deadline = nan"), "[scenario] deadline");
    let run = "label = \"ADMM ρ=2 T=30\"";
    let per_run = |keys: &str| format!("{run}\n{keys}");
    refused(run, &per_run("mpc_period = 0.0005"), "mpc_period");
    refused(run, &per_run("mpc_period = 9.0"), "mpc_period");
    refused(run, &per_run("latency = \"soon\""), "latency");
    let fine = per_run("mpc_period = 0.005\nlatency = \"measured\"\nlatency_compensation = true");
    ScenarioFile::from_toml_str(&edited(run, &fine)).unwrap();
}
