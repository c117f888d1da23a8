//! The exact stage's outputs, declared once: its scalars (fields of `bbi exact`, nullable
//! columns of `points.parquet`) and the columns of `exact_spectra.parquet` (also the
//! fields of each `bins` entry of `bbi exact --format json`).

/// One output quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Quantity {
    /// Output field name (`bbi exact`, JSON bins, `exact_spectra.parquet`).
    pub name: &'static str,
    /// Column name in `points.parquet` (prefixed where the MC has the same quantity).
    pub column: &'static str,
    /// Meaning and unit.
    pub doc: &'static str,
    /// A count (Int64) rather than a measurement (Float64).
    pub count: bool,
}

const fn q(name: &'static str, column: &'static str, doc: &'static str) -> Quantity {
    Quantity {
        name,
        column,
        doc,
        count: false,
    }
}

const fn n(name: &'static str, column: &'static str, doc: &'static str) -> Quantity {
    Quantity {
        name,
        column,
        doc,
        count: true,
    }
}

/// The exact scalars of one point, in output and column order.
pub static EXACT_SCALARS: [Quantity; 19] = [
    q(
        "leakage",
        "exact_leakage",
        "I → P leakage on the unpolarized sky: √(Σ E|V̂_Q|² + E|V̂_U|² / Σ E|V_I|²) over \
         classes, the exact value of the Monte-Carlo `leakage`",
    ),
    q(
        "eb_leakage",
        "exact_eb_leakage",
        "E → B on the E-only sky: Σ E|V̂_B|² / Σ E|V_E|² (power ratio; includes the E/B \
         mixing of the band-averaged kernel itself)",
    ),
    q(
        "eb_leakage_reconstruction",
        "exact_eb_leakage_reconstruction",
        "the reconstruction's part of it: Σ E|V̂_B − V_B|² / Σ E|V_E|² on the E-only sky",
    ),
    q(
        "condition_number",
        "exact_condition_number",
        "ratio of the extreme singular values of the design matrix",
    ),
    n(
        "n_unknowns",
        "exact_n_unknowns",
        "columns of the design matrix",
    ),
    n("n_samples", "exact_n_samples", "bolometer samples N_d"),
    q(
        "noise_penalty_i",
        "noise_penalty_i",
        "mean diag (AᵀA)⁻¹ over the I unknowns (one sub-band's partial sum for the extended \
         matrix) / the same for the monochromatic matrix of the same samples (variance ratio)",
    ),
    q(
        "noise_penalty_pol",
        "noise_penalty_pol",
        "the same over the Q, U unknowns",
    ),
    q(
        "noise_penalty_i_broadband",
        "noise_penalty_i_broadband",
        "noise variance of the recombined broadband V̂_I / the monochromatic one",
    ),
    q(
        "noise_penalty_pol_broadband",
        "noise_penalty_pol_broadband",
        "the same for the recombined broadband V̂_Q, V̂_U: what the reconstruction does to the \
         noise of the B-mode estimate",
    ),
    q(
        "bias_tt",
        "exact_bias_tt",
        "mean |C_rec/C_true − 1| of TT over the ℓ bins (the Monte-Carlo rel_err_tt without \
         sample variance)",
    ),
    q("bias_ee", "exact_bias_ee", "the same for EE"),
    q(
        "bias_bb",
        "exact_bias_bb",
        "the same for BB (0 without input BB)",
    ),
    q(
        "vis_rel_err_i",
        "exact_vis_rel_err_i",
        "√(Σ E|V̂_I − V_I|² / Σ E|V_I|²), noise-free",
    ),
    q(
        "vis_rel_err_pol",
        "exact_vis_rel_err_pol",
        "the same for (V_Q, V_U)",
    ),
    q(
        "pol_power_bias",
        "exact_pol_power_bias",
        "Σ E|V̂_Q|² + E|V̂_U|² / Σ E|V_Q|² + E|V_U|² (1 = unbiased)",
    ),
    q(
        "r_spurious",
        "r_spurious",
        "the tensor-to-scalar ratio that the noise-free spurious BB (cl_rec_bb − cl_true_bb) \
         fakes: inverse-variance fit to the r = 1 tensor template over the bins",
    ),
    q(
        "sigma_r",
        "sigma_r",
        "Fisher error on r at r = 0: (Σ_b T_b²/ΔC_b²)^(−1/2), ΔC_b = ΔC_ℓ^BI of BB with the \
         lensing BB as signal variance (the paper's noise model, blind to the reconstruction)",
    ),
    q(
        "sigma_r_reconstructed",
        "sigma_r_reconstructed",
        "the same with the noise term of ΔC_b multiplied by noise_penalty_pol_broadband: σ(r) \
         of this reconstruction",
    ),
];

