//! ORB extraction (1200 features, 8 levels, scale 1.2) on a real 752x480 EuRoC frame
//! (`$SLAM_DATA_DIR/images/realImage.png`) or, without the data, a generated textured image;
//! single-threaded and with the levels in parallel, and ORB-SLAM2's exact preset single-threaded.
//! Also brute-force matching of two such descriptor sets.

use criterion::{Criterion, criterion_group, criterion_main};
use slam_orb::{BruteForceMatcher, OrbConfig, OrbExtractor};

fn frame() -> (image::GrayImage, &'static str) {
    if let Ok(dir) = std::env::var("SLAM_DATA_DIR") {
        let path = std::path::Path::new(&dir).join("images/realImage.png");
        if let Ok(img) = image::open(&path) {
            return (img.to_luma8(), "euroc");
        }
    }
    let img = image::GrayImage::from_fn(752, 480, |x, y| {
        let (fx, fy) = (x as f32, y as f32);
        let v = 128.0
            + 60.0 * ((fx * 0.09).sin() * (fy * 0.05).cos())
            + 40.0 * (((x / 21 + y / 13) % 3) as f32 - 1.0)
            + ((x.wrapping_mul(73_856_093) ^ y.wrapping_mul(19_349_663)) % 23) as f32;
        image::Luma([v.clamp(0.0, 255.0) as u8])
    });
    (img, "generated")
}

fn bench(c: &mut Criterion) {
    let (img, source) = frame();
    for (name, parallel, preset) in [
        ("serial", false, OrbConfig::default()),
        ("parallel", true, OrbConfig::default()),
        ("orb_slam2_serial", false, OrbConfig::orb_slam2()),
    ] {
        let extractor = OrbExtractor::new(OrbConfig { parallel, ..preset }).expect("valid config");
        c.bench_function(&format!("orb_extract_1200_{source}_{name}"), |b| {
            b.iter(|| extractor.extract(std::hint::black_box(&img)))
        });
    }
    let extractor = OrbExtractor::new(OrbConfig::default()).expect("valid config");
    let a = extractor.extract(&img);
    let shifted =
        image::imageops::crop_imm(&img, 3, 2, img.width() - 3, img.height() - 2).to_image();
    let b = extractor.extract(&shifted);
    let matcher = BruteForceMatcher {
        ratio: Some(0.9),
        parallel: false,
        ..BruteForceMatcher::default()
    };
    c.bench_function(
        &format!("orb_bf_match_cross_check_{source}_serial"),
        |bch| bch.iter(|| matcher.match_descriptors(&a.descriptors, &b.descriptors)),
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
