pub struct CollisionPair;
pub struct CollisionSet;
pub struct DistanceResult;
pub struct Obstacle;
pub struct PairTarget;
pub fn compute_distances() {}