/// The columns of `exact_spectra.parquet` after `point_id`, one row per (point, ℓ bin);
/// band powers in μK² (E|V|² over the band-averaged kernel's ∫|β̃|² d²w).
pub static EXACT_BIN_COLUMNS: [Quantity; 22] = [
    q("ell", "ell", "bin centre ℓ = 2π|u| of its baseline classes"),
    q(
        "delta_ell",
        "delta_ell",
        "bin width Δℓ: half the distance between the neighbouring centres on each side \
         (the full distance at the ends), so the bins tile ℓ without overlap",
    ),
    n("n_classes", "n_classes", "baseline classes in the bin"),
    q(
        "n_eq",
        "n_eq",
        "mean number of equivalent baselines N_eq of the bin's classes",
    ),
    q("kappa1", "kappa1", "κ1 of the band at the bin's ℓ"),
    q("cl_true_tt", "cl_true_tt", "true TT band power, μK²"),
    q("cl_true_ee", "cl_true_ee", "true EE band power, μK²"),
    q("cl_true_bb", "cl_true_bb", "true BB band power, μK²"),
    q("cl_true_te", "cl_true_te", "true TE band power, μK²"),
    q(
        "cl_rec_tt",
        "cl_rec_tt",
        "expected reconstructed TT band power, μK²",
    ),
    q(
        "cl_rec_ee",
        "cl_rec_ee",
        "expected reconstructed EE band power, μK²",
    ),
    q(
        "cl_rec_bb",
        "cl_rec_bb",
        "expected reconstructed BB band power, μK²",
    ),
    q(
        "cl_rec_te",
        "cl_rec_te",
        "expected reconstructed TE band power, μK²",
    ),
    q(
        "noise_tt",
        "noise_tt",
        "noise bias of the TT band power from σ_s²(AᵀA)⁻¹, μK² (0 when noise-free): \
         subtract it from a noisy estimate",
    ),
    q("noise_ee", "noise_ee", "the same for EE, μK²"),
    q("noise_bb", "noise_bb", "the same for BB, μK²"),
    q(
        "tensor_bb_r1",
        "tensor_bb_r1",
        "the r = 1 tensor BB template in the bin (same kernel weighting), μK²",
    ),
    q("lensing_bb", "lensing_bb", "the lensing BB in the bin, μK²"),
    q(
        "delta_cl_bi_bb",
        "delta_cl_bi_bb",
        "ΔC_ℓ^BI of BB (paper eq. sensfinal, lensing BB as signal), μK²",
    ),
    q(
        "delta_cl_bi_noise_bb",
        "delta_cl_bi_noise_bb",
        "its noise part alone (C_ℓ = 0), μK²",
    ),
    q(
        "heterodyne_ratio",
        "heterodyne_ratio",
        "ΔC^HI/ΔC^BI = (N_eq/N_h)(NET_HI/NET_BI)² K_sp⁻¹, noise dominated",
    ),
    q(
        "imager_ratio",
        "imager_ratio",
        "ΔC^Im/ΔC^BI = (N_eq/N_h)² B_ℓ⁻² K_sp⁻¹, noise dominated (B_ℓ of imager_fwhm_deg)",
    ),
];
