//! ORB features of an image or of every PNG of a directory (sorted by name) with slam-orb's
//! default configuration (or ORB-SLAM2's exact keypoint selection, `--orb-slam2`): per-image
//! extraction time (decode excluded), keypoints per level, and optionally a picture of the
//! keypoints with their scale and orientation.
//!
//! `orb_extract IMAGE_OR_DIR [--features N] [--orb-slam2] [--threads N] [--draw OUT.png] [--export OUT.json] [--json]`

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use slam_orb::{Features, OrbConfig, OrbExtractor};

#[derive(Parser, Debug)]
#[command(about = "ORB-SLAM2-compatible ORB features: timing, keypoints per level, a picture")]
struct Args {
    /// A gray (or colour, converted) image, or a directory of PNG images.
    input: PathBuf,
    /// Features wanted per image.
    #[arg(long, default_value_t = 1200)]
    features: usize,
    /// ORB-SLAM2's exact keypoint selection (every cell without a corner at FAST 20 searched
    /// again at 7) instead of the default, which uses the lower threshold only on levels whose
    /// strong corners do not fill the quota.
    #[arg(long)]
    orb_slam2: bool,
    /// Threads for the pyramid levels (1 = serial; default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Draw the keypoints of the first image into this PNG.
    #[arg(long)]
    draw: Option<PathBuf>,
    /// Write all keypoints and descriptors (hex) as JSON to this file.
    #[arg(long)]
    export: Option<PathBuf>,
    /// Print one JSON object instead of the human summary.
    #[arg(long)]
    json: bool,
}

fn main() {
    if let Err(e) = run(Args::parse()) {
        eprintln!("orb_extract: {e}");
        std::process::exit(1);
    }
}

fn images_of(input: &Path) -> Result<Vec<PathBuf>, String> {
    if !input.is_dir() {
        return Ok(vec![input.to_path_buf()]);
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(input)
        .map_err(|e| format!("{}: {e}", input.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("png")))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(format!("{}: no PNG images", input.display()));
    }
    Ok(files)
}

fn run(args: Args) -> Result<(), String> {
    let threads = args
        .threads
        .unwrap_or_else(rayon::current_num_threads)
        .max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    let config = OrbConfig {
        n_features: args.features,
        parallel: threads > 1,
        ..if args.orb_slam2 {
            OrbConfig::orb_slam2()
        } else {
            OrbConfig::default()
        }
    };
    let n_levels = config.n_levels;
    let extractor = OrbExtractor::new(config).map_err(|e| e.to_string())?;
    let files = images_of(&args.input)?;

    let mut times = Vec::with_capacity(files.len());
    let mut counts = Vec::with_capacity(files.len());
    let mut exported = Vec::new();
    for (i, path) in files.iter().enumerate() {
        let img = image::open(path)
            .map_err(|e| format!("{}: {e}", path.display()))?
            .to_luma8();
        let start = Instant::now();
        let features = pool.install(|| extractor.extract(&img));
        let ms = start.elapsed().as_secs_f64() * 1e3;
        times.push(ms);
        counts.push(features.len());
        if !args.json {
            println!(
                "{}  {:7.2} ms  {:5} keypoints  per level {:?}",
                path.file_name().map_or_else(
                    || path.display().to_string(),
                    |n| n.to_string_lossy().into_owned()
                ),
                ms,
                features.len(),
                features.per_level(n_levels)
            );
        }
        if i == 0
            && let Some(out) = &args.draw
        {
            draw(&img, &features, out)?;
        }
        if args.export.is_some() {
            exported.push(export_entry(path, &features));
        }
    }
    if let Some(out) = &args.export {
        let doc = serde_json::json!({ "images": exported });
        std::fs::write(out, doc.to_string()).map_err(|e| format!("{}: {e}", out.display()))?;
    }

    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let median = if sorted.len() % 2 == 1 {
        sorted[sorted.len() / 2]
    } else {
        0.5 * (sorted[sorted.len() / 2 - 1] + sorted[sorted.len() / 2])
    };
    let mean_kp = counts.iter().sum::<usize>() as f64 / counts.len() as f64;
    if args.json {
        let doc = serde_json::json!({
            "images": files.len(),
            "median_ms": median,
            "min_ms": sorted[0],
            "mean_keypoints": mean_kp,
            "threads": threads,
        });
        println!("{doc}");
    } else {
        println!(
            "{} images, extraction median {median:.2} ms, min {:.2} ms, {mean_kp:.1} keypoints on average, {threads} thread(s)",
            files.len(),
            sorted[0]
        );
    }
    Ok(())
}

fn export_entry(path: &Path, f: &Features) -> serde_json::Value {
    let kps: Vec<serde_json::Value> = f
        .keypoints
        .iter()
        .map(|k| serde_json::json!([k.x, k.y, k.angle, k.octave, k.response]))
        .collect();
    let descs: Vec<String> = f
        .descriptors
        .iter()
        .map(|d| d.iter().map(|b| format!("{b:02x}")).collect())
        .collect();
    serde_json::json!({ "path": path.display().to_string(), "keypoints": kps, "descriptors": descs })
}

/// The image in gray with each keypoint as a circle of its patch size (colour by level) and
/// a radius along its orientation.
fn draw(img: &image::GrayImage, f: &Features, out: &Path) -> Result<(), String> {
    const COLOURS: [[u8; 3]; 8] = [
        [255, 60, 60],
        [255, 160, 0],
        [240, 240, 0],
        [60, 220, 60],
        [0, 200, 255],
        [60, 100, 255],
        [190, 80, 255],
        [255, 80, 200],
    ];
    let mut rgb = image::RgbImage::from_fn(img.width(), img.height(), |x, y| {
        let v = img.get_pixel(x, y)[0];
        image::Rgb([v, v, v])
    });
    let mut plot = |x: f32, y: f32, c: [u8; 3]| {
        let (xi, yi) = (x.round() as i64, y.round() as i64);
        if xi >= 0 && yi >= 0 && xi < i64::from(rgb.width()) && yi < i64::from(rgb.height()) {
            rgb.put_pixel(xi as u32, yi as u32, image::Rgb(c));
        }
    };
    for k in &f.keypoints {
        let c = COLOURS[k.octave as usize % COLOURS.len()];
        let r = k.size / 2.0;
        let steps = (r * 8.0).ceil().max(16.0) as usize;
        for s in 0..steps {
            let t = s as f32 / steps as f32 * std::f32::consts::TAU;
            plot(k.x + r * t.cos(), k.y + r * t.sin(), c);
        }
        let (dx, dy) = (k.angle.to_radians().cos(), k.angle.to_radians().sin());
        for s in 0..=(r.ceil() as usize) {
            plot(k.x + dx * s as f32, k.y + dy * s as f32, c);
        }
    }
    rgb.save(out).map_err(|e| format!("{}: {e}", out.display()))
}
