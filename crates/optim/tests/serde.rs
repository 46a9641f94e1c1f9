//! The `serde` forms of the Lie groups: exact JSON round trips, rotations written as named
//! quaternion components, normalised on reading, and zero or non-finite ones refused.

use nalgebra::{Vector3, Vector6};
use proptest::prelude::*;
use slam_optim::lie::{LieGroup, Se2, Se3, Sim3, So3};

fn round_trip<T: serde::Serialize + serde::de::DeserializeOwned>(value: &T) -> T {
    serde_json::from_str(&serde_json::to_string(value).expect("written")).expect("read back")
}

proptest! {
    #[test]
    fn groups_round_trip_exactly(
        w in prop::array::uniform3(-3.0f64..3.0),
        t in prop::array::uniform3(-100.0f64..100.0),
        scale in 0.01f64..100.0,
        theta in -3.0f64..3.0,
    ) {
        let t_ab = Se3::exp(&Vector6::new(w[0], w[1], w[2], t[0], t[1], t[2]));
        prop_assert_eq!(round_trip(&t_ab), t_ab);
        let s_ab = Sim3::new(t_ab.rotation, t_ab.translation, scale);
        prop_assert_eq!(round_trip(&s_ab), s_ab);
        let planar = Se2::new(t[0], t[1], theta);
        prop_assert_eq!(round_trip(&planar), planar);
    }
}

#[test]
fn rotations_are_named_quaternions_normalised_on_reading() {
    let r = So3::exp(&Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
    let json = serde_json::to_value(r).expect("written");
    let half = std::f64::consts::FRAC_1_SQRT_2;
    assert!((json["w"].as_f64().expect("w") - half).abs() < 1e-15);
    assert!((json["z"].as_f64().expect("z") - half).abs() < 1e-15);
    assert_eq!(json["x"].as_f64(), Some(0.0));
    // A hand-written, unnormalised quaternion reads as the same rotation.
    let doubled: So3 =
        serde_json::from_str(r#"{"w": 2.0, "x": 0.0, "y": 0.0, "z": 2.0}"#).expect("normalised");
    assert!((doubled.log() - r.log()).norm() < 1e-15);
    for bad in [
        r#"{"w": 0.0, "x": 0.0, "y": 0.0, "z": 0.0}"#,
        r#"{"w": 1.0, "x": 0.0, "y": 0.0}"#,
        r#"{"w": 1e309, "x": 0.0, "y": 0.0, "z": 0.0}"#,
    ] {
        assert!(serde_json::from_str::<So3>(bad).is_err(), "{bad}");
    }
}
