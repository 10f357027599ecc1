//! A map of the experiment: the world, where the robots start and the
//! hidden targets.

use super::World;
use crate::geometry::Vec2;
use crate::robot::RobotState;
use crate::util::Fnv1a;

/// One map of the experiment: the world plus the start and the hidden targets.
#[derive(Debug, Clone)]
pub struct Scene {
    pub world: World,
    /// Where each robot of the team starts; never empty. Robot 0's is the
    /// start a single robot has on this map.
    pub starts: Vec<RobotState>,
    /// Target centres, m. Planners never see these.
    pub targets: Vec<Vec2>,
    /// Obstacle count the scene was drawn for (or the count in a map file).
    pub obstacle_count: usize,
    /// Index of the map within its obstacle count (0 for map files).
    pub map_index: usize,
    /// Human-readable origin, e.g. a file name.
    pub label: String,
}

impl Scene {
    /// Robot 0's start: a single robot's.
    pub fn start(&self) -> &RobotState {
        &self.starts[0]
    }

    /// How many robots start in the scene.
    pub fn robots(&self) -> usize {
        self.starts.len()
    }

    /// A stable 64-bit hash of the scene's content (obstacle vertices,
    /// starts, targets), printed as 16 hex digits. Identical maps give
    /// identical hashes on every platform; a single robot's scene hashes as
    /// it did before teams existed (its teammates' starts come after the
    /// targets).
    pub fn content_hash(&self) -> String {
        let mut h = Fnv1a::default();
        for o in self.world.obstacles() {
            h.write_u64(o.vertices().len() as u64);
            for v in o.vertices() {
                h.write_f64(v.x);
                h.write_f64(v.y);
            }
        }
        let write_state = |h: &mut Fnv1a, s: &RobotState| {
            for x in [s.position.x, s.position.y, s.heading, s.speed, s.yaw_rate] {
                h.write_f64(x);
            }
        };
        write_state(&mut h, self.start());
        for t in &self.targets {
            h.write_f64(t.x);
            h.write_f64(t.y);
        }
        for s in &self.starts[1..] {
            write_state(&mut h, s);
        }
        h.hex()
    }
}
