//! Rigid-body dynamics for tompc: URDF models, kinematics, RNEA/CRBA/ABA, analytic derivatives, collision distances.
