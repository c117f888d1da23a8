//! Convolution kernels in the uv-plane: β̃ (eq. convkernap), β̃^T (eq. convkertemp with
//! eq. BeamDep) and the phase-shifter kernel η̃ (eq. firsteta).
//!
//! Vectors are `[f64; 2]` in uv units (wavelengths at ν0); kernels are in sr.

use std::f64::consts::PI;

use num_complex::Complex64;

use crate::planck::{planck_derivative_ratio, planck_x0};
use crate::{Bandpass, Beam, Instrument, PhaseLaw};

/// A uv-plane vector (wavelengths at ν0).
pub type Uv = [f64; 2];

fn dot(a: Uv, b: Uv) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn norm2(a: Uv) -> f64 {
    dot(a, a)
}

/// κ1² = 1 + 2πΩ(σ_ν/ν0)² u0² for a Gaussian band (eq. kappa1def).
pub fn kappa1_squared_gaussian(omega_sr: f64, sigma_x: f64, u0_squared: f64) -> f64 {
    1.0 + 2.0 * PI * omega_sr * sigma_x * sigma_x * u0_squared
}

/// β̃(u0, w) for a Gaussian band (eq. fourthbeta), in sr:
/// Ã(w')/κ1 · exp[πΩ(1 − κ1⁻²)(u0·w')²/u0²], w' = u0 − w.
pub fn beta_gaussian(omega_sr: f64, sigma_x: f64, u0: Uv, w: Uv) -> f64 {
    let u02 = norm2(u0);
    let wp = [u0[0] - w[0], u0[1] - w[1]];
    let k2 = kappa1_squared_gaussian(omega_sr, sigma_x, u02);
    let longitudinal = if u02 > 0.0 {
        dot(u0, wp).powi(2) / u02
    } else {
        0.0
    };
    // One exponent: Ã(w') and the stretch factor overflow separately at large |w'|.
    let exponent = -PI * omega_sr * (norm2(wp) - (1.0 - 1.0 / k2) * longitudinal);
    omega_sr * exponent.exp() / k2.sqrt()
}

/// Width in x of the panels resolving Ã(x u0 − w) and e^{iΔΦ f(x)}: one e-fold length
/// of the beam Gaussian along x, 1/(|u0|√(πΩ)), and 1/|ΔΦ| of phase.
fn panel_width(omega_max: f64, u0: Uv, phase: f64) -> f64 {
    let beam = 1.0 / (norm2(u0).sqrt() * (PI * omega_max).sqrt());
    let phase = 1.0 / phase.abs();
    beam.min(phase).min(0.25)
}

/// Σ over the band of weight(x) · Ã_x(x u0 − w), the generic numerical kernel.
fn band_sum<T: std::iter::Sum<T>>(
    bandpass: &Bandpass,
    omega_max: f64,
    u0: Uv,
    w: Uv,
    phase: f64,
    term: impl Fn(f64, f64, f64) -> T,
) -> T {
    bandpass
        .integration_nodes(panel_width(omega_max, u0, phase))
        .into_iter()
        .map(|(x, jw)| {
            let d = [x * u0[0] - w[0], x * u0[1] - w[1]];
            term(x, jw, norm2(d))
        })
        .sum()
}

/// Largest Ω_ν over the band (for panel widths when the beam scales as x⁻²).
fn omega_max(beam: &Beam, bandpass: &Bandpass) -> f64 {
    let lowest = bandpass
        .integration_nodes(0.25)
        .first()
        .map_or(1.0, |node| node.0);
    beam.omega_at(lowest.min(1.0))
}

/// β̃(u0, w) = ∫ Ã(x u0 − w) J_N dx by quadrature (eq. convkernap), any band; the beam
/// is held at its ν0 size (the approximate kernel), in sr.
pub fn beta_numerical(beam: &Beam, bandpass: &Bandpass, u0: Uv, w: Uv) -> f64 {
    let omega = beam.omega_sr;
    band_sum(bandpass, omega, u0, w, 0.0, |_, jw, d2| {
        jw * omega * (-PI * omega * d2).exp()
    })
}

