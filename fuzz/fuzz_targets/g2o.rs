//! g2o pose graphs (`slam_optim::g2o::parse_g2o`), then the factor graph built from them:
//! an edge to an unknown vertex or a bad information matrix must be an error, not a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use slam_optim::g2o::{G2o, parse_g2o};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(g2o) = parse_g2o(text, "fuzz.g2o") else {
        return;
    };
    let _ = match &g2o {
        G2o::Se2(graph) => graph.build().map(drop),
        G2o::Se3(graph) => graph.build().map(drop),
    };
    let _ = g2o.to_g2o_string();
});
