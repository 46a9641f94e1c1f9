//! End-to-end properties of the solver on problems with known answers.

use approx::assert_relative_eq;
use nalgebra::{Vector2, Vector3, Vector6};
use slam_optim::covariance::marginal_covariances;
use slam_optim::factors::{Between, Prior};
use slam_optim::g2o::PoseGraph;
use slam_optim::lie::{LieGroup, Se3};
use slam_optim::synthetic::GridPoseGraph;
use slam_optim::{
    Algorithm, Error, EvalError, EvalResult, FactorGraph, JacobianOut, LinearSolver, NumericFactor,
    RobustKernel, Solver, SolverOptions, SqrtInformation, Termination, Vars,
};

/// A well-constrained grid: every lattice neighbour linked.
fn small_grid(seed: u64) -> (PoseGraph<Se3, 6>, Vec<Se3>) {
    GridPoseGraph {
        size: [5, 5, 4],
        loop_probability: 1.0,
        rotation_sigma: 0.005,
        translation_sigma: 0.02,
        seed,
    }
    .generate()
}

/// The cost of the pose graph at the ground truth.
fn cost_at(graph: &PoseGraph<Se3, 6>, t_wb: &[Se3]) -> f64 {
    let at_truth = PoseGraph {
        vertices: t_wb.iter().copied().enumerate().collect(),
        ..graph.clone()
    };
    at_truth.build().unwrap().0.cost().unwrap()
}

fn solve(
    graph: &PoseGraph<Se3, 6>,
    options: SolverOptions,
) -> (Vec<Se3>, slam_optim::SolverSummary) {
    let (mut fg, keys) = graph.build().unwrap();
    let summary = Solver::new(options).solve(&mut fg).unwrap();
    let t_wb = keys.iter().map(|(_, k)| *fg.value(*k).unwrap()).collect();
    (t_wb, summary)
}

fn rmse(a: &[Se3], b: &[Se3]) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x.translation - y.translation).norm_squared())
        .sum();
    (s / a.len() as f64).sqrt()
}

#[test]
fn pose_graph_converges_to_ground_truth() {
    let (graph, truth_t_wb) = small_grid(3);
    let initial_t_wb: Vec<Se3> = graph.vertices.iter().map(|(_, t_wb)| *t_wb).collect();
    let (t_wb, summary) = solve(&graph, SolverOptions::default());
    // The maximum-likelihood estimate is at least as likely as the truth...
    assert!(summary.final_cost <= cost_at(&graph, &truth_t_wb));
    // ...its χ² (twice the cost) is near the degrees of freedom...
    let dof = ((graph.edges.len() - truth_t_wb.len() + 1) * 6) as f64;
    assert!(
        (0.7 * dof..1.3 * dof).contains(&(2.0 * summary.final_cost)),
        "{} vs {dof}",
        summary.final_cost
    );
    // ...and it is much closer to the truth than the odometry guess.
    let (before, after) = (rmse(&initial_t_wb, &truth_t_wb), rmse(&t_wb, &truth_t_wb));
    assert!(after < 0.2 * before && after < 0.06, "{before} -> {after}");
    assert_eq!(summary.termination, Termination::FunctionTolerance);
}

#[test]
fn the_last_step_reuses_the_factorisation_without_losing_the_minimum() {
    // Noisy enough odometry to take a few iterations, like sphere2500.
    let (graph, _) = GridPoseGraph {
        size: [8, 8, 4],
        loop_probability: 0.3,
        rotation_sigma: 0.05,
        translation_sigma: 0.1,
        seed: 2,
    }
    .generate();
    let options = SolverOptions::pose_graph();
    let tolerance = options.function_tolerance;
    let (_, summary) = solve(&graph, options);
    // The minimum to many more digits.
    let tight = SolverOptions {
        function_tolerance: 1e-15,
        gradient_tolerance: 0.0,
        parameter_tolerance: 0.0,
        ..SolverOptions::pose_graph()
    };
    let (_, best) = solve(&graph, tight);
    assert_eq!(summary.termination, Termination::FunctionTolerance);
    let last = summary.iterations.last().unwrap();
    assert!(last.accepted && !last.factorized, "{summary}");
    assert!(
        summary
            .iterations
            .iter()
            .rev()
            .skip(1)
            .all(|i| i.factorized)
    );
    // ...and it stops within the function tolerance of the minimum.
    assert!(summary.final_cost >= best.final_cost * (1.0 - 1e-12));
    assert!(
        summary.final_cost <= best.final_cost * (1.0 + tolerance),
        "{summary} vs {best}"
    );
}

