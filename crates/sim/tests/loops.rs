//! The loop scenarios (`indoor-loop`, `rgbd-loop`): their circuit stays in the room's free space
//! at EuRoC-like rates, every lap revisits the first one's places and viewing directions, and
//! outages added to them black out exactly their frames.

use slam_sim::trajectory::LOOP_PERIOD;
use slam_sim::{Outage, OutageKind, Scenario, Simulation, Trajectory};

/// The sequence length the loop checks run: three laps.
const SECONDS: f64 = 60.0;

#[test]
fn the_circuit_stays_in_the_free_space_at_euroc_like_rates() {
    for seed in 0..8 {
        let traj = Trajectory::indoor_loop(seed, 0.3);
        for i in 0..(SECONDS * 20.0) as usize {
            let p = traj.state(i as f64 * 0.05).position;
            // The free space of World::indoor_room is |x|, |y| < 2.6, 0.3 < z < 2.7.
            assert!(
                p.x.abs() < 2.45 && p.y.abs() < 2.45 && (0.8..2.2).contains(&p.z),
                "seed {seed} t {}: {p:?}",
                i as f64 * 0.05
            );
        }
        let (v, w) = traj.mean_rates(SECONDS);
        assert!(
            (0.5..0.8).contains(&v) && (0.3..1.0).contains(&w),
            "seed {seed}: {v} m/s, {w} rad/s"
        );
    }
}

#[test]
fn every_lap_revisits_the_first_one() {
    for name in ["indoor-loop", "rgbd-loop"] {
        for seed in [0, 3, 7] {
            let sim = Simulation::new(&Scenario::preset(name, SECONDS, seed).unwrap()).unwrap();
            let lap_ns = (LOOP_PERIOD * 1e9).round() as i64;
            let (mut max_m, mut max_deg, mut max_lap_m) = (0.0f64, 0.0f64, 0.0f64);
            for &stamp in sim
                .camera_stamps
                .iter()
                .filter(|&&s| s + 2 * lap_ns <= *sim.camera_stamps.last().unwrap())
            {
                let first = sim.camera_pose(0, stamp).unwrap();
                for lap in [1, 2] {
                    let again = sim.camera_pose(0, stamp + lap * lap_ns).unwrap();
                    let delta = first.inverse() * again;
                    max_m = max_m.max(delta.translation.vector.norm());
                    max_deg = max_deg.max(delta.rotation.angle().to_degrees());
                }
                // Half a lap later the camera is elsewhere: the revisit is not standing still.
                let half = sim.camera_pose(0, stamp + lap_ns / 2).unwrap();
                max_lap_m =
                    max_lap_m.max((half.translation.vector - first.translation.vector).norm());
            }
            assert!(
                max_m < 0.05 && max_deg < 2.0,
                "{name} seed {seed}: {max_m} m, {max_deg}°"
            );
            // The laps are not copies of each other to the bit (a small wobble differs).
            assert!(max_m > 1e-3, "{name} seed {seed}: {max_m} m");
            assert!(max_lap_m > 3.0, "{name} seed {seed}: {max_lap_m} m");
        }
    }
}

#[test]
fn the_rgbd_loop_is_the_indoor_loop_tilted_down_for_the_rgbd_camera() {
    let stereo = Scenario::preset("indoor-loop", SECONDS, 3).unwrap();
    let rgbd = Scenario::preset("rgbd-loop", SECONDS, 3).unwrap();
    assert_eq!(stereo.trajectory.position, rgbd.trajectory.position);
    assert_eq!(stereo.trajectory.yaw, rgbd.trajectory.yaw);
    assert!((rgbd.trajectory.pitch.offset - stereo.trajectory.pitch.offset - 0.3).abs() < 1e-12);
    assert!(stereo.imaging.stereo().is_some() && rgbd.imaging.rgbd().is_some());
}

/// Mean grey level of an image.
fn mean(image: &[u8]) -> f64 {
    image.iter().map(|&v| v as f64).sum::<f64>() / image.len() as f64
}

#[test]
fn an_added_outage_blacks_out_exactly_its_frames() {
    let outage: Outage = "1:0.5:black".parse().unwrap();
    let scenario = Scenario::preset("indoor-loop", 2.0, 0)
        .unwrap()
        .with_outage(outage);
    assert_eq!(scenario.effects.outages, vec![outage]);
    let sim = Simulation::new(&scenario).unwrap();
    // 20 Hz: frames 20..30 are inside [1, 1.5) s; the ones on both sides are not.
    for index in 17..33 {
        let frame = sim.frame(index).unwrap();
        let inside = (20..30).contains(&index);
        for image in &frame.images {
            let m = mean(image);
            assert_eq!(m < 1.0, inside, "frame {index}: mean {m}");
            assert!(inside || m > 30.0, "frame {index}: mean {m}");
        }
        // The depth (the truth) is still there.
        assert!(frame.depths.iter().all(|d| d.iter().any(|&z| z > 0.0)));
    }
    // A blur outage keeps the brightness but not the detail.
    let blur = Scenario::preset("rgbd-loop", 2.0, 0)
        .unwrap()
        .with_outage(Outage {
            start: 1.0,
            end: 1.5,
            kind: OutageKind::Blur,
        });
    let sim = Simulation::new(&blur).unwrap();
    let steps = |im: &[u8]| {
        im.windows(2)
            .map(|w| (w[0] as i64 - w[1] as i64).abs())
            .sum::<i64>()
    };
    // 30 Hz: frame 36 is at 1.2 s, frame 20 at 0.67 s.
    let (sharp, blurred) = (sim.frame(20).unwrap(), sim.frame(36).unwrap());
    assert!(steps(&blurred.images[0]) * 5 < steps(&sharp.images[0]));
    assert!(mean(&blurred.images[0]) > 30.0);
}
