//! Scenarios: a world, a trajectory and a sensor suite, and the simulation that samples them.

use nalgebra::Isometry3;
use slam_camera::CameraCalibration;
use slam_gnss::GnssFix;
use slam_preint::{ImuBias, ImuSample};

use crate::camera::{self, StereoRig};
use crate::effects::{ImageEffects, Outage, OutageKind};
use crate::error::{Error, Result, check_positive};
use crate::gps::{self, GpsConfig, GpsTruth};
use crate::imu::{self, ImuConfig};
use crate::render::Renderer;
use crate::trajectory::{State, Trajectory};
use crate::world::World;

/// The preset scenario names, for [`Scenario::preset`].
pub const NAMES: [&str; 7] = [
    "indoor-easy",
    "indoor-easy-rectified",
    "indoor-difficult",
    "indoor-loop",
    "outdoor-gps",
    "rgbd-easy",
    "rgbd-loop",
];

/// Which preset world.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum WorldKind {
    /// [`World::indoor_room`].
    IndoorRoom,
    /// [`World::outdoor`].
    Outdoor,
}

/// The imaging sensor, which also decides the dataset layout.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Imaging {
    /// A stereo pair, written in EuRoC's ASL layout.
    Stereo(StereoRig),
    /// An RGB-D camera, written in TUM's RGB-D layout (depth scale 5000 per metre).
    Rgbd(CameraCalibration),
}

impl Imaging {
    /// The stereo rig, if this is one.
    pub fn stereo(&self) -> Option<&StereoRig> {
        match self {
            Imaging::Stereo(rig) => Some(rig),
            Imaging::Rgbd(_) => None,
        }
    }

    /// The RGB-D camera, if this is one.
    pub fn rgbd(&self) -> Option<&CameraCalibration> {
        match self {
            Imaging::Rgbd(cam) => Some(cam),
            Imaging::Stereo(_) => None,
        }
    }

    /// The cameras (left, right or the single RGB-D one).
    pub fn cameras(&self) -> Vec<&CameraCalibration> {
        match self {
            Imaging::Stereo(rig) => vec![&rig.left, &rig.right],
            Imaging::Rgbd(cam) => vec![cam],
        }
    }
}

/// Everything that defines a synthetic sequence. Same scenario, same bytes.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Scenario {
    /// Preset name or a user's label.
    pub name: String,
    /// Seed of every random quantity (textures, layout, trajectory phases, noise).
    pub seed: u64,
    /// Length, seconds.
    pub duration: f64,
    /// Timestamp of t = 0 in the written files, nanoseconds.
    pub start_ns: i64,
    /// The world.
    pub world: WorldKind,
    /// The body trajectory.
    pub trajectory: Trajectory,
    /// Cameras.
    pub imaging: Imaging,
    /// Sub-pixel rays per side on edge pixels (anti-aliasing).
    pub supersampling: usize,
    /// Image formation.
    pub effects: ImageEffects,
    /// The IMU.
    pub imu: ImuConfig,
    /// The GPS, if any.
    pub gps: Option<GpsConfig>,
}

