//! Properties of the extractor on generated images: counts, bounds, quotas, determinism,
//! serial = parallel, invariance, and the degenerate inputs of the issue.

use slam_orb::{BruteForceMatcher, Error, Fallback, GrayView, OrbConfig, OrbExtractor, TH_LOW};

/// A textured test image: blobs and edges at several scales (deterministic).
fn textured(w: u32, h: u32, seed: u32) -> image::GrayImage {
    image::GrayImage::from_fn(w, h, |x, y| {
        let (fx, fy) = (x as f32, y as f32);
        let s = seed as f32;
        let v = 128.0
            + 50.0 * ((fx * 0.11 + s).sin() * (fy * 0.07).cos())
            + 40.0 * (((x / 23 + y / 17 + seed) % 3) as f32 - 1.0)
            + 25.0 * ((fx * 0.013 * fy * 0.021).sin());
        let noise = ((x.wrapping_mul(73_856_093) ^ y.wrapping_mul(19_349_663) ^ seed) % 17) as f32;
        image::Luma([(v + noise).clamp(0.0, 255.0) as u8])
    })
}

fn extractor(parallel: bool) -> OrbExtractor {
    OrbExtractor::new(OrbConfig {
        parallel,
        ..OrbConfig::default()
    })
    .unwrap()
}

#[test]
fn finds_the_requested_features_inside_the_image() {
    let img = textured(752, 480, 1);
    let e = extractor(false);
    let f = e.extract(&img);
    assert_eq!(f.keypoints.len(), f.descriptors.len());
    assert!(f.len() >= 1100 && f.len() <= 1260, "{}", f.len());
    let per_level = f.per_level(8);
    assert!(per_level.iter().all(|&n| n > 0), "{per_level:?}");
    for k in &f.keypoints {
        let s = e.scale_factors()[k.octave as usize];
        // 19-pixel margin on the keypoint's level
        assert!(
            k.x >= 19.0 * s - 1e-3 && k.x <= (752.0 - 19.0) * s.max(1.0) && k.y >= 19.0 * s - 1e-3
        );
        assert!(k.x < 752.0 - 18.0 && k.y < 480.0 - 18.0);
        assert!((0.0..360.0).contains(&k.angle));
        assert!(k.response >= 7.0);
        assert_eq!(k.size, (31.0 * s) as i32 as f32);
    }
    // a level never gets many more features than its quota (quadtree overshoot < 4)
    for (n, q) in per_level.iter().zip(e.features_per_level()) {
        assert!(*n <= q + 3, "{n} > {q}");
    }
}

#[test]
fn serial_and_parallel_are_identical_and_deterministic() {
    let img = textured(640, 400, 7);
    let a = extractor(false).extract(&img);
    let b = extractor(true).extract(&img);
    let c = extractor(true).extract(&img);
    assert_eq!(a, b);
    assert_eq!(b, c);
    let orb_slam2 = |parallel| {
        OrbExtractor::new(OrbConfig {
            parallel,
            ..OrbConfig::orb_slam2()
        })
        .unwrap()
        .extract(&img)
    };
    assert_eq!(orb_slam2(false), orb_slam2(true));
}

#[test]
fn strided_view_equals_the_image() {
    let img = textured(300, 200, 3);
    let stride = 320;
    let mut buf = vec![0xAAu8; stride * 200];
    for y in 0..200 {
        for x in 0..300 {
            buf[y * stride + x] = img.get_pixel(x as u32, y as u32)[0];
        }
    }
    let e = extractor(false);
    let view = GrayView::new(&buf, 300, 200, stride).unwrap();
    assert_eq!(e.extract_view(&view), e.extract(&img));
}

#[test]
fn recomputing_descriptors_at_the_keypoints_gives_the_same_bits() {
    let img = textured(500, 360, 5);
    let e = extractor(false);
    let f = e.extract(&img);
    let view = GrayView::from_image(&img);
    let again = e.compute(&view, &f.keypoints);
    let angles = e.orientations(&view, &f.keypoints);
    for ((d, a), (k, dd)) in again
        .iter()
        .zip(&angles)
        .zip(f.keypoints.iter().zip(&f.descriptors))
    {
        assert_eq!(d.as_ref(), Some(dd));
        assert_eq!(*a, Some(k.angle));
    }
}

#[test]
fn a_shifted_image_gives_shifted_matching_features() {
    let big = textured(700, 460, 9);
    let a = image::imageops::crop_imm(&big, 0, 0, 640, 400).to_image();
    let b = image::imageops::crop_imm(&big, 20, 10, 640, 400).to_image();
    let e = extractor(false);
    let (fa, fb) = (e.extract(&a), e.extract(&b));
    let m = BruteForceMatcher {
        max_distance: TH_LOW,
        ..BruteForceMatcher::default()
    }
    .match_descriptors(&fa.descriptors, &fb.descriptors);
    let consistent = m
        .iter()
        .filter(|m| {
            let (p, q) = (fa.keypoints[m.query_idx], fb.keypoints[m.train_idx]);
            // positions are quantised to the pixels of the keypoint's level
            let tol = 1.0 + e.scale_factors()[p.octave as usize];
            (p.x - q.x - 20.0).abs() < tol && (p.y - q.y - 10.0).abs() < tol
        })
        .count();
    // the texture is partly periodic, so some matches are legitimately ambiguous
    assert!(consistent > 400, "{consistent} of {}", m.len());
    assert!(
        consistent as f64 > 0.8 * m.len() as f64,
        "{consistent} of {}",
        m.len()
    );
}

