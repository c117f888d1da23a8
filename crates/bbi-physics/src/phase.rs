use serde::{Deserialize, Serialize};

use crate::PhysicsError;
use crate::bandpass::{interpolate, parse_table};

/// Phase-shifter law ΔΦ(ν) applied to a nominal phase ΔΦ defined at ν0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum PhaseLaw {
    /// ΔΦ(ν) = ΔΦ (ideal achromatic shifter).
    Constant,
    /// ΔΦ(ν) = ΔΦ · x (delay line; unwrapped).
    Linear,
    /// ΔΦ(ν) = ΔΦ · f(x), f tabulated at x (linear interpolation), f(1) = 1.
    Tabulated {
        /// Abscissae x = ν/ν0, strictly increasing.
        x: Vec<f64>,
        /// Law f(x) at those abscissae.
        factor: Vec<f64>,
    },
}

fn law_error(reason: impl Into<String>) -> PhysicsError {
    PhysicsError::Table {
        what: "phase law",
        line: 0,
        reason: reason.into(),
    }
}

/// Largest |f| of a tabulated law.
const MAX_FACTOR: f64 = 1000.0;

impl PhaseLaw {
    /// Tabulated law f(x) (linear interpolation, constant beyond the ends). Errors on fewer
    /// than 2 rows, non-increasing x, non-finite values, or x = 1 outside the table. The
    /// factors are used as given (callers normalise to f(1) = 1 if they want ΔΦ at ν0).
    pub fn tabulated(x: Vec<f64>, factor: Vec<f64>) -> Result<Self, PhysicsError> {
        if x.len() != factor.len() || x.len() < 2 {
            return Err(law_error(
                "need at least 2 (x, factor) rows of equal length",
            ));
        }
        if x.windows(2).any(|p| p[1] <= p[0]) {
            return Err(law_error("x must increase strictly"));
        }
        if x.iter().chain(&factor).any(|v| !v.is_finite()) {
            return Err(law_error("values must be finite"));
        }
        if factor.iter().any(|f| f.abs() > MAX_FACTOR) {
            return Err(law_error(
                "factors must lie in [-1000, 1000] (a delay line spans f = ν/ν0; larger factors \
                 turn a phase step into thousands of turns)",
            ));
        }
        if !(x[0] <= 1.0 && 1.0 <= x[x.len() - 1]) {
            return Err(law_error("the table must contain x = 1 (ν0)"));
        }
        Ok(Self::Tabulated { x, factor })
    }

    /// Parses a two-column text table (frequency in GHz, factor f; `#` comments) into a
    /// tabulated law in x = ν/ν0. Errors as [`PhaseLaw::tabulated`], with line numbers for
    /// unparsable rows.
    pub fn from_table(text: &str, nu0_ghz: f64) -> Result<Self, PhysicsError> {
        crate::planck::check_positive("nu0_ghz", nu0_ghz)?;
        let (x, factor) = parse_table(text, "phase law", nu0_ghz, "factor")?;
        Self::tabulated(x, factor)
    }

    /// f(x) such that ΔΦ(ν) = ΔΦ · f(ν/ν0).
    pub fn factor(&self, x: f64) -> f64 {
        match self {
            Self::Constant => 1.0,
            Self::Linear => x,
            Self::Tabulated { x: xs, factor } => {
                let clamped = x.clamp(xs[0], xs[xs.len() - 1]);
                interpolate(xs, factor, clamped)
            }
        }
    }

    /// Largest |df/dx| (sets the quadrature resolution of the phase).
    pub fn max_slope(&self) -> f64 {
        match self {
            Self::Constant => 0.0,
            Self::Linear => 1.0,
            Self::Tabulated { x, factor } => x
                .windows(2)
                .zip(factor.windows(2))
                .map(|(xs, fs)| ((fs[1] - fs[0]) / (xs[1] - xs[0])).abs())
                .fold(0.0, f64::max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_parses_interpolates_and_clamps() {
        let law = PhaseLaw::from_table("# GHz factor\n72 0.7\n90 1.0\n108 1.4\n", 90.0).unwrap();
        assert!((law.factor(1.0) - 1.0).abs() < 1e-15);
        assert!((law.factor(1.1) - 1.2).abs() < 1e-12);
        assert!((law.factor(2.0) - 1.4).abs() < 1e-15);
        assert!((law.max_slope() - 2.0).abs() < 1e-12);
        let err = PhaseLaw::from_table("90 1\n80 x\n", 90.0)
            .unwrap_err()
            .to_string();
        assert!(err.contains("phase law") && err.contains("line 2"), "{err}");
        assert!(PhaseLaw::from_table("100 1\n110 1\n", 90.0).is_err());
    }
}
