//! IMU noise parameters by Allan deviation.
//!
//! ```text
//! cargo run --release --example allan -- [IMU_FILE] [--rate HZ] [--yaml OUT] [--imu-utils OUT]
//!                                        [--plot OUT.png|OUT.svg] [--json] [--topic TOPIC]
//! ```
//!
//! IMU_FILE is an EuRoC/ASL `imu0/data.csv` (ns, gyro xyz, accel xyz), a csv of seconds and
//! the same six columns, or an MCAP recording of `sensor_msgs/Imu` (a ROS 1 bag converts with
//! `mcap convert in.bag out.mcap`). Without a file, a 2-hour 200 Hz ADIS16448-like record
//! (EuRoC's noise values) is simulated and the recovered values are shown beside the true ones.
//! `--json` prints one JSON object; "seconds" is the computation time without file reading.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use slam_allan::{AnalysisConfig, ImuRecord, SimulatedImu, Summary, TauSpec};
use slam_dataset::imu::{self, TimeUnit};

#[derive(Parser)]
#[command(
    about = "IMU noise parameters (white noise, bias instability, random walk) by Allan deviation"
)]
struct Args {
    /// IMU csv (EuRoC ns or seconds) or MCAP file; none: simulate a 2 h ADIS16448-like record.
    imu_file: Option<PathBuf>,
    /// Sampling rate in Hz (default: the median rate of the timestamps).
    #[arg(long)]
    rate: Option<f64>,
    /// Averaging times: "octave", "all" or "decade:N" (N per decade).
    #[arg(long, default_value = "octave")]
    taus: String,
    /// Write Kalibr's imu.yaml here.
    #[arg(long)]
    yaml: Option<PathBuf>,
    /// Write imu_utils' result yaml here.
    #[arg(long)]
    imu_utils: Option<PathBuf>,
    /// Write a log-log plot here (.svg for SVG, PNG otherwise).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// ROS topic: the one to read from an MCAP file, and the one written into imu.yaml.
    #[arg(long)]
    topic: Option<String>,
    /// Length of the simulated record in seconds.
    #[arg(long, default_value_t = 7200.0)]
    seconds: f64,
    /// Seed of the simulated record.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
}

fn main() {
    let args = Args::parse();
    if let Err(message) = run(&args) {
        eprintln!("allan: {message}");
        std::process::exit(1);
    }
}

fn run(args: &Args) -> Result<(), String> {
    let taus = parse_taus(&args.taus)?;
    let (record, truth) = match &args.imu_file {
        Some(path) => (read(path, args.topic.as_deref())?, None),
        None => {
            let model = SimulatedImu::adis16448();
            let rate = args.rate.unwrap_or(200.0);
            let record = slam_allan::simulate(&model, args.seconds, rate, args.seed);
            (record, Some(model))
        }
    };
    let config = AnalysisConfig {
        rate: args.rate,
        taus,
        ..Default::default()
    };
    let start = Instant::now();
    let analysis = slam_allan::analyze(&record, &config).map_err(|e| e.to_string())?;
    let seconds = start.elapsed().as_secs_f64();

    let topic = args.topic.as_deref().unwrap_or("/imu0");
    if let Some(path) = &args.yaml {
        write(path, &slam_allan::kalibr_yaml(&analysis, topic))?;
    }
    if let Some(path) = &args.imu_utils {
        write(path, &slam_allan::imu_utils_yaml(&analysis, "imu"))?;
    }
    if let Some(path) = &args.plot {
        slam_allan::write_plot(&analysis, path).map_err(|e| e.to_string())?;
    }
    let mut summary = Summary::new(&analysis);
    if let Some(model) = &truth {
        summary = summary.with_truth(model);
    }
    if args.json {
        let mut json = serde_json::to_value(&summary).map_err(|e| e.to_string())?;
        json["seconds"] = seconds.into();
        println!("{json}");
        return Ok(());
    }
    match &args.imu_file {
        Some(path) => println!("{}", path.display()),
        None => println!(
            "simulated ADIS16448-like record (EuRoC noise values), seed {}",
            args.seed
        ),
    }
    println!("analysed in {:.1} ms\n{summary}", seconds * 1e3);
    for (what, path) in [
        ("Kalibr imu.yaml", &args.yaml),
        ("imu_utils yaml", &args.imu_utils),
        ("plot", &args.plot),
    ] {
        if let Some(p) = path {
            println!("{what}: {}", p.display());
        }
    }
    Ok(())
}

fn parse_taus(text: &str) -> Result<TauSpec, String> {
    match text {
        "octave" => Ok(TauSpec::Octave),
        "all" => Ok(TauSpec::All),
        _ => text
            .strip_prefix("decade:")
            .and_then(|n| n.parse().ok())
            .map(TauSpec::PerDecade)
            .ok_or_else(|| format!("--taus {text:?}: expected octave, all or decade:N")),
    }
}

/// Reads a csv or MCAP file with a progress bar on stderr (hidden when stderr is no terminal).
fn read(path: &Path, topic: Option<&str>) -> Result<ImuRecord, String> {
    let is_mcap = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"));
    let bar = if is_mcap {
        ProgressBar::new_spinner().with_message("IMU messages")
    } else {
        let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        ProgressBar::new(size).with_style(
            ProgressStyle::with_template("{bar:40} {bytes}/{total_bytes} {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        )
    };
    let samples = if is_mcap {
        imu::read_mcap_with(path, topic, |n, _| bar.set_position(n))
    } else {
        imu::read_csv_with(path, TimeUnit::Auto, |done, _| bar.set_position(done))
    };
    bar.finish_and_clear();
    let samples = samples.map_err(|e| e.to_string())?;
    ImuRecord::from_samples(&samples).map_err(|e| format!("{}: {e}", path.display()))
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}
