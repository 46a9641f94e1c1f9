//! One stereo frame of the indoor room rendered and exposed to 8 bits (752x480 x 2, EuRoC's
//! distorted rig, 3x3 coverage samples on edge pixels; no PNG encoding).

use criterion::{Criterion, criterion_group, criterion_main};
use slam_sim::{Scenario, Simulation};

fn stereo_frame(c: &mut Criterion) {
    let sim = match Scenario::preset("indoor-easy", 10.0, 1).and_then(|s| Simulation::new(&s)) {
        Ok(sim) => sim,
        Err(e) => panic!("scenario: {e}"),
    };
    let mut group = c.benchmark_group("sim");
    group.sample_size(20);
    let mut k = 0;
    group.bench_function("stereo_frame_752x480", |b| {
        b.iter(|| {
            k = (k + 7) % sim.camera_stamps.len();
            sim.frame(k)
        })
    });
    group.finish();
}

criterion_group! {
    name = benches;
    // No plots: criterion's plotters backend needs system fonts, which a fresh machine lacks.
    config = Criterion::default().without_plots();
    targets = stereo_frame
}
criterion_main!(benches);
