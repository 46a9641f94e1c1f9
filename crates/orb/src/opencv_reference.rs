//! Pixel-exact agreement of the pyramid resize, the descriptor blur and FAST with OpenCV, on
//! the synthetic image of `tools/fixtures/orb/make_fixtures.py` (numbers in `synthetic.json`).

use crate::blur::gaussian_7x7;
use crate::fast::{detect_in, strength_map};
use crate::pyramid::{self, Level};
use crate::view::GrayView;

/// The image formula of `make_fixtures.py::synthetic`.
fn synthetic(w: usize, h: usize) -> Vec<u8> {
    let mut v = Vec::with_capacity(w * h);
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let p = (x * x + 3 * y * y + 5 * x * y) / 7
                + 90 * ((x / 9 + y / 7) % 2)
                + (x * 31 + y * 17) % 13;
            v.push((p % 256) as u8);
        }
    }
    v
}

fn fixture() -> serde_json::Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tools/fixtures/orb/synthetic.json"
    );
    let text = std::fs::read_to_string(path).expect("fixture synthetic.json");
    serde_json::from_str(&text).expect("valid json")
}

fn inner(level: &Level, buf: &[u8]) -> Vec<u8> {
    let (_, origin) = level.padded();
    (0..level.height)
        .flat_map(|y| {
            let s = origin + y * level.stride;
            buf[s..s + level.width].to_vec()
        })
        .collect()
}

fn numbers(v: &serde_json::Value) -> Vec<u8> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_u64().expect("number") as u8)
        .collect()
}

fn levels() -> (serde_json::Value, Vec<Level>) {
    let f = fixture();
    let (w, h) = (
        f["width"].as_u64().unwrap() as usize,
        f["height"].as_u64().unwrap() as usize,
    );
    let img = synthetic(w, h);
    let view = GrayView::new(&img, w, h, w).unwrap();
    let levels = pyramid::build(&view, &[1.0, 1.0 / 1.2]);
    (f, levels)
}

#[test]
fn resize_equals_opencv_inter_linear() {
    let (f, levels) = levels();
    let l = &levels[1];
    assert_eq!(
        (l.width as u64, l.height as u64),
        (
            f["resize_width"].as_u64().unwrap(),
            f["resize_height"].as_u64().unwrap()
        )
    );
    let (buf, _) = l.padded();
    let ours = inner(l, buf);
    let theirs = numbers(&f["resize_linear"]);
    let differ = ours.iter().zip(&theirs).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{differ} of {} pixels differ", ours.len());
}

#[test]
fn blur_equals_opencv_orb_blur() {
    let (f, levels) = levels();
    let ours = inner(&levels[0], &gaussian_7x7(&levels[0]));
    assert_eq!(ours, numbers(&f["orb_blur"]));
}

#[test]
fn fast_equals_opencv_fast() {
    let (f, levels) = levels();
    let l = &levels[0];
    let (buf, origin) = l.padded();
    let (xr, yr) = ((3, l.width - 3), (3, l.height - 3));
    let map = strength_map(buf, origin, l.stride, xr, yr, 7);
    let mut ours = Vec::new();
    detect_in(&map, &map.maxima(7), xr, yr, 7, &mut ours);
    let theirs: Vec<(usize, usize, u8)> = f["fast7"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let c: Vec<u64> = c
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_u64().unwrap())
                .collect();
            (c[0] as usize, c[1] as usize, c[2] as u8)
        })
        .collect();
    assert!(theirs.len() > 100);
    assert_eq!(ours, theirs);
}