/// β̃^T(u0, w) = ∫ [∂_T B(ν)/∂_T B(ν0)] Ã_ν(x u0 − w) J_N dx (eq. convkertemp), the
/// refined kernel: exact Planck derivative at `instrument.t_cmb_k` and the beam's own
/// frequency scaling (Ω_ν = Ω x⁻² when `beam.frequency_scaling`), in sr.
pub fn beta_refined(instrument: &Instrument, u0: Uv, w: Uv) -> f64 {
    let beam = instrument.beam;
    let x0 = planck_x0(instrument.nu0_ghz, instrument.t_cmb_k);
    let omega_max = omega_max(&beam, &instrument.bandpass);
    band_sum(&instrument.bandpass, omega_max, u0, w, 0.0, |x, jw, d2| {
        jw * planck_derivative_ratio(x, x0) * beam.transform(d2, x)
    })
}

/// η̃(u0, w) = ∫ Ã(x u0 − w) J_N e^{iΔΦ f(x)} dx (eq. firsteta) by quadrature, any band
/// and phase law, beam at its ν0 size, in sr.
pub fn eta_numerical(
    beam: &Beam,
    bandpass: &Bandpass,
    law: &PhaseLaw,
    delta_phi: f64,
    u0: Uv,
    w: Uv,
) -> Complex64 {
    let omega = beam.omega_sr;
    // Tabulated laws may be steeper than linear: resolve their largest slope too.
    let phase_scale = delta_phi * law.max_slope();
    band_sum(bandpass, omega, u0, w, phase_scale, |x, jw, d2| {
        Complex64::from_polar(
            jw * omega * (-PI * omega * d2).exp(),
            delta_phi * law.factor(x),
        )
    })
}

