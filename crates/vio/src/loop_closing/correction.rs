//! Loop correction (ORB-SLAM2's `CorrectLoop` and `Optimizer::OptimizeEssentialGraph`, SE3 for
//! a stereo / RGB-D map): the new keyframe and its covisible neighbours jump to where the
//! alignment puts them, with their points; the loop's points are fused into them (the places
//! mapped twice become one); then the essential graph (spanning tree, strong covisibility, the
//! loop edges) spreads the correction along the drifted part of the trajectory, and every point
//! follows the keyframe it hangs on. The whole correction is one write of the map.

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::Vector3;
use slam_optim::factors::Between;
use slam_optim::lie::{LieGroup, Se3};
use slam_optim::noise::SqrtInformation;
use slam_optim::variable::Key;
use slam_optim::{FactorGraph, Solver, SolverOptions};

use super::LoopClosingConfig;
use super::alignment::Alignment;
use crate::local_mapping::fusion::{distinct_points_of, fuse_batch};
use crate::map::{KeyFrameId, Map, MapId, MapPointId};

/// What one correction did.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopCorrection {
    /// The new keyframe.
    pub keyframe: KeyFrameId,
    /// The new keyframe's timestamp, seconds.
    pub stamp: f64,
    /// The old keyframe it closed the loop with.
    pub loop_keyframe: KeyFrameId,
    /// How far the new keyframe moved, metres.
    pub translation: f64,
    /// Points fused (replaced or given an observation) by the loop.
    pub fused: usize,
    /// Edges of the essential graph.
    pub edges: usize,
    /// For a merge, the map set aside the keyframe's map was merged into (and which is now
    /// the active map); `None` for a loop within a map.
    pub merged_into: Option<MapId>,
}

/// Corrects the loop from keyframe `kf` to `alignment.keyframe` in `map`.
pub(super) fn correct(
    map: &mut Map,
    kf: KeyFrameId,
    alignment: &Alignment,
    config: &LoopClosingConfig,
) -> Option<LoopCorrection> {
    let original: BTreeMap<KeyFrameId, Se3> =
        map.keyframes().map(|k| (k.id(), *k.t_cw())).collect();
    let t_cw_old = *original.get(&kf)?;
    let connected = map.covisibility().neighbourhood(kf);
    let neighbours_before: BTreeMap<KeyFrameId, BTreeSet<KeyFrameId>> = connected
        .iter()
        .map(|&k| (k, map.covisibility().neighbours(k).map(|n| n.0).collect()))
        .collect();
    // The connected keyframes keep their poses relative to `kf`; their points keep theirs
    // relative to the first connected keyframe that sees them.
    let t_wc_old = t_cw_old.inverse();
    let mut anchor: BTreeMap<MapPointId, KeyFrameId> = BTreeMap::new();
    for &k in &connected {
        let t_iw = original[&k].compose(&t_wc_old).compose(&alignment.t_cw);
        let points: Vec<MapPointId> = map
            .keyframe(k)?
            .map_points()
            .iter()
            .flatten()
            .copied()
            .collect();
        for mp in points {
            if anchor.contains_key(&mp) {
                continue;
            }
            anchor.insert(mp, k);
            if let Some(p) = map.point(mp) {
                let moved = t_iw.inverse_act(&original[&k].act(p.position()));
                map.set_point_position(mp, moved);
            }
        }
        map.set_keyframe_pose(k, t_iw);
    }
    let fused = fuse_loop(map, kf, alignment, &connected, config);
    // The links the fusion made between the two sides are the loop's edges.
    let mut loop_links = BTreeSet::new();
    for (&k, before) in &neighbours_before {
        for (n, _) in map.covisibility().neighbours(k) {
            if !before.contains(&n) && !connected.contains(&n) {
                loop_links.insert((k.min(n), k.max(n)));
            }
        }
    }
    map.add_loop_edge(kf, alignment.keyframe);
    loop_links.insert((kf.min(alignment.keyframe), kf.max(alignment.keyframe)));
    let initial: BTreeMap<KeyFrameId, Se3> = map.keyframes().map(|k| (k.id(), *k.t_cw())).collect();
    let edges = essential_edges(map, config.essential_min_weight, &loop_links);
    let optimised =
        optimise_essential_graph(&initial, &original, &edges, &loop_links, alignment.keyframe)?;
    for (&k, t_cw) in &optimised {
        map.set_keyframe_pose(k, *t_cw);
    }
    move_points(map, &anchor, &initial, &optimised);
    map.mark_corrected();
    let origin = Vector3::zeros();
    let translation =
        (optimised.get(&kf)?.inverse_act(&origin) - t_cw_old.inverse_act(&origin)).norm();
    Some(LoopCorrection {
        keyframe: kf,
        stamp: map.keyframe(kf)?.stamp(),
        loop_keyframe: alignment.keyframe,
        translation,
        fused,
        edges: edges.len(),
        merged_into: None,
    })
}

