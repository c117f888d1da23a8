//! Black-body temperature derivative ∂B_ν/∂T (paper eqs. bbintensity, dpdt; appendix E).

use crate::{Bandpass, PhysicsError};

/// h/k_B in K/GHz (exact SI constants).
pub const H_OVER_K_K_PER_GHZ: f64 = 6.626_070_15e-34 / 1.380_649e-23 * 1e9;

/// Default CMB temperature in K.
pub const T_CMB_K: f64 = 2.725;

/// Dimensionless frequency x0 = hν0/(k_B T).
pub fn planck_x0(nu0_ghz: f64, t_k: f64) -> f64 {
    H_OVER_K_K_PER_GHZ * nu0_ghz / t_k
}

/// Exact ratio ∂_T B(ν)/∂_T B(ν0) at x = ν/ν0 for a black body with hν0/kT = `x0`.
///
/// ∂_T B ∝ ν⁴ e^{hν/kT}/(e^{hν/kT} − 1)² = ν⁴ / (4 sinh²(hν/2kT)), hence
/// ratio = x⁴ sinh²(x0/2) / sinh²(x0 x/2) (the sinh form avoids cancellation at low ν).
pub fn planck_derivative_ratio(x: f64, x0: f64) -> f64 {
    PlanckRatio::new(x0).at(x)
}

/// [`planck_derivative_ratio`] at one x0 for many x: sinh(x0/2) is computed once, so a
/// node costs one exponential.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PlanckRatio {
    half_x0: f64,
    sinh_half_x0: f64,
}

impl PlanckRatio {
    pub(crate) fn new(x0: f64) -> Self {
        Self {
            half_x0: 0.5 * x0,
            sinh_half_x0: (0.5 * x0).sinh(),
        }
    }

    /// x⁴ sinh²(x0/2) / sinh²(x0 x/2), dimensionless.
    pub(crate) fn at(&self, x: f64) -> f64 {
        let y = self.half_x0 * x;
        // 1/sinh y = 2h/(1 − h²) with h = e^{−y}: one exponential, and 1 − h² ≥ 1/2
        // carries no cancellation above y = ln 2 / 2; sinh itself below.
        let inverse_sinh = if y > 0.35 {
            let h = (-y).exp();
            2.0 * h / (1.0 - h * h)
        } else {
            1.0 / y.sinh()
        };
        let ratio = self.sinh_half_x0 * inverse_sinh;
        x.powi(4) * ratio * ratio
    }

    /// d ln R/dx = 4/x − x0 coth(x0 x/2): how strongly the ratio tilts a band.
    pub(crate) fn log_slope(&self, x: f64) -> f64 {
        4.0 / x - 2.0 * self.half_x0 / (self.half_x0 * x).tanh()
    }
}

/// Diagnostic only: the exponent α of the paper's eq. dpdt, α = x0 (e^{x0}+1)/(e^{x0}−1)
/// = x0 coth(x0/2). \[erratum\] The local law is ∂_T B ∝ (ν/ν0)^{4−α}, not (ν0/ν)^α; see
/// [`planck_local_index`]. Neither is used by the kernels, which use the exact ratio.
pub fn planck_power_law_alpha(x0: f64) -> f64 {
    x0 / (0.5 * x0).tanh()
}

/// Local logarithmic slope d ln ∂_T B / d ln ν at ν0: 4 − α (the corrected power law).
pub fn planck_local_index(x0: f64) -> f64 {
    4.0 - planck_power_law_alpha(x0)
}

/// κ2 = ∫ (ν0/ν)² [∂_T B(ν)/∂_T B(ν0)] J_N dν (appendix E), the factor of the visibility
/// noise in K, for a black body at `t_k` observed at ν0 = `nu0_ghz`.
pub fn kappa2(bandpass: &Bandpass, nu0_ghz: f64, t_k: f64) -> Result<f64, PhysicsError> {
    check_positive("nu0_ghz", nu0_ghz)?;
    check_positive("t_cmb_k", t_k)?;
    let x0 = planck_x0(nu0_ghz, t_k);
    let scale = bandpass.sigma_x().unwrap_or(bandpass.bandwidth()) * 0.5;
    Ok(bandpass
        .integration_nodes(scale)
        .iter()
        .map(|&(x, w)| w * planck_derivative_ratio(x, x0) / (x * x))
        .sum())
}

