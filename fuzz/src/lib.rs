//! What the fuzz targets share: a scratch folder for the parsers whose public API takes a path
//! (no reader or string variant), and the dataset layouts built in it.

use std::path::{Path, PathBuf};

/// A folder of this process's own under the temporary directory, emptied on creation: the
/// files a target writes its input to (one process fuzzes one target, so the folder of the
/// process is the target's).
pub struct Scratch {
    root: PathBuf,
}

impl Scratch {
    /// The folder `slam-fuzz-NAME-PID`, created empty.
    pub fn new(name: &str) -> Self {
        let root = std::env::temp_dir().join(format!("slam-fuzz-{name}-{}", std::process::id()));
        // A leftover of an earlier process with the same id may be there: start empty.
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&root).expect("create the fuzz scratch folder");
        Self { root }
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Writes `bytes` to `relative` (its folders created), returning the path.
    pub fn write(&self, relative: &str, bytes: &[u8]) -> PathBuf {
        let path = self.root.join(relative);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).expect("create a scratch subfolder");
        }
        std::fs::write(&path, bytes).expect("write a scratch file");
        path
    }

    /// Removes `relative` when it exists, so the next layout does not see it.
    pub fn remove(&self, relative: &str) {
        let _ = std::fs::remove_file(self.root.join(relative));
    }
}

/// A valid 1x1 8-bit gray PNG, for the layouts that need an image to exist and be readable.
pub fn tiny_png() -> Vec<u8> {
    let mut bytes = Vec::new();
    image::GrayImage::new(1, 1)
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .expect("encode a 1x1 PNG");
    bytes
}

/// A map file (`slam_vio::map::file`'s format) whose header is valid for `payload`: magic,
/// format version, length and CRC-32.
pub fn map_file_with_payload(payload: &[u8]) -> Vec<u8> {
    let mut bytes = slam_vio::map::file::MAGIC.to_vec();
    bytes.extend_from_slice(&slam_vio::map::file::FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    bytes.extend_from_slice(payload);
    bytes
}
