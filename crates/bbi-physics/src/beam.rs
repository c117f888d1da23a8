use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::PhysicsError;

/// Gaussian primary beam: power pattern A = exp(−n²/2σ²), σ = FWHM/√(8 ln 2), Ω = 2πσ²,
/// Fourier transform Ã(w) = Ω exp(−πΩw²).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Beam {
    /// Solid angle Ω at ν0 in steradians.
    pub omega_sr: f64,
    /// When true, Ω_ν = Ω (ν0/ν)² (diffraction-limited horns).
    pub frequency_scaling: bool,
}

impl Beam {
    /// Beam from the FWHM of the power pattern in degrees (error unless FWHM > 0).
    /// 15° ⇒ Ω = 0.077661 sr.
    pub fn from_fwhm_deg(fwhm_deg: f64, frequency_scaling: bool) -> Result<Self, PhysicsError> {
        if !(fwhm_deg.is_finite() && fwhm_deg > 0.0) {
            return Err(PhysicsError::OutOfRange {
                parameter: "fwhm_deg",
                value: fwhm_deg,
                reason: "must be finite and > 0",
            });
        }
        let sigma = fwhm_deg.to_radians() / (8.0 * 2f64.ln()).sqrt();
        Ok(Self {
            omega_sr: 2.0 * PI * sigma * sigma,
            frequency_scaling,
        })
    }

    /// Solid angle Ω_ν at x = ν/ν0 in sr: Ω x⁻² with frequency scaling, Ω otherwise.
    pub fn omega_at(&self, x: f64) -> f64 {
        if self.frequency_scaling {
            self.omega_sr / (x * x)
        } else {
            self.omega_sr
        }
    }

    /// Ã_ν(w) = Ω_ν exp(−πΩ_ν w²) at |w|² = `w2` (uv-plane units, i.e. wavelengths at ν0,
    /// squared) and x = ν/ν0, in sr (paper eqs. gaussianbeam and BeamDep).
    pub fn transform(&self, w2: f64, x: f64) -> f64 {
        let omega = self.omega_at(x);
        omega * (-PI * omega * w2).exp()
    }

    /// Sky fraction f_sky = Ω/4π.
    pub fn f_sky(&self) -> f64 {
        self.omega_sr / (4.0 * PI)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifteen_degree_beam_has_the_paper_solid_angle() {
        let beam = Beam::from_fwhm_deg(15.0, false).unwrap();
        assert!((beam.omega_sr - 0.077661).abs() < 5e-7, "{}", beam.omega_sr);
        // Ã(0) = Ω and the power pattern is at half maximum at FWHM/2: the transform
        // of exp(−n²/2σ²) is 2πσ² exp(−2π²σ²w²).
        assert_eq!(beam.transform(0.0, 1.3), beam.omega_sr);
        let sigma = (beam.omega_sr / (2.0 * PI)).sqrt();
        let w2 = 0.7;
        let direct = 2.0 * PI * sigma * sigma * (-2.0 * PI * PI * sigma * sigma * w2).exp();
        assert!((beam.transform(w2, 1.0) / direct - 1.0).abs() < 1e-14);
    }

    #[test]
    fn scaled_beam_shrinks_with_frequency() {
        let beam = Beam::from_fwhm_deg(15.0, true).unwrap();
        assert!((beam.omega_at(1.2) * 1.44 / beam.omega_sr - 1.0).abs() < 1e-15);
        assert!((beam.transform(0.0, 0.5) / (4.0 * beam.omega_sr) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn non_positive_fwhm_is_rejected_with_its_value() {
        for bad in [0.0, -3.0, f64::NAN] {
            let err = Beam::from_fwhm_deg(bad, false).unwrap_err();
            assert!(err.to_string().contains("fwhm_deg"), "{err}");
        }
    }
}
