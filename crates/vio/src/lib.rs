//! The tracking front end of a stereo / RGB-D ORB-SLAM: frames with per-keypoint depth from
//! stereo matching or a depth image, the map, and visual odometry.
//!
//! ```no_run
//! use slam_camera::{Camera, StereoRectification};
//! use slam_vio::{StereoFrontEnd, Tracker, TrackerConfig};
//! # fn pose() -> slam_optim::lie::Se3 { unimplemented!() }
//! # let (t_b_cam0, t_b_cam1) = (pose(), pose());
//! # let (left, right) = (image::GrayImage::new(752, 480), image::GrayImage::new(752, 480));
//! let cam0 = Camera::from_kalibr("pinhole", &[458.654, 457.296, 367.215, 248.375],
//!     "radial-tangential", &[-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05])?;
//! let cam1 = cam0; // cam1's calibration in practice
//! let rect = StereoRectification::from_body_poses(&cam0, &t_b_cam0, &cam1, &t_b_cam1,
//!     (752, 480), 0.0)?;                                   // Bouguet, as OpenCV
//! let front = StereoFrontEnd::new(&rect, &cam0, &cam1, &Default::default())?; // ORB 1200
//! let mut tracker = Tracker::new(TrackerConfig::default());
//! let frame = front.frame(0, 0.0, &left, &right)?;         // rectify, ORB x2, stereo match
//! let result = tracker.track(frame);                        // state, T_cw, inliers
//! println!("{:?} {:?}", result.state, result.pose);
//! # Ok::<(), slam_vio::Error>(())
//! ```
//!
//! Features: `parallel` (default: left and right extraction at the same time, stereo matching
//! on rayon's pool; same results), `serde` (camera models, rectification, settings).

mod error;
pub mod frame;
pub mod map;
pub mod search;
pub mod stereo;
pub mod tracking;

pub use error::{Error, Result};
pub use frame::{Frame, RgbdFrontEnd, StereoFrontEnd};
pub use map::{KeyFrame, KeyFrameId, Map, MapPoint, MapPointId, SharedMap};
pub use tracking::{Tracker, TrackerConfig, TrackingResult, TrackingState};
