//! Image files and extraction surveys: the PNGs found, every image extracted once, the
//! figures of the survey those extractions'.

use std::path::PathBuf;

use slam_orb::survey::{ExportedFeatures, draw_keypoints, survey};
use slam_orb::{OrbConfig, OrbExtractor, images};

/// A folder `name` with two textured PNGs, one in a subfolder, and a text file; one folder per
/// test, because the tests run in parallel and would read each other's half-written files.
fn folder(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("survey")
        .join(name);
    std::fs::create_dir_all(dir.join("sub")).expect("dir");
    let texture = |seed: u32| {
        image::GrayImage::from_fn(160, 120, move |x, y| {
            image::Luma([(((x / 8 + y / 8 + seed) % 2) * 200 + (x * y + seed) % 40) as u8])
        })
    };
    texture(0).save(dir.join("b.png")).expect("png");
    texture(1).save(dir.join("sub/a.PNG")).expect("png");
    std::fs::write(dir.join("notes.txt"), "not an image").expect("txt");
    dir
}

#[test]
fn png_files_finds_the_pngs_sorted_and_descends_only_when_asked() {
    let dir = folder("png_files");
    assert_eq!(images::png_files(&dir, false).unwrap(), [dir.join("b.png")]);
    assert_eq!(
        images::png_files(&dir, true).unwrap(),
        [dir.join("b.png"), dir.join("sub/a.PNG")]
    );
    let file = dir.join("b.png");
    assert_eq!(images::png_files(&file, false).unwrap(), [file]);
    assert!(images::load_gray(&dir.join("notes.txt")).is_err());
}

#[test]
fn survey_reports_each_extraction() {
    let dir = folder("survey");
    let files = images::png_files(&dir, true).unwrap();
    let extractor = OrbExtractor::new(OrbConfig::default()).unwrap();
    let mut visited = Vec::new();
    let report = survey(
        &files,
        8,
        1,
        |img| extractor.extract(img),
        |i, path, img, f| {
            assert_eq!(*f, extractor.extract(img));
            assert_eq!(draw_keypoints(img, f).dimensions(), img.dimensions());
            let exported = ExportedFeatures::new(path, f);
            assert_eq!(exported.keypoints.len(), f.len());
            assert!(exported.descriptors.iter().all(|d| d.len() == 64));
            visited.push(i);
            Ok(())
        },
    )
    .unwrap();
    assert_eq!(visited, [0, 1]);
    assert_eq!(report.images.len(), 2);
    for image in &report.images {
        assert_eq!(image.per_level.iter().sum::<usize>(), image.keypoints);
        assert!(image.keypoints > 0);
    }
    assert!(report.min_ms() <= report.median_ms());
    let mean = (report.images[0].keypoints + report.images[1].keypoints) as f64 / 2.0;
    assert_eq!(report.mean_keypoints(), mean);
    assert!(
        report
            .to_string()
            .lines()
            .last()
            .unwrap()
            .starts_with("2 images, ")
    );
}
