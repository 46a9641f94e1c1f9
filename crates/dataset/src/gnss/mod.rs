//! GNSS fixes as [`slam_gnss::GnssFix`]: csv exports (slam-sim's `gnss0/data.csv`, ROS
//! `NavSatFix` dumps) and NMEA 0183 logs.

mod csv;
mod nmea;

pub use csv::{parse_fix_csv, read_fix_csv};
pub use nmea::{parse_nmea, read_nmea_file};
