//! Registry parameters → the analytic instrument and the Monte-Carlo configuration: the
//! one mapping that `bbi eval`, `bbi mc` and every sweep point go through.

use bbi_physics::{Bandpass, Beam, Instrument, KernelModel, PhaseLaw, PhysicsError};
use bbi_results::{
    BandShape, EXACT_BIN_COLUMNS, EXACT_SCALARS, KernelKind, P, ParamSet, ReconstructionChoice,
    ShifterLaw,
    schema::{McScalar, col},
};

use crate::{
    ExactBin, ExactResult, ExactSummary, McConfig, McResult, McSummary, Reconstruction,
    SampleCount, Sensitivity, SimError,
};

/// The analytic band of `bandwidth` and `bandpass`.
pub fn bandpass(p: &ParamSet) -> Result<Bandpass, PhysicsError> {
    let b = p.f(P::Bandwidth);
    match p.choice(P::Bandpass) {
        BandShape::Gaussian => Bandpass::gaussian(b),
        BandShape::TopHat => Bandpass::top_hat(b),
    }
}

/// The analytic instrument of a parameter set.
pub fn instrument(p: &ParamSet) -> Result<Instrument, PhysicsError> {
    let beam = Beam::from_fwhm_deg(p.f(P::FwhmDeg), p.flag(P::BeamFrequencyScaling))?;
    let mut inst = Instrument::new(beam, bandpass(p)?, p.f(P::Nu0Ghz))?;
    inst.t_cmb_k = p.f(P::TCmbK);
    inst.validate()?;
    Ok(inst)
}

/// The simulated bolometer's direction θ = r/F in rad (x, y) from its focal-plane
/// position and the combiner's focal length.
pub fn bolometer_theta_rad(p: &ParamSet) -> [f64; 2] {
    [P::BolometerXMm, P::BolometerYMm].map(|axis| p.f(axis) / p.f(P::FocalLengthMm))
}

/// The kernel model of the derived ℓ quantities.
pub fn kernel_model(p: &ParamSet) -> KernelModel {
    match p.choice(P::KernelModel) {
        KernelKind::Approximate => KernelModel::Approximate,
        KernelKind::Refined => KernelModel::Refined,
    }
}

impl McConfig {
    /// The Monte-Carlo configuration of a parameter set, seeded with `seed`.
    pub fn from_params(p: &ParamSet, seed: u64) -> Result<Self, PhysicsError> {
        let net = p.f(P::NetUkSqrtS);
        Ok(Self {
            n_horns: p.count(P::NHorns),
            horn_spacing_lambda: p.f(P::HornSpacingLambda),
            fwhm_deg: p.f(P::FwhmDeg),
            beam_frequency_scaling: p.flag(P::BeamFrequencyScaling),
            nu0_ghz: p.f(P::Nu0Ghz),
            bandpass: bandpass(p)?,
            phase_law: match p.choice(P::PhaseLaw) {
                ShifterLaw::Constant => PhaseLaw::Constant,
                ShifterLaw::Linear => PhaseLaw::Linear,
            },
            phase_range_turns: p.f(P::PhaseRangeTurns),
            phase_scheme: p.choice(P::PhaseScheme),
            n_phases: p.count(P::NPhases),
            n_subbands: p.count(P::NSubbands),
            reconstruction: match p.choice(P::Reconstruction) {
                ReconstructionChoice::Auto => None,
                ReconstructionChoice::Monochromatic => Some(Reconstruction::Monochromatic),
                ReconstructionChoice::Extended => Some(Reconstruction::Extended),
                ReconstructionChoice::Full => Some(Reconstruction::Full),
            },
            n_samples: SampleCount::Factor(p.f(P::NSamplesFactor)),
            n_freq: p.count(P::NFreq),
            n_maps: p.count(P::NMaps),
            net_uk_sqrt_s: (net > 0.0).then_some(net),
            sample_time_s: p.f(P::SampleTimeS),
            seed,
            uv_step: p.f(P::UvStep),
            auto_terms: p.flag(P::AutoTerms),
            solver: p.choice(P::Solver),
            exact_bins: p.count(P::ExactBins),
            bolometer_theta_rad: bolometer_theta_rad(p),
            cl_file: None,
        })
    }
}

