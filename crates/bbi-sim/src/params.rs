//! Registry parameters → the analytic instrument and the Monte-Carlo configuration: the
//! one mapping that `bbi eval`, `bbi mc` and every sweep point go through.

use bbi_physics::{Bandpass, Beam, Instrument, KernelModel, PhaseLaw, PhysicsError};
use bbi_results::{
    BandShape, KernelKind, P, ParamSet, ReconstructionChoice, ShifterLaw,
    schema::{McScalar, col},
};

use crate::{McConfig, McResult, McSummary, Reconstruction, SampleCount, SimError};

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
            cl_file: None,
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
