//! The IMU in local mapping once the map's IMU is initialised (ORB-SLAM3's visual-inertial
//! local mapping): every keyframe carries a velocity and a bias, a new keyframe's predicted
//! from the one before it by the preintegrated IMU, and local BA refines the newest keyframes'
//! states with the IMU between them ([`Chain`]).

use nalgebra::Vector3;
use slam_optim::lie::{LieGroup, Se3};
use slam_preint::{NavState, Preintegrated};

use crate::inertial::{ImuInitialisation, ImuInitialiser};
use crate::map::{KeyFrameId, KeyFrameImu, Map};

/// Keyframes whose states local BA refines with the IMU (ORB-SLAM3: 10); the one before them
/// holds the chain, fixed.
pub(super) const CHAIN_LENGTH: usize = 10;

/// The body pose `T_wb` of a camera pose `T_cw`, the camera at `T_bc` in the body.
pub(super) fn t_wb(t_cw: &Se3, t_bc: &Se3) -> Se3 {
    t_cw.inverse().compose(&t_bc.inverse())
}

/// The newest keyframes with an inertial state, in time order, and the IMU between each
/// consecutive pair, preintegrated at the bias of the first of the pair.
pub(super) struct Chain {
    /// The keyframes, oldest first: the first is held fixed.
    pub keyframes: Vec<(KeyFrameId, KeyFrameImu)>,
    /// Between keyframes `k` and `k + 1`.
    pub preintegrations: Vec<Preintegrated>,
}

impl Chain {
    /// The chain of `map` (at most [`CHAIN_LENGTH`] + 1 keyframes); `None` before the IMU is
    /// initialised, with fewer than two keyframes, or where the IMU record has a gap.
    pub fn of(map: &Map, imu: &ImuInitialiser) -> Option<Self> {
        let gravity = imu.gravity_in_world(map.imu_initialisation()?);
        let states = chain_states(map);
        if states.len() < 2 {
            return None;
        }
        let preintegrations = states
            .windows(2)
            .map(|pair| imu.preintegrate(pair[0].0, pair[1].0, pair[0].2.bias, gravity))
            .collect::<Option<Vec<_>>>()?;
        Some(Self {
            keyframes: states.iter().map(|&(_, id, s)| (id, s)).collect(),
            preintegrations,
        })
    }
}

/// The time of the oldest keyframe of the chain [`Chain::of`] builds now.
pub(super) fn chain_start(map: &Map) -> Option<f64> {
    chain_states(map).first().map(|s| s.0)
}

/// The newest [`CHAIN_LENGTH`] + 1 keyframes with an inertial state, oldest first: time, id,
/// state.
fn chain_states(map: &Map) -> Vec<(f64, KeyFrameId, KeyFrameImu)> {
    let mut states: Vec<(f64, KeyFrameId, KeyFrameImu)> = map
        .keyframes()
        .filter_map(|k| Some((k.frame().stamp, k.id(), *k.imu()?)))
        .collect();
    states.sort_by(|a, b| a.0.total_cmp(&b.0));
    let skip = states.len().saturating_sub(CHAIN_LENGTH + 1);
    states.split_off(skip)
}

/// Gives the window keyframes of an accepted initialisation their estimated velocities and
/// the estimated bias.
pub(super) fn set_initial_states(map: &mut Map, init: &ImuInitialisation) {
    let velocities = &init.estimate.velocities;
    for (kf, velocity) in init.keyframes.iter().zip(velocities) {
        let state = KeyFrameImu {
            velocity: *velocity,
            bias: init.estimate.bias,
        };
        map.set_keyframe_imu(*kf, state);
    }
}

/// Gives keyframe `kf` the state the IMU predicts from the newest keyframe before it that has
/// one: its velocity carried over the preintegrated interval, the same bias. Nothing happens
/// before the initialisation or where the IMU record does not reach.
pub(super) fn predict_state(map: &mut Map, imu: &ImuInitialiser, kf: KeyFrameId) {
    let Some(gravity) = map.imu_initialisation().map(|i| imu.gravity_in_world(i)) else {
        return;
    };
    let Some(t) = map.keyframe(kf).map(|k| k.frame().stamp) else {
        return;
    };
    let previous = map
        .keyframes()
        .filter(|k| k.frame().stamp < t)
        .filter_map(|k| Some((k.frame().stamp, *k.t_cw(), *k.imu()?)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let Some((t_prev, t_cw_prev, state)) = previous else {
        return;
    };
    let Some(pim) = imu.preintegrate(t_prev, t, state.bias, gravity) else {
        return;
    };
    let start = NavState::from_pose(&t_wb(&t_cw_prev, imu.t_bc()), state.velocity);
    let velocity: Vector3<f64> = pim.predict(&start, &state.bias).velocity;
    map.set_keyframe_imu(
        kf,
        KeyFrameImu {
            velocity,
            bias: state.bias,
        },
    );
}
