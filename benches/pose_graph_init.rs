//! Pose-graph initialisation (`PoseGraph::initialised`): the chordal start and the odometry
//! start of MIT, sphere2500 and parking-garage from `SLAM_DATA_DIR` when it is set, else of a
//! generated 3D grid graph of about sphere2500's size. Single-threaded.

use criterion::{Criterion, criterion_group, criterion_main};
use slam_optim::g2o::{G2o, read_g2o};
use slam_optim::pose_graph::Initialisation;
use slam_optim::synthetic::GridPoseGraph;
use std::hint::black_box;
use std::path::PathBuf;

fn graphs() -> Vec<(String, G2o)> {
    if let Ok(dir) = std::env::var("SLAM_DATA_DIR") {
        let dir = PathBuf::from(dir).join("posegraph");
        let found: Vec<_> = ["MIT", "sphere2500", "parking-garage"]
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

fn pose_graph_init(c: &mut Criterion) {
    let mut group = c.benchmark_group("pose_graph_init");
    group.sample_size(20);
    for (name, g2o) in graphs() {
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

criterion_group!(benches, pose_graph_init);
criterion_main!(benches);
