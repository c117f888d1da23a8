//! What one Monte-Carlo run will need, from its configuration alone: memory and CPU time,
//! estimated before anything is allocated, so that `bbi mc`, sweep specs and `--dry-run`
//! refuse or report a run that cannot finish on the machine.

use crate::design::Layout;
use crate::exact::{SAMPLE_CHUNK, Selection};
use crate::sky::KERNEL_RADIUS_SIGMAS;
use crate::{McConfig, SimError};

/// Largest memory a run may need: a third of the 24 GiB of the machines bbi is
/// designed for, leaving room for parallel sweep points.
pub const MAX_RUN_BYTES: f64 = 8.0 * 1024.0 * 1024.0 * 1024.0;

/// Largest memory a whole sweep may use at once (its points in parallel): the 24 GiB of
/// the machines bbi is designed for.
pub const MAX_SWEEP_BYTES: f64 = 3.0 * MAX_RUN_BYTES;

/// Longest a run may take, in core-seconds (one core-week): beyond it a sweep point
/// would never finish and the configuration is almost surely a mistake.
pub const MAX_RUN_CORE_SECONDS: f64 = 7.0 * 86_400.0;

/// Iterations of the iterative solver per solve (first pass and refinement), measured
/// 43–52 on 16 to 144 horns.
const ITERATIONS: f64 = 52.0;

/// Estimated needs of one run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cost {
    /// Peak memory in bytes (design matrix and its factorization, samples, sky modes).
    pub bytes: f64,
    /// CPU time in core-seconds: a fitted model, within a factor 1.5 of the runs it was
    /// fitted to; slower hosts of the same machine type take up to 4.9× longer, which
    /// [`crate::host_factor`] measures (docs/physics.md, §Cost model).
    pub core_seconds: f64,
    /// Unknowns of the design matrix.
    pub n_unknowns: f64,
    /// Bolometer samples N_d.
    pub n_samples: f64,
    /// Entries of the sky's uv engine: (class, frequency node, uv mode) triples.
    pub sky_entries: f64,
    /// Terms of the phase sequence per sample: one per class for the coherent scheme, one
    /// per horn pair otherwise.
    pub terms_per_sample: f64,
}

impl McConfig {
    /// The estimated memory and time of this configuration (counts as floats, so that
    /// absurd inputs give large numbers rather than overflows).
    pub fn cost(&self) -> Cost {
        let side = self.side() as f64;
        let n_classes = ((2.0 * side - 1.0).powi(2) - 1.0) / 2.0;
        let layout = Layout {
            kind: self.reconstruction_kind(),
            n_classes: 1,
            n_sub: self.n_subbands,
            auto_terms: false,
        };
        let n_unknowns =
            layout.n_unknowns() as f64 * n_classes + if self.auto_terms { 3.0 } else { 0.0 };
        let n_samples = match self.n_samples {
            crate::SampleCount::Absolute(n) => n as f64,
            crate::SampleCount::Factor(f) => (f * n_unknowns).ceil(),
        };
        // Each (class, node) kernel covers a disc of KERNEL_RADIUS_SIGMAS beam σ in the uv
        // plane: π r² / step² modes with r = K/√(2πΩ), step = uv_step/√Ω.
        let per_kernel = KERNEL_RADIUS_SIGMAS.powi(2) / (2.0 * self.uv_step * self.uv_step);
        let sky_entries = n_classes * self.n_freq as f64 * per_kernel;
        let maps = self.n_maps as f64;
        let n_horns = side * side;
        let terms_per_sample = match self.phase_scheme {
            crate::PhaseScheme::Coherent => n_classes,
            _ => n_horns * (n_horns - 1.0) / 2.0,
        };
        let n_sub = if layout.kind == crate::Reconstruction::Monochromatic {
            1.0
        } else {
            self.n_subbands as f64
        };
        let iterative = crate::solver::is_iterative(self.solver, n_unknowns as usize);
        // The phase sequence (32 B a term), the maps' samples, the kernel samples and the
        // estimates; then the dense design matrix and faer's copy of it (factored in place),
        // or the iterative solver's class-major terms (16 B), one class block at a time
        // and its block vectors.
        let shared = 32.0 * n_samples * terms_per_sample
            + 8.0 * 3.0 * n_samples * maps
            + 24.0 * sky_entries
            + 16.0 * 8.0 * n_classes * maps;
        let per_class = layout.n_unknowns() as f64;
        let solver_bytes = if iterative {
            16.0 * n_samples * terms_per_sample
                + 16.0 * n_samples * per_class
                + 8.0 * crate::solver::WIDTH as f64 * (6.0 * n_samples + 8.0 * n_unknowns)
        } else {
            8.0 * n_samples * n_unknowns * 2.0
        };
        let bytes = shared + solver_bytes;
        // Seconds per unit of work, fitted to `bbi mc` on 16, 36 and 64 horns (monochromatic
        // and 5 sub-bands, 1 and 41 maps) on one core of the 2-core machine; the model is
        // within a factor 1.5 of every one of them there (docs/physics.md, §Cost model).
        // The iterative solver's terms: the class blocks' QR, and per map its passes over
        // the terms (two solves of about 50 iterations, each one A and one Aᵀ), fitted
        // to 64 and 144 horns.
        // Maps go in blocks of WIDTH (a lone map costs a block), and a noisy run solves a
        // third time, for the noise.
        let blocks = (maps / crate::solver::WIDTH as f64).ceil() * crate::solver::WIDTH as f64;
        let solves = if self.net_uk_sqrt_s.is_some() {
            3.0
        } else {
            2.0
        };
        // One block of conjugate gradients per map and solve; a noisy run adds one block
        // per class for its broadband noise covariance, measured at half a map block's
        // cost (36 and 64 horns).
        let block_pass = block_pass(n_samples, terms_per_sample);
        let covariance_blocks = if self.net_uk_sqrt_s.is_some() {
            0.5 * n_classes * crate::solver::WIDTH as f64
        } else {
            0.0
        };
        let (solver_setup, solver_per_map) = if iterative {
            (
                1.5e-10 * 2.0 * n_samples * per_class * per_class * n_classes
                    + block_pass * (solves * (blocks - maps) + covariance_blocks),
                block_pass * solves,
            )
        } else {
            // The QR; the condition number's Lanczos steps are O(n²) each.
            (
                1.5e-10 * n_unknowns * n_unknowns * n_samples,
                2e-10 * n_samples * n_unknowns,
            )
        };
        let setup =
            1e-3 + 5e-8 * sky_entries + 2e-8 * n_samples * terms_per_sample * n_sub + solver_setup;
        let per_map =
            2e-4 + 2.5e-9 * sky_entries + 5e-9 * n_samples * terms_per_sample + solver_per_map;
        let core_seconds = setup + maps * per_map;
        Cost {
            bytes,
            core_seconds,
            n_unknowns,
            n_samples,
            sky_entries,
            terms_per_sample,
        }
    }

