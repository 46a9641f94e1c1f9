//! GNSS for SLAM: WGS84 geodesy, fix readers and validation, SLAM ↔ ENU alignment, and the GPS/IMU
//! fallback that keeps the pose when visual tracking is lost.
//!
//! - [`wgs84`], [`local`]: geodetic ↔ ECEF (correctly rounded both ways, anywhere, poles
//!   included), ECEF/geodetic ↔ ENU/NED at a reference, batches over slices and vectorised
//!   columns (rayon with the `parallel` feature, same results).
//! - [`fix`], [`nmea`], [`csv`]: [`GnssFix`] and its readers (NMEA GGA/RMC through the `nmea`
//!   crate; NavSatFix-like csv, including slam-sim's `mav0/gnss0/data.csv`).
//! - [`validate`]: reference after N agreeing fixes, status/accuracy/innovation gates, dropout
//!   timeout, a readable [`Rejection`] for each refused fix.
//! - [`align`]: `T_wo` by weighted 4-DoF least squares over a sliding window with an
//!   observability flag, or Umeyama 6/7-DoF.
//! - [`eskf`], [`fallback`]: the error-state Kalman filter (IMU propagation, GPS correction,
//!   poses in the SLAM world with covariance) and its combination with the validator.
//! - [`export`]: trajectories as GeoJSON and KML.
//!
//! ```
//! use nalgebra::Vector3;
//! use slam_gnss::{Geodetic, LocalFrame};
//!
//! let zurich = LocalFrame::new(Geodetic::from_degrees(47.376887, 8.547657, 490.0)?)?;
//! let p = Geodetic::from_degrees(47.377, 8.548, 500.0)?;
//! let enu = zurich.geodetic_to_enu(&p); // east, north, up in metres
//! assert!((enu - Vector3::new(25.905, 12.564, 10.0)).norm() < 1e-3);
//! let back = zurich.enu_to_geodetic(&enu);
//! assert!((back.latitude - p.latitude).abs() < 1e-15);
//! let mut many = vec![Vector3::zeros(); 3];
//! zurich.geodetic_to_enu_batch(&[p, p, p], &mut many)?; // parallel with the `parallel` feature
//! assert!(Geodetic::from_degrees(91.0, 0.0, 0.0).is_err()); // latitudes beyond ±90°: errors
//! # Ok::<(), slam_gnss::Error>(())
//! ```

pub mod align;
pub mod csv;
mod dd;
pub mod error;
pub mod eskf;
pub mod export;
pub mod fallback;
pub mod fix;
pub mod local;
pub mod nmea;
mod trig;
pub mod validate;
pub mod wgs84;

pub use align::{Aligner, Alignment, AlignmentConfig, AlignmentModel, AlignmentPair};
pub use error::{Error, Result};
pub use eskf::{FallbackFilter, FilterConfig, InitialSigmas, PoseEstimate};
pub use fallback::{GpsFallback, GpsOutcome};
pub use fix::{Accuracy, FixStatus, GnssFix};
pub use local::LocalFrame;
pub use validate::{GpsHealth, Prediction, Rejection, ValidatedFix, ValidationConfig, Validator};
pub use wgs84::Geodetic;
