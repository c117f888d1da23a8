//! End-to-end throughput of an analytic-only sweep: 10⁴ points × 100 ℓ = 10⁶
//! (point, ℓ) rows through validation, the parallel runner, part files and the final
//! zstd Parquet tables, on 2 threads (the target machine's cores). Goal: ≥ 10⁶ rows/s.
//! And the `--dry-run` estimate of a 10⁶-point grid with a Monte-Carlo sub-grid.

use std::hint::black_box;
use std::time::Duration;

use bbi_results::Provenance;
use bbi_sweep::{Invocation, RunOptions, estimate, parse_spec, run_sweep};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

const SPEC: &str = r#"
name = "bench"
ell = { linspace = [10, 1000, 100] }
[axes]
bandwidth = { linspace = [0.05, 0.40, 25] }
bandpass = ["gaussian", "tophat"]
n_subbands = { linspace = [1, 8, 8] }
fwhm_deg = { linspace = [7, 20, 25] }
"#;

fn analytic_sweep(c: &mut Criterion) {
    let spec = parse_spec(SPEC, "bench.toml").unwrap();
    assert_eq!(spec.n_points(), 10_000);
    let rows = spec.n_points() * spec.ell.len() as u64;
    let out = std::env::temp_dir().join(format!("bbi-sweep-bench-{}", std::process::id()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let mut group = c.benchmark_group("sweep");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(15));
    group.throughput(Throughput::Elements(rows));
    group.bench_function("analytic_1e4_points_x_100_ell_2_threads", |b| {
        b.iter(|| {
            let _ = std::fs::remove_dir_all(&out);
            let opts = RunOptions {
                out_dir: out.clone(),
                resume: false,
                shard: None,
                provenance: Provenance {
                    version: "bench".into(),
                    git_sha: None,
                },
                invocation: Invocation::default(),
                cancel: None,
                observer: None,
            };
            let summary = pool.install(|| run_sweep(&spec, &opts)).unwrap();
            assert!(summary.failures.is_empty());
            black_box(summary.n_run)
        });
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&out);
}

/// A million points, the Monte-Carlo on a thousand of them.
const LARGE_SPEC: &str = r#"
name = "large"
stages = ["analytic", "mc"]
ell = { linspace = [10, 500, 50] }
[mc]
where = { fwhm_deg = 13.5, n_subbands = 1 }
[axes]
bandwidth = { linspace = [0.05, 0.40, 125] }
bandpass = ["gaussian", "tophat"]
n_subbands = { linspace = [1, 8, 8] }
fwhm_deg = { linspace = [7, 20, 125] }
phase_law = ["constant", "linear"]
kernel_model = ["approximate", "refined"]
"#;

fn dry_run_estimate(c: &mut Criterion) {
    let spec = parse_spec(LARGE_SPEC, "large.toml").unwrap();
    assert_eq!(spec.n_points(), 1_000_000);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let mut group = c.benchmark_group("sweep");
    group.sample_size(10);
    group.throughput(Throughput::Elements(spec.n_points()));
    group.bench_function("dry_run_estimate_1e6_points_2_threads", |b| {
        b.iter(|| black_box(pool.install(|| estimate(&spec, None)).n_mc_points));
    });
    group.finish();
}

criterion_group!(benches, analytic_sweep, dry_run_estimate);
criterion_main!(benches);
