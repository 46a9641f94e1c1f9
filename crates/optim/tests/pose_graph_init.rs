//! Initialisation of pose graphs on constructed graphs with known poses: without noise the
//! chordal start is the truth, and from a bad start it reaches a lower minimum than odometry.

use nalgebra::{Matrix3, Matrix6, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slam_optim::g2o::{Edge, G2o, PoseGraph, read_g2o};
use slam_optim::lie::{LieGroup, Se2, Se3};
use slam_optim::pose_graph::{ChordalPose, Initialisation};
use slam_optim::synthetic::GridPoseGraph;
use slam_optim::{Solver, SolverOptions};
use std::path::PathBuf;

/// A graph over `truth` with exact measurements: the chain, then `loops` random pairs; the
/// vertices start at the identity.
fn exact_graph<G: LieGroup<N> + Clone, const N: usize>(
    truth: &[G],
    loops: usize,
    information: nalgebra::SMatrix<f64, N, N>,
    rng: &mut ChaCha8Rng,
) -> PoseGraph<G, N> {
    let edge = |i: usize, j: usize| Edge {
        from: i,
        to: j,
        measured: truth[i].between(&truth[j]),
        information,
    };
    let mut edges: Vec<_> = (1..truth.len()).map(|j| edge(j - 1, j)).collect();
    for _ in 0..loops {
        let i = rng.random_range(0..truth.len());
        let j = rng.random_range(0..truth.len());
        if i.abs_diff(j) > 1 {
            edges.push(edge(i, j));
        }
    }
    let mut vertices: Vec<(usize, G)> = (0..truth.len()).map(|i| (i, G::identity())).collect();
    vertices[0].1 = truth[0].clone();
    PoseGraph {
        vertices,
        edges,
        fixed: Vec::new(),
    }
}

fn random_se3(rng: &mut ChaCha8Rng) -> Se3 {
    let v = Vector6::from_fn(|k, _| {
        if k < 3 {
            rng.random_range(-1.8..1.8)
        } else {
            rng.random_range(-20.0..20.0)
        }
    });
    Se3::exp(&v)
}

fn max_error<G: LieGroup<N>, const N: usize>(graph: &PoseGraph<G, N>, truth: &[G]) -> f64 {
    graph
        .vertices
        .iter()
        .map(|(id, t_wi)| t_wi.minus(&truth[*id]).amax())
        .fold(0.0, f64::max)
}

/// The chordal start of a graph without noise, asserted to be the truth (to 1e-9).
fn chordal_start_is_exact<G: ChordalPose<N>, const N: usize>(
    graph: &PoseGraph<G, N>,
    truth: &[G],
) -> PoseGraph<G, N> {
    let start = graph.initialised(Initialisation::Chordal).unwrap();
    let error = max_error(&start, truth);
    assert!(error < 1e-9, "{error}");
    start
}

#[test]
fn chordal_recovers_exact_se3_poses() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let truth: Vec<Se3> = (0..60).map(|_| random_se3(&mut rng)).collect();
    let information = Matrix6::from_diagonal(&Vector6::new(100.0, 200.0, 300.0, 1.0, 2.0, 3.0));
    let graph = exact_graph(&truth, 80, information, &mut rng);
    let start = chordal_start_is_exact(&graph, &truth);
    assert_eq!(start.vertices[0].1, truth[0]);
}

#[test]
fn chordal_recovers_exact_se2_poses() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let truth: Vec<Se2> = (0..80)
        .map(|_| {
            Se2::new(
                rng.random_range(-30.0..30.0),
                rng.random_range(-30.0..30.0),
                rng.random_range(-3.1..3.1),
            )
        })
        .collect();
    let information = Matrix3::new(10.0, 1.0, 0.0, 1.0, 20.0, 0.5, 0.0, 0.5, 300.0);
    let graph = exact_graph(&truth, 100, information, &mut rng);
    chordal_start_is_exact(&graph, &truth);
}

#[test]
fn fixed_vertices_anchor_the_chordal_and_odometry_starts() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let truth: Vec<Se3> = (0..30).map(|_| random_se3(&mut rng)).collect();
    let mut graph = exact_graph(&truth, 20, Matrix6::identity(), &mut rng);
    // Vertex 10 fixed at its true pose, all others (vertex 0 too) start at the identity.
    graph.vertices[0].1 = Se3::identity();
    graph.vertices[10].1 = truth[10];
    graph.fixed = vec![10];
    for init in [Initialisation::Chordal, Initialisation::Odometry] {
        let start = graph.initialised(init).unwrap();
        assert_eq!(start.vertices[10].1, truth[10], "{init:?}");
        assert!(max_error(&start, &truth) < 1e-9, "{init:?}");
    }
    let given = graph.initialised(Initialisation::AsGiven).unwrap();
    assert_eq!(given, graph);
}

#[test]
fn odometry_follows_the_chain_and_unreached_vertices_keep_their_pose() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let truth: Vec<Se2> = (0..20)
        .map(|i| Se2::new(i as f64, (i as f64).sin(), 0.3 * i as f64))
        .collect();
    let mut graph = exact_graph(&truth, 0, Matrix3::identity(), &mut rng);
    // A wrong loop closure 0 -> 19: odometry must not use it.
    graph.edges.push(Edge {
        from: 0,
        to: 19,
        measured: Se2::new(5.0, 5.0, 1.0),
        information: Matrix3::identity(),
    });
    // Vertex 20 with no edges.
    graph.vertices.push((20, Se2::new(1.0, 2.0, 3.0)));
    let start = graph.initialised(Initialisation::Odometry).unwrap();
    assert!(
        max_error(
            &PoseGraph {
                vertices: start.vertices[..20].to_vec(),
                ..start.clone()
            },
            &truth
        ) < 1e-9
    );
    assert_eq!(start.vertices[20].1, Se2::new(1.0, 2.0, 3.0));
    let chordal = graph.initialised(Initialisation::Chordal).unwrap();
    assert_eq!(chordal.vertices[20].1, Se2::new(1.0, 2.0, 3.0));
}

