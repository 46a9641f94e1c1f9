//! Pose graphs from `SLAM_DATA_DIR` when it is set, else a generated 3D grid graph of about
//! sphere2500's size; single-threaded, like the GTSAM comparison in docs/BENCHMARKS.md.
//! `pose_graph`: the optimisation of sphere2500 and parking-garage from their given starts.
//! `pose_graph_init`: the chordal and the odometry start (`PoseGraph::initialised`) of MIT,
//! sphere2500 and parking-garage.

use criterion::{Criterion, criterion_group, criterion_main};
use slam_optim::g2o::{G2o, read_g2o};
use slam_optim::pose_graph::Initialisation;
use slam_optim::synthetic::GridPoseGraph;
use slam_optim::{Solver, SolverOptions};
use std::hint::black_box;
use std::path::PathBuf;

/// The shared graphs of `names` that exist, else the generated grid.
fn graphs(names: &[&str]) -> Vec<(String, G2o)> {
    if let Ok(dir) = std::env::var("SLAM_DATA_DIR") {
        let dir = PathBuf::from(dir).join("posegraph");
        let found: Vec<_> = names
            .iter()
            .filter_map(|name| {
                read_g2o(dir.join(format!("{name}.g2o")))
                    .ok()
                    .map(|g| (name.to_string(), g))
            })
            .collect();
        if !found.is_empty() {
            return found;
        }
    }
    vec![(
        "grid3d-2500".to_string(),
        G2o::Se3(GridPoseGraph::default().generate().0),
    )]
}

fn pose_graph(c: &mut Criterion) {
    let options = SolverOptions {
        parallel: false,
        ..SolverOptions::pose_graph()
    };
    let solver = Solver::new(options);
    let mut group = c.benchmark_group("pose_graph");
    group.sample_size(10);
    for (name, g2o) in graphs(&["sphere2500", "parking-garage"]) {
        group.bench_function(&name, |b| {
            b.iter(|| match &g2o {
                G2o::Se2(g) => {
                    let (mut fg, _) = g.build().expect("valid graph");
                    black_box(solver.solve(&mut fg).expect("solves"))
                }
                G2o::Se3(g) => {
                    let (mut fg, _) = g.build().expect("valid graph");
                    black_box(solver.solve(&mut fg).expect("solves"))
                }
            })
        });
    }
    group.finish();
}

fn pose_graph_init(c: &mut Criterion) {
    let mut group = c.benchmark_group("pose_graph_init");
    group.sample_size(20);
    for (name, g2o) in graphs(&["MIT", "sphere2500", "parking-garage"]) {
        for init in [Initialisation::Chordal, Initialisation::Odometry] {
            group.bench_function(format!("{name}/{init}"), |b| {
                b.iter(|| match &g2o {
                    G2o::Se2(g) => black_box(g.initialised(init).expect("initialises"))
                        .edges
                        .len(),
                    G2o::Se3(g) => black_box(g.initialised(init).expect("initialises"))
                        .edges
                        .len(),
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, pose_graph, pose_graph_init);
criterion_main!(benches);
