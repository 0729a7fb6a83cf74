//! Agreement with Pinocchio 4.0.0 to 1e-9 on the fixtures written by
//! `tests/fixtures/gen_pinocchio.py`: our Panda (loaded from our URDF) and the UR5 (built
//! through the builder API from the fixture's "model" section).

mod common;

use nalgebra::{DMatrix, Matrix3, Vector3};
use serde_json::Value;
use tompc_multibody::*;

const TOL: f64 = 1e-9;

fn fixture(name: &str) -> Value {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("fixture {}: {e}", path.display()));
    serde_json::from_str(&text).expect("fixture json")
}

fn vecf(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn mat(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().expect("rows").iter().map(vecf).collect();
    let (r, c) = (rows.len(), rows.first().map_or(0, |x| x.len()));
    DMatrix::from_fn(r, c, |i, j| rows[i][j])
}

fn m3(v: &Value) -> Matrix3<f64> {
    let m = mat(v);
    Matrix3::from_fn(|i, j| m[(i, j)])
}

fn v3(v: &Value) -> Vector3<f64> {
    Vector3::from_column_slice(&vecf(v))
}

fn se3(v: &Value) -> Se3 {
    Se3::new(m3(&v["rotation"]), v3(&v["translation"]))
}

static WORST: std::sync::Mutex<f64> = std::sync::Mutex::new(0.0);

fn assert_close(what: &str, ours: &DMatrix<f64>, theirs: &DMatrix<f64>) {
    assert_eq!(ours.shape(), theirs.shape(), "{what}: shape");
    let scale = theirs.abs().max().max(1.0);
    let err = (ours - theirs).abs().max();
    if let Ok(mut w) = WORST.lock() {
        *w = w.max(err / scale);
    }
    assert!(
        err <= TOL * scale,
        "{what}: max error {err:.3e} (scale {scale:.3e})\nours {ours}\npinocchio {theirs}"
    );
}

fn col(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_column_slice(v.len(), 1, v)
}

/// Builds a model from the fixture's "model" section (Pinocchio's joint placements and
/// body inertias), through the public builder.
fn model_from_fixture(fx: &Value) -> Model {
    let mut b = ModelBuilder::new("fixture");
    b.add_link("universe", Inertia::zero());
    let joints = fx["model"]["joints"].as_array().expect("joints");
    for j in joints {
        let name = j["name"].as_str().expect("name");
        let inl = &j["inertia"];
        let inertia = Inertia::new(
            inl["mass"].as_f64().expect("mass"),
            v3(&inl["com"]),
            m3(&inl["inertia"]),
        );
        b.add_link(&format!("{name}_body"), inertia);
    }
    for j in joints {
        let name = j["name"].as_str().expect("name");
        let parent = j["parent"].as_i64().expect("parent");
        let parent_link = if parent < 0 {
            "universe".to_string()
        } else {
            format!(
                "{}_body",
                joints[parent as usize]["name"].as_str().expect("name")
            )
        };
        let kind = match j["type"].as_str() {
            Some("prismatic") => JointSpecKind::Prismatic,
            _ => JointSpecKind::Revolute,
        };
        b.add_joint(
            name,
            kind,
            &parent_link,
            &format!("{name}_body"),
            se3(&j["placement"]),
            v3(&j["axis"]),
        );
    }
    for f in fx["model"]["frames"].as_array().expect("frames") {
        let name = f["name"].as_str().expect("name");
        let pj = f["parent_joint"].as_i64().expect("parent_joint");
        let parent_link = if pj < 0 {
            "universe".to_string()
        } else {
            format!(
                "{}_body",
                joints[pj as usize]["name"].as_str().expect("name")
            )
        };
        b.add_link(name, Inertia::zero());
        b.add_joint(
            &format!("{name}_fixture_joint"),
            JointSpecKind::Fixed,
            &parent_link,
            name,
            se3(&f["placement"]),
            Vector3::z(),
        );
    }
    b.build().expect("fixture model")
}

fn compare_samples(model: &Model, fx: &Value) {
    let n = model.nv();
    assert_eq!(fx["nq"].as_u64(), Some(n as u64));
    assert_eq!(v3(&fx["gravity"]), model.gravity);
    let mut d = model.create_data();
    let samples = fx["samples"].as_array().expect("samples");
    assert!(!samples.is_empty());
    let mut jac = DMatrix::zeros(6, n);
    for (k, s) in samples.iter().enumerate() {
        let (q, v, tau, a) = (vecf(&s["q"]), vecf(&s["v"]), vecf(&s["tau"]), vecf(&s["a"]));
        let tag = |w: &str| format!("sample {k}: {w}");
        let r = rnea(model, &mut d, &q, &v, &a, &[]).unwrap().clone();
        assert_close(&tag("rnea"), &col(r.as_slice()), &col(&vecf(&s["rnea"])));
        let r = nonlinear_effects(model, &mut d, &q, &v).unwrap().clone();
        assert_close(&tag("nle"), &col(r.as_slice()), &col(&vecf(&s["nle"])));
        let r = generalized_gravity(model, &mut d, &q).unwrap().clone();
        assert_close(
            &tag("gravity"),
            &col(r.as_slice()),
            &col(&vecf(&s["gravity"])),
        );
        let r = aba(model, &mut d, &q, &v, &tau, &[]).unwrap().clone();
        assert_close(&tag("aba"), &col(r.as_slice()), &col(&vecf(&s["aba"])));
        let r = crba(model, &mut d, &q).unwrap().clone();
        assert_close(&tag("crba"), &r, &mat(&s["crba"]));
        let r = compute_minverse(model, &mut d, &q).unwrap().clone();
        assert_close(&tag("minv"), &r, &mat(&s["minv"]));
        rnea_derivatives(model, &mut d, &q, &v, &a, &[]).unwrap();
        assert_close(&tag("drnea_dq"), &d.drnea_dq, &mat(&s["drnea_dq"]));
        assert_close(&tag("drnea_dv"), &d.drnea_dv, &mat(&s["drnea_dv"]));
        aba_derivatives(model, &mut d, &q, &v, &tau, &[]).unwrap();
        assert_close(&tag("daba_dq"), &d.ddq_dq, &mat(&s["daba_dq"]));
        assert_close(&tag("daba_dv"), &d.ddq_dv, &mat(&s["daba_dv"]));
        forward_kinematics(model, &mut d, &q).unwrap();
        for (name, f) in s["frames"].as_object().expect("frames") {
            let id = model
                .frame_id(name)
                .unwrap_or_else(|| panic!("frame {name}"));
            let x = frame_placement(model, &d, id).unwrap();
            let rot = DMatrix::from_fn(3, 3, |i, j| x.r[(i, j)]);
            assert_close(
                &tag(&format!("{name} rotation")),
                &rot,
                &mat(&f["rotation"]),
            );
            assert_close(
                &tag(&format!("{name} translation")),
                &col(x.t.as_slice()),
                &col(&vecf(&f["translation"])),
            );
            for (key, rf) in [
                ("jacobian_world", ReferenceFrame::World),
                ("jacobian_local", ReferenceFrame::Local),
                ("jacobian_lwa", ReferenceFrame::LocalWorldAligned),
            ] {
                frame_jacobian(model, &d, id, rf, &mut jac).unwrap();
                assert_close(&tag(&format!("{name} {key}")), &jac, &mat(&f[key]));
            }
        }
    }
}

#[test]
fn panda_urdf_matches_pinocchio() {
    let fx = fixture("pinocchio_panda.json");
    let model = common::panda();
    // the model itself: joint placements and merged body inertias
    for (j, fj) in model
        .joints
        .iter()
        .zip(fx["model"]["joints"].as_array().expect("joints"))
    {
        assert_eq!(j.name, fj["name"].as_str().expect("name"));
        let x = se3(&fj["placement"]);
        assert!(
            (j.placement.r - x.r).abs().max() < TOL && (j.placement.t - x.t).abs().max() < TOL,
            "{} placement",
            j.name
        );
        let inl = &fj["inertia"];
        assert!(
            (j.inertia.mass - inl["mass"].as_f64().expect("mass")).abs() < TOL,
            "{} mass",
            j.name
        );
        assert!(
            (j.inertia.com - v3(&inl["com"])).abs().max() < TOL,
            "{} com",
            j.name
        );
        assert!(
            (j.inertia.inertia - m3(&inl["inertia"])).abs().max() < TOL,
            "{} inertia",
            j.name
        );
    }
    compare_samples(&model, &fx);
    println!(
        "panda: worst scaled error so far {:.2e}",
        WORST.lock().map(|w| *w).unwrap_or(f64::NAN)
    );
}

#[test]
fn ur5_from_builder_matches_pinocchio() {
    let fx = fixture("pinocchio_ur5.json");
    let model = model_from_fixture(&fx);
    compare_samples(&model, &fx);
    println!(
        "ur5: worst scaled error so far {:.2e}",
        WORST.lock().map(|w| *w).unwrap_or(f64::NAN)
    );
}
