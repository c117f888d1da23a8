//! Column and metadata names of the results store: the sweep's own constants
//! (`bbi_results::schema`, documented in `docs/schema.md`) plus what the report needs
//! from the parameter registry (units, defaults).

pub use bbi_results::schema::STATUS_OK;
pub use bbi_results::schema::col::{
    CL_IN, CL_REC, ELAPSED_S, ELL, ELL_CENTROID_SHIFT, ELL0, ERROR, K_SP, KAPPA1, KERNEL, LEAKAGE,
    MC_RUN, POINT_ID, RECONSTRUCTION, REL_ERR, REL_ERR_EXPECTED, SPECTRUM, STATUS,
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

/// Whether a column of `points.parquet` is a point parameter (swept or fixed).
pub fn is_parameter(name: &str) -> bool {
    param_index(name).is_some()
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
        assert_eq!(unit(FWHM_DEG), "deg");
        assert_eq!(default_number(FWHM_DEG), Some(15.0));
        assert!(!is_parameter(LEAKAGE));
    }
}