    /// The estimated memory and time of an exact evaluation (`n_maps` unused) of the
    /// classes of the ℓ bins `exact_bins` selects: the MC's setup, the broadband
    /// pseudo-inverse rows (Q applied to 6 per class; beside the structured solver, a block
    /// of conjugate gradients per 8 rows, and per class the blocks of its noise penalties:
    /// its unknowns' variances and the monochromatic reference's), their weights on the
    /// band integrals (6 coefficients a phase-sequence term), the per-mode functionals (one
    /// product of k node-basis coefficients per kernel run: k/(samples per run) ≈ 1.4 for
    /// chromatic shifters, 0.1 for achromatic ones) and the per-mode statistics (about 35
    /// kernel samples a mode). Fitted like [`Self::cost`], on 16, 36 and 64 horns.
    pub fn exact_cost(&self) -> Cost {
        let e = self.exact_sizes();
        let setup = &e.setup;
        let per_run = if self.phase_law.max_slope() == 0.0 {
            0.1
        } else {
            1.4
        };
        let pinv = if crate::solver::is_iterative(self.solver, setup.n_unknowns as usize) {
            let width = crate::solver::WIDTH as f64;
            let per_class = setup.n_unknowns / e.n_classes;
            let blocks = (e.rows / width).ceil() + e.selected * ((per_class / width).ceil() + 1.0);
            0.5 * width * block_pass(setup.n_samples, setup.terms_per_sample) * blocks
        } else {
            1e-10 * 4.0 * setup.n_samples * setup.n_unknowns * e.rows
        };
        let seconds = pinv
            + 0.9e-10 * 12.0 * e.rows * setup.n_samples * setup.terms_per_sample
            + 4e-11 * 12.0 * e.rows * setup.sky_entries * per_run
            + 1.5e-10 * 40.0 * e.rows * setup.sky_entries / 35.0;
        Cost {
            bytes: e.memory_terms().iter().map(|(bytes, _)| bytes).sum(),
            core_seconds: setup.core_seconds + seconds,
            ..e.setup
        }
    }