/// η̃ in closed form where the paper gives it: constant law (eq. etakernana,
/// η̃ = β̃ e^{iΔΦ}) for a Gaussian band, and linear law with a Gaussian band
/// (eq. secondeta): η̃ = β̃ exp[−ΔΦ² G + iΔΦ(1 − H(w))], G = (σ_ν/ν0)²/(2κ1²),
/// H = (1 − κ1⁻²) u0·(u0 − w)/u0². `None` for other cases (use [`eta_numerical`]).
pub fn eta_closed_form(
    beam: &Beam,
    bandpass: &Bandpass,
    law: &PhaseLaw,
    delta_phi: f64,
    u0: Uv,
    w: Uv,
) -> Option<Complex64> {
    let s = bandpass.sigma_x()?;
    let omega = beam.omega_sr;
    let beta = beta_gaussian(omega, s, u0, w);
    match law {
        PhaseLaw::Constant => Some(Complex64::from_polar(beta, delta_phi)),
        PhaseLaw::Linear => {
            let u02 = norm2(u0);
            let k2 = kappa1_squared_gaussian(omega, s, u02);
            let g = s * s / (2.0 * k2);
            let h = if u02 > 0.0 {
                (1.0 - 1.0 / k2) * dot(u0, [u0[0] - w[0], u0[1] - w[1]]) / u02
            } else {
                0.0
            };
            Some(Complex64::from_polar(
                beta * (-delta_phi * delta_phi * g).exp(),
                delta_phi * (1.0 - h),
            ))
        }
        PhaseLaw::Tabulated { .. } => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planck::T_CMB_K;

    fn beam15() -> Beam {
        Beam::from_fwhm_deg(15.0, false).unwrap()
    }

    /// (u0, w) pairs around the kernel peak, along u0 (fractions of |u0|) and across it
    /// (units of the beam width 1/√Ω), ℓ from 30 to 600.
    fn points() -> Vec<(Uv, Uv)> {
        let scale = 1.0 / beam15().omega_sr.sqrt();
        let mut out = Vec::new();
        for ell in [30.0, 100.0, 150.0, 600.0] {
            let u = ell / (2.0 * PI);
            let u0 = [u * 0.6, u * 0.8];
            for (along, across) in [(0.0, 0.0), (0.1, 0.0), (-0.07, 0.5), (0.03, -1.0)] {
                let (a, c) = (along * u, across * scale);
                out.push((u0, [u0[0] - a * 0.6 + c * 0.8, u0[1] - a * 0.8 - c * 0.6]));
            }
        }
        out
    }

    #[test]
    fn gaussian_closed_form_matches_quadrature() {
        let beam = beam15();
        for b in [0.05, 0.2, 0.4] {
            let band = Bandpass::gaussian(b).unwrap();
            let s = band.sigma_x().unwrap();
            for (u0, w) in points() {
                let closed = beta_gaussian(beam.omega_sr, s, u0, w);
                let numeric = beta_numerical(&beam, &band, u0, w);
                assert!(
                    (numeric / closed - 1.0).abs() < 1e-9,
                    "b={b} u0={u0:?} w={w:?}: {numeric} vs {closed}"
                );
            }
        }
    }

    #[test]
    fn eta_closed_forms_match_quadrature() {
        let beam = beam15();
        let band = Bandpass::gaussian(0.25).unwrap();
        for law in [PhaseLaw::Constant, PhaseLaw::Linear] {
            for delta_phi in [0.3, -2.0, 4.0 * PI] {
                for (u0, w) in points() {
                    let closed = eta_closed_form(&beam, &band, &law, delta_phi, u0, w).unwrap();
                    let numeric = eta_numerical(&beam, &band, &law, delta_phi, u0, w);
                    let err = (numeric - closed).norm() / closed.norm();
                    assert!(err < 1e-9, "{law:?} ΔΦ={delta_phi} {u0:?} {w:?}: {err:e}");
                }
            }
        }
    }

    #[test]
    fn tabulated_linear_law_equals_linear_law() {
        let beam = beam15();
        let band = Bandpass::top_hat(0.3).unwrap();
        let table = PhaseLaw::tabulated(vec![0.5, 1.0, 1.5], vec![0.5, 1.0, 1.5]).unwrap();
        for (u0, w) in points() {
            let a = eta_numerical(&beam, &band, &table, 3.0, u0, w);
            let b = eta_numerical(&beam, &band, &PhaseLaw::Linear, 3.0, u0, w);
            assert!((a - b).norm() <= 1e-12 * b.norm().max(1e-300), "{a} {b}");
        }
    }

    #[test]
    fn refined_kernel_at_the_origin_is_omega_kappa2() {
        // u0 = w = 0: β̃^T = Ω ∫ x⁻² [∂_T B(ν)/∂_T B(ν0)] J_N dx = Ω κ2 (appendix E) with a
        // scaling beam, and Ω ∫ [∂_T B ratio] J_N dx → Ω(1 + s²) in the Rayleigh–Jeans
        // limit (ratio → x²) with a fixed beam.
        let band = Bandpass::gaussian(0.2).unwrap();
        let scaled = Instrument {
            beam: Beam::from_fwhm_deg(15.0, true).unwrap(),
            bandpass: band.clone(),
            nu0_ghz: 150.0,
            t_cmb_k: T_CMB_K,
        };
        let k2 = crate::kappa2(&band, 150.0, T_CMB_K).unwrap();
        let value = beta_refined(&scaled, [0.0, 0.0], [0.0, 0.0]);
        assert!((value / (scaled.beam.omega_sr * k2) - 1.0).abs() < 1e-12);
        let rayleigh_jeans = Instrument {
            beam: beam15(),
            nu0_ghz: 1e-4,
            ..scaled
        };
        let s = band.sigma_x().unwrap();
        let value = beta_refined(&rayleigh_jeans, [0.0, 0.0], [0.0, 0.0]);
        let expected = rayleigh_jeans.beam.omega_sr * (1.0 + s * s);
        assert!((value / expected - 1.0).abs() < 1e-9, "{value} {expected}");
    }
}