impl Scenario {
    /// The preset names.
    pub fn names() -> &'static [&'static str] {
        &NAMES
    }

    /// One line about a preset.
    pub fn describe(name: &str) -> Option<&'static str> {
        Some(match name {
            "indoor-easy" => {
                "EuRoC-like room, ~0.5 m/s and 0.5 rad/s, raw distorted stereo 752x480 @ 20 Hz, IMU 200 Hz"
            }
            "indoor-easy-rectified" => {
                "indoor-easy with an ideal rectified stereo pair (ORB-SLAM2's EuRoC pinhole)"
            }
            "indoor-difficult" => {
                "EuRoC-like room, ~1.5 m/s, spins > 2 rad/s, exposure changes, motion blur"
            }
            "indoor-loop" => {
                "EuRoC-like room gone round in 24 s laps (~0.6 m/s, looking outwards), each lap revisiting the first, raw stereo + IMU as indoor-easy"
            }
            "outdoor-gps" => {
                "buildings around a loop at ~4 m/s, stereo + IMU + 5 Hz GPS (noise, dropouts, outliers), a black-frame vision outage"
            }
            "rgbd-easy" => {
                "EuRoC-like room, ~0.5 m/s, TUM-like RGB-D 640x480 @ 30 Hz (depth scale 5000), IMU 200 Hz"
            }
            "rgbd-loop" => {
                "indoor-loop's laps with rgbd-easy's RGB-D camera tilted 17° down, IMU 200 Hz"
            }
            _ => return None,
        })
    }

    /// The preset `name` lasting `duration` seconds with `seed`.
    pub fn preset(name: &str, duration: f64, seed: u64) -> Result<Self> {
        check_positive("duration", duration)?;
        let base = Scenario {
            name: name.to_string(),
            seed,
            duration,
            start_ns: 1_403_715_273_262_142_976,
            world: WorldKind::IndoorRoom,
            trajectory: Trajectory::indoor_easy(seed),
            imaging: Imaging::Stereo(StereoRig::euroc()),
            supersampling: 3,
            effects: ImageEffects::default(),
            imu: ImuConfig::default(),
            gps: None,
        };
        Ok(match name {
            "indoor-easy" => base,
            "indoor-easy-rectified" => Scenario {
                imaging: Imaging::Stereo(StereoRig::euroc_rectified()),
                ..base
            },
            "indoor-difficult" => Scenario {
                trajectory: Trajectory::indoor_difficult(seed),
                effects: ImageEffects {
                    exposure_variation: 0.25,
                    motion_blur_samples: 3,
                    exposure_time: 0.008,
                    ..Default::default()
                },
                ..base
            },
            "indoor-loop" => Scenario {
                trajectory: Trajectory::indoor_loop(seed, 0.0),
                ..base
            },
            "outdoor-gps" => Scenario {
                world: WorldKind::Outdoor,
                trajectory: Trajectory::outdoor_loop(seed),
                effects: ImageEffects {
                    exposure_variation: 0.1,
                    // Vision lost for 12% of the sequence, from 40% on: long enough to lose
                    // tracking, with GPS valid meanwhile.
                    outages: vec![Outage {
                        start: 0.40 * duration,
                        end: 0.52 * duration,
                        kind: OutageKind::Black,
                    }],
                    ..Default::default()
                },
                gps: Some(GpsConfig {
                    // And GPS lost for 5% later on, while vision works.
                    dropouts: vec![(0.70 * duration, 0.75 * duration)],
                    ..Default::default()
                }),
                ..base
            },
            "rgbd-easy" => Scenario {
                imaging: Imaging::Rgbd(camera::tum_rgbd()),
                ..base
            },
            // Tilted 17° down, as a hand-held RGB-D camera often is: its 62° field of view
            // would be filled by the +y wall's plain panel.
            "rgbd-loop" => Scenario {
                trajectory: Trajectory::indoor_loop(seed, 0.3),
                imaging: Imaging::Rgbd(camera::tum_rgbd()),
                ..base
            },
            _ => return Err(Error::UnknownScenario(name.to_string())),
        })
    }

    /// This scenario with its images taken `seconds` after their stamps on the IMU's clock
    /// ([`ImageEffects::time_offset`]).
    pub fn with_time_offset(mut self, seconds: f64) -> Self {
        self.effects.time_offset = seconds;
        self
    }

    /// This scenario with its images also broken over `outage` (added to those it has).
    pub fn with_outage(mut self, outage: Outage) -> Self {
        self.effects.outages.push(outage);
        self
    }

    /// Checks every setting.
    pub fn validate(&self) -> Result<()> {
        check_positive("duration", self.duration)?;
        self.imu.validate()?;
        self.effects.validate()?;
        if let Some(g) = &self.gps {
            g.validate()?;
        }
        for cam in self.imaging.cameras() {
            check_positive("camera.rate_hz", cam.rate_hz)?;
            let k = cam.camera.pinhole();
            for (what, v) in [("camera.fx", k.fx), ("camera.fy", k.fy)] {
                check_positive(what, v)?;
            }
            let (width, height) = cam.resolution;
            if width == 0 || height == 0 {
                return Err(Error::InvalidConfig {
                    what: "camera resolution",
                    value: format!("{width}x{height}"),
                });
            }
        }
        if self.supersampling == 0 {
            return Err(Error::InvalidConfig {
                what: "supersampling",
                value: "0".into(),
            });
        }
        Ok(())
    }
}

/// Timestamps in nanoseconds after `start_ns` of a sensor at `rate_hz` over `duration` seconds
/// (`k · 10⁹ / rate` rounded to the nanosecond, so 200 Hz and 20 Hz share their instants).
pub fn timestamps(start_ns: i64, rate_hz: f64, duration: f64) -> Vec<i64> {
    let n = (duration * rate_hz + 1e-9).floor() as i64;
    (0..n)
        .map(|k| start_ns + (k as f64 * 1e9 / rate_hz).round() as i64)
        .collect()
}

/// A ready-to-sample scenario: the world with its textures, the per-camera renderers, the IMU
/// and GPS records.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The scenario.
    pub scenario: Scenario,
    /// The world.
    pub world: World,
    renderers: Vec<Renderer>,
    /// Camera timestamps, ns.
    pub camera_stamps: Vec<i64>,
    /// IMU timestamps, ns (also those of the ground truth).
    pub imu_stamps: Vec<i64>,
    /// IMU samples, one per IMU timestamp.
    pub imu: Vec<ImuSample>,
    /// The true biases of each IMU sample.
    pub imu_biases: Vec<ImuBias>,
    /// GPS fixes with their timestamps, ns (dropouts removed).
    pub gps: Vec<(i64, GnssFix)>,
    /// The truth of each fix of `gps`: the antenna position and the outlier flag.
    pub gps_truth: Vec<GpsTruth>,
}

