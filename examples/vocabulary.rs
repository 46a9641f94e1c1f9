//! Bag-of-words vocabularies: train one on images (a folder's PNGs or slam-sim renders),
//! convert between ORB-SLAM2's text format and our binary one, and query a folder of images
//! against itself.
//!
//! ```text
//! vocabulary train DIR... [--sim SCENARIO]... [--k 10] [--levels 5] -o voc.bin [--json]
//! vocabulary convert IN OUT [--json]          (OUT ending in .txt: text, else binary)
//! vocabulary query VOC DIR [--top N] [--json]
//! ```

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use slam::cli;
use slam_orb::bow::{self, TrainConfig, TreeShape, Vocabulary};
use slam_orb::images::{load_gray, png_files};
use slam_orb::{Descriptor, OrbConfig, OrbExtractor};
use slam_sim::{Scenario, Simulation};

#[derive(Parser, Debug)]
#[command(about = "Train, convert and query DBoW2-compatible bag-of-words vocabularies")]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Train a vocabulary on the ORB descriptors of every PNG under the DIRs (recursively)
    /// and/or of rendered slam-sim frames.
    Train(TrainArgs),
    /// Convert a vocabulary between the text and the binary format (the input's format is
    /// recognised; the output's is text if it ends in `.txt`, else binary).
    Convert(ConvertArgs),
    /// Each image's best matches among all PNGs under DIR (recursively).
    Query(QueryArgs),
}

#[derive(clap::Args, Debug)]
struct TrainArgs {
    /// Folders searched recursively for PNG images.
    dirs: Vec<PathBuf>,
    /// Also train on the frames (both cameras) of this slam-sim scenario (repeatable).
    #[arg(long)]
    sim: Vec<String>,
    /// Seconds of each simulated scenario.
    #[arg(long, default_value_t = 30.0)]
    sim_seconds: f64,
    /// Use every N-th simulated frame.
    #[arg(long, default_value_t = 4)]
    sim_stride: usize,
    /// Seed of the simulated worlds.
    #[arg(long, default_value_t = 1)]
    sim_seed: u64,
    /// Branching factor.
    #[arg(long, default_value_t = 10)]
    k: usize,
    /// Depth.
    #[arg(long, default_value_t = 5)]
    levels: usize,
    /// Weighting: tf-idf, tf, idf or binary.
    #[arg(long, default_value = "tf-idf")]
    weighting: String,
    /// Scoring: l1, l2, chi-square, kl, bhattacharyya or dot.
    #[arg(long, default_value = "l1")]
    scoring: String,
    /// Seed of the k-means++ draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// ORB features per image.
    #[arg(long, default_value_t = 1200)]
    features: usize,
    /// Output file (`.txt`: ORB-SLAM2 text, else binary).
    #[arg(short, long)]
    output: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args, Debug)]
struct ConvertArgs {
    input: PathBuf,
    output: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args, Debug)]
struct QueryArgs {
    vocabulary: PathBuf,
    dir: PathBuf,
    /// Matches per image.
    #[arg(long, default_value_t = 5)]
    top: usize,
    /// Feature-vector level above the words (ORB-SLAM2: 4).
    #[arg(long, default_value_t = 4)]
    levels_up: usize,
    /// ORB features per image.
    #[arg(long, default_value_t = 1200)]
    features: usize,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn main() -> ExitCode {
    cli::main("vocabulary", |args: Args| match args.command {
        Command::Train(a) => {
            let (scoring, weighting) = (a.scoring.parse()?, a.weighting.parse()?);
            let shape = TreeShape {
                k: a.k,
                levels: a.levels,
                scoring,
                weighting,
            };
            let extractor = extractor(a.features)?;
            let start = Instant::now();
            let mut images = Vec::new();
            for dir in &a.dirs {
                images.extend(describe(&extractor, &png_files(dir, true)?)?);
            }
            for name in &a.sim {
                let scenario = Scenario::preset(name, a.sim_seconds, a.sim_seed)?;
                images.extend(rendered(&extractor, &scenario, a.sim_stride.max(1))?);
            }
            if images.is_empty() {
                return Err("no images: give DIRs with PNGs or --sim SCENARIO".into());
            }
            let extract_s = start.elapsed().as_secs_f64();
            let config = TrainConfig {
                shape,
                seed: a.seed,
                ..TrainConfig::default()
            };
            let report = bow::train_and_save(&images, &config, extract_s, &a.output)?;
            cli::print(&report, a.json)
        }
        Command::Convert(a) => cli::print(&bow::convert(&a.input, &a.output)?, a.json),
        Command::Query(a) => {
            let (voc, _) = Vocabulary::load(&a.vocabulary)?;
            let files = png_files(&a.dir, true)?;
            if files.is_empty() {
                return Err(format!("{}: no PNG images", a.dir.display()).into());
            }
            let name = |p: &PathBuf| p.strip_prefix(&a.dir).unwrap_or(p).display().to_string();
            let descriptors = describe(&extractor(a.features)?, &files)?;
            let images: Vec<_> = files.iter().map(name).zip(descriptors).collect();
            cli::print(
                &bow::query_each_other(&voc, &images, a.top, a.levels_up),
                a.json,
            )
        }
    })
}

fn extractor(features: usize) -> slam_orb::Result<OrbExtractor> {
    OrbExtractor::new(OrbConfig {
        n_features: features,
        ..OrbConfig::default()
    })
}

/// The descriptors of each image file.
fn describe(extractor: &OrbExtractor, files: &[PathBuf]) -> slam_orb::Result<Vec<Vec<Descriptor>>> {
    files
        .iter()
        .map(|p| Ok(extractor.extract(&load_gray(p)?).descriptors))
        .collect()
}

/// The descriptors of every `stride`-th rendered frame of every camera of `scenario`.
fn rendered(
    extractor: &OrbExtractor,
    scenario: &Scenario,
    stride: usize,
) -> Result<Vec<Vec<Descriptor>>, Box<dyn std::error::Error>> {
    let sim = Simulation::new(scenario)?;
    let cameras = scenario.imaging.cameras();
    let mut out = Vec::new();
    for frame in (0..sim.camera_stamps.len())
        .step_by(stride)
        .map_while(|i| sim.frame(i))
    {
        for (pixels, camera) in frame.images.into_iter().zip(&cameras) {
            let (width, height) = camera.resolution;
            let img = image::GrayImage::from_raw(width, height, pixels)
                .ok_or("a rendered frame has the wrong size")?;
            out.push(extractor.extract(&img).descriptors);
        }
    }
    Ok(out)
}
