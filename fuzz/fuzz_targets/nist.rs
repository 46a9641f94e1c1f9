//! NIST StRD `.dat` files (`nist::Problem::parse`), then what a fit reads of them first: the
//! start points and the residual sum of squares at the certified values.
#![no_main]

use libfuzzer_sys::fuzz_target;
use slam_optim::nist::{Problem, Start};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(problem) = Problem::parse(text, "fuzz.dat") {
        for start in Start::BOTH {
            let _ = problem.residual_sum_of_squares_at(&problem.start(start));
        }
        let _ = problem.certified_rss_mismatch();
    }
});