    /// The sizes an exact evaluation's cost follows from.
    fn exact_sizes(&self) -> ExactSizes {
        let n_classes = ((2.0 * self.side() as f64 - 1.0).powi(2) - 1.0) / 2.0;
        let selected = if self.exact_bins == 0 {
            n_classes
        } else {
            let array = crate::HornArray {
                side: self.side(),
                spacing_lambda: self.horn_spacing_lambda,
            };
            Selection::new(&array.classes(), self.exact_bins).len() as f64
        };
        ExactSizes {
            // Without the Monte-Carlo's noise-covariance blocks: the exact engine's noise
            // comes from its rows.
            setup: Self {
                n_maps: 0,
                net_uk_sqrt_s: None,
                ..self.clone()
            }
            .cost(),
            n_classes,
            selected,
            rows: 6.0 * selected,
            targets: (n_classes + 1.0) * self.n_freq as f64,
            n_delta: 2.0 * self.n_phases as f64 - 1.0,
        }
    }

    /// Refuses a configuration whose run would need more than [`MAX_RUN_BYTES`] or
    /// [`MAX_RUN_CORE_SECONDS`], naming what drives the cost.
    pub(crate) fn validate_cost(&self) -> Result<(), SimError> {
        let cost = self.cost();
        check_cost(&cost, || self.cost_driver(&cost))
    }

    /// [`Self::validate_cost`] for an exact evaluation.
    pub(crate) fn validate_exact_cost(&self) -> Result<(), SimError> {
        let cost = self.exact_cost();
        check_cost(&cost, || self.exact_cost_driver())
    }

    /// The parameter behind the largest memory term of an exact evaluation: the shared
    /// setup (as for the MC), the pseudo-inverse rows (exact_bins), the weights on the
    /// band integrals (n_phases), on the node visibilities (n_freq) or the kernel samples
    /// (uv_step).
    fn exact_cost_driver(&self) -> (&'static str, String) {
        let e = self.exact_sizes();
        let terms = e.memory_terms();
        let (_, driver) =
            terms.into_iter().fold(
                (f64::NEG_INFINITY, None),
                |a, b| if b.0 > a.0 { b } else { a },
            );
        match driver {
            Some((parameter, what)) => (
                parameter,
                format!(
                    "the exact operator's weights on its {what} ({:.3e} rows for {} \
                     classes; exact_bins evaluates fewer ℓ bins)",
                    e.rows, e.selected
                ),
            ),
            None => self.cost_driver(&e.setup),
        }
    }

    /// The parameter that drives the cost, and what it makes large.
    fn cost_driver(&self, cost: &Cost) -> (&'static str, String) {
        let design = if crate::solver::is_iterative(self.solver, cost.n_unknowns as usize) {
            0.0
        } else {
            16.0 * cost.n_samples * cost.n_unknowns
        };
        let samples = 24.0 * cost.n_samples * self.n_maps as f64;
        let sky = 24.0 * cost.sky_entries;
        let sequence = 32.0 * cost.n_samples * cost.terms_per_sample;
        let matrix = format!("{:.3e} × {:.3e}", cost.n_samples, cost.n_unknowns);
        if sequence >= design && sequence >= samples && sequence >= sky {
            let what = format!(
                "the phase sequence's {:.3e} terms (one per horn pair and sample; the \
                 coherent scheme has one per class)",
                cost.n_samples * cost.terms_per_sample
            );
            ("phase_scheme", what)
        } else if sky >= design && sky >= samples {
            let what = format!(
                "{:.3e} sky entries (uv_step = {})",
                cost.sky_entries,
                bbi_results::Number(self.uv_step)
            );
            ("uv_step", what)
        } else if samples >= design {
            let what = format!(
                "the samples of {} maps ({matrix} design matrix)",
                self.n_maps
            );
            ("n_maps", what)
        } else if matches!(self.n_samples, crate::SampleCount::Absolute(_)) {
            ("n_samples", format!("the {matrix} design matrix"))
        } else {
            (
                "n_horns",
                format!("the {matrix} design matrix (n_horns = {})", self.n_horns),
            )
        }
    }
}

/// Sizes of an exact evaluation: the MC setup it shares, baseline classes, output rows,
/// (point, node) targets and phase differences.
struct ExactSizes {
    setup: Cost,
    n_classes: f64,
    /// Classes evaluated.
    selected: f64,
    rows: f64,
    targets: f64,
    n_delta: f64,
}