impl Sensitivity {
    /// The sensitivity model of a parameter set.
    pub fn from_params(p: &ParamSet) -> Self {
        Self {
            net_bi_20_uk_sqrt_s: p.f(P::NetBi20UkSqrtS),
            observing_time_s: p.f(P::ObservingTimeS),
            net_hi_uk_sqrt_s: p.f(P::NetHiUkSqrtS),
            imager_fwhm_deg: p.f(P::ImagerFwhmDeg),
        }
    }
}

impl Default for Sensitivity {
    /// The registry defaults.
    fn default() -> Self {
        Self::from_params(&ParamSet::defaults())
    }
}

impl ExactSummary {
    /// The scalars in the order of [`EXACT_SCALARS`].
    pub fn values(&self) -> [f64; EXACT_SCALARS.len()] {
        [
            self.leakage,
            self.eb_leakage,
            self.eb_leakage_reconstruction,
            self.condition_number,
            self.n_unknowns as f64,
            self.n_samples as f64,
            self.noise_penalty_i,
            self.noise_penalty_pol,
            self.noise_penalty_i_broadband,
            self.noise_penalty_pol_broadband,
            self.bias_tt,
            self.bias_ee,
            self.bias_bb,
            self.vis_rel_err_i,
            self.vis_rel_err_pol,
            self.pol_power_bias,
            self.r_spurious,
            self.sigma_r,
            self.sigma_r_reconstructed,
        ]
    }
}

impl ExactBin {
    /// The values in the order of [`EXACT_BIN_COLUMNS`].
    pub fn values(&self) -> [f64; EXACT_BIN_COLUMNS.len()] {
        [
            self.ell,
            self.delta_ell,
            self.n_classes as f64,
            self.n_eq,
            self.kappa1,
            self.cl_true_tt,
            self.cl_true_ee,
            self.cl_true_bb,
            self.cl_true_te,
            self.cl_rec_tt,
            self.cl_rec_ee,
            self.cl_rec_bb,
            self.cl_rec_te,
            self.noise_tt,
            self.noise_ee,
            self.noise_bb,
            self.tensor_bb_r1,
            self.lensing_bb,
            self.delta_cl_bi_bb,
            self.delta_cl_bi_noise_bb,
            self.heterodyne_ratio,
            self.imager_ratio,
        ]
    }
}

impl ExactResult {
    /// Refuses a result holding NaN or ±∞ in any scalar or bin value.
    pub fn check_finite(&self) -> Result<(), SimError> {
        let scalars = EXACT_SCALARS.iter().zip(self.summary.values());
        let bins = self
            .bins
            .iter()
            .flat_map(|b| EXACT_BIN_COLUMNS.iter().zip(b.values()));
        scalars
            .chain(bins)
            .find(|(_, v)| !v.is_finite())
            .map_or(Ok(()), |(q, value)| {
                Err(SimError::NonFinite {
                    quantity: q.name,
                    value,
                })
            })
    }
}

impl McSummary {
    /// One scalar of the summary (a column of `points.parquet`).
    pub fn scalar(&self, s: McScalar) -> f64 {
        match s {
            McScalar::Leakage => self.leakage,
            McScalar::ConditionNumber => self.condition_number,
            McScalar::NUnknowns => self.n_unknowns as f64,
            McScalar::NSamples => self.n_samples as f64,
            McScalar::RelErrTt => self.rel_err_tt,
            McScalar::RelErrEe => self.rel_err_ee,
            McScalar::RelErrBb => self.rel_err_bb,
            McScalar::RelErrExpected => self.rel_err_expected,
            McScalar::VisRelErrI => self.vis_rel_err_i,
            McScalar::VisRelErrPol => self.vis_rel_err_pol,
            McScalar::PolPowerBias => self.pol_power_bias,
            McScalar::SigmaVisUkSr => self.sigma_vis_uk_sr,
        }
    }
}

