//! Support shared by the dataset tests: scratch folders and the real data's location.

use std::path::{Path, PathBuf};

/// A fresh, empty directory for one test, below the target's temporary directory.
pub fn scratch(name: impl AsRef<Path>) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// `relative` inside `SLAM_DATA_DIR` (the tests that call this are ignored without it).
pub fn real_data(relative: &str) -> PathBuf {
    PathBuf::from(std::env::var("SLAM_DATA_DIR").expect("SLAM_DATA_DIR")).join(relative)
}