/// Fuses the loop's points into `kf` (its matches: the loop point replaces the keypoint's)
/// and into the other connected keyframes (by projection); how many were fused.
fn fuse_loop(
    map: &mut Map,
    kf: KeyFrameId,
    alignment: &Alignment,
    connected: &BTreeSet<KeyFrameId>,
    config: &LoopClosingConfig,
) -> usize {
    let mut fused = 0;
    for &(index, loop_point) in &alignment.matches {
        if map.point(loop_point).is_none() {
            continue;
        }
        let done = match map.keyframe(kf).and_then(|k| k.map_point(index)) {
            Some(current) if current == loop_point => false,
            Some(current) => map.replace_point(current, loop_point),
            None => map.add_observation(loop_point, kf, index),
        };
        fused += usize::from(done);
    }
    let mut neighbourhood = vec![alignment.keyframe];
    neighbourhood.extend(
        map.covisibility()
            .best_covisible(alignment.keyframe, config.neighbourhood),
    );
    let outside = neighbourhood.into_iter().filter(|k| !connected.contains(k));
    let loop_points = distinct_points_of(map, outside);
    for &k in connected {
        fused += fuse_batch(map, k, &loop_points);
    }
    fused
}

/// The essential graph's edges, each pair once (lower id first): every keyframe to its
/// spanning-tree parent, the pairs sharing at least `min_weight` points, the loop edges of
/// the map and `loop_links`.
fn essential_edges(
    map: &Map,
    min_weight: usize,
    loop_links: &BTreeSet<(KeyFrameId, KeyFrameId)>,
) -> BTreeSet<(KeyFrameId, KeyFrameId)> {
    let graph = map.covisibility();
    let mut edges: BTreeSet<(KeyFrameId, KeyFrameId)> = map.loop_edges().collect();
    edges.extend(loop_links.iter().copied());
    for k in map.keyframes() {
        let id = k.id();
        if let Some(parent) = graph.parent(id) {
            edges.insert((id.min(parent), id.max(parent)));
        }
        for (n, weight) in graph.neighbours(id) {
            if weight >= min_weight && n < id {
                edges.insert((n, id));
            }
        }
    }
    edges.retain(|(a, b)| map.keyframe(*a).is_some() && map.keyframe(*b).is_some());
    edges
}

/// The essential graph (ORB-SLAM2's `OptimizeEssentialGraph` in SE3) over the keyframe poses
/// `T_cw` from `initial`: each edge measures the relative pose of its keyframes before the
/// correction (`original`), an edge of `loop_links` the corrected one (`initial`); `fixed`
/// held, unit information on every edge, 20 Levenberg-Marquardt iterations. The optimised
/// `T_cw` of every keyframe; `None` if an edge names a keyframe without a pose or the solver
/// fails.
pub fn optimise_essential_graph(
    initial: &BTreeMap<KeyFrameId, Se3>,
    original: &BTreeMap<KeyFrameId, Se3>,
    edges: &BTreeSet<(KeyFrameId, KeyFrameId)>,
    loop_links: &BTreeSet<(KeyFrameId, KeyFrameId)>,
    fixed: KeyFrameId,
) -> Option<BTreeMap<KeyFrameId, Se3>> {
    let mut graph = FactorGraph::new();
    let keys: BTreeMap<KeyFrameId, Key<Se3>> = initial
        .iter()
        .map(|(&k, t_cw)| (k, graph.add_variable(t_cw.inverse())))
        .collect();
    graph.fix(*keys.get(&fixed)?);
    for &(a, b) in edges {
        let poses = if loop_links.contains(&(a, b)) {
            initial
        } else {
            original
        };
        let t_ab = poses[&a].compose(&poses[&b].inverse());
        let factor = Between::new(keys[&a], keys[&b], &t_ab, SqrtInformation::identity());
        graph.add_factor(factor).ok()?;
    }
    let solver = Solver::new(SolverOptions {
        max_iterations: 20,
        ..SolverOptions::default()
    });
    solver.solve(&mut graph).ok()?;
    keys.iter()
        .map(|(&k, key)| Some((k, graph.value(*key)?.inverse())))
        .collect()
}

