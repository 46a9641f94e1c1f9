//! SLAM datasets and trajectory evaluation: EuRoC MAV and TUM RGB-D readers ([`dataset`]),
//! trajectory files in TUM, EuRoC and KITTI formats ([`Trajectory`]), and ATE/RPE with
//! Umeyama alignment that give the same numbers as evo ([`eval`]), with pictures ([`plot`]).
//!
//! ```no_run
//! use slam::{Trajectory, TrajectoryFormat, dataset::Euroc, eval};
//!
//! let seq = Euroc::open("V1_01_easy/mav0")?;                 // calibration, IMU, image lists
//! for event in seq.events().take(10) { println!("{}", event.stamp_ns()); }
//! let gt = Trajectory::read("gt.csv", TrajectoryFormat::Euroc)?;
//! let est = Trajectory::read("est.txt", TrajectoryFormat::guess("est.txt")?)?;
//! let settings = eval::EvalSettings { align: eval::Alignment::Sim3, ..Default::default() };
//! let result = eval::evaluate(&gt, &est, &settings)?;
//! println!("{} pairs, ATE rmse {:.4} m, scale {:.3}", result.pairs, result.ape.rmse, result.scale());
//! # Ok::<(), slam::Error>(())
//! ```
//!
//! Features: `plot` (default; PNG/SVG pictures with plotters), `serde` (Serialize/Deserialize
//! on calibrations, settings and statistics).

pub mod dataset;
mod error;
pub mod eval;
#[cfg(feature = "plot")]
pub mod plot;
mod text;
mod trajectory;

pub use error::{Error, Result};
pub use trajectory::{Trajectory, TrajectoryFormat};
