//! A run alone uses every core rayon offers; the same run as a sweep's point (inside a
//! rayon pool) uses one thread. Their numbers agree to rounding: the maps are the same,
//! and faer's parallel factorization sums its products in another order.

use bbi_physics::PhaseLaw;
use bbi_sim::{McConfig, Sensitivity, exact, run};
use serde_json::Value;

/// The largest |a − b| / max(|a|, |b|) over the numbers of two serialized results, but
/// their wall times.
fn largest_relative_difference(a: &Value, b: &Value) -> f64 {
    match (a, b) {
        (Value::Object(a), Value::Object(b)) => (a.iter())
            .filter(|(key, _)| *key != "elapsed_s")
            .map(|(key, x)| largest_relative_difference(x, &b[key]))
            .fold(0.0, f64::max),
        (Value::Array(a), Value::Array(b)) => {
            assert_eq!(a.len(), b.len());
            (a.iter().zip(b))
                .map(|(x, y)| largest_relative_difference(x, y))
                .fold(0.0, f64::max)
        }
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            let scale = x.abs().max(y.abs());
            if scale == 0.0 {
                0.0
            } else {
                (x - y).abs() / scale
            }
        }
        _ => {
            assert_eq!(a, b);
            0.0
        }
    }
}

fn on_one_thread<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(f)
}

/// The paper's configuration (delay lines, extended matrix with 5 sub-bands), whose
/// every output is nonzero, by the Monte-Carlo and by the exact engine: alone (on every
/// core rayon offers; skipped where that is one) and on one thread, within 1e-9 relative
/// (measured with the CLI on 2 cores: 1.3e-11 for the exact engine here, 3.6e-11 for the
/// Monte-Carlo at 36 horns).
#[test]
#[expect(
    clippy::print_stderr,
    reason = "a skipped comparison is reported on the real stderr"
)]
fn a_run_alone_agrees_with_the_same_run_on_one_thread() {
    if rayon::current_num_threads() < 2 {
        eprintln!("skipped: rayon offers one thread here, so a run alone is on one thread too");
        return;
    }
    let config = McConfig {
        phase_law: PhaseLaw::Linear,
        n_subbands: 5,
        ..McConfig::default()
    };
    let mc_alone = serde_json::to_value(run(&config).unwrap()).unwrap();
    let mc_one = serde_json::to_value(on_one_thread(|| run(&config).unwrap())).unwrap();
    let d = largest_relative_difference(&mc_alone, &mc_one);
    assert!(d <= 1e-9, "Monte-Carlo: {d:e}");
    let sensitivity = Sensitivity::default();
    let exact_alone = serde_json::to_value(exact(&config, &sensitivity).unwrap()).unwrap();
    let exact_one =
        serde_json::to_value(on_one_thread(|| exact(&config, &sensitivity).unwrap())).unwrap();
    let d = largest_relative_difference(&exact_alone, &exact_one);
    assert!(d <= 1e-9, "exact: {d:e}");
}
