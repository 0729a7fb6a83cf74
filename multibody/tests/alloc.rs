//! The algorithms allocate nothing once `Data` (and the collision set) exist.

mod common;

use nalgebra::{DMatrix, Vector3};
use tompc_multibody::*;
use tompc_test_kit::allocations_in;

tompc_test_kit::install_counting_allocator!();

#[test]
fn algorithms_do_not_allocate() {
    let m = common::panda();
    let mut d = m.create_data();
    let hand = m.frame_id("panda_hand").unwrap();
    let mut jac = DMatrix::zeros(6, 7);
    let mut set = CollisionSet::new(&m);
    set.add_obstacle(Obstacle {
        name: "ball".into(),
        shape: Shape::Sphere { radius: 0.1 },
        pose: Se3::from_translation(Vector3::new(0.5, 0.0, 0.5)),
    })
    .unwrap();
    set.add_obstacle(Obstacle {
        name: "box".into(),
        shape: Shape::Box {
            half_extents: Vector3::new(0.1, 0.1, 0.1),
        },
        pose: Se3::from_translation(Vector3::new(0.3, 0.3, 0.3)),
    })
    .unwrap();
    let q = [0.1, -0.5, 0.2, -2.0, 0.3, 1.5, 0.7];
    let v = [0.1; 7];
    let w = [FrameWrench {
        frame: hand,
        wrench: Vec6::new(1.0, 2.0, 3.0, 0.1, 0.2, 0.3),
        reference: ReferenceFrame::LocalWorldAligned,
    }];
    let reference = Se3::from_translation(Vector3::new(0.3, 0.0, 0.5));
    let (allocations, ()) = allocations_in(|| {
        for _ in 0..3 {
            rnea(&m, &mut d, &q, &v, &v, &w).unwrap();
            aba(&m, &mut d, &q, &v, &v, &w).unwrap();
            crba(&m, &mut d, &q).unwrap();
            compute_minverse(&m, &mut d, &q).unwrap();
            generalized_gravity(&m, &mut d, &q).unwrap();
            nonlinear_effects(&m, &mut d, &q, &v).unwrap();
            rnea_derivatives(&m, &mut d, &q, &v, &v, &w).unwrap();
            aba_derivatives(&m, &mut d, &q, &v, &v, &w).unwrap();
            compute_frame_jacobian(
                &m,
                &mut d,
                &q,
                hand,
                ReferenceFrame::LocalWorldAligned,
                &mut jac,
            )
            .unwrap();
            forward_kinematics_velocity(&m, &mut d, &q, &v).unwrap();
            frame_velocity(&m, &d, hand, ReferenceFrame::Local).unwrap();
            frame_log_error(&m, &d, hand, &reference, &mut jac).unwrap();
            update_frame_placements(&m, &mut d);
            compute_distances(&m, &d, &mut set).unwrap();
        }
    });
    assert_eq!(allocations, 0, "allocations during the algorithms");
}
