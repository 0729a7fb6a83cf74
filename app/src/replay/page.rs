//! `replay.html`: the page template, its script and three.js (vendored under `app/replay/`,
//! compiled in) with the run data as JSON, in one file.

use super::{geometry_placements, pose7, se3_of, ReplayLog};
use crate::scenarios::{RunSetup, ScenarioFile};
use anyhow::{Context, Result};
use serde_json::{json, Value};
use tompc_multibody::{compute_distances, CollisionSet, Model, PairTarget, Shape};

const TEMPLATE: &str = include_str!("../../replay/page.html");
const SCRIPT: &str = include_str!("../../replay/replay.js");
const THREE: &str = include_str!("../../replay/vendor/three.module.min.js");
const ORBIT: &str = include_str!("../../replay/vendor/OrbitControls.js");

/// Why a page could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PageError {
    /// The template lost one of its placeholders.
    #[error("the page template has no {0}")]
    Template(&'static str),
}

/// Rounds to `digits` decimals: the page needs no more (poses at 1e-8, well inside the 1e-6
/// its test asks, paths and timelines at 1e-6), and short numbers keep it small.
fn round(x: f64, digits: i32) -> f64 {
    let s = 10f64.powi(digits);
    (x * s).round() / s
}

fn rounded(xs: impl IntoIterator<Item = f64>, digits: i32) -> Vec<f64> {
    xs.into_iter().map(|x| round(x, digits)).collect()
}

fn shape_json(shape: &Shape) -> Value {
    match shape {
        Shape::Sphere { radius } => json!({"kind": "sphere", "radius": radius}),
        Shape::Box { half_extents: h } => json!({"kind": "box", "half_extents": [h.x, h.y, h.z]}),
        Shape::Capsule {
            radius,
            half_length,
        } => json!({"kind": "capsule", "radius": radius, "half_length": half_length}),
        Shape::Cylinder {
            radius,
            half_length,
        } => json!({"kind": "cylinder", "radius": radius, "half_length": half_length}),
        Shape::ConvexHull(h) => json!({
            "kind": "hull",
            "vertices": rounded(h.vertices().iter().flat_map(|v| [v.x, v.y, v.z]), 7),
            "triangles": h.triangles().iter().flat_map(|t| *t).collect::<Vec<u32>>(),
        }),
    }
}

/// The page data of one run: per row the geometry placements, tool and reference positions,
/// obstacle poses, the closest robot–obstacle pair, and the timelines.
fn run_json(
    model: &Model,
    file: &ScenarioFile,
    run: &super::ReplayRun,
    index: usize,
) -> Result<Value> {
    let setup = RunSetup::new(file, run.run).with_context(|| format!("replay run {index}"))?;
    let tool = model
        .require_frame(&setup.config.task.tool_frame)
        .context("the tool frame")?;
    let reference = setup.reference();
    let motion = setup.obstacle_motion();
    let mut scene = CollisionSet::new(model);
    for o in &setup.obstacles {
        scene.add_obstacle(o.clone())?;
    }
    let pair_geometry: Vec<usize> = scene.pairs.iter().map(|p| p.geometry).collect();
    let mut data = model.create_data();
    let (mut t, mut pose, mut tool_path, mut reference_path) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut obstacles, mut closest, mut distance, mut solve, mut force) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for row in &run.rows {
        t.push(round(row.t, 9));
        for x in geometry_placements(model, &row.q)? {
            pose.extend(rounded(pose7(&x), 8));
        }
        tompc_multibody::forward_kinematics(model, &mut data, &row.q)?;
        let p = tompc_multibody::frame_placement(model, &data, tool)?;
        tool_path.extend(rounded([p.t.x, p.t.y, p.t.z], 6));
        let r = reference.pose(row.t);
        reference_path.extend(rounded([r.t.x, r.t.y, r.t.z], 6));
        let poses: Vec<[f64; 7]> = match (&row.obstacles, &motion) {
            (Some(o), _) => o.clone(),
            (None, Some(m)) => m(row.t).iter().map(pose7).collect(),
            (None, None) => setup.obstacles.iter().map(|o| pose7(&o.pose)).collect(),
        };
        for (k, p) in poses.iter().enumerate() {
            scene.set_obstacle_pose(k, se3_of(p))?;
            obstacles.extend(rounded(*p, 8));
        }
        compute_distances(model, &data, &mut scene)?;
        let best = scene
            .pairs
            .iter()
            .zip(&scene.results)
            .enumerate()
            .filter(|(_, (p, _))| matches!(p.target, PairTarget::Obstacle(_)))
            .min_by(|a, b| a.1 .1.distance.total_cmp(&b.1 .1.distance));
        match best {
            Some((k, (_, res))) => {
                let (a, b) = (res.point_a, res.point_b);
                closest.push(json!([
                    k,
                    round(res.distance, 7),
                    rounded([a.x, a.y, a.z, b.x, b.y, b.z], 7)
                ]));
                distance.push(json!(round(res.distance, 7)));
            }
            None => {
                closest.push(Value::Null);
                distance.push(Value::Null);
            }
        }
        solve.push(row.solve_time_s.map(|s| round(s, 7)));
        force.push(
            row.force
                .map(|f| round((f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt(), 5)),
        );
    }
    let plans: Vec<Value> = run
        .plans
        .iter()
        .map(|p| {
            json!({
                "t": round(p.t, 9),
                "tool": rounded(p.tool.iter().flat_map(|x| *x), 6),
            })
        })
        .collect();
    let has_force = force.iter().any(|f| f.is_some_and(|f| f > 0.0));
    let label = match run.label.is_empty() {
        true => setup.spec.label.clone(),
        false => run.label.clone(),
    };
    Ok(json!({
        "label": label,
        "method": setup.config.task.variant.name(),
        "d_th1": setup.config.task.avoidance.d_th1,
        "t": t,
        "pose": pose,
        "tool": tool_path,
        "reference": reference_path,
        "obstacles": setup.obstacles.iter().map(|o| json!({"name": o.name, "shape": shape_json(&o.shape)})).collect::<Vec<_>>(),
        "obstacle_pose": obstacles,
        "pair_geometry": pair_geometry,
        "closest": closest,
        "distance": distance,
        "solve_time": if solve.iter().all(Option::is_none) { Value::Null } else { json!(solve) },
        "force": if has_force { json!(force) } else { Value::Null },
        "plans": plans,
        "surface": setup.plant.surface.as_ref().map(|s| json!({"point": s.point, "normal": s.normal})),
    }))
}

