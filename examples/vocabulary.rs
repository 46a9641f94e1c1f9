//! Bag-of-words vocabularies: train one on images (a folder's PNGs or slam-sim renders),
//! convert between ORB-SLAM2's text format and our binary one, and query a folder of images
//! against itself.
//!
//! ```text
//! vocabulary train DIR... [--sim SCENARIO]... [--k 10] [--levels 5] -o voc.bin [--json]
//! vocabulary convert IN OUT [--json]          (OUT ending in .txt: text, else binary)
//! vocabulary query VOC DIR [--top N] [--json]
//! ```

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Parser, Subcommand};
use slam_orb::bow::{Database, Scoring, TrainConfig, TreeShape, Vocabulary, Weighting, is_binary};
use slam_orb::{Descriptor, OrbConfig, OrbExtractor};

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
    Train {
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
    },
    /// Convert a vocabulary between the text and the binary format (the input's format is
    /// recognised; the output's is text if it ends in `.txt`, else binary).
    Convert {
        input: PathBuf,
        output: PathBuf,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Each image's best matches among all PNGs under DIR (recursively).
    Query {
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
    },
}

fn main() {
    let result = match Args::parse().command {
        Command::Train {
            dirs,
            sim,
            sim_seconds,
            sim_stride,
            sim_seed,
            k,
            levels,
            weighting,
            scoring,
            seed,
            features,
            output,
            json,
        } => (|| {
            let shape = TreeShape {
                k,
                levels,
                scoring: parse_scoring(&scoring)?,
                weighting: parse_weighting(&weighting)?,
            };
            let sims = SimSource {
                names: sim,
                seconds: sim_seconds,
                stride: sim_stride.max(1),
                seed: sim_seed,
            };
            train(&dirs, &sims, shape, seed, features, &output, json)
        })(),
        Command::Convert {
            input,
            output,
            json,
        } => convert(&input, &output, json),
        Command::Query {
            vocabulary,
            dir,
            top,
            levels_up,
            features,
            json,
        } => query(&vocabulary, &dir, top, levels_up, features, json),
    };
    if let Err(e) = result {
        eprintln!("vocabulary: {e}");
        std::process::exit(1);
    }
}

fn parse_scoring(s: &str) -> Result<Scoring, String> {
    Ok(match s {
        "l1" => Scoring::L1,
        "l2" => Scoring::L2,
        "chi-square" => Scoring::ChiSquare,
        "kl" => Scoring::KullbackLeibler,
        "bhattacharyya" => Scoring::Bhattacharyya,
        "dot" => Scoring::DotProduct,
        _ => return Err(format!("unknown scoring {s:?}")),
    })
}

fn parse_weighting(s: &str) -> Result<Weighting, String> {
    Ok(match s {
        "tf-idf" => Weighting::TfIdf,
        "tf" => Weighting::Tf,
        "idf" => Weighting::Idf,
        "binary" => Weighting::Binary,
        _ => return Err(format!("unknown weighting {s:?}")),
    })
}

/// Every PNG under `dir`, recursively, sorted by path.
fn pngs_under(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).map_err(|e| format!("{}: {e}", d.display()))?;
        for e in entries {
            let p = e.map_err(|e| format!("{}: {e}", d.display()))?.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("png")) {
                out.push(p);
            }
        }
    }
    out.sort();
    Ok(out)
}

fn extractor(features: usize) -> Result<OrbExtractor, String> {
    OrbExtractor::new(OrbConfig {
        n_features: features,
        ..OrbConfig::default()
    })
    .map_err(|e| e.to_string())
}

fn describe(extractor: &OrbExtractor, path: &Path) -> Result<Vec<Descriptor>, String> {
    let img = image::open(path)
        .map_err(|e| format!("{}: {e}", path.display()))?
        .to_luma8();
    Ok(extractor.extract(&img).descriptors)
}

/// Rendered slam-sim frames to train on.
struct SimSource {
    names: Vec<String>,
    seconds: f64,
    stride: usize,
    seed: u64,
}

impl SimSource {
    /// The descriptors of every kept frame of every camera of every scenario.
    fn descriptors(&self, extractor: &OrbExtractor) -> Result<Vec<Vec<Descriptor>>, String> {
        let mut out = Vec::new();
        for name in &self.names {
            let scenario = slam_sim::Scenario::preset(name, self.seconds, self.seed)
                .map_err(|e| e.to_string())?;
            let sim = slam_sim::Simulation::new(&scenario).map_err(|e| e.to_string())?;
            let cams: Vec<(u32, u32)> = scenario
                .imaging
                .cameras()
                .iter()
                .map(|c| c.resolution)
                .collect();
            for i in (0..sim.camera_stamps.len()).step_by(self.stride) {
                let Some(frame) = sim.frame(i) else { break };
                for (pixels, &(w, h)) in frame.images.into_iter().zip(&cams) {
                    let img = image::GrayImage::from_raw(w, h, pixels)
                        .ok_or("a rendered frame has the wrong size")?;
                    out.push(extractor.extract(&img).descriptors);
                }
            }
        }
        Ok(out)
    }
}

