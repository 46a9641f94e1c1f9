//! ORB (slam-orb, ORB-SLAM2's extractor) on rendered frames behaves as on real EuRoC frames:
//! enough keypoints, consecutive-frame matches, and stereo matches whose disparity agrees with
//! the ground-truth depth.

use image::GrayImage;
use slam_orb::{BruteForceMatcher, Features, OrbConfig, OrbExtractor, TH_HIGH, TH_LOW, hamming};

mod common;

use common::{rectified_rig, simulate};

fn extractor() -> OrbExtractor {
    OrbExtractor::new(OrbConfig::default()).expect("default ORB config")
}

fn gray(pixels: &[u8], w: usize, h: usize) -> GrayImage {
    GrayImage::from_raw(w as u32, h as u32, pixels.to_vec()).expect("buffer size")
}

/// Matches between consecutive frames as a tracker without a motion prior would count them:
/// cross-checked nearest neighbours within TH_HIGH, Lowe ratio 0.9.
fn consecutive_matches(a: &Features, b: &Features) -> usize {
    let m = BruteForceMatcher {
        ratio: Some(0.9),
        max_distance: TH_HIGH,
        ..Default::default()
    };
    m.match_descriptors(&a.descriptors, &b.descriptors).len()
}

#[test]
fn rendered_frames_have_orb_keypoints_and_consecutive_matches() {
    let sim = simulate("indoor-easy", 6.0, 21);
    let orb = extractor();
    for index in [0, 40, 80, 118] {
        let (a, b) = (sim.frame(index).unwrap(), sim.frame(index + 1).unwrap());
        let fa = orb.extract(&gray(&a.images[0], 752, 480));
        let fb = orb.extract(&gray(&b.images[0], 752, 480));
        let matches = consecutive_matches(&fa, &fb);
        eprintln!(
            "sim frame {index}: {} keypoints, {matches} matches with the next frame",
            fa.len()
        );
        assert!(fa.len() >= 1000, "frame {index}: {} keypoints", fa.len());
        assert!(matches >= fa.len() / 3, "frame {index}: {matches} matches");
    }
}

/// ORB-SLAM2's stereo matching on a rectified pair: for each left keypoint, the best right
/// keypoint of the same octave on the same rows (±2 px times the octave's scale) within the
/// disparity range, then sub-pixel refinement by SAD of an 11x11 window over ±5 px and a
/// parabola (done here on the full-resolution image). Returns `(u, v, disparity)`.
fn stereo_matches(
    left: &[u8],
    right: &[u8],
    fl: &Features,
    fr: &Features,
    w: usize,
    max_d: f32,
) -> Vec<(f32, f32, f64)> {
    let mut out = Vec::new();
    for (kl, dl) in fl.keypoints.iter().zip(&fl.descriptors) {
        let rows = 2.0 * 1.2f32.powi(kl.octave as i32);
        let best = fr
            .keypoints
            .iter()
            .zip(&fr.descriptors)
            .filter(|(kr, _)| {
                kr.octave == kl.octave
                    && (kr.y - kl.y).abs() <= rows
                    && kl.x - kr.x >= 0.0
                    && kl.x - kr.x <= max_d
            })
            .map(|(kr, dr)| (hamming(dl, dr), kr))
            .min_by_key(|(d, _)| *d);
        let Some((dist, kr)) = best else { continue };
        if dist > TH_LOW {
            continue;
        }
        let (ul, vl, ur) = (
            kl.x.round() as i64,
            kl.y.round() as i64,
            kr.x.round() as i64,
        );
        const R: i64 = 5;
        const L: i64 = 5;
        if vl < R
            || vl + R >= 480
            || ul < R
            || ul + R >= w as i64
            || ur - R - L < 0
            || ur + R + L >= w as i64
        {
            continue;
        }
        let px = |img: &[u8], x: i64, y: i64| img[(y * w as i64 + x) as usize] as f64;
        let sad = |shift: i64| -> f64 {
            let mut s = 0.0;
            for dy in -R..=R {
                for dx in -R..=R {
                    let a = px(left, ul + dx, vl + dy) - px(left, ul, vl);
                    let b = px(right, ur + shift + dx, vl + dy) - px(right, ur + shift, vl);
                    s += (a - b).abs();
                }
            }
            s
        };
        let costs: Vec<f64> = (-L..=L).map(sad).collect();
        let (i, _) = costs
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        if i == 0 || i == costs.len() - 1 {
            continue;
        }
        let (a, b, c) = (costs[i - 1], costs[i], costs[i + 1]);
        let delta = (a - c) / (2.0 * (a + c - 2.0 * b));
        if !(-1.0..=1.0).contains(&delta) {
            continue;
        }
        let xr = ur as f64 + (i as i64 - L) as f64 + delta;
        out.push((kl.x, kl.y, ul as f64 - xr));
    }
    out
}

