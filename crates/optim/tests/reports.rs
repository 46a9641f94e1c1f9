//! The solve reports of `slam_optim::reports`: they describe the solve that ran, and serialize
//! to the keys the examples print.

use slam_optim::SolverOptions;
use slam_optim::g2o::G2o;
use slam_optim::pose_graph::Initialisation;
use slam_optim::reports::{solve_bal, solve_pose_graph};
use slam_optim::synthetic::{BundleScene, GridPoseGraph};

#[test]
fn bal_report_counts_the_problem_and_the_solution_lowers_the_cost() {
    let scene = BundleScene {
        cameras: 6,
        points: 300,
        ..BundleScene::default()
    };
    let problem = scene.generate().to_bal();
    let (report, solution) =
        solve_bal("scene".into(), &problem, &SolverOptions::default()).expect("solves");
    assert_eq!(report.cameras, problem.cameras.len());
    assert_eq!(report.points, problem.points.len());
    assert_eq!(report.observations, problem.observations.len());
    assert!(report.summary.final_cost < 0.1 * report.summary.initial_cost);
    // the solution carries the solved values: solving it again starts at the final cost
    let (again, _) =
        solve_bal("again".into(), &solution, &SolverOptions::default()).expect("solves");
    approx::assert_relative_eq!(
        again.summary.initial_cost,
        report.summary.final_cost,
        max_relative = 1e-9
    );
    let json = serde_json::to_value(&report).expect("serializes");
    for key in [
        "cameras",
        "points",
        "observations",
        "initial_cost",
        "final_cost",
        "iterations",
        "accepted_steps",
        "termination",
        "solve_seconds",
    ] {
        assert!(json.get(key).is_some(), "{key} missing from {json}");
    }
    assert_eq!(
        json["termination"],
        format!("{:?}", report.summary.termination)
    );
    assert!(
        report
            .to_string()
            .starts_with("scene: 6 cameras, 300 points, ")
    );
}

#[test]
fn pose_graph_report_repeats_the_same_solve_and_measures_the_truth() {
    let grid = GridPoseGraph {
        size: [4, 4, 4],
        ..GridPoseGraph::default()
    };
    let (graph, truth) = grid.generate();
    let input = G2o::Se3(graph.clone());
    let options = SolverOptions::pose_graph();
    let (once, solved_once) =
        solve_pose_graph("grid".into(), &input, Initialisation::Odometry, &options, 1)
            .expect("solves");
    let (thrice, solved_thrice) =
        solve_pose_graph("grid".into(), &input, Initialisation::Odometry, &options, 3)
            .expect("solves");
    assert_eq!(
        solved_once, solved_thrice,
        "every repetition starts from the same values"
    );
    assert_eq!(once.summary.final_cost, thrice.summary.final_cost);
    assert_eq!(
        (once.vertices, once.edges),
        (input.num_vertices(), input.num_edges())
    );
    let G2o::Se3(solved) = &solved_once else {
        unreachable!("an SE3 graph solves to an SE3 graph")
    };
    // the optimum is far closer to the truth than the drifting odometry it started from
    assert!(solved.translation_rmse(&truth) < 0.5 * graph.translation_rmse(&truth));
    let json = serde_json::to_value(&once).expect("serializes");
    assert!(
        json.get("translation_rmse").is_none(),
        "absent while unknown"
    );
    let mut measured = once.clone();
    measured.translation_rmse = Some(solved.translation_rmse(&truth));
    let json = serde_json::to_value(&measured).expect("serializes");
    assert_eq!(json["translation_rmse"], measured.translation_rmse.unwrap());
    assert!(measured.to_string().ends_with(" m"));
}
