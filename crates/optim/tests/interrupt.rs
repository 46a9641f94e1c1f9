//! The stop flag of `Solver::solve_with_stop`: local mapping aborts its bundle adjustment when
//! tracking needs a keyframe.

use nalgebra::Vector2;
use slam_optim::{FactorGraph, Key, NumericFactor, Solver, SolverOptions, Termination};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

/// The fit of `y = a·exp(b·x)` to exact data from a poor start. Each residual evaluation is
/// counted in `evaluations` and takes `pause` (a stand-in for a large problem).
fn curve_fit(evaluations: &Arc<AtomicUsize>, pause: Duration) -> (FactorGraph, Key<Vector2<f64>>) {
    let mut graph = FactorGraph::new();
    let p = graph.add_variable(Vector2::new(1.0, 0.0));
    for i in 0..20 {
        let x = i as f64 * 0.25;
        let y = 2.5 * (-0.7 * x).exp();
        let evaluations = Arc::clone(evaluations);
        let factor = NumericFactor::new(vec![p.id()], 1, move |vars, r| {
            evaluations.fetch_add(1, Ordering::Relaxed);
            std::thread::sleep(pause);
            let q = vars.get::<Vector2<f64>>(0)?;
            r[0] = q.x * (q.y * x).exp() - y;
            Ok(())
        });
        graph.add_factor(factor).unwrap();
    }
    (graph, p)
}

/// Heavy initial damping and no tolerance on the step: dozens of short steps before the fit
/// converges.
fn damped() -> Solver {
    Solver::new(SolverOptions {
        initial_lambda: 1e8,
        parameter_tolerance: 0.0,
        parallel: false,
        ..SolverOptions::default()
    })
}

#[test]
fn a_raised_flag_runs_no_iteration_and_keeps_the_initial_values() {
    let (mut graph, p) = curve_fit(&Arc::default(), Duration::ZERO);
    let summary = damped()
        .solve_with_stop(&mut graph, &AtomicBool::new(true))
        .unwrap();
    assert_eq!(summary.termination, Termination::Interrupted);
    assert!(summary.iterations.is_empty());
    assert_eq!(summary.final_cost, summary.initial_cost);
    assert_eq!(*graph.value(p).unwrap(), Vector2::new(1.0, 0.0));
}

#[test]
fn a_never_raised_flag_solves_like_solve() {
    let (mut a, pa) = curve_fit(&Arc::default(), Duration::ZERO);
    let (mut b, pb) = curve_fit(&Arc::default(), Duration::ZERO);
    let x = damped().solve(&mut a).unwrap();
    let y = damped()
        .solve_with_stop(&mut b, &AtomicBool::new(false))
        .unwrap();
    assert_eq!(x.termination, y.termination);
    assert_eq!(x.iterations.len(), y.iterations.len());
    assert_eq!(x.final_cost, y.final_cost);
    assert_eq!(a.value(pa), b.value(pb));
}

#[test]
fn a_flag_raised_from_another_thread_stops_a_long_solve_with_its_best_values() {
    let uninterrupted = {
        let (mut graph, _) = curve_fit(&Arc::default(), Duration::ZERO);
        damped().solve(&mut graph).unwrap()
    };
    assert!(uninterrupted.iterations.len() >= 20, "{uninterrupted}");

    // 0.2 ms per residual, 120 residuals an iteration (the numeric Jacobian takes 4 each): the
    // whole solve would take over half a second. The other thread raises the flag once the
    // solve is a few iterations in.
    let evaluations = Arc::new(AtomicUsize::new(0));
    let (mut graph, p) = curve_fit(&evaluations, Duration::from_micros(200));
    let stop = AtomicBool::new(false);
    let summary = std::thread::scope(|scope| {
        scope.spawn(|| {
            while evaluations.load(Ordering::Relaxed) < 400 {
                std::thread::sleep(Duration::from_micros(200));
            }
            stop.store(true, Ordering::Relaxed);
        });
        damped().solve_with_stop(&mut graph, &stop).unwrap()
    });
    assert_eq!(summary.termination, Termination::Interrupted);
    let n = summary.iterations.len();
    assert!(n > 0 && n < uninterrupted.iterations.len(), "{summary}");
    // The same steps as the uninterrupted solve up to the stop, ending at the last accepted one.
    for (x, y) in summary.iterations.iter().zip(&uninterrupted.iterations) {
        assert_eq!((x.cost, x.accepted), (y.cost, y.accepted));
    }
    let best = summary
        .iterations
        .iter()
        .map(|i| i.cost)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(summary.final_cost, best);
    assert!(summary.final_cost < summary.initial_cost);
    assert_ne!(*graph.value(p).unwrap(), Vector2::new(1.0, 0.0));
    assert_eq!(graph.cost().unwrap(), summary.final_cost);
}
