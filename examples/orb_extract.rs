//! ORB features of an image or of every PNG of a directory (sorted by name) with slam-orb's
//! default configuration (or ORB-SLAM2's exact keypoint selection, `--orb-slam2`): per-image
//! extraction time (decode excluded), keypoints per level, and optionally a picture of the
//! keypoints with their scale and orientation.
//!
//! `orb_extract IMAGE_OR_DIR [--features N] [--orb-slam2] [--threads N] [--draw OUT.png] [--export OUT.json] [--json]`

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use slam::cli;
use slam_orb::survey::{ExportedFeatures, save_keypoints, survey};
use slam_orb::{OrbConfig, OrbExtractor, images};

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

fn main() -> ExitCode {
    cli::main("orb_extract", |args: Args| {
        let threads = args
            .threads
            .unwrap_or_else(rayon::current_num_threads)
            .max(1);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        let config = OrbConfig {
            n_features: args.features,
            parallel: threads > 1,
            ..match args.orb_slam2 {
                true => OrbConfig::orb_slam2(),
                false => OrbConfig::default(),
            }
        };
        let n_levels = config.n_levels;
        let extractor = OrbExtractor::new(config)?;
        let files = images::png_files(&args.input, false)?;
        if files.is_empty() {
            return Err(format!("{}: no PNG images", args.input.display()).into());
        }
        let mut exported = Vec::new();
        let extract = |img: &_| pool.install(|| extractor.extract(img));
        let report = survey(
            &files,
            n_levels,
            threads,
            extract,
            |index, path, img, features| {
                if let (Some(out), 0) = (&args.draw, index) {
                    save_keypoints(img, features, out)?;
                }
                if args.export.is_some() {
                    exported.push(ExportedFeatures::new(path, features));
                }
                Ok(())
            },
        )?;
        if let Some(out) = &args.export {
            let doc = serde_json::json!({ "images": exported });
            std::fs::write(out, doc.to_string())?;
        }
        cli::print(&report, args.json)
    })
}
