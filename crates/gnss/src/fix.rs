//! One GNSS fix as receivers and ROS's `sensor_msgs/NavSatFix` report it.

use nalgebra::Matrix3;

use crate::wgs84::Geodetic;

/// The receiver's solution type, ordered from worst to best (the validator gates on a minimum).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum FixStatus {
    /// No position (GGA quality 0, RMC status V, NavSatFix −1).
    NoFix,
    /// Dead reckoning, manual input or simulator mode (GGA 6–8): not a measurement.
    Estimated,
    /// Autonomous GNSS (GGA 1, NavSatFix 0).
    Fix,
    /// Differential or augmented: DGPS, SBAS, GBAS, PPS (GGA 2–3, NavSatFix 1–2).
    Differential,
    /// RTK with float ambiguities (GGA 5).
    RtkFloat,
    /// RTK with fixed ambiguities (GGA 4).
    RtkFixed,
}

/// What the receiver says about the fix's accuracy.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Accuracy {
    /// Full ENU covariance, m² (NavSatFix's `position_covariance`, row-major east-north-up).
    Covariance(Matrix3<f64>),
    /// Standard deviations: horizontal per axis and vertical, metres.
    Sigmas {
        /// Per horizontal axis, metres.
        horizontal: f64,
        /// Vertical, metres.
        vertical: f64,
    },
    /// Only the horizontal dilution of precision (NMEA GGA).
    Hdop(f64),
    /// Nothing.
    Unknown,
}

/// One fix: `t` in seconds (the reader says from when), a WGS84 position, its accuracy, the
/// solution type and the number of satellites used when known.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GnssFix {
    /// Time, seconds.
    pub t: f64,
    /// Position; the height is above the ellipsoid.
    pub position: Geodetic,
    /// Reported accuracy.
    pub accuracy: Accuracy,
    /// Solution type.
    pub status: FixStatus,
    /// Satellites used, when reported.
    pub satellites: Option<u32>,
}

impl GnssFix {
    /// The ENU covariance of the position, m²: the reported one, or diagonal from sigmas, or
    /// from HDOP as `σ_h = HDOP · uere` per horizontal axis and `σ_v = 2 σ_h` (VDOP is typically
    /// 1.5–2 × HDOP); `None` when nothing was reported.
    pub fn enu_covariance(&self, uere: f64) -> Option<Matrix3<f64>> {
        match self.accuracy {
            Accuracy::Covariance(c) => Some(c),
            Accuracy::Sigmas {
                horizontal,
                vertical,
            } => Some(diagonal(horizontal, vertical)),
            Accuracy::Hdop(hdop) => Some(diagonal(hdop * uere, 2.0 * hdop * uere)),
            Accuracy::Unknown => None,
        }
    }
}

fn diagonal(horizontal: f64, vertical: f64) -> Matrix3<f64> {
    let (h, v) = (horizontal * horizontal, vertical * vertical);
    Matrix3::from_diagonal(&nalgebra::Vector3::new(h, h, v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn covariance_from_each_kind_of_accuracy() {
        let mut fix = GnssFix {
            t: 0.0,
            position: Geodetic::default(),
            accuracy: Accuracy::Sigmas {
                horizontal: 1.0,
                vertical: 2.0,
            },
            status: FixStatus::Fix,
            satellites: Some(9),
        };
        let c = fix.enu_covariance(3.0).unwrap();
        assert_eq!(
            (c[(0, 0)], c[(1, 1)], c[(2, 2)], c[(0, 1)]),
            (1.0, 1.0, 4.0, 0.0)
        );
        fix.accuracy = Accuracy::Hdop(0.5);
        let c = fix.enu_covariance(4.0).unwrap();
        assert_eq!((c[(0, 0)], c[(2, 2)]), (4.0, 16.0));
        fix.accuracy = Accuracy::Unknown;
        assert!(fix.enu_covariance(4.0).is_none());
        assert!(FixStatus::RtkFixed > FixStatus::Fix && FixStatus::Estimated < FixStatus::Fix);
    }
}
