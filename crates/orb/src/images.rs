//! The image files a program extracts features from: the PNGs of a folder (or one file), read
//! as gray images, with the failing path in the error.

use std::path::{Path, PathBuf};

use image::GrayImage;

use crate::error::{Error, Result};

fn io_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// The PNG files of the folder `input` (of its subfolders too when `recursive`), sorted by
/// path; `input` itself when it is not a folder.
pub fn png_files(input: &Path, recursive: bool) -> Result<Vec<PathBuf>> {
    if !input.is_dir() {
        return Ok(vec![input.to_path_buf()]);
    }
    let mut out = Vec::new();
    let mut folders = vec![input.to_path_buf()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).map_err(|e| io_error(&folder, e))? {
            let path = entry.map_err(|e| io_error(&folder, e))?.path();
            if path.is_dir() {
                if recursive {
                    folders.push(path);
                }
            } else if path
                .extension()
                .is_some_and(|x| x.eq_ignore_ascii_case("png"))
            {
                out.push(path);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// The image at `path` in gray (a colour image converted).
pub fn load_gray(path: &Path) -> Result<GrayImage> {
    Ok(image::open(path).map_err(|e| io_error(path, e))?.to_luma8())
}
