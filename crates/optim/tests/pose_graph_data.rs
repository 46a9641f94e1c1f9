//! The standard pose-graph benchmarks against GTSAM's LevenbergMarquardtOptimizer on the same
//! files (fixture made by `tools/fixtures/optim/gtsam_pose_graph.py`).

use slam_optim::g2o::{G2o, read_g2o};
use slam_optim::{Solver, SolverOptions, SolverSummary};
use std::path::PathBuf;

const GTSAM: &str = include_str!("../../../tools/fixtures/optim/gtsam_pose_graph.json");

fn data_dir() -> PathBuf {
    PathBuf::from(std::env::var("SLAM_DATA_DIR").expect("SLAM_DATA_DIR is set")).join("posegraph")
}

fn solve(name: &str) -> SolverSummary {
    let solver = Solver::new(SolverOptions::pose_graph());
    match read_g2o(data_dir().join(format!("{name}.g2o"))).unwrap() {
        G2o::Se2(g) => solver.solve(&mut g.build().unwrap().0).unwrap(),
        G2o::Se3(g) => solver.solve(&mut g.build().unwrap().0).unwrap(),
    }
}

fn check(name: &str) {
    let reference: serde_json::Value = serde_json::from_str(GTSAM).unwrap();
    let gtsam = &reference[name]["default"];
    let ours = solve(name);
    let gtsam_initial = gtsam["initial_cost"].as_f64().unwrap();
    let gtsam_final = gtsam["final_cost"].as_f64().unwrap();
    // Same objective: the initial costs agree to rounding.
    assert!(
        (ours.initial_cost - gtsam_initial).abs() <= 1e-9 * gtsam_initial,
        "{name}: initial {} vs GTSAM {gtsam_initial}",
        ours.initial_cost
    );
    // At least as good a minimum.
    assert!(
        ours.final_cost <= gtsam_final * (1.0 + 1e-6),
        "{name}: final {} vs GTSAM {gtsam_final}",
        ours.final_cost
    );
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn sphere2500() {
    check("sphere2500");
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn parking_garage() {
    check("parking-garage");
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn small_grid_3d() {
    check("smallGrid3D");
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn intel() {
    check("intel");
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn csail() {
    check("CSAIL");
}
