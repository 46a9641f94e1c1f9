//! Precomputed remap tables (OpenCV's `initUndistortRectifyMap` + `remap` with bilinear
//! interpolation): for every pixel of an ideal (optionally rotated) pinhole image, where to read
//! the raw, distorted image. Built once per camera, applied to every frame.

use image::GrayImage;
use nalgebra::{Matrix3, Vector2};

use crate::error::{Error, Result};
use crate::model::{CameraModel, Pinhole};

/// Bits of the fixed-point bilinear weights (OpenCV uses 5 for the table, 15 for the sum;
/// 8 keeps the sum of four products in `u32` with room to spare).
const WEIGHT_BITS: u32 = 8;
const WEIGHT_ONE: u32 = 1 << WEIGHT_BITS;

/// One output pixel: the top-left source pixel and the fractional weights, or nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tap {
    /// `y0 * width + x0` in the source, `u32::MAX` when the ray misses the source image.
    offset: u32,
    wx: u16,
    wy: u16,
}

/// A remap table from a raw camera image to an ideal pinhole image.
#[derive(Debug, Clone, PartialEq)]
pub struct RemapTable {
    width: u32,
    height: u32,
    source_width: u32,
    source_height: u32,
    taps: Vec<Tap>,
}

impl RemapTable {
    /// The table that renders the `width x height` image of the ideal camera `target`, rotated
    /// by `r_target_raw` (OpenCV's `R`: raw camera coordinates into the target's; identity for
    /// plain undistortion), from the raw `source_width x source_height` image of `camera`.
    pub fn new(
        camera: &impl CameraModel,
        r_target_raw: &Matrix3<f64>,
        target: &Pinhole,
        (width, height): (u32, u32),
        (source_width, source_height): (u32, u32),
    ) -> Result<Self> {
        if width == 0 || height == 0 || source_width < 2 || source_height < 2 {
            return Err(Error::InvalidParameter {
                name: "remap size",
                value: format!("{width}x{height} from {source_width}x{source_height}"),
                reason: "target must be non-empty and source at least 2x2",
            });
        }
        let r_raw_target = r_target_raw.transpose();
        let (sw, sh) = (f64::from(source_width), f64::from(source_height));
        let mut taps = Vec::with_capacity(width as usize * height as usize);
        for v in 0..height {
            for u in 0..width {
                let Some(ray) = target.unproject(&Vector2::new(f64::from(u), f64::from(v))) else {
                    taps.push(MISS);
                    continue;
                };
                let tap = camera
                    .project(&(r_raw_target * ray))
                    .filter(|s| s.x >= 0.0 && s.y >= 0.0 && s.x <= sw - 1.0 && s.y <= sh - 1.0)
                    .map_or(MISS, |s| {
                        // Sources on the last row/column read one pixel in with a full weight.
                        let x0 = s.x.floor().min(sw - 2.0);
                        let y0 = s.y.floor().min(sh - 2.0);
                        let w = |f: f64| (f * f64::from(WEIGHT_ONE)).round() as u16;
                        Tap {
                            offset: y0 as u32 * source_width + x0 as u32,
                            wx: w(s.x - x0),
                            wy: w(s.y - y0),
                        }
                    });
                taps.push(tap);
            }
        }
        Ok(Self {
            width,
            height,
            source_width,
            source_height,
            taps,
        })
    }

    /// Size of the output image.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Remaps `source` (which must have the table's source size); pixels whose ray misses the
    /// source are black.
    pub fn apply(&self, source: &GrayImage) -> Result<GrayImage> {
        if source.dimensions() != (self.source_width, self.source_height) {
            return Err(Error::SizeMismatch {
                what: "remap source image",
                expected: format!("{}x{}", self.source_width, self.source_height),
                got: format!("{}x{}", source.width(), source.height()),
            });
        }
        let src = source.as_raw();
        let sw = self.source_width as usize;
        let data = self
            .taps
            .iter()
            .map(|t| {
                if t.offset == u32::MAX {
                    return 0;
                }
                let o = t.offset as usize;
                let (wx, wy) = (u32::from(t.wx), u32::from(t.wy));
                let p = |i: usize| u32::from(src[i]);
                let top = p(o) * (WEIGHT_ONE - wx) + p(o + 1) * wx;
                let bottom = p(o + sw) * (WEIGHT_ONE - wx) + p(o + sw + 1) * wx;
                let sum = top * (WEIGHT_ONE - wy) + bottom * wy;
                ((sum + (1 << (2 * WEIGHT_BITS - 1))) >> (2 * WEIGHT_BITS)) as u8
            })
            .collect();
        GrayImage::from_raw(self.width, self.height, data).ok_or(Error::SizeMismatch {
            what: "remapped image",
            expected: format!("{}x{}", self.width, self.height),
            got: "a different buffer length".into(),
        })
    }
}

const MISS: Tap = Tap {
    offset: u32::MAX,
    wx: 0,
    wy: 0,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Camera, RadTan};

    #[test]
    fn identity_table_copies_and_distortion_moves_corners() {
        let k = Pinhole::new(300.0, 300.0, 40.0, 30.0).unwrap();
        let img = GrayImage::from_fn(80, 60, |x, y| image::Luma([(x * 3 + y) as u8]));
        let id = RemapTable::new(&k, &Matrix3::identity(), &k, (80, 60), (80, 60)).unwrap();
        assert_eq!(id.apply(&img).unwrap(), img);
        // A distorted camera: the remapped image at (u, v) holds the raw intensity at
        // project(unproject_ideal(u, v)), interpolated.
        let cam = Camera::RadTan(RadTan::new(k, &[-0.3, 0.1, 0.001, -0.001]).unwrap());
        let smooth = GrayImage::from_fn(80, 60, |x, y| image::Luma([(x * 2 + y) as u8]));
        let t = RemapTable::new(&cam, &Matrix3::identity(), &k, (80, 60), (80, 60)).unwrap();
        let out = t.apply(&smooth).unwrap();
        for (u, v) in [(10u32, 10u32), (70, 50), (40, 30)] {
            let s = cam
                .project(
                    &k.unproject(&Vector2::new(f64::from(u), f64::from(v)))
                        .unwrap(),
                )
                .unwrap();
            let want = 2.0 * s.x + s.y;
            let got = f64::from(out.get_pixel(u, v)[0]);
            assert!((got - want).abs() <= 1.0, "({u},{v}): {got} vs {want}");
        }
        assert!(t.apply(&GrayImage::new(10, 10)).is_err());
        assert!(RemapTable::new(&k, &Matrix3::identity(), &k, (0, 60), (80, 60)).is_err());
    }
}