#[test]
fn dense_and_sparse_agree_and_threads_do_not_change_the_result() {
    let (graph, _) = small_grid(5);
    let dense = SolverOptions {
        linear_solver: LinearSolver::Dense,
        ..SolverOptions::default()
    };
    let sparse = SolverOptions {
        linear_solver: LinearSolver::Sparse,
        ..SolverOptions::default()
    };
    let (a, sa) = solve(&graph, dense);
    let (b, sb) = solve(&graph, sparse.clone());
    assert_relative_eq!(sa.final_cost, sb.final_cost, max_relative = 1e-9);
    for (x, y) in a.iter().zip(&b) {
        assert!(x.minus(y).amax() < 1e-7);
    }
    let serial = SolverOptions {
        parallel: false,
        ..sparse
    };
    let (c, sc) = solve(&graph, serial);
    assert_eq!(sb.final_cost.to_bits(), sc.final_cost.to_bits());
    assert_eq!(b, c);
}

#[test]
fn gauss_newton_reaches_the_same_minimum() {
    let (graph, _) = small_grid(7);
    let (_, lm) = solve(&graph, SolverOptions::default());
    let (_, gn) = solve(
        &graph,
        SolverOptions {
            algorithm: Algorithm::GaussNewton,
            ..SolverOptions::default()
        },
    );
    assert_relative_eq!(lm.final_cost, gn.final_cost, max_relative = 1e-5);
}

#[test]
fn robust_kernels_suppress_wrong_loop_closures() {
    let (mut graph, truth_t_wb) = small_grid(11);
    // Corrupt a tenth of the loop closures with gross errors.
    let n_odometry = truth_t_wb.len() - 1;
    let loops: Vec<usize> = (n_odometry..graph.edges.len()).step_by(10).collect();
    for &k in &loops {
        let e = &mut graph.edges[k];
        e.measured = e
            .measured
            .plus(&Vector6::new(0.8, -0.5, 1.0, 2.0, -3.0, 1.5));
    }
    let build = |kernel: Option<RobustKernel>| {
        let (mut fg, keys) = PoseGraph {
            edges: Vec::new(),
            ..graph.clone()
        }
        .build()
        .unwrap();
        for e in &graph.edges {
            let f = Between::new(
                keys[e.from].1,
                keys[e.to].1,
                &e.measured,
                SqrtInformation::from_information(&e.information, "e").unwrap(),
            );
            match kernel {
                Some(k) => fg.add_robust_factor(f, k).unwrap(),
                None => fg.add_factor(f).unwrap(),
            };
        }
        Solver::default().solve(&mut fg).unwrap();
        let t_wb: Vec<Se3> = keys.iter().map(|(_, k)| *fg.value(*k).unwrap()).collect();
        rmse(&t_wb, &truth_t_wb)
    };
    let plain = build(None);
    for kernel in [RobustKernel::Huber(1.0), RobustKernel::Cauchy(1.0)] {
        let robust = build(Some(kernel));
        assert!(robust < 0.1 * plain, "{kernel:?}: {robust} vs {plain}");
        assert!(robust < 0.1, "{kernel:?}: {robust}");
    }
}

#[test]
fn singular_systems_raise_damping_instead_of_failing() {
    // Gauge freedom: no variable fixed, so JᵀJ is singular; LM must still converge.
    let mut fg = FactorGraph::new();
    let a = fg.add_variable(Se3::identity());
    let b = fg.add_variable(Se3::exp(&Vector6::new(0.1, 0.2, 0.3, 1.0, 2.0, 3.0)));
    let z = Se3::exp(&Vector6::new(0.0, 0.0, 0.5, 1.0, 0.0, 0.0));
    fg.add_factor(Between::new(a, b, &z, SqrtInformation::identity()))
        .unwrap();
    // An unconstrained variable: the damped system stays positive definite.
    let _lonely = fg.add_variable(Vector3::new(1.0, 2.0, 3.0));
    for linear_solver in [LinearSolver::Dense, LinearSolver::Sparse] {
        let mut problem = FactorGraph::new();
        let a = problem.add_variable(Se3::identity());
        let b = problem.add_variable(*fg.value(b).unwrap());
        let _lonely = problem.add_variable(Vector3::new(1.0, 2.0, 3.0));
        problem
            .add_factor(Between::new(a, b, &z, SqrtInformation::identity()))
            .unwrap();
        let options = SolverOptions {
            linear_solver,
            initial_lambda: 0.0,
            ..SolverOptions::default()
        };
        let summary = Solver::new(options).solve(&mut problem).unwrap();
        assert!(summary.final_cost < 1e-12, "{linear_solver:?}");
        // The undamped first attempt fails to factorise and is retried with damping.
        assert!(!summary.iterations[0].accepted, "{linear_solver:?}");
    }
}

