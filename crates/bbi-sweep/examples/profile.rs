//! Temporary profiling driver (removed before hand-off).
use bbi_sweep::{Grid, Provenance, RunOptions, Spec, run_sweep, validate_points};
use std::time::Instant;
fn main() {
    let spec = Spec::parse(
        r#"
name = "bench"
ell = { linspace = [10, 1000, 100] }
[axes]
bandwidth = { linspace = [0.05, 0.40, 25] }
bandpass = ["gaussian", "tophat"]
n_subbands = { linspace = [1, 8, 8] }
fwhm_deg = { linspace = [7, 20, 25] }
"#,
        "b",
    )
    .unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let t = Instant::now();
    validate_points(&spec, None).unwrap();
    eprintln!("validate {:?}", t.elapsed());
    let t = Instant::now();
    let g = Grid::new(&spec);
    let n: u64 = (0..g.len()).map(|i| g.point(i).seed % 2).sum();
    eprintln!("points {:?} {n}", t.elapsed());
    let t = Instant::now();
    let inst = bbi_sweep::instrument(&g.point(0)).unwrap();
    let mut rows = 0;
    for _ in 0..10000 {
        rows += bbi_physics::ell_records(
            &inst,
            &spec.ell,
            &[3],
            bbi_physics::KernelModel::Approximate,
        )
        .unwrap()
        .len();
    }
    eprintln!("ell_records 1e6 rows 1 thread {:?} {rows}", t.elapsed());
    for _ in 0..3 {
        let out = std::path::PathBuf::from("/tmp/bbi-prof");
        let _ = std::fs::remove_dir_all(&out);
        let opts = RunOptions {
            out_dir: out,
            resume: false,
            shard: None,
            provenance: Provenance {
                version: "x".into(),
                git_sha: None,
            },
            cancel: None,
            observer: None,
        };
        let t = Instant::now();
        pool.install(|| run_sweep(&spec, &opts)).unwrap();
        eprintln!("run_sweep {:?}", t.elapsed());
    }
}
