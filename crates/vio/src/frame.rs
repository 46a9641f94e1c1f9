//! `Frame`: what tracking knows of one image (pair): ORB keypoints (undistorted), descriptors,
//! the grid for search by projection, per-keypoint depth and right-image column, and the
//! map points matched so far. Built by a [`StereoFrontEnd`] (rectification by remap tables, left
//! and right extraction at the same time, stereo matching) or an [`RgbdFrontEnd`] (keypoint
//! undistortion, depth image lookup).

use image::GrayImage;
use nalgebra::{Vector2, Vector3};
use slam_optim::camera::StereoPinhole;
use slam_optim::lie::Se3;
use slam_orb::{Descriptor, FeatureGrid, Features, KeyPoint, OrbConfig, OrbExtractor};

use crate::error::{Error, Result, check_positive};
use crate::map::MapPointId;
use crate::stereo::{StereoGeometry, StereoSide, compute_stereo_matches};
use slam_camera::{Camera, CameraModel, Pinhole, RemapTable, StereoRectification};

/// One tracked image (pair).
#[derive(Debug, Clone)]
pub struct Frame {
    /// Sequence number given by the caller.
    pub id: u64,
    /// Timestamp, seconds.
    pub stamp: f64,
    /// The rectified (or undistorted) pinhole and `fx · baseline`.
    pub camera: StereoPinhole,
    /// Undistorted keypoints (ORB-SLAM2's `mvKeysUn`), level-0 pixels of `camera`.
    pub keypoints: Vec<KeyPoint>,
    /// `descriptors[i]` describes `keypoints[i]`.
    pub descriptors: Vec<Descriptor>,
    /// Column of the keypoint in the right image (real or virtual for RGB-D).
    pub u_right: Vec<Option<f32>>,
    /// Depth of the keypoint, metres.
    pub depth: Vec<Option<f32>>,
    /// Keypoints binned for search by projection.
    pub grid: FeatureGrid,
    /// `[min_x, max_x, min_y, max_y]` of the undistorted image.
    pub bounds: [f32; 4],
    /// Scale of each pyramid level.
    pub scale_factors: Vec<f32>,
    /// `T_cw` once tracked.
    pub pose: Option<Se3>,
    /// The map point matched to each keypoint.
    pub map_points: Vec<Option<MapPointId>>,
    /// Keypoints whose match the last pose optimisation rejected.
    pub outliers: Vec<bool>,
}

impl Frame {
    /// Assembles a frame from undistorted keypoints and their depth information.
    #[allow(clippy::too_many_arguments)]
    fn assemble(
        id: u64,
        stamp: f64,
        camera: StereoPinhole,
        features: Features,
        u_right: Vec<Option<f32>>,
        depth: Vec<Option<f32>>,
        bounds: [f32; 4],
        scale_factors: Vec<f32>,
    ) -> Self {
        let n = features.keypoints.len();
        let grid = FeatureGrid::new(
            &features.keypoints,
            (bounds[0], bounds[1]),
            (bounds[2], bounds[3]),
            FeatureGrid::DEFAULT_COLS,
            FeatureGrid::DEFAULT_ROWS,
        );
        Self {
            id,
            stamp,
            camera,
            keypoints: features.keypoints,
            descriptors: features.descriptors,
            u_right,
            depth,
            grid,
            bounds,
            scale_factors,
            pose: None,
            map_points: vec![None; n],
            outliers: vec![false; n],
        }
    }

    /// Number of keypoints.
    pub fn len(&self) -> usize {
        self.keypoints.len()
    }

    /// Whether there are no keypoints.
    pub fn is_empty(&self) -> bool {
        self.keypoints.is_empty()
    }

    /// Keypoints with a depth.
    pub fn stereo_count(&self) -> usize {
        self.depth.iter().flatten().count()
    }

    /// Baseline (real or virtual), metres.
    pub fn baseline(&self) -> f64 {
        self.camera.bf / self.camera.fx
    }

    /// The pinhole of the undistorted keypoints.
    pub fn pinhole(&self) -> Pinhole {
        Pinhole {
            fx: self.camera.fx,
            fy: self.camera.fy,
            cx: self.camera.cx,
            cy: self.camera.cy,
        }
    }

    /// Keypoint `i` in camera coordinates from its depth.
    pub fn point_in_camera(&self, i: usize) -> Option<Vector3<f64>> {
        let z = f64::from((*self.depth.get(i)?)?);
        let k = &self.keypoints[i];
        let ray = self
            .pinhole()
            .unproject(&Vector2::new(f64::from(k.x), f64::from(k.y)))?;
        Some(ray * z)
    }

