//! IMU records outside a dataset folder: csv files (EuRoC/ASL `imu0/data.csv` or seconds) and,
//! with the `mcap` feature, `sensor_msgs/Imu` in MCAP recordings.

mod csv;
#[cfg(feature = "mcap")]
mod mcap;

pub use csv::{TimeUnit, read_csv, read_csv_with};
#[cfg(feature = "mcap")]
pub use mcap::{read_mcap, read_mcap_with};
