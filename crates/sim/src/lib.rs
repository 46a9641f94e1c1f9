#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod camera;
pub mod effects;
mod error;
pub mod gps;
pub mod imu;
pub mod render;
mod rng;
pub mod scenario;
pub mod texture;
pub mod trajectory;
pub mod world;
pub mod writer;

pub use camera::StereoRig;
pub use effects::{ImageEffects, Outage, OutageKind};
pub use error::{Error, Result};
pub use gps::{GpsConfig, GpsTruth};
pub use imu::{ImuConfig, ImuRecord};
pub use render::{Rendered, Renderer};
pub use scenario::{Frame, Imaging, Scenario, Simulation, WorldKind};
pub use texture::{Texture, TextureKind};
pub use trajectory::{State, Trajectory};
pub use world::{Quad, World};