/// The page data of a log: the model's geometries and every run.
pub(crate) fn page_data(log: &ReplayLog, file: &ScenarioFile) -> Result<Value> {
    log.check(file)?;
    let model = file.robot.model.as_ref();
    let geometries: Vec<Value> = model
        .geometries()
        .iter()
        .map(|g| json!({"name": g.name, "link": g.link, "shape": shape_json(&g.shape)}))
        .collect();
    let runs = log
        .runs
        .iter()
        .enumerate()
        .map(|(k, r)| run_json(model, file, r, k))
        .collect::<Result<Vec<_>>>()?;
    let title = match log.source.as_str() {
        "" | "simulation" => format!("{} — tompc replay", file.header.name),
        source => format!("{} ({source}) — tompc replay", file.header.name),
    };
    Ok(json!({
        "format": "tompc-replay-page/1",
        "title": title,
        "scenario": file.header.name,
        "description": file.header.description,
        "robot": file.robot.name,
        "geometries": geometries,
        "runs": runs,
    }))
}

/// Standard base64 (RFC 4648, with padding): three.js goes into the page as `data:` URLs of
/// its import map.
fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ABC[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// JSON that is safe inside a `<script>` element (no `</script>`, no `<!--`).
fn script_safe(json: &str) -> String {
    json.replace('<', "\\u003c")
}

/// The self-contained page of `log` on the scenario `file`.
pub fn page(log: &ReplayLog, file: &ScenarioFile) -> Result<String> {
    let data = page_data(log, file)?;
    let js = |src: &str| format!("data:text/javascript;base64,{}", base64(src.as_bytes()));
    let importmap = json!({"imports": {
        "three": js(THREE),
        "three/addons/controls/OrbitControls.js": js(ORBIT),
    }});
    let mut html = TEMPLATE.to_string();
    for (key, value) in [
        (
            "__TOMPC_TITLE__",
            html_escape(data["title"].as_str().unwrap_or("tompc replay")),
        ),
        ("__TOMPC_IMPORTMAP__", importmap.to_string()),
        ("__TOMPC_SCRIPT__", SCRIPT.to_string()),
        // last: nothing is looked for in the run data
        ("__TOMPC_DATA__", script_safe(&data.to_string())),
    ] {
        if !html.contains(key) {
            return Err(PageError::Template(key).into());
        }
        html = html.replacen(key, &value, 1);
    }
    Ok(html)
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    #[test]
    fn base64_matches_rfc4648_examples() {
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(super::base64(plain.as_bytes()), coded);
        }
    }
}