impl ExactSizes {
    /// Bytes of each part, with the parameter that drives it (none: the setup's): the
    /// setup, the broadband pseudo-inverse rows (and their padded copy), the sampler's
    /// coefficients of [`SAMPLE_CHUNK`] samples sorted by band integral (16 B each,
    /// twice), the weights on the band integrals, the node-basis weights of every point
    /// and its mirror (k ≤ n_freq) and the kernel samples grouped by mode.
    fn memory_terms(&self) -> [(f64, Option<(&'static str, &'static str)>); 6] {
        let n_z = 3.0 * (self.n_classes + 1.0) * self.n_delta;
        [
            (self.setup.bytes, None),
            (
                16.0 * self.rows * self.setup.n_samples,
                Some(("exact_bins", "samples (pseudo-inverse rows)")),
            ),
            (
                192.0 * self.setup.n_samples.min(SAMPLE_CHUNK as f64) * self.setup.terms_per_sample,
                Some(("phase_scheme", "phase-sequence coefficients")),
            ),
            (
                8.0 * self.rows * n_z,
                Some(("n_phases", "phase differences")),
            ),
            (
                96.0 * self.rows * self.targets,
                Some(("n_freq", "frequency nodes")),
            ),
            (
                16.0 * self.setup.sky_entries,
                Some(("uv_step", "sky entries")),
            ),
        ]
    }
}

/// Seconds per map (one column of a block) of the structured solver's solve (two passes
/// of conjugate gradients, each an A and an Aᵀ per iteration) on N_d samples of
/// `terms_per_sample` terms; a single pass (a covariance or pseudo-inverse column) costs
/// about half.
fn block_pass(n_samples: f64, terms_per_sample: f64) -> f64 {
    0.65e-9 * 2.0 * ITERATIONS * n_samples * terms_per_sample
}

/// Refuses `cost` beyond the limits; `driver` names the parameter and what it makes large.
fn check_cost(
    cost: &Cost,
    driver: impl FnOnce() -> (&'static str, String),
) -> Result<(), SimError> {
    // NaN counts as over the limit: `within` is false for it.
    let within = |value: f64, limit: f64| value <= limit;
    let limit = if !within(cost.bytes, MAX_RUN_BYTES) {
        format!(
            "about {} of memory (limit {})",
            human_bytes(cost.bytes),
            human_bytes(MAX_RUN_BYTES)
        )
    } else if !within(cost.core_seconds, MAX_RUN_CORE_SECONDS) {
        format!(
            "about {} of CPU time (limit {})",
            human_seconds(cost.core_seconds),
            human_seconds(MAX_RUN_CORE_SECONDS)
        )
    } else {
        return Ok(());
    };
    let (parameter, driver) = driver();
    Err(SimError::TooLarge {
        parameter,
        what: format!("needs {limit}, mostly for {driver}"),
    })
}

/// Bytes with a binary unit: `512 B`, `3.2 GiB`, `1.5e6 TiB`.
pub fn human_bytes(bytes: f64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut value = bytes;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if value >= 1e4 {
        format!("{value:.1e} {}", UNITS[unit])
    } else if unit == 0 {
        format!("{value:.0} B")
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}

/// Seconds in the largest fitting unit: `0.8 s`, `12 min`, `3.5 h`, `2.1 days`.
pub fn human_seconds(seconds: f64) -> String {
    if seconds < 60.0 {
        format!("{seconds:.1} s")
    } else if seconds < 3600.0 {
        format!("{:.0} min", seconds / 60.0)
    } else if seconds < 86_400.0 {
        format!("{:.1} h", seconds / 3600.0)
    } else if seconds < 1e4 * 86_400.0 {
        format!("{:.1} days", seconds / 86_400.0)
    } else {
        format!("{:.1e} days", seconds / 86_400.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_configuration_is_cheap_and_its_counts_are_exact() {
        let c = McConfig::default().cost();
        assert_eq!(c.n_unknowns, 192.0);
        assert_eq!(c.n_samples, 768.0);
        assert!(c.bytes < 64e6, "{}", human_bytes(c.bytes));
        assert!(c.core_seconds < 5.0, "{}", c.core_seconds);
    }

    #[test]
    fn absurd_sizes_are_refused_before_allocation() {
        let huge_maps = McConfig {
            n_maps: 100_000_000_000,
            ..McConfig::default()
        };
        let fine_grid = McConfig {
            uv_step: 1e-9,
            ..McConfig::default()
        };
        let many_samples = McConfig {
            n_samples: crate::SampleCount::Absolute(10_000_000_000),
            ..McConfig::default()
        };
        for config in [huge_maps, fine_grid, many_samples] {
            let err = config.validate_cost().unwrap_err().to_string();
            assert!(err.contains("limit"), "{err}");
        }
        assert!(McConfig::default().validate_cost().is_ok());
    }

    #[test]
    fn human_units() {
        assert_eq!(human_bytes(512.0), "512 B");
        assert_eq!(human_bytes(3.5 * 1024.0 * 1024.0 * 1024.0), "3.5 GiB");
        assert_eq!(human_seconds(0.84), "0.8 s");
        assert_eq!(human_seconds(720.0), "12 min");
        assert_eq!(human_seconds(5.24e8), "6064.8 days");
    }
}
