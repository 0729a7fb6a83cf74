//! The `tompc` binary end to end: a solve demo, URDF inspection, and a clear error on bad input.

use std::process::Command;

fn tompc(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_tompc"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .output()
        .expect("the tompc binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn solve_demo_converges_with_every_solver() {
    for solver in ["fddp", "ddp", "ilqr"] {
        let (ok, out, err) = tompc(&["solve", "--problem", "pendulum", "--solver", solver]);
        assert!(ok, "{solver}: {err}");
        assert!(out.contains(": converged after "), "{solver}: {out}");
    }
}

#[test]
fn inspect_urdf_prints_the_panda_tree() {
    let (ok, out, err) = tompc(&["inspect-urdf", "problems/assets/panda.urdf"]);
    assert!(ok, "{err}");
    for name in ["panda_joint1", "panda_joint7", "panda_hand"] {
        assert!(out.contains(name), "missing {name} in:\n{out}");
    }
}

/// A robot whose link is an ASCII STL box in the package `demo` under a fresh directory.
fn mesh_robot() -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("tompc-cli-mesh-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("ws/demo/meshes")).unwrap();
    let mut stl = String::from("solid box\n");
    let c = |i: usize| {
        let s = |b: usize| if i & b != 0 { "0.1" } else { "-0.1" };
        format!("{} {} {}", s(1), s(2), s(4))
    };
    for [a, b, d] in [
        [0, 1, 3],
        [0, 3, 2],
        [4, 6, 7],
        [4, 7, 5],
        [0, 4, 5],
        [0, 5, 1],
    ] {
        stl += &format!(
            "facet normal 0 0 0\nouter loop\nvertex {}\nvertex {}\nvertex {}\nendloop\nendfacet\n",
            c(a),
            c(b),
            c(d)
        );
    }
    stl += "endsolid box\n";
    std::fs::write(dir.join("ws/demo/meshes/box.stl"), stl).unwrap();
    let urdf = r#"<robot name="cli"><link name="base"/>
      <link name="arm"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
        <collision name="box"><geometry><mesh filename="package://demo/meshes/box.stl" scale="1 1 3"/></geometry></collision></link>
      <joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#;
    std::fs::write(dir.join("robot.urdf"), urdf).unwrap();
    dir
}

#[test]
fn inspect_urdf_lists_mesh_hulls_and_capsule_fits() {
    let dir = mesh_robot();
    let (urdf, ws) = (dir.join("robot.urdf"), dir.join("ws"));
    let (urdf, ws) = (urdf.to_str().unwrap(), ws.to_str().unwrap());
    let (ok, out, err) = tompc(&["inspect-urdf", urdf, "--package-path", ws]);
    assert!(ok, "{err}");
    assert!(
        out.contains("convex hull, 8 vertices, volume 0.024000 m^3"),
        "{out}"
    );
    let (ok, out, err) = tompc(&[
        "inspect-urdf",
        urdf,
        "--package-path",
        ws,
        "--collision",
        "capsules",
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("box on link 'arm' (joint j): capsule r="),
        "{out}"
    );
    assert!(
        out.contains("capsule fit along the principal axis") && out.contains("x the hull's"),
        "{out}"
    );
    let (ok, out, _) = tompc(&["inspect-urdf", urdf, "--collision", "primitives"]);
    assert!(
        ok && out.contains("collision mode is `primitives`; skipped"),
        "{out}"
    );
    // without the package path the mesh is not found: a warning that says so
    let (ok, out, _) = tompc(&["inspect-urdf", urdf]);
    assert!(ok && out.contains("package 'demo'"), "{out}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn inspect_urdf_reports_a_missing_file() {
    let (ok, _out, err) = tompc(&["inspect-urdf", "no/such/robot.urdf"]);
    assert!(!ok);
    assert!(err.contains("no/such/robot.urdf"), "{err}");
}

#[test]
fn list_and_scenario_commands() {
    let (ok, out, err) = tompc(&["list"]);
    assert!(ok, "{err}");
    for name in [
        "obstacle-avoidance",
        "task-oriented",
        "interaction",
        "hybrid-wiping",
    ] {
        assert!(out.contains(name), "missing {name} in:\n{out}");
    }
    let (ok, _out, err) = tompc(&["scenario", "no-such-scenario"]);
    assert!(!ok);
    assert!(
        err.contains("no-such-scenario") && !err.contains("backtrace"),
        "{err}"
    );
    let dir = std::env::temp_dir().join("tompc-cli-table1");
    let (ok, out, err) = tompc(&[
        "table1",
        "--duration",
        "0.3",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("Min Dist (m)") && out.contains("fddp-barrier"),
        "{out}"
    );
    assert!(dir.join("summary.json").exists() && dir.join("distance.png").exists());
}

/// `--config` runs the file it is given only under its own name.
#[test]
fn scenario_name_and_config_must_agree() {
    let (ok, _out, err) = tompc(&[
        "scenario",
        "interaction",
        "--config",
        "configs/scenarios/obstacle-avoidance.toml",
    ]);
    assert!(!ok);
    assert!(
        err.contains("obstacle-avoidance") && err.contains("interaction"),
        "{err}"
    );
}

/// An obstacle inside the arm at the start: every MPC call is refused; the cause is printed
/// and the command fails (the files are still written).
#[test]
fn a_run_that_never_plans_fails_the_command() {
    let base = include_str!("../../configs/scenarios/obstacle-avoidance.toml");
    let text = base.replacen("offset = [0.1, 0.25, 0.1]", "offset = [0.0, 0.0, 0.0]", 1);
    let dir = std::env::temp_dir().join("tompc-cli-inside");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("inside.toml");
    std::fs::write(&path, text).unwrap();
    let out = dir.join("out");
    let (ok, _stdout, err) = tompc(&[
        "scenario",
        "obstacle-avoidance",
        "--config",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "0.1",
    ]);
    assert!(!ok, "{err}");
    assert!(err.contains("in collision"), "{err}");
    assert!(out.join("summary.json").exists());
}

/// Numbers a typo makes huge are refused, not allocated for.
#[test]
fn huge_numbers_on_the_command_line_are_refused() {
    let (ok, _out, err) = tompc(&["solve", "--horizon", "18446744073709551615"]);
    assert!(!ok);
    assert!(err.contains("horizon"), "{err}");
    let (ok, out, err) = tompc(&["solve", "--max-iterations", "18446744073709551615"]);
    assert!(ok, "a huge budget is only a budget: {err}");
    assert!(out.contains(": converged after "), "{out}");
}

/// An endless file is not read to its end.
#[test]
fn an_endless_config_is_refused_quickly() {
    let (ok, _out, err) = tompc(&["scenario", "obstacle-avoidance", "--config", "/dev/zero"]);
    assert!(!ok);
    assert!(err.contains("larger than"), "{err}");
}

/// A negative duration reaches the check that explains it (not clap's "use -- -1" hint).
#[test]
fn a_negative_duration_is_explained() {
    let (ok, _out, err) = tompc(&["table1", "--duration", "-1"]);
    assert!(!ok);
    assert!(err.contains("duration") && !err.contains("'--'"), "{err}");
}

#[test]
fn replay_writes_the_page_of_a_log_and_its_kinematics() {
    let dir = std::env::temp_dir().join(format!("tompc-cli-replay-{}", std::process::id()));
    let out = dir.to_str().unwrap();
    let (ok, _, err) = tompc(&["table1", "--duration", "0.2", "--out", out]);
    assert!(ok, "{err}");
    let page = std::fs::read_to_string(dir.join("replay.html")).unwrap();
    assert!(page.contains("tompc-data") && !page.contains("https://"));
    let log = dir.join("replay.json");
    let again = dir.join("again.html");
    let (ok, stdout, err) = tompc(&[
        "replay",
        log.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert_eq!(stdout.trim(), again.to_str().unwrap());
    assert_eq!(std::fs::read_to_string(&again).unwrap(), page);
    let (ok, stdout, err) = tompc(&[
        "replay",
        log.to_str().unwrap(),
        "--fk-check",
        "0,0.1",
        "--run",
        "4",
    ]);
    assert!(ok, "{err}");
    let fk: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(fk.as_array().unwrap().len(), 2);
    assert_eq!(fk[1]["row"], 10);
    assert_eq!(
        fk[0]["geometries"][0]["rotation"].as_array().unwrap().len(),
        9
    );
    let (ok, _, err) = tompc(&[
        "replay",
        log.to_str().unwrap(),
        "--fk-check",
        "0",
        "--run",
        "9",
    ]);
    assert!(!ok && err.contains("no run 9"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
