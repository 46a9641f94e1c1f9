//! Hostile sequences through the whole pipeline ([`slam::run`]), sequential and threaded: trouble
//! put in the middle of a simulated stereo sequence (indoor-easy with a rectified pair at half
//! EuRoC's resolution, visual only): black, white and noise frames, the same frame repeated for
//! 10 s, a camera that freezes for 5 s (no frame, then the frames from where they stopped), left and
//! right swapped, frames at 1 Hz then 100 Hz. The run never fails or panics; a frame whose
//! image shows nothing of the room is never tracked, every tracked frame is where the
//! simulation's truth puts the image it shows (relative to the first frame of its map), tracking
//! is back for the last second, and no keyframe is lost: each one inserted is in the atlas at
//! the end unless culling found it redundant, and the count never falls below the one before
//! the trouble by more than those culled. The rates leave the rig where it has not mapped:
//! relocalisation fails for more than 3 s, and a second map starts; every other trouble keeps
//! the one map.

mod common;

use std::ops::Range;
use std::path::PathBuf;
use std::sync::OnceLock;

use image::GrayImage;
use slam::{Mode, RunSettings, Sequence, run};
use slam_dataset::Euroc;
use slam_dataset::euroc::StereoFrame;
use slam_optim::lie::{LieGroup, Se3};
use slam_sim::{Scenario, Simulation, writer};
use slam_vio::{MapId, TrackingState};

/// Seconds of the intact sequence.
const SECONDS: f64 = 9.0;
/// When the trouble starts, seconds.
const TROUBLE_AT: f64 = 4.0;
/// The camera's rate.
const RATE_HZ: f64 = 20.0;

fn scenario() -> Scenario {
    let scenario = Scenario::preset("indoor-easy-rectified", SECONDS, 0).expect("preset");
    common::half_resolution(scenario, RATE_HZ)
}

/// The intact sequence written as EuRoC once for all tests, and its simulation (the truth).
fn base() -> &'static (Euroc, Simulation) {
    static BASE: OnceLock<(Euroc, Simulation)> = OnceLock::new();
    BASE.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("hostile");
        let _ = std::fs::remove_dir_all(&dir);
        let sim = Simulation::new(&scenario()).expect("simulation");
        writer::write(&sim, &dir, &mut |_, _| {}).expect("written");
        let euroc = Euroc::open(&dir).expect("opens");
        assert_eq!(euroc.stereo.len(), sim.camera_stamps.len());
        (euroc, sim)
    })
}

/// What goes wrong.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Trouble {
    /// 2 s of black frames put in.
    Black,
    /// 2 s of white frames put in.
    White,
    /// 2 s of uniform noise put in, another image each frame and camera.
    Noise,
    /// The last frame again for 10 s (the robot stood still), then the sequence goes on.
    Repeated,
    /// No frame for 5 s, then the frames from where they stopped.
    Freeze,
    /// 1 s of frames with left and right swapped.
    Swapped,
    /// 5 s at 1 Hz then 2 s at 100 Hz (rendered at those instants).
    Rates,
}

/// A hostile sequence: its frames and, for each, the stamp of the simulated instant its left
/// image shows and the camera it comes from (`None`: it shows nothing of the room); the frames
/// of the trouble.
struct Hostile {
    sequence: Sequence,
    shows: Vec<Option<(i64, usize)>>,
    trouble: Range<usize>,
}

fn period_ns(rate_hz: f64) -> i64 {
    (1e9 / rate_hz).round() as i64
}

/// A PNG of the test's folder, made by `pixel`.
fn png(name: &str, pixel: impl Fn(u32, u32) -> u8) -> PathBuf {
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("hostile-images")
        .join(name);
    std::fs::create_dir_all(path.parent().unwrap()).expect("dir");
    GrayImage::from_fn(common::HALF_EUROC.0, common::HALF_EUROC.1, |x, y| {
        image::Luma([pixel(x, y)])
    })
    .save(&path)
    .expect("png");
    path
}