#[test]
fn marginal_covariance_of_a_gaussian_chain() {
    // x0 ~ N(0, 0.5²) by a prior, x1 = x0 + d with noise 0.3: var(x1) = 0.25 + 0.09.
    let mut fg = FactorGraph::new();
    let x0 = fg.add_variable(Vector2::new(0.3, -0.2));
    let x1 = fg.add_variable(Vector2::new(2.0, 1.0));
    fg.add_factor(Prior::new(
        x0,
        &Vector2::zeros(),
        SqrtInformation::from_sigmas(&Vector2::repeat(0.5), "prior").unwrap(),
    ))
    .unwrap();
    fg.add_factor(Between::new(
        x0,
        x1,
        &Vector2::new(1.0, 1.0),
        SqrtInformation::from_sigmas(&Vector2::repeat(0.3), "odo").unwrap(),
    ))
    .unwrap();
    Solver::default().solve(&mut fg).unwrap();
    assert_relative_eq!(
        *fg.value(x1).unwrap(),
        Vector2::new(1.0, 1.0),
        epsilon = 1e-7
    );
    let cov = marginal_covariances(&fg, &[x0.id(), x1.id()]).unwrap();
    assert_relative_eq!(cov[0][(0, 0)], 0.25, epsilon = 1e-12);
    assert_relative_eq!(cov[1][(1, 1)], 0.34, epsilon = 1e-12);
    assert_relative_eq!(cov[1][(0, 1)], 0.0, epsilon = 1e-12);
    // Without the prior nothing anchors the chain.
    let mut loose = FactorGraph::new();
    let a = loose.add_variable(Vector2::new(0.0, 0.0));
    let b = loose.add_variable(Vector2::new(1.0, 0.0));
    loose
        .add_factor(Between::new(
            a,
            b,
            &Vector2::new(1.0, 0.0),
            SqrtInformation::identity(),
        ))
        .unwrap();
    assert!(matches!(
        marginal_covariances(&loose, &[b.id()]),
        Err(Error::Singular)
    ));
}

#[test]
fn numeric_factors_fit_a_curve() {
    // y = a·exp(b·x) through exact data, from a poor start.
    let (a, b) = (2.5, -0.7);
    let xs: Vec<f64> = (0..20).map(|i| i as f64 * 0.25).collect();
    let mut fg = FactorGraph::new();
    let p = fg.add_variable(Vector2::new(1.0, 0.0));
    for x in xs {
        let y = a * (b * x).exp();
        fg.add_factor(NumericFactor::new(vec![p.id()], 1, move |vars, r| {
            let q = vars.get::<Vector2<f64>>(0)?;
            r[0] = q.x * (q.y * x).exp() - y;
            Ok(())
        }))
        .unwrap();
    }
    Solver::default().solve(&mut fg).unwrap();
    assert_relative_eq!(*fg.value(p).unwrap(), Vector2::new(a, b), epsilon = 1e-7);
}

#[test]
fn bad_input_is_reported() {
    let mut fg = FactorGraph::new();
    let a = fg.add_variable(Vector2::new(f64::NAN, 0.0));
    fg.add_factor(Prior::new(
        a,
        &Vector2::zeros(),
        SqrtInformation::identity(),
    ))
    .unwrap();
    assert!(matches!(
        Solver::default().solve(&mut fg),
        Err(Error::NonFinite { .. })
    ));

    // A factor on a variable that does not exist in this graph.
    let mut g = FactorGraph::new();
    let err = g.add_factor(NumericFactor::new(
        vec![slam_optim::VariableId(5)],
        1,
        |_, r| {
            r[0] = 0.0;
            Ok(())
        },
    ));
    assert!(matches!(err, Err(Error::InvalidFactor { .. })));

    // A factor that cannot be evaluated at the start is an error, not a panic.
    let mut h = FactorGraph::new();
    let x = h.add_variable(Vector2::new(0.0, 0.0));
    h.add_factor(NumericFactor::new(vec![x.id()], 1, |_, _| {
        Err(EvalError("point behind the camera".into()))
    }))
    .unwrap();
    assert!(matches!(
        Solver::default().solve(&mut h),
        Err(Error::Evaluation { factor: 0, .. })
    ));

    // Empty problem.
    let mut empty = FactorGraph::new();
    let s = Solver::default().solve(&mut empty).unwrap();
    assert_eq!(s.termination, Termination::NothingToDo);
}

/// `r = x − 10` with a Jacobian that is NaN beyond `x = 8`: steps into that region have a cost
/// but no usable linearisation, and must be rejected rather than end the solve.
struct NanJacobianBeyond8([slam_optim::VariableId; 1]);

impl slam_optim::Factor for NanJacobianBeyond8 {
    fn keys(&self) -> &[slam_optim::VariableId] {
        &self.0
    }
    fn residual_dim(&self) -> usize {
        1
    }
    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult {
        let x = vars.get::<nalgebra::Vector1<f64>>(0)?.x;
        out[0] = x - 10.0;
        if let Some(mut j) = jacobian {
            j[(0, 0)] = if x > 8.0 { f64::NAN } else { 1.0 };
        }
        Ok(())
    }
}

#[test]
fn steps_without_a_finite_jacobian_are_rejected() {
    let mut fg = FactorGraph::new();
    let x = fg.add_variable(nalgebra::Vector1::new(0.0));
    fg.add_factor(NanJacobianBeyond8([x.id()])).unwrap();
    let summary = Solver::default().solve(&mut fg).unwrap();
    let x = fg.value(x).unwrap().x;
    assert!(x <= 8.0 && x > 7.0, "{x} {summary:?}");
    assert!(summary.iterations.iter().any(|i| !i.accepted));
}
