//! The page data against the model's kinematics, and the page's self-containedness.

use super::*;
use crate::scenarios::{find, run_scenario};

fn short_run(name: &str) -> (ScenarioFile, ReplayLog) {
    let file = find(name).unwrap();
    let mut one = file.clone();
    one.runs.truncate(2);
    let records = run_scenario(&one, Some(0.2), |_| {}).unwrap();
    let log = ReplayLog::from_records(&one, &records);
    (one, log)
}

#[test]
fn placements_in_the_page_are_the_kinematics_of_the_log() {
    let (file, log) = short_run("obstacle-moving");
    let data = page::page_data(&log, &file).unwrap();
    let model = &file.robot.model;
    let ng = model.geometries().len();
    for (k, run) in log.runs.iter().enumerate() {
        let pose = data["runs"][k]["pose"].as_array().unwrap();
        assert_eq!(pose.len(), run.rows.len() * ng * 7);
        for (i, row) in run.rows.iter().enumerate().step_by(7) {
            for (g, x) in geometry_placements(model, &row.q)
                .unwrap()
                .iter()
                .enumerate()
            {
                let p: Vec<f64> = (0..7)
                    .map(|c| pose[(i * ng + g) * 7 + c].as_f64().unwrap())
                    .collect();
                let y = se3_of(&[p[0], p[1], p[2], p[3], p[4], p[5], p[6]]);
                assert!((y.t - x.t).norm() < 1e-7, "row {i} geometry {g}");
                assert!((y.r - x.r).abs().max() < 1e-7, "row {i} geometry {g}");
            }
        }
        // the moving obstacle moves in the page as in the log
        let ob = data["runs"][k]["obstacle_pose"].as_array().unwrap();
        let nob = file.obstacles.len();
        let last = run.rows.len() - 1;
        let moved: f64 = (0..3)
            .map(|c| (ob[last * nob * 7 + c].as_f64().unwrap() - ob[c].as_f64().unwrap()).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(moved > 1e-3, "the obstacle moved {moved} m");
        // a plan per MPC call, each one tool position per knot
        let plans = data["runs"][k]["plans"].as_array().unwrap();
        assert!(!plans.is_empty());
        let horizon = crate::scenarios::RunSetup::new(&file, run.run)
            .unwrap()
            .config
            .task
            .horizon;
        assert_eq!(
            plans[0]["tool"].as_array().unwrap().len(),
            3 * (horizon + 1)
        );
    }
}

#[test]
fn the_closest_pair_is_the_smallest_logged_distance() {
    let file = find("obstacle-avoidance").unwrap();
    let mut one = file.clone();
    one.runs.truncate(1);
    let records = run_scenario(&one, Some(0.2), |_| {}).unwrap();
    let log = ReplayLog::from_records(&one, &records);
    let data = page::page_data(&log, &one).unwrap();
    let closest = data["runs"][0]["closest"].as_array().unwrap();
    for (row, c) in records[0].log.rows.iter().zip(closest) {
        let logged = row.distances.iter().copied().fold(f64::INFINITY, f64::min);
        let d = c[1].as_f64().unwrap();
        assert!((d - logged).abs() < 1e-6, "{d} vs {logged}");
        let w: Vec<f64> = c[2]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let gap = ((w[0] - w[3]).powi(2) + (w[1] - w[4]).powi(2) + (w[2] - w[5]).powi(2)).sqrt();
        assert!(
            (gap - d.abs()).abs() < 1e-6,
            "the witness points are {gap} m apart, d = {d}"
        );
    }
}

#[test]
fn the_page_is_self_contained_and_the_log_round_trips() {
    let (file, log) = short_run("hybrid-wiping");
    let html = page(&log, &file).unwrap();
    for needle in ["http://", "https://", " src=", "<link", "@import"] {
        assert!(!html.contains(needle), "the page contains {needle}");
    }
    assert!(html.contains("tompc-data") && html.contains("data:text/javascript;base64,"));
    // the contact surface of the force task is in the page
    let data = page::page_data(&log, &file).unwrap();
    assert!(data["runs"][0]["surface"].is_object());
    assert!(data["runs"][0]["force"].is_array());
    let dir = std::env::temp_dir().join(format!("tompc-replay-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("replay.json");
    log.write(&path).unwrap();
    assert_eq!(ReplayLog::read(&path).unwrap(), log);
    let out = write_page(&path, None, None).unwrap();
    assert_eq!(std::fs::read_to_string(&out).unwrap(), html);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_logs_are_refused_with_the_reason() {
    let (file, mut log) = short_run("obstacle-avoidance");
    log.runs[0].rows[1].q.pop();
    let e = page(&log, &file).unwrap_err();
    assert!(format!("{e:#}").contains("q needs 7"), "{e:#}");
    let (_, mut log) = short_run("obstacle-avoidance");
    log.runs[0].rows[2].t = log.runs[0].rows[1].t;
    let e = page(&log, &file).unwrap_err();
    assert!(format!("{e:#}").contains("times must increase"), "{e:#}");
    let (_, mut log) = short_run("obstacle-avoidance");
    log.runs[0].run = 99;
    assert!(page(&log, &file).is_err());
    log.scenario = "no-such-scenario".into();
    assert!(scenario_of(&log, None).is_err());
}

#[test]
fn fk_check_picks_the_nearest_rows() {
    let (file, log) = short_run("obstacle-avoidance");
    let rows = &log.runs[1].rows;
    let fk = fk_check(&log, &file, 1, &[rows[3].t + 1e-4, 1e9]).unwrap();
    assert_eq!(fk[0]["row"], 3);
    assert_eq!(fk[1]["row"], rows.len() - 1);
    let x = &geometry_placements(&file.robot.model, &rows[3].q).unwrap()[2];
    assert_eq!(
        fk[0]["geometries"][2]["position"][1].as_f64().unwrap(),
        x.t.y
    );
    assert!(fk_check(&log, &file, 5, &[0.0]).is_err());
}