#[test]
fn orb_stereo_disparity_agrees_with_ground_truth_depth() {
    let sim = simulate("indoor-easy-rectified", 3.0, 22);
    let (_, fb) = rectified_rig();
    let orb = extractor();
    for index in [0, 30, 59] {
        let f = sim.frame(index).unwrap();
        let fl = orb.extract(&gray(&f.images[0], 752, 480));
        let fr = orb.extract(&gray(&f.images[1], 752, 480));
        let depth = &f.depths[0];
        let mut errors: Vec<f64> = stereo_matches(&f.images[0], &f.images[1], &fl, &fr, 752, 120.0)
            .into_iter()
            .filter_map(|(u, v, d)| {
                let z = depth[v.round() as usize * 752 + u.round() as usize] as f64;
                (z > 0.0).then(|| (d - fb / z).abs())
            })
            .collect();
        errors.sort_by(f64::total_cmp);
        let median = errors[errors.len() / 2];
        eprintln!(
            "frame {index}: {} stereo matches, median |disparity error| {median:.3} px",
            errors.len()
        );
        assert!(
            errors.len() > 300,
            "frame {index}: {} matches",
            errors.len()
        );
        assert!(median < 0.3, "frame {index}: median {median}");
    }
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn keypoints_and_matches_comparable_to_real_euroc_frames() {
    let Ok(data) = std::env::var("SLAM_DATA_DIR") else {
        panic!("SLAM_DATA_DIR not set")
    };
    let dir = std::path::Path::new(&data).join("euroc/V1_01_easy_head/mav0/cam0/data");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let orb = extractor();
    let stats = |frames: Vec<GrayImage>| -> (f64, f64) {
        let feats: Vec<Features> = frames.iter().map(|f| orb.extract(f)).collect();
        let kp = feats.iter().map(|f| f.len() as f64).sum::<f64>() / feats.len() as f64;
        let m = feats
            .windows(2)
            .map(|w| consecutive_matches(&w[0], &w[1]) as f64)
            .sum::<f64>()
            / (feats.len() - 1) as f64;
        (kp, m)
    };
    let real: Vec<GrayImage> = files
        .iter()
        .step_by(4)
        .take(10)
        .map(|p| image::open(p).unwrap().into_luma8())
        .collect();
    let (real_kp, real_m) = stats(real);
    let sim = simulate("indoor-easy", 3.0, 23);
    let rendered: Vec<GrayImage> = (0..10)
        .map(|i| gray(&sim.frame(i * 4).unwrap().images[0], 752, 480))
        .collect();
    let (sim_kp, sim_m) = stats(rendered);
    eprintln!("real EuRoC: {real_kp:.0} keypoints, {real_m:.0} matches to the frame 0.2 s later");
    eprintln!("rendered:   {sim_kp:.0} keypoints, {sim_m:.0} matches to the frame 0.2 s later");
    assert!(
        sim_kp >= 0.9 * real_kp,
        "keypoints {sim_kp} vs real {real_kp}"
    );
    assert!(
        sim_m >= 0.5 * real_m && sim_m <= 2.0 * real_m.max(1.0),
        "matches {sim_m} vs real {real_m}"
    );
}