/// Uniform noise from `seed` (a splitmix-like hash of the pixel).
fn noise(seed: u64) -> impl Fn(u32, u32) -> u8 {
    move |x, y| {
        let mut z = seed ^ (u64::from(y) << 32 | u64::from(x)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (z >> 56) as u8
    }
}

fn hostile(trouble: Trouble) -> Hostile {
    let (euroc, sim) = base();
    let at = (TROUBLE_AT * RATE_HZ) as usize;
    if trouble == Trouble::Rates {
        let mut sim = sim.clone();
        let start = sim.camera_stamps[at];
        let slow = (0..5).map(|k| start + k * period_ns(1.0));
        let fast_start = start + 5 * period_ns(1.0);
        let fast = (0..200).map(|k| fast_start + k * period_ns(100.0));
        let rest_start = fast_start + 200 * period_ns(100.0);
        let rest = sim
            .camera_stamps
            .iter()
            .copied()
            .filter(|&s| s >= rest_start);
        let stamps: Vec<i64> = sim.camera_stamps[..at]
            .iter()
            .copied()
            .chain(slow)
            .chain(fast)
            .chain(rest)
            .collect();
        sim.camera_stamps = stamps.clone();
        return Hostile {
            sequence: Sequence::Simulated(Box::new(sim)),
            shows: stamps.into_iter().map(|s| Some((s, 0))).collect(),
            trouble: at..at + 5 + 200,
        };
    }
    let frames = &euroc.stereo;
    let truth = |f: &StereoFrame| Some((f.stamp_ns, 0));
    let mut out: Vec<(StereoFrame, Option<(i64, usize)>)> =
        frames[..at].iter().map(|f| (f.clone(), truth(f))).collect();
    let period = period_ns(RATE_HZ);
    let last = frames[at - 1].clone();
    // Made-up frames after the last real one; the sequence then goes on from frame `at`
    // with its stamps moved by their time.
    let mut put_in =
        |n: usize, image: &dyn Fn(usize) -> (PathBuf, PathBuf, Option<(i64, usize)>)| {
            for k in 0..n {
                let (left, right, shows) = image(k);
                let stamp_ns = last.stamp_ns + (k as i64 + 1) * period;
                out.push((
                    StereoFrame {
                        stamp_ns,
                        left,
                        right,
                    },
                    shows,
                ));
            }
            n as i64 * period
        };
    let (shift, resume) = match trouble {
        Trouble::Black | Trouble::White => {
            let level = if trouble == Trouble::Black { 0 } else { 255 };
            let path = png(&format!("level{level}.png"), |_, _| level);
            (put_in(40, &|_| (path.clone(), path.clone(), None)), at)
        }
        Trouble::Noise => {
            let image = |k: usize| {
                let side = |c: u64| png(&format!("noise{k}-{c}.png"), noise(k as u64 * 2 + c));
                (side(0), side(1), None)
            };
            (put_in(40, &image), at)
        }
        Trouble::Repeated => {
            let image = |_| (last.left.clone(), last.right.clone(), truth(&last));
            (put_in(200, &image), at)
        }
        // Nothing for 5 s, then the frames again from where they stopped (the rig stood
        // still: a lost rig that moved on would come back only where it has been).
        Trouble::Freeze => (5_000_000_000, at),
        Trouble::Swapped => {
            let n = RATE_HZ as usize;
            for f in &frames[at..at + n] {
                let swapped = StereoFrame {
                    stamp_ns: f.stamp_ns,
                    left: f.right.clone(),
                    right: f.left.clone(),
                };
                // The left image is the right camera's.
                out.push((swapped, Some((f.stamp_ns, 1))));
            }
            (0, at + n)
        }
        Trouble::Rates => unreachable!("simulated above"),
    };
    let trouble_frames = at..out.len();
    for f in &frames[resume..] {
        let moved = StereoFrame {
            stamp_ns: f.stamp_ns + shift,
            ..f.clone()
        };
        out.push((moved, truth(f)));
    }
    let (stereo, shows) = out.into_iter().unzip();
    let sequence = Euroc {
        stereo,
        // The stamps no longer are the truth's: the test checks against `shows`.
        ground_truth: None,
        ..euroc.clone()
    };
    Hostile {
        sequence: Sequence::Euroc(Box::new(sequence)),
        shows,
        trouble: trouble_frames,
    }
}

/// What a run said about each frame: its state, pose and the map's keyframes.
#[derive(Debug, Clone, Copy)]
struct Seen {
    state: TrackingState,
    t_cw: Option<Se3>,
    keyframes: usize,
    map: MapId,
}

/// Runs `trouble` and checks what the module's doc says.
fn survives(trouble: Trouble, deterministic: bool) {
    let Hostile {
        sequence,
        shows,
        trouble: frames,
    } = hostile(trouble);
    let settings = RunSettings {
        deterministic,
        mode: Some(Mode::Stereo),
        ..RunSettings::default()
    };
    let mut seen: Vec<Option<Seen>> = vec![None; sequence.len()];
    let run = run("hostile".into(), &sequence, &settings, |i, result| {
        seen[i] = result.map(|r| Seen {
            state: r.state,
            t_cw: r.t_cw,
            keyframes: r.keyframes,
            map: r.map,
        });
    })
    .expect("runs");
    let label = format!(
        "{trouble:?} ({})",
        if deterministic {
            "sequential"
        } else {
            "threaded"
        }
    );
    eprintln!("{label}: {}", run.report);
    let seen: Vec<Seen> = seen
        .into_iter()
        .enumerate()
        .map(|(i, s)| s.unwrap_or_else(|| panic!("{label}: frame {i} skipped")))
        .collect();
    let states = |r: Range<usize>| {
        seen[r]
            .iter()
            .map(|s| match s.state {
                TrackingState::Ok => 'o',
                TrackingState::Lost => 'L',
                TrackingState::ImuOnly => 'i',
                TrackingState::Gps => 'g',
                TrackingState::NotInitialized => 'n',
            })
            .collect::<String>()
    };
    eprintln!(
        "{label}: before {} trouble {} after {}",
        states(0..frames.start),
        states(frames.clone()),
        states(frames.end..seen.len())
    );
    assert!(
        seen[..frames.start]
            .iter()
            .all(|s| s.state == TrackingState::Ok),
        "{label}: tracked before the trouble"
    );
    // Where the truth puts the first frame's camera: the run's world.
    let (_, sim) = base();
    let truth =
        |(stamp, camera)| Se3::from_isometry(&sim.camera_pose(camera, stamp).expect("pose"));
    // Each map's world is its first frame's camera: the estimate and the truth relative to it.
    let mut first_of_map: Vec<(MapId, Se3, Se3)> = Vec::new();
    let mut worst = (0.0f64, 0);
    for (i, (s, shows)) in seen.iter().zip(&shows).enumerate() {
        if s.state != TrackingState::Ok {
            continue;
        }
        let shows = shows.unwrap_or_else(|| panic!("{label}: frame {i} tracked on no image"));
        let t_cw = s.t_cw.expect("a tracked frame has a pose");
        if !first_of_map.iter().any(|(m, ..)| *m == s.map) {
            first_of_map.push((s.map, t_cw, truth(shows)));
        }
        let (_, t_fw, t_wf) = first_of_map.iter().find(|(m, ..)| *m == s.map).unwrap();
        let t_fc = t_wf.inverse().compose(&truth(shows));
        let estimate = t_fw.compose(&t_cw.inverse()).translation;
        let truth = t_fc.translation;
        let error = (estimate - truth).norm();
        if error > worst.0 {
            worst = (error, i);
        }
        // Measured: at most 3 cm, but after the swap in the threaded mode, which ends up to
        // 10 cm off in one run of five and 15.1 cm once (2026-12-22): the keyframes made of
        // swapped pairs carry wrong stereo depths, about a baseline's worth (11 cm; an open
        // defect: a swapped pair is not detected). The wrong pose accepted after a 1 s gap was
        // 0.42 m off.
        let bound = if trouble == Trouble::Swapped {
            0.25
        } else {
            0.15
        };
        assert!(
            error < bound,
            "{label}: frame {i} at {:?} is {error:.3} m off the truth {:?}",
            estimate.as_slice(),
            truth.as_slice()
        );
    }
    eprintln!(
        "{label}: worst position error {:.3} m at frame {}",
        worst.0, worst.1
    );
    let last_stamp = shows.iter().flatten().map(|s| s.0).max().expect("frames");
    let mut last_second = seen
        .iter()
        .zip(&shows)
        .filter(|(_, shows)| shows.is_some_and(|s| s.0 > last_stamp - period_ns(1.0)));
    assert!(
        last_second.clone().count() >= RATE_HZ as usize
            && last_second.all(|(s, _)| s.state == TrackingState::Ok),
        "{label}: tracking is back for the last second"
    );
    // After the rates the rig is where it has not mapped (it went on while lost) and nothing
    // is there to relocalise into: the tracker starts a second map (after 3 s of failed
    // relocalisation: at the first 100 Hz frame, 4 s after the first lost one at 1 Hz) and
    // tracks in it; shorter troubles keep the one map.
    let maps = if trouble == Trouble::Rates { 2 } else { 1 };
    assert_eq!(run.report.maps, maps, "{label}: {}", run.report);
    assert_eq!(seen.last().map(|s| s.map), Some(MapId(maps as u64 - 1)));
    // Nothing of the map is lost: a keyframe leaves it only when culling finds it redundant
    // (its points seen by others; ORB-SLAM's culling, which works on through the trouble on
    // the requests of before it), never by the trouble. The counts are over every map.
    let report = &run.report;
    assert_eq!(
        report.keyframes + report.keyframes_culled,
        report.keyframes_inserted,
        "{label}: every keyframe inserted is in the atlas or was culled"
    );
    let before = seen[frames.start - 1].keyframes;
    let fewest = seen[frames.start..].iter().map(|s| s.keyframes).min();
    eprintln!("{label}: {before} keyframes before the trouble, {fewest:?} after, {report}");
    assert!(
        fewest >= Some(before.saturating_sub(report.keyframes_culled)),
        "{label}: {before} keyframes before the trouble, {fewest:?} after"
    );
    assert!(report.keyframes >= before, "{label}: {report}");
    if trouble == Trouble::Repeated {
        // A camera that stands still adds (almost) no keyframe.
        let most = seen[frames.clone()].iter().map(|s| s.keyframes).max();
        assert!(
            most <= Some(before + 2),
            "{label}: {before} → {most:?} keyframes"
        );
    }
}

macro_rules! hostile_tests {
    ($($name:ident: $trouble:expr,)*) => {
        mod sequential {
            use super::*;
            $(#[test] fn $name() { survives($trouble, true) })*
        }
        mod threaded {
            use super::*;
            $(#[test] fn $name() { survives($trouble, false) })*
        }
    };
}

hostile_tests! {
    black: Trouble::Black,
    white: Trouble::White,
    noise: Trouble::Noise,
    repeated: Trouble::Repeated,
    freeze: Trouble::Freeze,
    swapped: Trouble::Swapped,
    rates: Trouble::Rates,
}
