//! The reference keyframe by descriptor (ORB-SLAM2's `TrackReferenceKeyFrame`): a frame far
//! from the last one, with no motion model, is tracked to its true pose on a rendered
//! simulated sequence.

mod common;

use image::GrayImage;
use slam_optim::lie::{LieGroup, Se3};
use slam_vio::{TrackerConfig, TrackingState};

#[test]
fn a_large_jump_without_motion_model_is_tracked() {
    let (sim, front, size) = common::indoor_easy_stereo(4.0, 3);
    let truth =
        |i: usize| Se3::from_isometry(&sim.camera_pose(0, sim.camera_stamps[i]).unwrap()).inverse();
    // The first frame the camera has turned 6° or moved 25 cm from, at most 3 s on.
    let jump = (1..60)
        .find(|&i| {
            let d = truth(i).compose(&truth(0).inverse());
            d.rotation.angle().to_degrees() > 6.0 || d.translation.norm() > 0.25
        })
        .expect("a large enough jump within 3 s");
    let frame = |i: usize| {
        let f = sim.frame(i).unwrap();
        let image = |k: usize| GrayImage::from_raw(size.0, size.1, f.images[k].clone()).unwrap();
        front
            .frame(
                i as u64,
                sim.scenario.seconds(f.stamp),
                &image(0),
                &image(1),
            )
            .unwrap()
    };
    let (mut tracker, mut mapping) =
        slam_vio::pipeline(TrackerConfig::default(), Default::default());
    let first = tracker.track(frame(0));
    mapping.run();
    assert_eq!(first.state, TrackingState::Ok);
    // Frame `jump` comes second: no velocity, and the scene moved far beyond the projection
    // windows around the first pose.
    let second = tracker.track(frame(jump));
    assert_eq!(second.state, TrackingState::Ok, "frame {jump}");
    // The relative motion in the rectified camera is the true one in the left camera turned by
    // the rectification: its angle and length are the same.
    let estimated = second.t_cw.unwrap().compose(&first.t_cw.unwrap().inverse());
    let true_motion = truth(jump).compose(&truth(0).inverse());
    let dt = estimated.translation.norm() - true_motion.translation.norm();
    let da = estimated.rotation.angle() - true_motion.rotation.angle();
    eprintln!(
        "frame {jump}: true {:.3} m {:.2}°, error {dt:.4} m {:.3}°",
        true_motion.translation.norm(),
        true_motion.rotation.angle().to_degrees(),
        da.to_degrees()
    );
    assert!(dt.abs() < 0.01, "{dt}");
    assert!(da.abs().to_degrees() < 0.2, "{}", da.to_degrees());
}
