//! Bundle Adjustment in the Large problems (`BalProblem::parse`), then their factor graph.
#![no_main]

use libfuzzer_sys::fuzz_target;
use slam_optim::bal::BalProblem;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(problem) = BalProblem::parse("fuzz.txt", text) {
        let _ = problem.build();
        let _ = problem.to_text();
    }
});
