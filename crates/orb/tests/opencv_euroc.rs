//! Bit-compatibility of the descriptors (and orientations) with `cv2.ORB` on real EuRoC frames:
//! at OpenCV's own keypoints, our 256 bits must equal `cv2.ORB.compute`'s on level 0 and agree
//! on at least 99 % of the bits on the other levels (OpenCV 4+ resizes its pyramid with
//! `INTER_LINEAR_EXACT`, ORB-SLAM2 and we with `INTER_LINEAR`). Numbers from
//! `tools/fixtures/orb/make_fixtures.py`.

use slam_orb::{GrayView, KeyPoint, OrbConfig, OrbExtractor};

fn data_dir() -> std::path::PathBuf {
    std::path::PathBuf::from(std::env::var("SLAM_DATA_DIR").expect("SLAM_DATA_DIR"))
}

fn fixture() -> serde_json::Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tools/fixtures/orb/euroc_orb.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("json")
}

fn hex_to_desc(s: &str) -> [u8; 32] {
    let mut d = [0u8; 32];
    for (i, b) in d.iter_mut().enumerate() {
        *b = u8::from_str_radix(&s[2 * i..2 * i + 2], 16).expect("hex");
    }
    d
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn descriptors_are_bit_compatible_with_opencv() {
    let f = fixture();
    // OpenCV's ORB pyramid: scale 1.2, 8 levels (description does not depend on the fallback)
    let extractor = OrbExtractor::new(OrbConfig::orb_slam2()).unwrap();
    let mut level0 = (0usize, 0usize, 0usize); // keypoints, equal descriptors, equal angles
    let mut upper = (0usize, 0usize); // bits compared, bits equal
    for entry in f["images"].as_array().unwrap() {
        let path = data_dir().join(entry["path"].as_str().unwrap());
        let img = image::open(&path).expect("image").to_luma8();
        let mut kps = Vec::new();
        let mut theirs = Vec::new();
        for k in entry["keypoints"].as_array().unwrap() {
            let k = k.as_array().unwrap();
            kps.push(KeyPoint {
                x: k[0].as_f64().unwrap() as f32,
                y: k[1].as_f64().unwrap() as f32,
                size: 31.0,
                angle: k[2].as_f64().unwrap() as f32,
                response: 0.0,
                octave: k[3].as_u64().unwrap() as u32,
            });
            theirs.push(hex_to_desc(k[4].as_str().unwrap()));
        }
        let view = GrayView::from_image(&img);
        let ours = extractor.compute(&view, &kps);
        let angles = extractor.orientations(&view, &kps);
        for ((k, d), (o, a)) in kps.iter().zip(&theirs).zip(ours.iter().zip(&angles)) {
            let o = o.expect("OpenCV keypoints are inside the margin");
            let same = slam_orb::hamming(&o, d);
            if k.octave == 0 {
                level0.0 += 1;
                level0.1 += usize::from(same == 0);
                level0.2 += usize::from(a.is_some_and(|a| a == k.angle));
            } else {
                upper.0 += 256;
                upper.1 += 256 - same as usize;
            }
        }
    }
    println!("level 0: {level0:?}, upper levels bits: {upper:?}");
    assert!(level0.0 > 800);
    assert_eq!(level0.1, level0.0, "level-0 descriptors equal to OpenCV's");
    assert_eq!(level0.2, level0.0, "level-0 angles equal to OpenCV's");
    let agreement = upper.1 as f64 / upper.0 as f64;
    assert!(agreement >= 0.99, "upper-level bit agreement {agreement}");
}

/// ORB-SLAM2's level-0 selection (cell FAST with the 20 -> 7 fallback and `DistributeOctTree`,
/// ported to Python on `cv2.FAST` by `tools/fixtures/orb/orbslam2_level0.py`): the ORB-SLAM2
/// preset selects exactly its keypoints; the default replaces the weak fallback corners by
/// corners of the initial threshold.
#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn orb_slam2_preset_selects_orb_slam2s_keypoints() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tools/fixtures/orb/orbslam2_level0.json"
    );
    let f: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("json");
    let level0 = |e: &OrbExtractor, img: &image::GrayImage| {
        let mut k: Vec<(u32, u32, u32)> = e
            .extract(img)
            .keypoints
            .iter()
            .filter(|k| k.octave == 0)
            .map(|k| (k.x as u32, k.y as u32, k.response as u32))
            .collect();
        k.sort_unstable();
        k
    };
    let orb_slam2 = OrbExtractor::new(OrbConfig::orb_slam2()).unwrap();
    let default = OrbExtractor::new(OrbConfig::default()).unwrap();
    let images = f["images"].as_array().unwrap();
    assert_eq!(images.len(), 5);
    for entry in images {
        let img = image::open(data_dir().join(entry["path"].as_str().unwrap()))
            .expect("image")
            .to_luma8();
        let theirs: Vec<(u32, u32, u32)> = entry["keypoints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|k| {
                let v = |i: usize| k[i].as_f64().unwrap() as u32;
                (v(0), v(1), v(2))
            })
            .collect();
        assert!(
            theirs.iter().any(|k| k.2 < 20),
            "the frame uses the fallback"
        );
        assert_eq!(level0(&orb_slam2, &img), theirs);
        let strong = level0(&default, &img);
        assert!(strong.len() >= 261 && strong.iter().all(|k| k.2 >= 20));
    }
}
