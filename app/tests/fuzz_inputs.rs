//! Mutated input files (numbers swapped for NaN, ±∞, negative, zero or huge values,
//! lines removed or duplicated, sections renamed, lists lengthened or shortened) never panic
//! the readers: each one is accepted or refused with a message. Deterministic (fixed seeds),
//! so a failure reproduces; the failing text is printed.

use std::panic::{catch_unwind, AssertUnwindSafe};
use tompc_app::scenarios::{run_scenario, ScenarioFile};
use tompc_multibody::Model;
use tompc_problems::panda::TompcConfig;
use tompc_sim::PlantConfig;
use tompc_solvers::SolverConfig;
use tompc_test_kit::Rng;

const NUMBERS: [&str; 14] = [
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "0.0",
    "1e300",
    "-1e300",
    "1e-300",
    "18446744073709551615",
    "-5.5",
    "3",
    "\"text\"",
    "[1.0, 2.0]",
];

/// Byte ranges of number literals in `text` (digits with sign, dot, exponent).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'));
        if starts {
            let s = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
            let mut e = i;
            while e < b.len()
                && (b[e].is_ascii_digit() || matches!(b[e], b'.' | b'e' | b'-' | b'+'))
            {
                e += 1;
            }
            out.push((s, e));
            i = e;
        } else {
            i += 1;
        }
    }
    out
}

fn mutate_once(text: &str, rng: &mut Rng, xml: bool) -> String {
    let lines: Vec<&str> = text.lines().collect();
    match rng.below(6) {
        0 | 1 => {
            let nums = numbers(text);
            if nums.is_empty() {
                return text.to_string();
            }
            let (s, e) = nums[rng.below(nums.len())];
            let new = NUMBERS[rng.below(NUMBERS.len())];
            let new = if xml {
                new.trim_matches(|c| c == '"' || c == '[' || c == ']')
            } else {
                new
            };
            format!("{}{}{}", &text[..s], new, &text[e..])
        }
        2 => {
            let k = rng.below(lines.len());
            lines
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != k)
                .map(|(_, l)| *l)
                .collect::<Vec<_>>()
                .join("\n")
        }
        3 => {
            let k = rng.below(lines.len());
            let mut v = lines.clone();
            v.insert(k, lines[k]);
            v.join("\n")
        }
        4 => {
            // rename a section (or an element): one letter doubled
            let heads: Vec<usize> = lines
                .iter()
                .enumerate()
                .filter(|(_, l)| l.trim_start().starts_with(if xml { "<" } else { "[" }))
                .map(|(i, _)| i)
                .collect();
            if heads.is_empty() {
                return text.to_string();
            }
            let k = heads[rng.below(heads.len())];
            let mut v: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            if let Some(p) = v[k].find(|c: char| c.is_ascii_alphabetic()) {
                let c = v[k].as_bytes()[p] as char;
                v[k].insert(p, c);
            }
            v.join("\n")
        }
        _ => {
            // lengthen or shorten a list
            let Some(open) = text.match_indices('[').map(|(i, _)| i).nth(rng.below(20)) else {
                return text.to_string();
            };
            let Some(close) = text[open..].find(']').map(|c| open + c) else {
                return text.to_string();
            };
            let inner = &text[open + 1..close];
            if !inner.contains(',') {
                return text.to_string();
            }
            let new = if rng.below(2) == 0 {
                format!("{inner}, 1.0")
            } else {
                inner
                    .rsplit_once(',')
                    .map(|(a, _)| a.to_string())
                    .unwrap_or_default()
            };
            format!("{}{}{}", &text[..open + 1], new, &text[close..])
        }
    }
}

fn mutate(text: &str, rng: &mut Rng, xml: bool) -> String {
    let mut t = text.to_string();
    for _ in 0..1 + rng.below(3) {
        t = mutate_once(&t, rng, xml);
    }
    t
}

