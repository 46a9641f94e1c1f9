//! Allan deviation of a 6-axis, 2-hour, 200 Hz record at octave τ (the example's default
//! simulated ADIS16448 record): the whole analysis (six curves and their noise fits) and one
//! axis alone.

use criterion::{Criterion, criterion_group, criterion_main};
use slam_allan::{AnalysisConfig, Axis, SimulatedImu, TauSpec, allan_deviation, analyze, simulate};
use std::hint::black_box;

fn allan(c: &mut Criterion) {
    let record = simulate(&SimulatedImu::adis16448(), 7200.0, 200.0, 1);
    let config = AnalysisConfig::default();
    let mut group = c.benchmark_group("allan_2h_200hz_octave");
    group.sample_size(20);
    group.bench_function("analyze_6_axes", |b| {
        b.iter(|| analyze(black_box(&record), &config))
    });
    group.bench_function("oadev_1_axis", |b| {
        b.iter(|| allan_deviation(black_box(record.axis(Axis::AccZ)), 200.0, &TauSpec::Octave))
    });
    group.finish();
}

criterion_group!(benches, allan);
criterion_main!(benches);