/// One rendered frame of every camera: 8-bit intensity and metric depth.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Timestamp, ns.
    pub stamp: i64,
    /// Per camera: grey image, row major.
    pub images: Vec<Vec<u8>>,
    /// Per camera: z-depth of the pixel centres, metres (0 where nothing is hit).
    pub depths: Vec<Vec<f32>>,
}

impl Simulation {
    /// Builds the world and samples IMU and GPS (images are rendered on demand by
    /// [`Simulation::frame`]).
    pub fn new(scenario: &Scenario) -> Result<Self> {
        scenario.validate()?;
        let s = scenario;
        let world = match s.world {
            WorldKind::IndoorRoom => World::indoor_room(s.seed),
            WorldKind::Outdoor => World::outdoor(s.seed),
        };
        let renderers = s
            .imaging
            .cameras()
            .iter()
            .map(|c| Renderer::new(c, s.supersampling))
            .collect();
        let rate = s.imaging.cameras()[0].rate_hz;
        let camera_stamps = timestamps(s.start_ns, rate, s.duration);
        let imu_stamps = timestamps(s.start_ns, s.imu.rate_hz, s.duration);
        let times: Vec<f64> = imu_stamps.iter().map(|&ns| s.seconds(ns)).collect();
        let imu = imu::synthesize(&s.trajectory, &s.imu, &times, s.seed);
        let (gps, gps_truth) = match &s.gps {
            Some(g) => {
                let stamps = timestamps(s.start_ns, g.rate_hz, s.duration);
                let times: Vec<f64> = stamps.iter().map(|&ns| s.seconds(ns)).collect();
                gps::synthesize(&s.trajectory, g, &times, s.seed)?
                    .into_iter()
                    .map(|(f, truth)| ((s.start_ns + (f.t * 1e9).round() as i64, f), truth))
                    .unzip()
            }
            None => (Vec::new(), Vec::new()),
        };
        Ok(Simulation {
            scenario: s.clone(),
            world,
            renderers,
            camera_stamps,
            imu_stamps,
            imu: imu.samples,
            imu_biases: imu.biases,
            gps,
            gps_truth,
        })
    }

    /// The true body state at a timestamp.
    pub fn state(&self, stamp_ns: i64) -> State {
        self.scenario
            .trajectory
            .state(self.scenario.seconds(stamp_ns))
    }

    /// Renders camera frame `index` (of [`Simulation::camera_stamps`]); `None` past the end.
    pub fn frame(&self, index: usize) -> Option<Frame> {
        let stamp = *self.camera_stamps.get(index)?;
        let s = &self.scenario;
        let t = s.seconds(stamp) + s.effects.time_offset;
        let mut images = Vec::new();
        let mut depths = Vec::new();
        for (c, (cam, renderer)) in s
            .imaging
            .cameras()
            .into_iter()
            .zip(&self.renderers)
            .enumerate()
        {
            let t_bc = cam.t_bc.to_isometry();
            let t_wc = |t: f64| s.trajectory.state(t).t_wb() * t_bc;
            // A black frame shows nothing of the scene: only its depth is rendered.
            let black = s.effects.outage_at(t) == Some(OutageKind::Black);
            let sub_times = if black {
                Vec::new()
            } else {
                s.effects.exposure_times(t)
            };
            let width = cam.resolution.0 as usize;
            let mut radiance = vec![0.0f32; width * cam.resolution.1 as usize];
            let mut depth = None;
            for &ts in &sub_times {
                let r = renderer.render(&self.world, &t_wc(ts));
                for (a, b) in radiance.iter_mut().zip(&r.radiance) {
                    *a += b / sub_times.len() as f32;
                }
                if ts == t {
                    depth = Some(r.depth);
                }
            }
            // Depth of the frame's own instant, so that it stays exact under motion blur.
            let depth = depth.unwrap_or_else(|| renderer.depth(&self.world, &t_wc(t)));
            images.push(
                s.effects
                    .expose(&radiance, width, t, s.seed, (index * 4 + c) as u64),
            );
            depths.push(depth);
        }
        Some(Frame {
            stamp,
            images,
            depths,
        })
    }

    /// Camera pose `T_wc` of camera `camera` at a timestamp.
    pub fn camera_pose(&self, camera: usize, stamp_ns: i64) -> Option<Isometry3<f64>> {
        let cam = *self.scenario.imaging.cameras().get(camera)?;
        Some(self.state(stamp_ns).t_wb() * cam.t_bc.to_isometry())
    }
}

impl Scenario {
    /// Seconds from the start of a timestamp.
    pub fn seconds(&self, stamp_ns: i64) -> f64 {
        (stamp_ns - self.start_ns) as f64 * 1e-9
    }
}