    /// Keypoint `i` in world coordinates from its depth and the frame's pose.
    pub fn point_in_world(&self, i: usize) -> Option<Vector3<f64>> {
        let pose = self.pose?;
        Some(pose.inverse_act(&self.point_in_camera(i)?))
    }

    /// Camera centre in the world, once tracked.
    pub fn centre(&self) -> Option<Vector3<f64>> {
        self.pose.map(|p| p.inverse_act(&Vector3::zeros()))
    }

    /// Whether level-0 pixel `(u, v)` is inside the undistorted image.
    pub fn in_bounds(&self, u: f64, v: f64) -> bool {
        let b = self.bounds.map(f64::from);
        u >= b[0] && u < b[1] && v >= b[2] && v < b[3]
    }
}

/// Checks the size of an input image.
fn check_size(what: &'static str, image: &GrayImage, size: (u32, u32)) -> Result<()> {
    if image.dimensions() == size {
        Ok(())
    } else {
        Err(Error::SizeMismatch {
            what,
            expected: format!("{}x{}", size.0, size.1),
            got: format!("{}x{}", image.width(), image.height()),
        })
    }
}

/// Builds stereo frames: rectifies raw pairs (or takes rectified ones), extracts left and right
/// ORB features at the same time, matches them along rows.
#[derive(Debug, Clone)]
pub struct StereoFrontEnd {
    left: OrbExtractor,
    right: OrbExtractor,
    camera: StereoPinhole,
    baseline: f64,
    size: (u32, u32),
    remap: Option<(RemapTable, RemapTable)>,
    parallel: bool,
}

impl StereoFrontEnd {
    /// For raw images of the cameras `left`, `right` rectified by `rectification`.
    pub fn new(
        rectification: &StereoRectification,
        left: &Camera,
        right: &Camera,
        orb: &OrbConfig,
    ) -> Result<Self> {
        let remap = rectification.remap_tables(left, right)?;
        let mut s = Self::rectified(rectification.stereo_pinhole(), rectification.size, orb)?;
        s.remap = Some(remap);
        Ok(s)
    }

    /// For images that are already rectified, with the common pinhole and `bf` of `camera`.
    pub fn rectified(camera: StereoPinhole, size: (u32, u32), orb: &OrbConfig) -> Result<Self> {
        check_positive("fx", camera.fx)?;
        check_positive("fy", camera.fy)?;
        check_positive("bf", camera.bf)?;
        Ok(Self {
            left: OrbExtractor::new(orb.clone())?,
            right: OrbExtractor::new(orb.clone())?,
            baseline: camera.bf / camera.fx,
            camera,
            size,
            remap: None,
            parallel: orb.parallel,
        })
    }

    /// The rectified camera.
    pub fn camera(&self) -> &StereoPinhole {
        &self.camera
    }

    /// Rectifies `(left, right)` when the front end has remap tables, else returns them.
    pub fn rectify(&self, left: &GrayImage, right: &GrayImage) -> Result<(GrayImage, GrayImage)> {
        check_size("left image", left, self.size)?;
        check_size("right image", right, self.size)?;
        match &self.remap {
            Some((l, r)) => Ok((l.apply(left)?, r.apply(right)?)),
            None => Ok((left.clone(), right.clone())),
        }
    }

    /// The frame of a raw (or rectified, see [`StereoFrontEnd::rectified`]) image pair.
    pub fn frame(&self, id: u64, stamp: f64, left: &GrayImage, right: &GrayImage) -> Result<Frame> {
        check_size("left image", left, self.size)?;
        check_size("right image", right, self.size)?;
        // Each side rectifies and extracts on its own core.
        let side = |image: &GrayImage, table: Option<&RemapTable>, orb: &OrbExtractor| {
            let rectified = match table {
                Some(t) => t.apply(image),
                None => Ok(image.clone()),
            }?;
            let features = orb.extract(&rectified);
            Ok::<_, Error>((rectified, features))
        };
        let tables = self.remap.as_ref();
        let (l, r) = self.join(
            || side(left, tables.map(|t| &t.0), &self.left),
            || side(right, tables.map(|t| &t.1), &self.right),
        );
        let ((left, fl), (right, fr)) = (l?, r?);
        let scale_factors = self.left.scale_factors().to_vec();
        let matches = compute_stereo_matches(
            &StereoSide {
                keypoints: &fl.keypoints,
                descriptors: &fl.descriptors,
                image: &left,
            },
            &StereoSide {
                keypoints: &fr.keypoints,
                descriptors: &fr.descriptors,
                image: &right,
            },
            &scale_factors,
            &StereoGeometry {
                baseline: self.baseline as f32,
                bf: self.camera.bf as f32,
            },
            self.parallel,
        );
        let u_right = matches.iter().map(|m| m.map(|m| m.u_right)).collect();
        let depth = matches.iter().map(|m| m.map(|m| m.depth)).collect();
        let bounds = [0.0, self.size.0 as f32, 0.0, self.size.1 as f32];
        Ok(Frame::assemble(
            id,
            stamp,
            self.camera,
            fl,
            u_right,
            depth,
            bounds,
            scale_factors,
        ))
    }