/// Runs `read` on `cases` mutants of `base`; panics (with the input) if any read panics or
/// refuses with an empty message. Returns how many were accepted.
fn fuzz(
    name: &str,
    base: &str,
    cases: usize,
    seed: u64,
    xml: bool,
    read: impl Fn(&str) -> Result<(), String>,
) -> usize {
    let mut rng = Rng::from_state(seed);
    let mut accepted = 0;
    for case in 0..cases {
        let text = mutate(base, &mut rng, xml);
        match catch_unwind(AssertUnwindSafe(|| read(&text))) {
            Ok(Ok(())) => accepted += 1,
            Ok(Err(msg)) => assert!(!msg.trim().is_empty(), "{name} case {case}: empty message"),
            Err(_) => panic!("{name} case {case} panicked on:\n{text}"),
        }
    }
    eprintln!("{name}: {accepted} of {cases} mutants accepted, the rest refused with a message");
    accepted
}

const SCENARIOS: [&str; 6] = [
    include_str!("../../configs/scenarios/obstacle-avoidance.toml"),
    include_str!("../../configs/scenarios/armature.toml"),
    include_str!("../../configs/scenarios/task-oriented.toml"),
    include_str!("../../configs/scenarios/interaction.toml"),
    include_str!("../../configs/scenarios/hybrid-wiping.toml"),
    // per-run MPC periods, latency models and compensation
    include_str!("../../configs/scenarios/mpc-rate.toml"),
];

#[test]
fn mutated_scenario_files_never_panic() {
    for (k, base) in SCENARIOS.iter().enumerate() {
        fuzz("scenario", base, 2_500, 1 + k as u64, false, |t| {
            ScenarioFile::from_toml_str(t)
                .map(|_| ())
                .map_err(|e| e.to_string())
        });
    }
}

/// The `[controller]` part of Scenario 1 as a stand-alone ToMPC config.
fn tompc_config_text() -> String {
    let s = SCENARIOS[0];
    let from = s.find("[controller]").unwrap();
    s[from..]
        .replace("[controller]\n", "")
        .replace("[controller.", "[")
}

