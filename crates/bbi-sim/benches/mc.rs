//! The paper's configuration (16 horns, 15°, 90 GHz, 20% Gaussian band, linear shifters,
//! extended matrix with 5 sub-bands, N_d = 4× unknowns, 32 frequency nodes, 100 maps)
//! end to end and by stage (goal: the whole run under 2 s). The exact engine
//! beside a 20-map Monte-Carlo of the same configuration, for the paper's configuration
//! and for the constant-law monochromatic one. The same run on 36 and 64 horns, with either
//! solver and beside the exact engine (goal for 64: under 5 s on 2 cores). A run alone
//! uses every core; the 64-horn runs again on one thread, as a sweep's point runs them.

use std::hint::black_box;

use bbi_physics::PhaseLaw;
use bbi_sim::{McConfig, Pipeline, Sensitivity, SolverChoice, exact, run};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::DMatrix;

fn paper() -> McConfig {
    McConfig {
        phase_law: PhaseLaw::Linear,
        n_subbands: 5,
        ..McConfig::default()
    }
}

fn bench(c: &mut Criterion) {
    let config = paper();
    let pipeline = Pipeline::new(&config).expect("paper configuration");
    let sky = pipeline.sky(0);
    let vis = pipeline.visibilities(&sky);
    let samples = pipeline.samples(&vis);
    let n_maps = config.n_maps;
    let batch = DMatrix::from_fn(pipeline.n_samples(), 2 * n_maps, |k, _| {
        samples.intensity[k]
    });

    let mut group = c.benchmark_group("mc_paper");
    group.sample_size(10);
    group.bench_function("run_100_maps", |b| {
        b.iter(|| run(black_box(&config)).unwrap());
    });
    group.bench_function("setup_factorization", |b| {
        b.iter(|| Pipeline::new(black_box(&config)).unwrap());
    });
    group.finish();

    let mut group = c.benchmark_group("mc_stage_per_map");
    group.bench_function("sky", |b| b.iter(|| pipeline.sky(black_box(1))));
    group.bench_function("visibilities", |b| {
        b.iter(|| pipeline.visibilities(black_box(&sky)));
    });
    group.bench_function("samples", |b| b.iter(|| pipeline.samples(black_box(&vis))));
    group.finish();

    let mut group = c.benchmark_group("mc_stage_batch");
    group.bench_function("solve_200_columns", |b| {
        b.iter(|| pipeline.solve(black_box(&batch)));
    });
    group.finish();

    bench_exact(c);
    bench_horns(c);
}

/// The paper's configuration (linear shifters, extended matrix, 5 sub-bands, 100 maps)
/// on larger square arrays: how the Monte-Carlo scales with the number of horns, with
/// the dense QR and with the structured solver; then the exact engine of the same
/// instruments (larger arrays: README, CLI timings).
fn bench_horns(c: &mut Criterion) {
    let sensitivity = Sensitivity::default();
    let mut group = c.benchmark_group("mc_horns_100_maps");
    group.sample_size(10);
    for n_horns in [16, 36, 64] {
        for (name, solver) in [
            ("dense", SolverChoice::Dense),
            ("iterative", SolverChoice::Iterative),
        ] {
            let config = McConfig {
                n_horns,
                solver,
                ..paper()
            };
            group.bench_function(format!("{n_horns}_horns_{name}"), |b| {
                b.iter(|| run(black_box(&config)).unwrap());
            });
        }
    }
    group.finish();
    let mut group = c.benchmark_group("exact_horns");
    group.sample_size(10);
    for n_horns in [16, 36, 64] {
        let config = McConfig { n_horns, ..paper() };
        group.bench_function(format!("{n_horns}_horns"), |b| {
            b.iter(|| exact(black_box(&config), &sensitivity).unwrap());
        });
    }
    group.finish();
    bench_one_thread(c, &sensitivity);
}

/// The 64-horn runs as a sweep's point runs them (inside a one-thread rayon pool), beside
/// the runs alone above (every core).
fn bench_one_thread(c: &mut Criterion, sensitivity: &Sensitivity) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let config = McConfig {
        n_horns: 64,
        solver: SolverChoice::Dense,
        ..paper()
    };
    let mut group = c.benchmark_group("one_thread");
    group.sample_size(10);
    group.bench_function("mc_64_horns_dense", |b| {
        b.iter(|| pool.install(|| run(black_box(&config)).unwrap()));
    });
    group.bench_function("exact_64_horns", |b| {
        b.iter(|| pool.install(|| exact(black_box(&config), sensitivity).unwrap()));
    });
    group.finish();
}

/// The exact engine (no map drawn) against a 20-map Monte-Carlo of the same instrument.
fn bench_exact(c: &mut Criterion) {
    let sensitivity = Sensitivity::default();
    let mut group = c.benchmark_group("exact_vs_mc");
    group.sample_size(10);
    for (name, config) in [("paper", paper()), ("constant_mono", McConfig::default())] {
        let mc = McConfig {
            n_maps: 20,
            ..config.clone()
        };
        group.bench_function(format!("exact_{name}"), |b| {
            b.iter(|| exact(black_box(&config), &sensitivity).unwrap());
        });
        group.bench_function(format!("mc_20_maps_{name}"), |b| {
            b.iter(|| run(black_box(&mc)).unwrap());
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
