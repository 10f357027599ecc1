//! Visible-cell query at typical poses on 3-obstacle maps.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use wtln::config::ExperimentConfig;
use wtln::generator;

fn visibility(c: &mut Criterion) {
    let cfg = ExperimentConfig::default();
    let scenes: Vec<_> = (0..8)
        .map(|i| generator::generate(&cfg, 2022, 3, i).unwrap())
        .collect();
    let poses: Vec<_> = scenes
        .iter()
        .map(|s| (&s.world, s.start().position))
        .collect();
    c.bench_function("visible_cells/3_obstacles", |b| {
        let mut k = 0;
        b.iter(|| {
            let (world, p) = poses[k % poses.len()];
            k += 1;
            black_box(wtln::sensing::visible_cells(
                world,
                &cfg.sensor,
                black_box(p),
            ))
        })
    });
}

criterion_group!(benches, visibility);
criterion_main!(benches);
