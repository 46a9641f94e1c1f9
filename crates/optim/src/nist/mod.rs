//! The NIST StRD nonlinear regression suite on the solver: the 27 problems' `.dat` files, their
//! models with analytic Jacobians, and the log relative error of a fit against the certified
//! values.
//!
//! ```no_run
//! use slam_optim::nist::{self, Problem, Start};
//! let problem = Problem::read("nist/Misra1a.dat")?;
//! let run = nist::run(&problem, Start::One, &nist::solver_options())?;
//! println!("{} start {}: LRE {:.1}", run.problem, run.start.number(), run.lre);
//! # Ok::<(), slam_optim::Error>(())
//! ```

/// Calls `$f::<N>($args)` with the const `N` equal to the runtime parameter count `$n` (2 to
/// 9, the range of the suite), or evaluates `$otherwise`: the parameter vector is an
/// `SVector<f64, N>` variable, whose dimension the solver needs as a constant.
macro_rules! for_parameter_count {
    ($n:expr, $f:ident ( $($arg:expr),* ), $otherwise:expr) => {
        match $n {
            2 => $f::<2>($($arg),*),
            3 => $f::<3>($($arg),*),
            4 => $f::<4>($($arg),*),
            5 => $f::<5>($($arg),*),
            6 => $f::<6>($($arg),*),
            7 => $f::<7>($($arg),*),
            8 => $f::<8>($($arg),*),
            9 => $f::<9>($($arg),*),
            _ => $otherwise,
        }
    };
}

mod factor;
mod model;
mod problem;
mod run;
mod suite;

pub use factor::RegressionFactor;
pub use model::{MAX_PARAMETERS, Model, PROBLEMS};
pub use problem::{Observation, Parameter, Problem, Start};
pub use run::{MAX_LRE, PASS_LRE, Run, lre, run, solver_options};
pub use suite::{Outcome, Suite, run_suite};

use crate::error::{Error, Result};
use std::path::Path;

/// Reads every `.dat` file of a directory, sorted by file name.
pub fn read_dir(dir: impl AsRef<Path>) -> Result<Vec<Problem>> {
    let dir = dir.as_ref();
    let io = |source| Error::io(dir)(source);
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        if path.extension().is_some_and(|e| e == "dat") {
            paths.push(path);
        }
    }
    paths.sort();
    paths.iter().map(Problem::read).collect()
}