pub(crate) fn check_positive(parameter: &'static str, value: f64) -> Result<f64, PhysicsError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(PhysicsError::OutOfRange {
            parameter,
            value,
            reason: "must be finite and > 0",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_ratio_matches_finite_difference_of_planck_law() {
        // B ∝ ν³/(e^{hν/kT} − 1); central difference in T at ν and ν0 (90 GHz, 2.725 K).
        let b = |nu: f64, t: f64| nu.powi(3) / ((H_OVER_K_K_PER_GHZ * nu / t).exp() - 1.0);
        let d = |nu: f64| (b(nu, 2.725 + 1e-5) - b(nu, 2.725 - 1e-5)) / 2e-5;
        let x0 = planck_x0(90.0, 2.725);
        for x in [0.8, 0.95, 1.0, 1.17] {
            let numeric = d(90.0 * x) / d(90.0);
            let exact = planck_derivative_ratio(x, x0);
            assert!(
                (numeric / exact - 1.0).abs() < 1e-8,
                "x={x}: {numeric} {exact}"
            );
        }
    }

    #[test]
    fn one_exponential_form_equals_the_sinh_form() {
        // Both branches of PlanckRatio::at against x⁴ sinh²(x0/2)/sinh²(x0x/2) written out.
        for x0 in [1e-6_f64, 0.05, 0.6, 1.58, 4.4, 12.0, 60.0] {
            let planck = PlanckRatio::new(x0);
            for x in [1e-3_f64, 0.2, 0.58, 0.9, 1.0, 1.3, 2.5] {
                let direct: f64 = x.powi(4) * ((0.5 * x0).sinh() / (0.5 * x0 * x).sinh()).powi(2);
                let got = planck.at(x);
                assert!(
                    (got / direct - 1.0).abs() < 1e-14,
                    "x0={x0} x={x}: {got} vs {direct}"
                );
            }
        }
    }

    #[test]
    fn log_slope_is_the_derivative_of_the_log_ratio() {
        let planck = PlanckRatio::new(12.0);
        for x in [0.3, 1.0, 1.7] {
            let h = 1e-6;
            let numeric = (planck.at(x + h).ln() - planck.at(x - h).ln()) / (2.0 * h);
            assert!((planck.log_slope(x) - numeric).abs() < 1e-7, "x={x}");
        }
    }

    #[test]
    fn corrected_power_law_is_the_local_slope() {
        let x0 = planck_x0(150.0, 2.725);
        let h = 1e-6;
        let slope = (planck_derivative_ratio(1.0 + h, x0).ln()
            - planck_derivative_ratio(1.0 - h, x0).ln())
            / ((1.0 + h).ln() - (1.0 - h).ln());
        assert!((slope - planck_local_index(x0)).abs() < 1e-7, "{slope}");
        // The paper's (ν0/ν)^α would give slope −α: wrong sign and size.
        assert!((slope + planck_power_law_alpha(x0)).abs() > 1.0);
    }

    #[test]
    fn kappa2_signs_of_appendix_e() {
        // 3 K black body, 20% Gaussian band (paper table E): −, −, + (~1e−2 at 250 GHz).
        let band = Bandpass::gaussian(0.2).unwrap();
        let k30 = kappa2(&band, 30.0, 3.0).unwrap() - 1.0;
        let k90 = kappa2(&band, 90.0, 3.0).unwrap() - 1.0;
        let k250 = kappa2(&band, 250.0, 3.0).unwrap() - 1.0;
        assert!(k30 < 0.0 && k30 > -1e-2, "{k30}");
        assert!(k90 < 0.0 && k90 > -3e-2, "{k90}");
        assert!(k250 > 3e-3 && k250 < 3e-2, "{k250}");
        // Same signs for the CMB at 2.725 K: −1.4e−4, −6.7e−4, +1.5e−2.
        let cmb: Vec<f64> = [30.0, 90.0, 250.0]
            .iter()
            .map(|&nu| kappa2(&band, nu, T_CMB_K).unwrap() - 1.0)
            .collect();
        assert!(cmb[0] < 0.0 && cmb[1] < 0.0 && cmb[2] > 1e-2, "{cmb:?}");
        // Rayleigh–Jeans limit: ratio → x², κ2 → 1.
        let rj = kappa2(&band, 0.01, 3.0).unwrap();
        assert!((rj - 1.0).abs() < 1e-6, "{rj}");
    }
}
