//! Which sensors a run uses (the examples' `--mode`).

use crate::error::{Error, Result};
use crate::sequence::Sequence;

/// The sensors a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Mode {
    /// A stereo pair.
    Stereo,
    /// A stereo pair and an IMU.
    StereoInertial,
    /// A colour camera with registered depth.
    Rgbd,
    /// RGB-D and an IMU.
    RgbdInertial,
    /// One camera.
    Mono,
    /// One camera and an IMU.
    MonoInertial,
}

impl Mode {
    /// The mode a run of `sequence` uses: `asked`, or without it the most capable the data
    /// allows (the IMU whenever there is one). An error says why the data cannot give the mode
    /// asked, or that the pipeline does not have it yet.
    pub fn resolve(asked: Option<Mode>, sequence: &Sequence) -> Result<Mode> {
        let (rgbd, imu) = (sequence.is_rgbd(), sequence.has_imu());
        let visual = if rgbd { Mode::Rgbd } else { Mode::Stereo };
        let mode = asked.unwrap_or(match (visual, imu) {
            (Mode::Stereo, true) => Mode::StereoInertial,
            _ => visual,
        });
        mode.check("the sequence", rgbd, imu)
    }

    /// The mode itself if `sensors` (named in the error: "the sequence", "the rig"), RGB-D or
    /// stereo and with an IMU or not, can give it and the pipeline has it.
    pub(crate) fn check(self, sensors: &str, rgbd: bool, imu: bool) -> Result<Mode> {
        let refuse = |why: &str| Err(Error::Rig(format!("--mode {}: {why}", self.name())));
        match self {
            Mode::MonoInertial => refuse("monocular-inertial SLAM is not built yet"),
            Mode::RgbdInertial if rgbd && imu => {
                refuse("RGB-D with an IMU is not built yet (use --mode rgbd)")
            }
            Mode::Stereo | Mode::StereoInertial if rgbd => refuse(&format!("{sensors} is RGB-D")),
            Mode::Rgbd | Mode::RgbdInertial if !rgbd => refuse(&format!("{sensors} is stereo")),
            Mode::StereoInertial | Mode::RgbdInertial if !imu => {
                refuse(&format!("{sensors} has no IMU"))
            }
            _ => Ok(self),
        }
    }

    /// Whether the mode uses the IMU.
    pub fn inertial(self) -> bool {
        matches!(
            self,
            Mode::StereoInertial | Mode::RgbdInertial | Mode::MonoInertial
        )
    }

    /// The name `--mode` takes.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Stereo => "stereo",
            Mode::StereoInertial => "stereo-inertial",
            Mode::Rgbd => "rgbd",
            Mode::RgbdInertial => "rgbd-inertial",
            Mode::Mono => "mono",
            Mode::MonoInertial => "mono-inertial",
        }
    }
}