#[test]
fn mutated_tompc_configs_never_panic() {
    let base = tompc_config_text();
    assert!(
        TompcConfig::from_toml_str(&base).is_ok(),
        "the base config must parse"
    );
    fuzz("tompc config", &base, 10_000, 7, false, |t| {
        TompcConfig::from_toml_str(t)
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

const PLANT_CONFIG: &str = "dt = 0.001\nintegrator = \"semi_implicit_euler\"\n\n[mismatch]\n\
                mass_scale = [1.1, 0.9, 1.1, 0.9, 1.1, 0.9, 1.1]\nviscous_friction = [0.5]\n\
                coulomb_friction = [0.3]\ntorque_noise_std = 0.01\n\n[surface]\n\
                point = [0.0, 0.0, 0.1]\nnormal = [0.0, 0.0, 1.0]\nstiffness = 50000.0\n\
                damping = 100.0\nfriction = 0.3\n";

fn read_plant_config(t: &str) -> Result<(), String> {
    let c: PlantConfig = toml::from_str(t).map_err(|e| e.to_string())?;
    c.validate().map_err(|e| e.to_string())
}

#[test]
fn mutated_plant_configs_never_panic() {
    let (base, read) = (PLANT_CONFIG, read_plant_config);
    assert!(
        read(base).is_ok(),
        "the base plant config must parse: {:?}",
        read(base)
    );
    fuzz("plant config", base, 10_000, 11, false, read);
}

#[test]
fn mutated_solver_configs_never_panic() {
    let base = include_str!("../../configs/swap_backends.toml");
    assert!(SolverConfig::from_toml_str(base).is_ok());
    fuzz("solver config", base, 10_000, 13, false, |t| {
        SolverConfig::from_toml_str(t)
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn mutated_urdfs_never_panic() {
    let base = include_str!("../../problems/assets/panda.urdf");
    fuzz("urdf", base, 10_000, 17, true, |t| {
        Model::from_urdf_str(t)
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

/// The whole path on 200 mutants that parse: build two runs each and simulate 0.05 s of
/// closed loop.
/// Errors are fine (typed, reported); a panic is not.
#[test]
fn accepted_mutant_scenarios_run_without_panicking() {
    let mut rng = Rng::from_state(23);
    let (mut ran, mut tried) = (0, 0);
    while ran < 200 && tried < 20_000 {
        tried += 1;
        let text = mutate(SCENARIOS[0], &mut rng, false);
        let Ok(mut file) = ScenarioFile::from_toml_str(&text) else {
            continue;
        };
        file.runs.truncate(2);
        ran += 1;
        let result = catch_unwind(AssertUnwindSafe(|| run_scenario(&file, Some(0.05), |_| {})));
        assert!(result.is_ok(), "running panicked on:\n{text}");
    }
    assert!(ran >= 100, "too few mutants parsed ({ran} of {tried})");
}

/// The key (TOML) or attribute (XML) whose value holds the byte at `at`.
fn key_at(text: &str, at: usize, xml: bool) -> Option<String> {
    let before = &text[..at];
    if xml {
        let eq = before.rfind("=\"")?;
        let name_start = before[..eq]
            .rfind(|c: char| c.is_whitespace())
            .map_or(0, |i| i + 1);
        return Some(before[name_start..eq].to_string());
    }
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[at..].find('\n').map_or(text.len(), |i| at + i);
    let (key, _) = text[line_start..line_end].split_once('=')?;
    let key = key.trim();
    (!key.is_empty() && !key.starts_with('#')).then(|| key.to_string())
}

/// The `name` of the `<link>` or `<joint>` that holds the byte at `at` (URDF).
fn enclosing_name(text: &str, at: usize) -> Option<String> {
    let before = &text[..at];
    let open = before.rfind("<link ").max(before.rfind("<joint "))?;
    let rest = &text[open..];
    let start = rest.find("name=\"")? + 6;
    let end = rest[start..].find('"')? + start;
    Some(rest[start..end].to_string())
}

/// One number changed to a bad value: a refusal names the key it was changed in (the key or
/// attribute name appears in the message; in a URDF, the link or joint that holds it also
/// counts, as semantic checks name the element). Rejections from relations between keys may
/// name the other key of the relation; those are listed by `related`.
fn refusals_name_the_key(
    name: &str,
    base: &str,
    cases: usize,
    seed: u64,
    xml: bool,
    related: &[(&str, &str)],
    read: impl Fn(&str) -> Result<(), String>,
) {
    let mut rng = Rng::from_state(seed);
    let nums = numbers(base);
    let (mut refused, mut named) = (0, 0);
    for case in 0..cases {
        let (s, e) = nums[rng.below(nums.len())];
        let Some(key) = key_at(base, s, xml) else {
            continue;
        };
        let new = NUMBERS[rng.below(NUMBERS.len())];
        let new = if xml {
            new.trim_matches(|c| c == '"' || c == '[' || c == ']')
        } else {
            new
        };
        let text = format!("{}{}{}", &base[..s], new, &base[e..]);
        let Err(msg) = read(&text) else { continue };
        refused += 1;
        let names = |k: &str| msg.contains(k);
        let ok = names(&key)
            || related
                .iter()
                .any(|(a, b)| (key == *a && names(b)) || (key == *b && names(a)));
        let ok = ok || (xml && enclosing_name(base, s).is_some_and(|n| names(&n)));
        assert!(
            ok,
            "{name} case {case}: `{key}` set to {new} was refused without naming it: {msg}"
        );
        named += 1;
    }
    eprintln!("{name}: {named} of {refused} refusals name the key");
    assert!(refused > cases / 10, "{name}: too few refusals ({refused})");
}

#[test]
fn refusals_of_bad_numbers_name_the_key() {
    let related = [("d_th1", "d_th2"), ("d_th1", "margin")];
    for (k, base) in SCENARIOS.iter().enumerate() {
        refusals_name_the_key(
            "scenario",
            base,
            1_000,
            31 + k as u64,
            false,
            &related,
            |t| {
                ScenarioFile::from_toml_str(t)
                    .map(|_| ())
                    .map_err(|e| format!("{e:#}"))
            },
        );
    }
    refusals_name_the_key(
        "tompc config",
        &tompc_config_text(),
        2_000,
        37,
        false,
        &related,
        |t| {
            TompcConfig::from_toml_str(t)
                .map(|_| ())
                .map_err(|e| e.to_string())
        },
    );
    refusals_name_the_key(
        "plant config",
        PLANT_CONFIG,
        2_000,
        47,
        false,
        &[],
        read_plant_config,
    );
    let solver = include_str!("../../configs/swap_backends.toml");
    refusals_name_the_key("solver config", solver, 2_000, 41, false, &[], |t| {
        SolverConfig::from_toml_str(t)
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    let urdf = include_str!("../../problems/assets/panda.urdf");
    refusals_name_the_key("urdf", urdf, 2_000, 43, true, &[], |t| {
        Model::from_urdf_str(t)
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}
