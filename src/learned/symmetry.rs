//! The eight symmetries of the square world (rotations by multiples of 90°
//! and reflections), used to multiply the cloning data: the walls are
//! symmetric and obstacles are drawn with 0° or 90° orientation at uniform
//! positions, so a transformed episode is as likely as the original one.

use tch::Tensor;

use super::network::ObservationBatch;

/// p ↦ R p with R = diag(±1, ±1) · (swap x and y, or not); `index` 0..8.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Symmetry {
    swap: bool,
    neg_x: bool,
    neg_y: bool,
}

impl Symmetry {
    pub const COUNT: usize = 8;

    pub fn new(index: usize) -> Self {
        Self {
            swap: index & 1 != 0,
            neg_x: index & 2 != 0,
            neg_y: index & 4 != 0,
        }
    }

    /// Whether R reverses orientation (det R = −1).
    fn is_reflection(&self) -> bool {
        self.swap ^ self.neg_x ^ self.neg_y
    }

    /// Maps over the world lattice, [..., row = y, column = x].
    pub fn maps(&self, t: &Tensor) -> Tensor {
        let mut t = if self.swap {
            t.transpose(-2, -1)
        } else {
            t.shallow_clone()
        };
        if self.neg_x {
            t = t.flip([-1]);
        }
        if self.neg_y {
            t = t.flip([-2]);
        }
        t.contiguous()
    }

    /// The egocentric grid, [..., row = forward, column = left]: a rotation
    /// of the world leaves it as it is; a reflection swaps left and right.
    pub fn local(&self, t: &Tensor) -> Tensor {
        if self.is_reflection() {
            t.flip([-1])
        } else {
            t.shallow_clone()
        }
    }

    /// A batch of observations seen in the transformed world: maps, the
    /// egocentric grid, the state and the action-grid mask (whose rows and
    /// columns are δy and δx, like a map's).
    pub fn observations(&self, obs: &ObservationBatch) -> ObservationBatch {
        ObservationBatch {
            maps: self.maps(&obs.maps),
            local: self.local(&obs.local),
            state: self.state(&obs.state),
            feasible: obs.feasible.as_ref().map(|f| self.maps(f)),
        }
    }

    /// World-frame vectors, [N, 2].
    pub fn vectors(&self, t: &Tensor) -> Tensor {
        let t = if self.swap {
            t.flip([1])
        } else {
            t.shallow_clone()
        };
        let sign = Tensor::from_slice(&[
            if self.neg_x { -1.0f32 } else { 1.0 },
            if self.neg_y { -1.0 } else { 1.0 },
        ]);
        t * sign
    }

    /// The robot state of [`crate::observation::PolicyObservation`], [N, 6]:
    /// position and heading vector turn with R, the speed stays, the yaw rate
    /// changes sign under a reflection.
    pub fn state(&self, t: &Tensor) -> Tensor {
        let position = self.vectors(&t.narrow(1, 0, 2));
        let heading = self.vectors(&t.narrow(1, 2, 2));
        let speed = t.narrow(1, 4, 1);
        let yaw_rate = t.narrow(1, 5, 1);
        let yaw_rate = if self.is_reflection() {
            -yaw_rate
        } else {
            yaw_rate
        };
        Tensor::cat(&[position, heading, speed, yaw_rate], 1)
    }
}
