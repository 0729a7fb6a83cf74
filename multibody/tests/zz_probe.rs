use tompc_multibody::*;
#[test]
fn probe() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../problems/assets/panda.urdf");
    let model = Model::from_urdf_file(path).unwrap();
    for j in model.joints() { println!("{} axis {:?} r {:?}", j.name, j.axis, j.placement.r); }
}