/// Moves each point with the keyframe it hangs on (its anchor of the first step, else its
/// reference keyframe, else its first observer) from that keyframe's `initial` to its
/// `optimised` pose.
fn move_points(
    map: &mut Map,
    anchor: &BTreeMap<MapPointId, KeyFrameId>,
    initial: &BTreeMap<KeyFrameId, Se3>,
    optimised: &BTreeMap<KeyFrameId, Se3>,
) {
    let moves: Vec<(MapPointId, Vector3<f64>)> = map
        .points()
        .filter_map(|p| {
            let on = anchor
                .get(&p.id())
                .copied()
                .filter(|k| p.observations().contains_key(k))
                .or_else(|| Some(p.reference()).filter(|r| initial.contains_key(r)))
                .or_else(|| p.observations().keys().next().copied())?;
            let moved = optimised[&on].inverse_act(&initial[&on].act(p.position()));
            Some((p.id(), moved))
        })
        .collect();
    for (mp, position) in moves {
        map.set_point_position(mp, position);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector6;

    /// Keyframes on a circle of radius 2 m looking outwards, `T_cw`.
    fn circle(n: usize) -> Vec<Se3> {
        (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                let t_wc = Se3::exp(&Vector6::new(0.0, a, 0.0, 0.0, 0.0, 0.0))
                    .compose(&Se3::exp(&Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, -2.0)));
                t_wc.inverse()
            })
            .collect()
    }

    /// The essential graph spreads a loop's correction along the drifted chain: with the last
    /// keyframe moved back onto the first's part of the map, the largest error of the chain
    /// (21 cm of odometry drift) is less than half what odometry left, and the last keyframe
    /// stays where the loop put it.
    #[test]
    fn essential_graph_spreads_the_correction() {
        let n = 24;
        let truth = circle(n);
        // Odometry that drifts: every step a little too long and turning a little too much.
        let step_error = Se3::exp(&Vector6::new(0.0, 0.004, 0.0, 0.01, 0.0, 0.0));
        let mut drifted = vec![truth[0]];
        for i in 1..n {
            let t_prev_i = truth[i - 1].compose(&truth[i].inverse());
            let t_iw = t_prev_i
                .compose(&step_error)
                .inverse()
                .compose(&drifted[i - 1]);
            drifted.push(t_iw);
        }
        let id = |i: usize| KeyFrameId(i as u64);
        let original: BTreeMap<KeyFrameId, Se3> = drifted
            .iter()
            .enumerate()
            .map(|(i, p)| (id(i), *p))
            .collect();
        let mut initial = original.clone();
        initial.insert(id(n - 1), truth[n - 1]);
        let mut edges: BTreeSet<(KeyFrameId, KeyFrameId)> =
            (1..n).map(|i| (id(i - 1), id(i))).collect();
        let loop_links = BTreeSet::from([(id(0), id(n - 1))]);
        edges.extend(loop_links.iter().copied());
        let optimised = optimise_essential_graph(&initial, &original, &edges, &loop_links, id(0))
            .expect("solves");
        let error = |poses: &BTreeMap<KeyFrameId, Se3>, i: usize| {
            let origin = Vector3::zeros();
            (poses[&id(i)].inverse_act(&origin) - truth[i].inverse_act(&origin)).norm()
        };
        let worst =
            |poses: &BTreeMap<KeyFrameId, Se3>| (0..n).map(|i| error(poses, i)).fold(0.0, f64::max);
        eprintln!(
            "largest error: odometry {:.3} m, optimised {:.3} m",
            worst(&original),
            worst(&optimised)
        );
        assert!(worst(&original) > 0.1);
        assert!(worst(&optimised) < worst(&original) / 2.0);
        assert!(error(&optimised, n - 1) < 0.02);
        assert!(error(&optimised, 0) < 1e-9, "the loop keyframe is held");
    }
}
