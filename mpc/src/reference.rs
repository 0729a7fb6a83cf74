//! Time-varying task references: the tool pose and the contact force the MPC tracks.

use tompc_multibody::Se3;

/// What the task asks at time `t`: a tool pose and (for force tasks) a force on the tool.
pub trait TaskReference: Send {
    /// Reference pose of the tool frame at time `t` (s).
    fn pose(&self, t: f64) -> Se3;
    /// Reference force (world axes, the environment on the robot) at time `t` (N).
    fn force(&self, _t: f64) -> [f64; 3] {
        [0.0; 3]
    }
}

/// A reference from two closures.
pub struct FnReference<P, F> {
    /// Pose at t.
    pub pose: P,
    /// Force at t.
    pub force: F,
}

impl<P, F> TaskReference for FnReference<P, F>
where
    P: Fn(f64) -> Se3 + Send,
    F: Fn(f64) -> [f64; 3] + Send,
{
    fn pose(&self, t: f64) -> Se3 {
        (self.pose)(t)
    }
    fn force(&self, t: f64) -> [f64; 3] {
        (self.force)(t)
    }
}

impl TaskReference for Se3 {
    fn pose(&self, _t: f64) -> Se3 {
        *self
    }
}