    fn join<A: Send, B: Send>(
        &self,
        a: impl FnOnce() -> A + Send,
        b: impl FnOnce() -> B + Send,
    ) -> (A, B) {
        #[cfg(feature = "parallel")]
        if self.parallel {
            return rayon::join(a, b);
        }
        (a(), b())
    }
}

/// Builds RGB-D frames: extracts ORB features, undistorts the keypoints, reads their depth from
/// the registered depth image and gives each a virtual right column `u − bf / z`.
#[derive(Debug, Clone)]
pub struct RgbdFrontEnd {
    extractor: OrbExtractor,
    camera: Camera,
    stereo: StereoPinhole,
    size: (u32, u32),
    bounds: [f32; 4],
}

impl RgbdFrontEnd {
    /// For images of `size` from `camera`, with ORB-SLAM2's virtual `bf` (`fx` times a virtual
    /// baseline, e.g. 40 for TUM's Kinect).
    pub fn new(camera: Camera, size: (u32, u32), bf: f64, orb: &OrbConfig) -> Result<Self> {
        check_positive("bf", bf)?;
        let k = *camera.pinhole();
        let (w, h) = (f64::from(size.0), f64::from(size.1));
        // The undistorted image's extent: the undistorted corners (as ORB-SLAM2).
        let corners = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)];
        let mut bounds = [
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        for (u, v) in corners {
            let p = camera
                .undistort(&Vector2::new(u, v), &k)
                .ok_or_else(|| Error::Degenerate {
                    what: "RGB-D image bounds",
                    reason: format!("cannot undistort corner ({u}, {v})"),
                })?;
            bounds = [
                bounds[0].min(p.x as f32),
                bounds[1].max(p.x as f32),
                bounds[2].min(p.y as f32),
                bounds[3].max(p.y as f32),
            ];
        }
        Ok(Self {
            extractor: OrbExtractor::new(orb.clone())?,
            stereo: StereoPinhole {
                fx: k.fx,
                fy: k.fy,
                cx: k.cx,
                cy: k.cy,
                bf,
            },
            camera,
            size,
            bounds,
        })
    }

    /// The undistorted camera and virtual `bf`.
    pub fn camera(&self) -> &StereoPinhole {
        &self.stereo
    }

    /// The frame of a gray image and its depth image (metres, row major, 0 or non-finite
    /// where unknown). A depth image without any valid pixel is an error (a failed sensor).
    pub fn frame(&self, id: u64, stamp: f64, image: &GrayImage, depth: &[f32]) -> Result<Frame> {
        check_size("RGB-D image", image, self.size)?;
        let (w, h) = (self.size.0 as usize, self.size.1 as usize);
        if depth.len() != w * h {
            return Err(Error::SizeMismatch {
                what: "depth image",
                expected: format!("{} values", w * h),
                got: depth.len().to_string(),
            });
        }
        if !depth.iter().any(|z| z.is_finite() && *z > 0.0) {
            return Err(Error::Degenerate {
                what: "depth image",
                reason: "no pixel has a finite positive depth".into(),
            });
        }
        let mut features = self.extractor.extract(image);
        let k = *self.camera.pinhole();
        let mut u_right = Vec::with_capacity(features.len());
        let mut depths = Vec::with_capacity(features.len());
        for kp in &mut features.keypoints {
            // Depth at the raw keypoint (the depth image is registered to the raw image).
            let (x, y) = (kp.x.round() as usize, kp.y.round() as usize);
            let z = depth
                .get(y.min(h - 1) * w + x.min(w - 1))
                .copied()
                .filter(|z| z.is_finite() && *z > 0.0);
            let und = self
                .camera
                .undistort(&Vector2::new(f64::from(kp.x), f64::from(kp.y)), &k);
            if let Some(p) = und {
                kp.x = p.x as f32;
                kp.y = p.y as f32;
            }
            let z = z.filter(|_| und.is_some());
            depths.push(z);
            u_right.push(z.map(|z| kp.x - (self.stereo.bf / f64::from(z)) as f32));
        }
        Ok(Frame::assemble(
            id,
            stamp,
            self.stereo,
            features,
            u_right,
            depths,
            self.bounds,
            self.extractor.scale_factors().to_vec(),
        ))
    }
}
