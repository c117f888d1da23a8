//! Column and metadata names of the results store: the sweep's own constants
//! (`bbi_results::schema`, documented in `docs/schema.md`) plus what the report needs
//! from the parameter registry (units, defaults).

pub use bbi_results::schema::STATUS_OK;
pub use bbi_results::schema::col::{
    BOLOMETER_POWER_RATIO, CL_IN, CL_REC, ELAPSED_S, ELL, ELL_CENTROID_SHIFT,
    ELL_SUBBAND_BREAKEVEN, ELL0, ERROR, EXACT_RUN, K_SP, KAPPA1, KERNEL, LEAKAGE, MC_RUN,
    OPTIMAL_BANDWIDTH, POINT_ID, RECONSTRUCTION, REL_ERR, REL_ERR_EXPECTED, SPECTRUM, STATUS,
    SUBBAND_INEFFICIENCY, VALUE, W_OVER_U0,
};
pub use bbi_results::schema::meta::{
    GIT_SHA as META_GIT_SHA, SCHEMA_VERSION as META_SCHEMA_VERSION, SPEC as META_SPEC,
    SPEC_HASH as META_SPEC_HASH, VERSION as META_VERSION,
};
use bbi_results::{DefaultValue, PARAMS, param_index};

/// Parameter columns the report slices and plots by (registry names; a test checks them).
pub const BANDWIDTH: &str = "bandwidth";
pub const BANDPASS: &str = "bandpass";
pub const N_SUBBANDS: &str = "n_subbands";
pub const FWHM_DEG: &str = "fwhm_deg";
pub const PHASE_LAW: &str = "phase_law";
pub const KERNEL_MODEL: &str = "kernel_model";
pub const BOLOMETER_X_MM: &str = "bolometer_x_mm";
pub const BOLOMETER_Y_MM: &str = "bolometer_y_mm";
pub const FOCAL_LENGTH_MM: &str = "focal_length_mm";

/// Exact-stage columns of `points.parquet` the report reads (`EXACT_SCALARS` names; a
/// test checks them).
pub const R_SPURIOUS: &str = "r_spurious";
pub const SIGMA_R: &str = "sigma_r";
pub const NOISE_PENALTY_I_BROADBAND: &str = "noise_penalty_i_broadband";
pub const EXACT_LEAKAGE: &str = "exact_leakage";
pub const EXACT_EB_LEAKAGE_RECONSTRUCTION: &str = "exact_eb_leakage_reconstruction";
/// Parameters of σ(r)'s noise model (registry names).
pub const NET_BI_20: &str = "net_bi_20_uk_sqrt_s";
pub const OBSERVING_TIME_S: &str = "observing_time_s";

/// Per spectrum of `mc_spectra.parquet`, the true and expected reconstructed band powers
/// of `exact_spectra.parquet` (`EXACT_BIN_COLUMNS` names; a test checks them).
pub const EXACT_BAND_POWERS: [(&str, &str, &str); 3] = [
    ("TT", "cl_true_tt", "cl_rec_tt"),
    ("EE", "cl_true_ee", "cl_rec_ee"),
    ("BB", "cl_true_bb", "cl_rec_bb"),
];

/// Whether a column of `points.parquet` is a point parameter (swept or fixed).
pub fn is_parameter(name: &str) -> bool {
    param_index(name).is_some()
}

/// Registry description of a parameter ("" when unknown).
pub fn doc(name: &str) -> &'static str {
    param_index(name).map_or("", |i| PARAMS[i].doc)
}

/// Unit of a parameter ("" when dimensionless or unknown).
pub fn unit(name: &str) -> &'static str {
    param_index(name).map_or("", |i| PARAMS[i].unit)
}

/// The registry default of a numeric parameter: the reference value of figures that do
/// not vary it (the paper's configuration: 20% band, 15° beam, 90 GHz, ...).
pub fn default_number(name: &str) -> Option<f64> {
    match PARAMS[param_index(name)?].default {
        DefaultValue::F(x) => Some(x),
        DefaultValue::I(i) => Some(i as f64),
        DefaultValue::S(_) | DefaultValue::B(_) => None,
    }
}

/// The registry default of a named or boolean parameter, as text.
pub fn default_text(name: &str) -> Option<String> {
    match PARAMS[param_index(name)?].default {
        DefaultValue::S(s) => Some(s.to_string()),
        DefaultValue::B(b) => Some(b.to_string()),
        DefaultValue::F(_) | DefaultValue::I(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bbi_results::P;

    #[test]
    fn parameter_names_are_the_registry_names() {
        let name = |p: P| PARAMS[p as usize].name;
        assert_eq!(BANDWIDTH, name(P::Bandwidth));
        assert_eq!(BANDPASS, name(P::Bandpass));
        assert_eq!(N_SUBBANDS, name(P::NSubbands));
        assert_eq!(FWHM_DEG, name(P::FwhmDeg));
        assert_eq!(PHASE_LAW, name(P::PhaseLaw));
        assert_eq!(KERNEL_MODEL, name(P::KernelModel));
        assert_eq!(BOLOMETER_X_MM, name(P::BolometerXMm));
        assert_eq!(BOLOMETER_Y_MM, name(P::BolometerYMm));
        assert_eq!(FOCAL_LENGTH_MM, name(P::FocalLengthMm));
        assert_eq!(unit(FWHM_DEG), "deg");
        assert_eq!(default_number(FWHM_DEG), Some(15.0));
        assert!(!is_parameter(LEAKAGE));
        assert_eq!(NET_BI_20, name(P::NetBi20UkSqrtS));
        assert_eq!(OBSERVING_TIME_S, name(P::ObservingTimeS));
    }

    #[test]
    fn exact_names_are_the_schema_names() {
        use bbi_results::{EXACT_BIN_COLUMNS, EXACT_SCALARS};
        for name in [
            R_SPURIOUS,
            SIGMA_R,
            NOISE_PENALTY_I_BROADBAND,
            EXACT_LEAKAGE,
            EXACT_EB_LEAKAGE_RECONSTRUCTION,
        ] {
            assert!(EXACT_SCALARS.iter().any(|q| q.column == name), "{name}");
        }
        for (_, truth, rec) in EXACT_BAND_POWERS {
            for name in [truth, rec] {
                assert!(EXACT_BIN_COLUMNS.iter().any(|q| q.name == name), "{name}");
            }
        }
    }
}
