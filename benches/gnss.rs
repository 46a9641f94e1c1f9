//! Geodetic → ENU over 1e6 points (a 2 km × 3 km × 500 m grid around Zurich, the points of
//! `tools/fixtures/gnss/time_pymap3d.py`): the column (structure of arrays, vectorised) and
//! point-slice batches on rayon's pool (both cores), and a plain single-point loop. Peers,
//! measured in the same minute: pymap3d's vectorised `geodetic2enu` (that script) and the
//! `map_3d` crate (a scratch crate outside the repository); see crates/gnss/README.md.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::Vector3;
use slam_gnss::{Geodetic, LocalFrame};
use std::hint::black_box;

const N: usize = 1_000_000;

/// The grid of the Python timing script, in radians.
fn points(origin: &Geodetic) -> Vec<Geodetic> {
    (0..N)
        .map(|i| {
            let lat = origin.latitude_deg() + ((i * 7919) % 1000) as f64 / 1000.0 * 0.018 - 0.009;
            let lon =
                origin.longitude_deg() + ((i * 104_729) % 1000) as f64 / 1000.0 * 0.027 - 0.0135;
            let h = origin.altitude + (i % 500) as f64;
            Geodetic {
                latitude: lat.to_radians(),
                longitude: lon.to_radians(),
                altitude: h,
            }
        })
        .collect()
}

fn geodetic_to_enu(c: &mut Criterion) {
    let origin = Geodetic::from_degrees(47.376887, 8.547657, 490.0).expect("valid origin");
    let frame = LocalFrame::new(origin).expect("valid origin");
    let input = points(&origin);
    let mut out = vec![Vector3::zeros(); N];
    let mut g = c.benchmark_group("gnss");
    g.throughput(Throughput::Elements(N as u64));
    g.sample_size(20);
    g.bench_function("geodetic_to_enu_1e6_batch", |b| {
        b.iter(|| {
            frame
                .geodetic_to_enu_batch(black_box(&input), &mut out)
                .expect("equal lengths");
            black_box(&out);
        })
    });
    let lat: Vec<f64> = input.iter().map(|p| p.latitude).collect();
    let lon: Vec<f64> = input.iter().map(|p| p.longitude).collect();
    let alt: Vec<f64> = input.iter().map(|p| p.altitude).collect();
    let (mut e, mut n, mut u) = (vec![0.0; N], vec![0.0; N], vec![0.0; N]);
    g.bench_function("geodetic_to_enu_1e6_columns", |b| {
        b.iter(|| {
            frame
                .geodetic_to_enu_columns(black_box(&lat), &lon, &alt, &mut e, &mut n, &mut u)
                .expect("equal lengths");
            black_box((&e, &n, &u));
        })
    });
    g.bench_function("geodetic_to_enu_1e6_serial", |b| {
        b.iter(|| {
            for (o, p) in out.iter_mut().zip(black_box(&input)) {
                *o = frame.geodetic_to_enu(p);
            }
            black_box(&out);
        })
    });
    g.finish();
}

criterion_group!(benches, geodetic_to_enu);
criterion_main!(benches);
