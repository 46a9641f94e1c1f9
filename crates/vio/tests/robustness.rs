//! Bad input never panics: black and textureless frames lose tracking, an all-zero depth image
//! is an error, mismatched sizes are errors.

mod common;

use image::GrayImage;
use slam_vio::{RgbdFrontEnd, TrackerConfig, TrackingState};

#[test]
fn black_and_textureless_frames_are_lost_then_tracking_resumes() {
    let (sim, front, size) = common::indoor_easy_stereo(0.5, 3);
    let (mut tracker, mut mapping) =
        slam_vio::pipeline(TrackerConfig::default(), Default::default());
    let mut track = |frame| {
        let state = tracker.track(frame).state;
        mapping.run();
        state
    };
    let black = GrayImage::new(size.0, size.1);
    let gray = GrayImage::from_pixel(size.0, size.1, image::Luma([128]));
    // Before any map: black frames leave the tracker uninitialised.
    let f = front.frame(0, 0.0, &black, &black).unwrap();
    assert!(f.is_empty());
    assert_eq!(track(f), TrackingState::NotInitialized);
    let img = |i: usize, k: usize| {
        GrayImage::from_raw(size.0, size.1, sim.frame(i).unwrap().images[k].clone()).unwrap()
    };
    let first = front.frame(1, 0.05, &img(0, 0), &img(0, 1)).unwrap();
    assert_eq!(track(first), TrackingState::Ok);
    for (id, bad) in [(2, &black), (3, &gray)] {
        let f = front.frame(id, 0.05 * id as f64, bad, bad).unwrap();
        assert_eq!(track(f), TrackingState::Lost);
    }
    // The next real frame is found again from the last tracked pose.
    let again = front.frame(4, 0.2, &img(1, 0), &img(1, 1)).unwrap();
    assert_eq!(track(again), TrackingState::Ok);
    // Wrong sizes are errors.
    assert!(
        front
            .frame(5, 0.25, &GrayImage::new(10, 10), &black)
            .is_err()
    );
}

#[test]
fn zero_depth_is_an_error_and_empty_depth_is_not_initialised() {
    let cam = slam_sim::camera::tum_rgbd();
    let front = RgbdFrontEnd::new(cam.camera, cam.resolution, 40.0, &Default::default()).unwrap();
    let textured = GrayImage::from_fn(640, 480, |x, y| {
        image::Luma([((x / 9 + y / 7) % 2 * 150 + (x * 7 + y * 13) % 50) as u8])
    });
    let zeros = vec![0.0f32; 640 * 480];
    assert!(front.frame(0, 0.0, &textured, &zeros).is_err());
    let nan = vec![f32::NAN; 640 * 480];
    assert!(front.frame(0, 0.0, &textured, &nan).is_err());
    assert!(front.frame(0, 0.0, &textured, &zeros[..100]).is_err());
    // One valid pixel: a frame, but too little depth to start a map.
    let mut one = zeros.clone();
    one[1000] = 1.5;
    let f = front.frame(0, 0.0, &textured, &one).unwrap();
    let (mut tracker, _mapping) = slam_vio::pipeline(TrackerConfig::default(), Default::default());
    assert_eq!(tracker.track(f).state, TrackingState::NotInitialized);
}

#[test]
fn depth_noise_weighs_the_disparity_and_bad_values_are_errors() {
    use slam_optim::camera::{Information, Measurement};
    let cam = slam_sim::camera::tum_rgbd();
    let front = RgbdFrontEnd::new(cam.camera, cam.resolution, 40.0, &Default::default()).unwrap();
    for bad in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(front.clone().with_depth_noise(Some(bad)).is_err(), "{bad}");
    }
    let textured = GrayImage::from_fn(640, 480, |x, y| {
        image::Luma([((x / 9 + y / 7) % 2 * 150 + (x * 7 + y * 13) % 50) as u8])
    });
    let depth = vec![2.0f32; 640 * 480];
    let frame = front.frame(0, 0.0, &textured, &depth).unwrap();
    assert!(!frame.is_empty());
    // The Kinect's σ_z = 1.5e-3 z² is a disparity σ of bf · 1.5e-3 = 0.06 px at any depth.
    let sigma = 40.0 * slam_vio::KINECT_DEPTH_NOISE;
    for i in 0..frame.len() {
        let (m, information) = frame.measurement(i);
        assert!(matches!(m, Measurement::Stereo(_)));
        let s = f64::from(frame.scale_factors[frame.keypoints[i].octave as usize]);
        assert_eq!(
            information,
            Information::Depth {
                pixel: 1.0 / (s * s),
                disparity: 1.0 / (sigma * sigma)
            }
        );
    }
    // Without a noise model the right column is weighed as the keypoint (ORB-SLAM2).
    let orb_slam2 = front.with_depth_noise(None).unwrap();
    let frame = orb_slam2.frame(0, 0.0, &textured, &depth).unwrap();
    assert!(matches!(frame.measurement(0).1, Information::Isotropic(_)));
}
