//! The values preintegration works on: samples, biases, navigation states.

use crate::error::{Result, non_finite};
use nalgebra::{Vector3, Vector6};
use slam_optim::Variable;
use slam_optim::lie::{LieGroup, Se3, So3};

/// One IMU reading: time in seconds, angular rate (rad/s) and specific force (m/s²) in the body
/// (IMU) frame.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ImuSample {
    /// Time in seconds.
    pub t: f64,
    /// Angular rate, rad/s.
    pub gyro: Vector3<f64>,
    /// Specific force (acceleration minus gravity, as the accelerometer reads it), m/s².
    pub accel: Vector3<f64>,
}

impl ImuSample {
    /// A sample at time `t`.
    pub fn new(t: f64, gyro: Vector3<f64>, accel: Vector3<f64>) -> Self {
        Self { t, gyro, accel }
    }

    /// An error naming sample `index` if any number of it is NaN or infinite.
    pub fn check_finite(&self, index: usize) -> Result<()> {
        if !self.t.is_finite() {
            return Err(non_finite(format!("sample {index} time"), self.t));
        }
        if !self
            .gyro
            .iter()
            .chain(self.accel.iter())
            .all(|x| x.is_finite())
        {
            return Err(non_finite(
                format!("sample {index} at t = {} s", self.t),
                (self.gyro, self.accel),
            ));
        }
        Ok(())
    }
}

/// Gyroscope and accelerometer biases: `measured = true + bias + noise`.
///
/// As an optimisation variable it is a 6-vector with the gyroscope first (rotation first, as
/// the workspace orders tangents), retracted additively. GTSAM's `imuBias::ConstantBias` orders
/// the accelerometer first.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ImuBias {
    /// Gyroscope bias, rad/s.
    pub gyro: Vector3<f64>,
    /// Accelerometer bias, m/s².
    pub accel: Vector3<f64>,
}

impl ImuBias {
    /// A bias from its two parts.
    pub fn new(gyro: Vector3<f64>, accel: Vector3<f64>) -> Self {
        Self { gyro, accel }
    }

    /// The zero bias.
    pub fn zero() -> Self {
        Self::default()
    }

    /// `[gyro; accel]`.
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(
            self.gyro.x,
            self.gyro.y,
            self.gyro.z,
            self.accel.x,
            self.accel.y,
            self.accel.z,
        )
    }

    /// From `[gyro; accel]`.
    pub fn from_vector(v: &Vector6<f64>) -> Self {
        Self {
            gyro: v.fixed_rows::<3>(0).into(),
            accel: v.fixed_rows::<3>(3).into(),
        }
    }
}

impl Variable for ImuBias {
    const DIM: usize = 6;
    fn retract(&self, delta: &[f64]) -> Self {
        Self::from_vector(&(self.to_vector() + Vector6::from_column_slice(delta)))
    }
    fn local(&self, other: &Self, out: &mut [f64]) {
        out.copy_from_slice((other.to_vector() - self.to_vector()).as_slice());
    }
    fn is_finite(&self) -> bool {
        self.gyro
            .iter()
            .chain(self.accel.iter())
            .all(|x| x.is_finite())
    }
}

/// Attitude, position and velocity of the body in the world frame: `rotation` is `R_wb`,
/// `position` and `velocity` are in W.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavState {
    /// `R_wb`.
    pub rotation: So3,
    /// Position of the body in W, m.
    pub position: Vector3<f64>,
    /// Velocity of the body in W, m/s.
    pub velocity: Vector3<f64>,
}

impl NavState {
    /// A state from its parts.
    pub fn new(rotation: So3, position: Vector3<f64>, velocity: Vector3<f64>) -> Self {
        Self {
            rotation,
            position,
            velocity,
        }
    }

    /// From a pose `T_wb` and a world-frame velocity.
    pub fn from_pose(t_wb: &Se3, velocity: Vector3<f64>) -> Self {
        Self::new(t_wb.rotation, t_wb.translation, velocity)
    }

    /// The pose `T_wb`.
    pub fn pose(&self) -> Se3 {
        Se3::new(self.rotation, self.position)
    }

    /// At rest at the origin.
    pub fn identity() -> Self {
        Self::new(So3::identity(), Vector3::zeros(), Vector3::zeros())
    }
}