#[test]
fn initialisations_parse_by_name() {
    for init in [
        Initialisation::AsGiven,
        Initialisation::Odometry,
        Initialisation::Chordal,
    ] {
        assert_eq!(init.name().parse::<Initialisation>().unwrap(), init);
    }
    assert!("spanning".parse::<Initialisation>().is_err());
}

fn solved_cost<G: ChordalPose<N>, const N: usize>(
    graph: &PoseGraph<G, N>,
    init: Initialisation,
) -> f64 {
    let start = graph.initialised(init).unwrap();
    let (mut factors, _) = start.build().unwrap();
    Solver::new(SolverOptions::pose_graph())
        .solve(&mut factors)
        .unwrap()
        .final_cost
}

/// 3D grids with big rotation noise (radians, metres): odometry drifts far and LM from it
/// stops in a poor minimum. Names as in `tools/fixtures/optim/hard_pose_graphs.json`.
const HARD: [(&str, usize, f64, f64, u64); 3] = [
    ("grid6-r0.3", 6, 0.3, 0.1, 3),
    ("grid8-r0.4", 8, 0.4, 0.2, 2),
    ("grid10-r0.25", 10, 0.25, 0.1, 4),
];

fn hard_graph(
    n: usize,
    rotation_sigma: f64,
    translation_sigma: f64,
    seed: u64,
) -> PoseGraph<Se3, 6> {
    GridPoseGraph {
        size: [n, n, n],
        rotation_sigma,
        translation_sigma,
        seed,
        ..GridPoseGraph::default()
    }
    .generate()
    .0
}

#[test]
fn chordal_start_beats_odometry_on_grids_with_big_rotation_noise() {
    for (name, n, r, t, seed) in HARD {
        let graph = hard_graph(n, r, t, seed);
        let odometry = solved_cost(&graph, Initialisation::Odometry);
        let chordal = solved_cost(&graph, Initialisation::Chordal);
        assert!(
            chordal < 0.6 * odometry,
            "{name}: chordal {chordal}, odometry {odometry}"
        );
    }
}

/// Writes the hard graphs for `tools/fixtures/optim/pose_graph_peers.py` into
/// `$HARD_GRAPH_DIR` (else a folder under the target dir), and checks that they read back.
#[test]
#[ignore = "writes the fixture's input files"]
fn write_hard_graphs() {
    let dir = std::env::var_os("HARD_GRAPH_DIR").map_or_else(
        || std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("hard_graphs"),
        std::path::PathBuf::from,
    );
    std::fs::create_dir_all(&dir).unwrap();
    for (name, n, r, t, seed) in HARD {
        let graph = hard_graph(n, r, t, seed);
        let path = dir.join(format!("{name}.g2o"));
        G2o::Se3(graph.clone()).write(&path).unwrap();
        match slam_optim::g2o::read_g2o(&path).unwrap() {
            G2o::Se3(read) => {
                assert_eq!(read.vertices.len(), graph.vertices.len(), "{name}");
                assert_eq!(read.edges.len(), graph.edges.len(), "{name}");
            }
            G2o::Se2(_) => panic!("{name} read back as a 2D graph"),
        }
    }
    println!("hard graphs in {}", dir.display());
}

const PEERS: &str = include_str!("../../../tools/fixtures/optim/pose_graph_peers.json");

/// The lowest final cost of GTSAM (from the file's values or from its InitializePose3) and g2o
/// on one graph of the fixture.
fn best_peer_cost(name: &str) -> f64 {
    let peers: serde_json::Value = serde_json::from_str(PEERS).unwrap();
    ["gtsam_lm", "gtsam_chordal_lm", "g2o_lm"]
        .iter()
        .filter_map(|method| peers[name][method]["final_cost"].as_f64())
        .fold(f64::INFINITY, f64::min)
}

/// Relative slack for a tie at the solver's function tolerance (1e-6 of the cost per step).
const TIE: f64 = 1e-8;

#[test]
fn hard_grids_reach_the_best_of_gtsam_and_g2o() {
    for (name, n, r, t, seed) in HARD {
        let graph = hard_graph(n, r, t, seed);
        let ours = solved_cost(&graph, Initialisation::default());
        let best = best_peer_cost(name);
        assert!(
            ours <= best * (1.0 + TIE),
            "{name}: ours {ours}, best peer {best}"
        );
    }
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn shared_graphs_reach_the_best_of_gtsam_and_g2o() {
    let dir =
        PathBuf::from(std::env::var("SLAM_DATA_DIR").expect("SLAM_DATA_DIR")).join("posegraph");
    for name in [
        "MIT",
        "intel",
        "CSAIL",
        "smallGrid3D",
        "sphere2500",
        "parking-garage",
        "tinyGrid3D",
    ] {
        let ours = match read_g2o(dir.join(format!("{name}.g2o"))).unwrap() {
            G2o::Se2(g) => solved_cost(&g, Initialisation::default()),
            G2o::Se3(g) => solved_cost(&g, Initialisation::default()),
        };
        let best = best_peer_cost(name);
        assert!(
            ours <= best * (1.0 + TIE),
            "{name}: ours {ours}, best peer {best}"
        );
    }
}
