//! Sweep files: parsing errors that name the key, draws that depend on (seed, index, key)
//! only and stay in their ranges, grids, and rows that do not depend on the thread count.

use tompc_app::sweep::{
    csv, run_sample, run_sweep, sample, KeyPath, SweepError, SweepFile, SweepRow,
};

const SHORT: &str = r#"
[sweep]
base = "obstacle-avoidance"
mode = "monte_carlo"
runs = 4
seed = 7
methods = ["FDDP σ=2 T=10", "ADMM ρ=2 T=30"]
collect = ["min_distance_m", "position_error_rms_m", "capped_calls", "avg_iterations"]

[set]
"scenario.duration" = 0.3
"scenario.log_every" = 100

[[vary]]
key = "plant.mismatch.mass_scale"
uniform = [0.9, 1.1]
size = 7

[[vary]]
key = "plant.mismatch.torque_noise_std"
normal = { mean = 0.1, std = 0.02 }

[[vary]]
key = "plant.mismatch.seed"
seed = true

[[vary]]
key = "obstacles[0].offset[1]"
values = [0.24, 0.25, 0.26]
"#;

fn parse(text: &str) -> Result<SweepFile, SweepError> {
    SweepFile::from_toml_str_in(text, None, "test")
}

fn error_of(text: &str) -> String {
    match parse(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_short_sweep_parses() {
    let file = parse(SHORT).unwrap();
    assert_eq!(file.samples, 4);
    assert_eq!(file.methods, vec![0, 4]);
    assert_eq!(file.vary.len(), 4);
    assert_eq!(file.labels, vec!["FDDP σ=2 T=10", "ADMM ρ=2 T=30"]);
}

#[test]
fn errors_name_the_key() {
    let misspelt = SHORT.replace("plant.mismatch.mass_scale", "plant.mismatch.mas_scale");
    let e = error_of(&misspelt);
    assert!(e.contains("plant.mismatch.mas_scale"), "{e}");
    assert!(e.contains("mas_scale"), "{e}");

    let negative = SHORT.replace("uniform = [0.9, 1.1]", "uniform = [-0.9, -0.5]");
    let e = error_of(&negative);
    assert!(e.contains("plant.mismatch.mass_scale"), "{e}");

    let two = SHORT.replace("seed = true", "seed = true\nuniform = [0, 1]");
    let e = error_of(&two);
    assert!(
        e.contains("plant.mismatch.seed") && e.contains("only one"),
        "{e}"
    );

    let none = SHORT.replace("seed = true", "");
    let e = error_of(&none);
    assert!(
        e.contains("plant.mismatch.seed") && e.contains("give one of"),
        "{e}"
    );

    let reversed = SHORT.replace("uniform = [0.9, 1.1]", "uniform = [1.1, 0.9]");
    assert!(error_of(&reversed).contains("lo ≤ hi"));

    let index = SHORT.replace("obstacles[0].offset[1]", "obstacles[3].offset[1]");
    let e = error_of(&index);
    assert!(
        e.contains("obstacles[3].offset[1]") && e.contains("no [3]"),
        "{e}"
    );

    let bad_path = SHORT.replace("obstacles[0].offset[1]", "obstacles[0.offset");
    let e = error_of(&bad_path);
    assert!(e.contains("obstacles[0.offset"), "{e}");

    let method = SHORT.replace("\"ADMM ρ=2 T=30\"]", "\"ADMM T=30\"]");
    let e = error_of(&method);
    assert!(
        e.contains("[sweep] methods") && e.contains("ADMM T=30"),
        "{e}"
    );

    let figure = SHORT.replace("\"avg_iterations\"", "\"avg_iters\"");
    let e = error_of(&figure);
    assert!(
        e.contains("[sweep] collect") && e.contains("avg_iters"),
        "{e}"
    );

    let base = SHORT.replace("\"obstacle-avoidance\"", "\"no-such-scenario\"");
    let e = error_of(&base);
    assert!(
        e.contains("[sweep] base") && e.contains("no-such-scenario"),
        "{e}"
    );

    let key = SHORT.replace("seed = 7", "seed = 7\nrun = 3");
    let e = error_of(&key);
    assert!(e.contains("[sweep]") && e.contains("run"), "{e}");

    let set = SHORT.replace(
        "\"scenario.duration\" = 0.3",
        "\"scenario.duration\" = \"long\"",
    );
    let e = error_of(&set);
    assert!(e.contains("scenario.duration"), "{e}");

    let runs = SHORT.replace("runs = 4", "runs = 0");
    assert!(error_of(&runs).contains("[sweep] runs"));

    let grid = SHORT
        .replace("monte_carlo", "grid")
        .replace("runs = 4\n", "");
    let e = error_of(&grid);
    assert!(
        e.contains("plant.mismatch.mass_scale") && e.contains("grid"),
        "{e}"
    );
}

#[test]
fn a_run_depends_on_seed_and_index_only() {
    let file = parse(SHORT).unwrap();
    let a = sample(&file, 2).unwrap();
    assert_eq!(a, sample(&file, 2).unwrap());
    assert_ne!(a.values, sample(&file, 1).unwrap().values);
    assert_ne!(a.seed, sample(&file, 1).unwrap().seed);
    let other_seed = parse(&SHORT.replace("seed = 7", "seed = 8")).unwrap();
    assert_ne!(a.values, sample(&other_seed, 2).unwrap().values);
    // a key's draws do not depend on the other keys: drop one entry, the rest keep theirs
    let without_noise = SHORT.replace(
        "[[vary]]\nkey = \"plant.mismatch.torque_noise_std\"\nnormal = { mean = 0.1, std = 0.02 }\n",
        "",
    );
    let fewer = parse(&without_noise).unwrap();
    assert_eq!(fewer.vary.len(), 3);
    let b = sample(&fewer, 2).unwrap();
    assert_eq!(a.values[0], b.values[0]);
    assert_eq!(a.values[2..], b.values[1..]);
    assert!(matches!(
        sample(&file, 4),
        Err(SweepError::NoSuchRun { index: 4, .. })
    ));
}

#[test]
fn monte_carlo_draws_stay_in_their_ranges() {
    let text = SHORT.replace("runs = 4", "runs = 500").replace(
        "values = [0.24, 0.25, 0.26]",
        "values = [0.24, 0.25, 0.26]\n\n[[vary]]\nkey = \"controller.horizon\"\nintegers = [10, 12]",
    );
    let file = parse(&text).unwrap();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut horizons = [0usize; 3];
    let mut offsets = std::collections::BTreeSet::new();
    for i in 0..file.samples {
        let s = sample(&file, i).unwrap();
        let masses = s.values[0].as_array().unwrap();
        assert_eq!(masses.len(), 7);
        for m in masses {
            let m = m.as_float().unwrap();
            assert!((0.9..=1.1).contains(&m), "{m}");
            lo = lo.min(m);
            hi = hi.max(m);
        }
        let seed = s.values[2].as_integer().unwrap();
        assert!((0..=i64::from(u32::MAX)).contains(&seed));
        offsets.insert(s.values[3].as_float().unwrap().to_bits());
        let t = s.values[4].as_integer().unwrap();
        assert!((10..=12).contains(&t), "{t}");
        horizons[(t - 10) as usize] += 1;
    }
    // the range is covered, not just respected
    assert!(lo < 0.905 && hi > 1.095, "{lo} {hi}");
    assert!(horizons.iter().all(|&n| n > 100), "{horizons:?}");
    assert_eq!(offsets.len(), 3);
}

#[test]
fn a_grid_runs_every_combination_in_order() {
    let text = r#"
[sweep]
base = "obstacle-avoidance"
mode = "grid"
methods = ["ADMM ρ=2 T=30"]

[[vary]]
key = "controller.horizon"
values = [10, 20, 30]

[[vary]]
key = "scenario.mpc_period"
values = [0.05, 0.025]

[[vary]]
key = "plant.mismatch.seed"
seed = true
"#;
    let file = parse(text).unwrap();
    assert_eq!(file.samples, 6);
    let grid: Vec<(i64, f64)> = (0..6)
        .map(|i| {
            let s = sample(&file, i).unwrap();
            (
                s.values[0].as_integer().unwrap(),
                s.values[1].as_float().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        grid,
        vec![
            (10, 0.05),
            (10, 0.025),
            (20, 0.05),
            (20, 0.025),
            (30, 0.05),
            (30, 0.025)
        ]
    );
    let wrong = text.replace("mode = \"grid\"", "mode = \"grid\"\nruns = 5");
    assert!(error_of(&wrong).contains("6 combinations"));
}

#[test]
fn key_paths_set_values() {
    let mut doc: toml::Table = "[a]\nlist = [1, 2]\n[[runs]]\nx = 1\n[[runs]]\nx = 2\n"
        .parse()
        .unwrap();
    KeyPath::parse("a.list[1]")
        .unwrap()
        .set(&mut doc, &toml::Value::Integer(5))
        .unwrap();
    KeyPath::parse("runs[*].y")
        .unwrap()
        .set(&mut doc, &toml::Value::Float(0.5))
        .unwrap();
    KeyPath::parse("b.c.d")
        .unwrap()
        .set(&mut doc, &toml::Value::Boolean(true))
        .unwrap();
    let expect: toml::Table =
        "[a]\nlist = [1, 5]\n[b.c]\nd = true\n[[runs]]\nx = 1\ny = 0.5\n[[runs]]\nx = 2\ny = 0.5\n"
            .parse()
            .unwrap();
    assert_eq!(doc, expect);
    let e = KeyPath::parse("a.list.z")
        .unwrap()
        .set(&mut doc, &toml::Value::Integer(1))
        .unwrap_err();
    assert!(e.contains("array, not a table"), "{e}");
    assert!(KeyPath::parse("a..b").is_err());
    assert!(KeyPath::parse("a[x]").is_err());
    assert!(KeyPath::parse("a[1").is_err());
}

/// The rows without the wall-clock figures (none are collected here) as CSV.
fn rows_csv(file: &SweepFile, rows: &[SweepRow]) -> String {
    csv(file, rows)
}

#[test]
fn rows_do_not_depend_on_the_thread_count() {
    let file = parse(SHORT).unwrap();
    let one = run_sweep(&file, 1, &|_| {}).unwrap();
    let two = run_sweep(&file, 2, &|_| {}).unwrap();
    assert_eq!(one.len(), 8);
    assert!(one.iter().all(|r| r.error.is_none()), "{:?}", one[0].error);
    let (a, b) = (rows_csv(&file, &one), rows_csv(&file, &two));
    assert_eq!(a, b);
    assert_eq!(a.lines().count(), 9);
    // and one run alone (what a Ray task or `tompc sweep --run 2` computes) is that run's rows
    let alone = run_sample(&file, 2).unwrap();
    assert_eq!(alone, one[4..6].to_vec());
    // the runs differ from each other: the values reached the plant
    let d: Vec<f64> = one
        .iter()
        .filter(|r| r.run == "ADMM ρ=2 T=30")
        .map(|r| r.figures["position_error_rms_m"].unwrap())
        .collect();
    assert!(d.windows(2).all(|w| w[0] != w[1]), "{d:?}");
}
