//! How many threads one run uses: every core rayon offers when the run is alone (`bbi mc`,
//! `bbi exact`, a benchmark), one when it is a point of a sweep, whose pool already keeps
//! every core busy with points (a point that waited on its own parallel work inside that
//! pool would steal and hold another point, and its memory, meanwhile).
//!
//! The maps of a run are independent and collected in order, and the exact engine's sums
//! over sky modes are cut into a fixed number of blocks added in order, so neither depends
//! on the threads. faer's parallel factorization sums in another order than its
//! sequential one: a run alone agrees with the same point of a sweep to rounding (about
//! 1e-11 relative, measured), and two runs on as many threads agree exactly.

use faer::Par;
use rayon::prelude::*;

/// Threads of a run started here: 1 inside a rayon pool (a sweep's point), else the
/// size of rayon's global pool (the cores, or `RAYON_NUM_THREADS`).
pub(crate) fn run_threads() -> usize {
    if rayon::current_thread_index().is_some() {
        1
    } else {
        rayon::current_num_threads()
    }
}

/// `f` of every item, in order, in parallel over [`run_threads`].
pub(crate) fn map_all<I: Send, T: Send>(items: Vec<I>, f: impl Fn(I) -> T + Sync + Send) -> Vec<T> {
    if run_threads() > 1 {
        items.into_par_iter().map(f).collect()
    } else {
        items.into_iter().map(f).collect()
    }
}

/// Runs faer work `f` on a pool of fresh threads ([`run_threads`] of them) and returns its
/// result (a panic is passed on); `f` gets the parallelism to pass to faer, and faer's
/// own calls (which take rayon's current pool) run on the same threads.
///
/// Why fresh threads: faer's assembly GEMM kernels return with the upper halves of the
/// AVX registers in use, and legacy-SSE code that runs afterwards on the same thread then
/// pays a false-dependency penalty on every instruction (measured: a sweep's refined
/// top-hat points ran 10× slower after the first Monte-Carlo or exact point on their
/// thread). The pool's threads exit once it is dropped.
pub(crate) fn isolated<T: Send>(f: impl FnOnce(Par) -> T + Send) -> T {
    let threads = run_threads();
    let par = if threads > 1 {
        Par::rayon(threads)
    } else {
        Par::Seq
    };
    on_fresh_threads(threads, || f(par))
}

/// Runs `f` on a new pool of `threads` threads, entered from a plain thread, which blocks
/// until it is done (a sweep's worker entering the pool would run other points meanwhile,
/// and hold their memory); a panic is passed on.
pub(crate) fn on_fresh_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("the operating system starts threads");
    std::thread::scope(|s| {
        s.spawn(|| pool.install(f))
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    })
}