fn train(
    dirs: &[PathBuf],
    sims: &SimSource,
    shape: TreeShape,
    seed: u64,
    features: usize,
    output: &Path,
    json: bool,
) -> Result<(), String> {
    let ex = extractor(features)?;
    let start = Instant::now();
    let mut images = Vec::new();
    for d in dirs {
        for p in pngs_under(d)? {
            images.push(describe(&ex, &p)?);
        }
    }
    images.extend(sims.descriptors(&ex)?);
    if images.is_empty() {
        return Err("no images: give DIRs with PNGs or --sim SCENARIO".into());
    }
    let extract_s = start.elapsed().as_secs_f64();
    let config = TrainConfig {
        shape,
        seed,
        ..TrainConfig::default()
    };
    let start = Instant::now();
    let voc = Vocabulary::train(&images, &config).map_err(|e| e.to_string())?;
    let train_s = start.elapsed().as_secs_f64();
    save(&voc, output)?;
    let descriptors: usize = images.iter().map(Vec::len).sum();
    if json {
        let doc = serde_json::json!({
            "images": images.len(),
            "descriptors": descriptors,
            "words": voc.word_count(),
            "nodes": voc.node_count(),
            "extract_s": extract_s,
            "train_s": train_s,
            "output": output.display().to_string(),
        });
        println!("{doc}");
    } else {
        println!(
            "{} images, {descriptors} descriptors (extracted in {extract_s:.1} s) -> {} words, {} nodes, trained in {train_s:.2} s, written to {}",
            images.len(),
            voc.word_count(),
            voc.node_count(),
            output.display()
        );
    }
    Ok(())
}

fn is_text_path(p: &Path) -> bool {
    p.extension().is_some_and(|x| x.eq_ignore_ascii_case("txt"))
}

fn save(voc: &Vocabulary, path: &Path) -> Result<(), String> {
    if is_text_path(path) {
        voc.save_text(path)
    } else {
        voc.save_binary(path)
    }
    .map_err(|e| e.to_string())
}

/// Loads either format (recognised by the binary magic); returns the format's name.
fn load(path: &Path) -> Result<(Vocabulary, &'static str), String> {
    let mut magic = [0u8; 8];
    let n = std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read(&mut f, &mut magic))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    if is_binary(&magic[..n]) {
        Ok((
            Vocabulary::load_binary(path).map_err(|e| e.to_string())?,
            "binary",
        ))
    } else {
        Ok((
            Vocabulary::load_text(path).map_err(|e| e.to_string())?,
            "text",
        ))
    }
}

fn convert(input: &Path, output: &Path, json: bool) -> Result<(), String> {
    // the timed load includes the 8-byte format check
    let start = Instant::now();
    let (voc, in_format) = load(input)?;
    let load_ms = start.elapsed().as_secs_f64() * 1e3;
    let start = Instant::now();
    save(&voc, output)?;
    let save_ms = start.elapsed().as_secs_f64() * 1e3;
    let out_format = if is_text_path(output) {
        "text"
    } else {
        "binary"
    };
    if json {
        let doc = serde_json::json!({
            "input": input.display().to_string(),
            "input_format": in_format,
            "output": output.display().to_string(),
            "output_format": out_format,
            "words": voc.word_count(),
            "nodes": voc.node_count(),
            "load_ms": load_ms,
            "save_ms": save_ms,
        });
        println!("{doc}");
    } else {
        println!(
            "{} ({in_format}, {} words) loaded in {load_ms:.1} ms, written as {out_format} to {} in {save_ms:.1} ms",
            input.display(),
            voc.word_count(),
            output.display()
        );
    }
    Ok(())
}

fn query(
    voc_path: &Path,
    dir: &Path,
    top: usize,
    levels_up: usize,
    features: usize,
    json: bool,
) -> Result<(), String> {
    let (voc, _) = load(voc_path)?;
    let ex = extractor(features)?;
    let files = pngs_under(dir)?;
    if files.is_empty() {
        return Err(format!("{}: no PNG images", dir.display()));
    }
    let mut db = Database::new(voc.scoring());
    let mut bows = Vec::with_capacity(files.len());
    let mut transform_ms = Vec::with_capacity(files.len());
    for p in &files {
        let d = describe(&ex, p)?;
        let start = Instant::now();
        let (bow, fv) = voc.transform(&d, levels_up);
        transform_ms.push(start.elapsed().as_secs_f64() * 1e3);
        db.add(bow.clone(), fv);
        bows.push(bow);
    }
    let name = |i: usize| {
        let p = &files[i];
        p.strip_prefix(dir).unwrap_or(p).display().to_string()
    };
    let mut images = Vec::with_capacity(files.len());
    for (i, bow) in bows.iter().enumerate() {
        let matches: Vec<serde_json::Value> = db
            .query_filtered(bow, top, |id| id as usize != i)
            .iter()
            .map(|r| serde_json::json!({ "image": name(r.entry as usize), "score": r.score }))
            .collect();
        if !json {
            let best = matches.first().map_or_else(
                || "no match".to_string(),
                |m| format!("{} ({:.4})", m["image"].as_str().unwrap_or(""), m["score"]),
            );
            println!("{}  best: {best}", name(i));
        }
        images.push(serde_json::json!({ "image": name(i), "matches": matches }));
    }
    if json {
        println!("{}", serde_json::json!({ "images": images }));
    } else {
        let mean = transform_ms.iter().sum::<f64>() / transform_ms.len() as f64;
        println!(
            "{} images, {} words, transform {mean:.3} ms per image on average",
            files.len(),
            voc.word_count()
        );
    }
    Ok(())
}