impl McResult {
    /// Refuses a result holding NaN or ±∞ (summary scalars and spectrum rows): no such
    /// number is ever written or printed as a result.
    pub fn check_finite(&self) -> Result<(), SimError> {
        let non_finite = |quantity: &'static str, value: f64| {
            (!value.is_finite()).then_some(SimError::NonFinite { quantity, value })
        };
        let summary = McScalar::ALL
            .iter()
            .find_map(|s| non_finite(s.name(), self.summary.scalar(*s)));
        let rows = self.spectra.iter().find_map(|r| {
            non_finite(col::CL_IN, r.cl_in)
                .or_else(|| non_finite(col::CL_REC, r.cl_rec))
                .or_else(|| non_finite(col::REL_ERR, r.rel_err))
                .or_else(|| non_finite(col::REL_ERR_EXPECTED, r.rel_err_expected))
        });
        summary.or(rows).map_or(Ok(()), Err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ExactBin, ExactSummary};

    /// The declared output order matches the structs field by field: each value sits
    /// under its declared name in the serialized struct, whose only other fields are the
    /// wall time and the solver's name.
    fn assert_declared_order(json: &serde_json::Value, names: &[&str], values: &[f64]) {
        let object = json.as_object().expect("an object");
        let undeclared = ["elapsed_s", "solver"];
        assert_eq!(
            object
                .keys()
                .filter(|k| !undeclared.contains(&k.as_str()))
                .count(),
            names.len()
        );
        for (name, value) in names.iter().zip(values) {
            assert_eq!(object[*name].as_f64(), Some(*value), "{name}");
        }
    }

    #[test]
    fn exact_values_follow_the_declared_columns() {
        let mut counter = 0.0;
        let mut next = || {
            counter += 1.0;
            counter
        };
        let summary = ExactSummary {
            leakage: next(),
            eb_leakage: next(),
            eb_leakage_reconstruction: next(),
            condition_number: next(),
            n_unknowns: 5,
            n_samples: 6,
            noise_penalty_i: next(),
            noise_penalty_pol: next(),
            noise_penalty_i_broadband: next(),
            noise_penalty_pol_broadband: next(),
            bias_tt: next(),
            bias_ee: next(),
            bias_bb: next(),
            vis_rel_err_i: next(),
            vis_rel_err_pol: next(),
            pol_power_bias: next(),
            r_spurious: next(),
            sigma_r: next(),
            sigma_r_reconstructed: next(),
            solver: "dense-qr",
            elapsed_s: 0.5,
        };
        let names: Vec<&str> = EXACT_SCALARS.iter().map(|q| q.name).collect();
        let json = serde_json::to_value(summary).unwrap();
        assert_declared_order(&json, &names, &summary.values());
        let values: Vec<f64> = (0..EXACT_BIN_COLUMNS.len())
            .map(|i| i as f64 + 0.5)
            .collect();
        let v = |i: usize| values[i];
        let bin = ExactBin {
            ell: v(0),
            delta_ell: v(1),
            n_classes: 2,
            n_eq: v(3),
            kappa1: v(4),
            cl_true_tt: v(5),
            cl_true_ee: v(6),
            cl_true_bb: v(7),
            cl_true_te: v(8),
            cl_rec_tt: v(9),
            cl_rec_ee: v(10),
            cl_rec_bb: v(11),
            cl_rec_te: v(12),
            noise_tt: v(13),
            noise_ee: v(14),
            noise_bb: v(15),
            tensor_bb_r1: v(16),
            lensing_bb: v(17),
            delta_cl_bi_bb: v(18),
            delta_cl_bi_noise_bb: v(19),
            heterodyne_ratio: v(20),
            imager_ratio: v(21),
        };
        let names: Vec<&str> = EXACT_BIN_COLUMNS.iter().map(|q| q.name).collect();
        assert_declared_order(&serde_json::to_value(bin).unwrap(), &names, &bin.values());
    }
}