/// Blobs whose contrast (at most 17 grey levels) passes FAST at the minimum threshold 7 but
/// never at the initial 20.
fn faint(x: u32, y: u32) -> u8 {
    let blob = ((x / 5 + y / 7) % 2 + (x / 13 + y / 3) % 2) as u8;
    120 + 7 * blob + ((x * 7 + y * 3) % 4) as u8
}

#[test]
fn weak_corners_only_where_a_level_needs_them() {
    let e = |config: OrbConfig| OrbExtractor::new(config).unwrap();
    let (short, orb_slam2) = (e(OrbConfig::default()), e(OrbConfig::orb_slam2()));
    assert_eq!(OrbConfig::default().fallback, Fallback::ShortLevels);
    assert_eq!(orb_slam2.config().fallback, Fallback::EmptyCells);

    // textured left half, faint right half: the strong corners fill every level's quota
    let tex = textured(752, 480, 11);
    let img = image::GrayImage::from_fn(752, 480, |x, y| {
        image::Luma([if x < 376 {
            tex.get_pixel(x, y)[0]
        } else {
            faint(x, y)
        }])
    });
    let (a, b) = (short.extract(&img), orb_slam2.extract(&img));
    assert!(
        a.len() >= 1200 && b.len() >= 1200,
        "{} {}",
        a.len(),
        b.len()
    );
    assert!(a.keypoints.iter().all(|k| k.response >= 20.0));
    // ORB-SLAM2 searches the faint cells again at 7 and keeps their weak corners
    let weak_right = |f: &slam_orb::Features| {
        f.keypoints
            .iter()
            .filter(|k| k.response < 20.0 && k.x > 400.0)
            .count()
    };
    assert!(weak_right(&b) > 100, "{}", weak_right(&b));
    assert_eq!(weak_right(&a), 0);

    // only faint blobs: no level has strong corners, both policies detect as ORB-SLAM2
    let img = image::GrayImage::from_fn(640, 480, |x, y| image::Luma([faint(x, y)]));
    let (a, b) = (short.extract(&img), orb_slam2.extract(&img));
    assert!(a.len() > 600, "{}", a.len());
    assert_eq!(a, b);
}

#[test]
fn degenerate_images_give_empty_results() {
    for config in [OrbConfig::default(), OrbConfig::orb_slam2()] {
        degenerate_images_give_empty_results_with(&OrbExtractor::new(config).unwrap());
    }
}

fn degenerate_images_give_empty_results_with(e: &OrbExtractor) {
    for (w, h) in [
        (0, 0),
        (0, 10),
        (10, 0),
        (1, 1),
        (5, 7),
        (38, 38),
        (39, 200),
    ] {
        let img = image::GrayImage::new(w, h);
        assert!(e.extract(&img).is_empty(), "{w}x{h}");
    }
    for (w, h) in [(40, 40), (60, 45), (752, 480)] {
        let img = image::GrayImage::from_pixel(w, h, image::Luma([77]));
        assert!(e.extract(&img).is_empty(), "constant {w}x{h}");
        // tiny textured images do not panic
        let _ = e.extract(&textured(w, h, 2));
    }
}

#[test]
fn wrong_buffer_sizes_are_errors() {
    let buf = vec![0u8; 100];
    assert!(matches!(
        GrayView::new(&buf, 10, 11, 10),
        Err(Error::BufferSize { .. })
    ));
    assert!(matches!(
        GrayView::new(&buf, 10, 5, 9),
        Err(Error::BufferSize { .. })
    ));
    assert!(GrayView::new(&buf, 10, 10, 10).is_ok());
    // the last row needs only `width` bytes
    assert!(GrayView::new(&buf, 4, 9, 12).is_ok());
    assert!(GrayView::new(&buf, 0, 0, 0).is_ok());
}

#[test]
fn other_configurations_work() {
    let img = textured(640, 480, 4);
    for (n, levels, s) in [(500, 4, 1.5f32), (2000, 8, 1.2), (300, 1, 1.2)] {
        let e = OrbExtractor::new(OrbConfig {
            n_features: n,
            n_levels: levels,
            scale_factor: s,
            ..OrbConfig::default()
        })
        .unwrap();
        let f = e.extract(&img);
        assert!(
            f.len() as f64 >= 0.8 * n as f64 && f.len() <= n + 4 * levels,
            "{n}: {}",
            f.len()
        );
        assert_eq!(f.per_level(levels).len(), levels);
    }
}
