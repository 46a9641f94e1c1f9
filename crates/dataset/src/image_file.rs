//! Decoding the image files of a dataset: a missing file, a file that does not decode and a
//! file of another sample depth than the reader needs are each an error naming the file (a
//! 16-bit PNG where a camera's 8-bit gray is expected would otherwise be scaled down silently,
//! an 8-bit one where 16-bit depth is expected read as depths 257 times too far).

use std::path::Path;

use image::{ColorType, DynamicImage};

use crate::error::{Error, Result};

/// The 8-bit layouts a gray or colour camera image may have.
pub(crate) const EIGHT_BIT: &[ColorType] = &[
    ColorType::L8,
    ColorType::La8,
    ColorType::Rgb8,
    ColorType::Rgba8,
];

/// The layout of a depth image: one 16-bit channel.
pub(crate) const DEPTH_16: &[ColorType] = &[ColorType::L16];

/// Decodes `path`, which must hold one of the layouts `accepted` (`expected` names them).
pub(crate) fn decode(
    path: &Path,
    accepted: &[ColorType],
    expected: &'static str,
) -> Result<DynamicImage> {
    if !path.is_file() {
        return Err(Error::Missing {
            path: path.to_path_buf(),
            what: "image file",
        });
    }
    let image = image::open(path).map_err(|source| Error::Image {
        path: path.to_path_buf(),
        source,
    })?;
    if !accepted.contains(&image.color()) {
        return Err(Error::ImageFormat {
            path: path.to_path_buf(),
            found: format!("{:?}", image.color()),
            expected,
        });
    }
    Ok(image)
}

/// An 8-bit camera image of `path` as gray.
pub(crate) fn gray(path: &Path) -> Result<image::GrayImage> {
    Ok(decode(path, EIGHT_BIT, "8-bit gray or colour")?.into_luma8())
}
