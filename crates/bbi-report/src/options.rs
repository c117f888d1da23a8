//! What the caller decides: reference multipole, leakage threshold, invocation details.

use crate::error::{ReportError, Result};

/// How the report is run; the binary fills [`Invocation`] from its environment, tests
/// fix it so that the output is reproducible.
#[derive(Debug, Clone)]
pub struct ReportOptions {
    /// Multipole at which the bandwidth trade-off and the sub-band inefficiency are read
    /// (the nearest ℓ of the grid is used).
    pub reference_ell: f64,
    /// Leakage below which a number of sub-bands counts as sufficient.
    pub leakage_threshold: f64,
    /// |r_spurious| below which a design's spurious B modes count as affordable.
    pub r_threshold: f64,
    /// Draw the two figures of every Monte-Carlo run, however many; by default a large
    /// Monte-Carlo grid gets an overview figure and the most biased runs only.
    pub all_mc_figures: bool,
    /// Who ran the report, where and when.
    pub invocation: Invocation,
}

/// Details of the run that produced the report (provenance section).
#[derive(Debug, Clone)]
pub struct Invocation {
    /// The command line, as typed.
    pub command_line: String,
    /// Threads available on the machine that rendered the report.
    pub threads: usize,
    /// Generation time, UTC ISO 8601.
    pub generated_at: String,
}

impl ReportOptions {
    /// Defaults: ℓ = 100 (the paper's Fig. 4 right), leakage 1e-3 and r 1e-3.
    pub fn new(invocation: Invocation) -> Self {
        Self {
            reference_ell: 100.0,
            leakage_threshold: 1e-3,
            r_threshold: 1e-3,
            all_mc_figures: false,
            invocation,
        }
    }

    /// Checks the ranges of the numeric options.
    pub fn validate(&self) -> Result<()> {
        if !(self.reference_ell.is_finite() && self.reference_ell > 0.0) {
            return Err(ReportError::InvalidOption {
                option: "--reference-ell",
                value: self.reference_ell.to_string(),
                reason: "must be a positive multipole",
            });
        }
        if !(self.leakage_threshold.is_finite() && self.leakage_threshold > 0.0) {
            return Err(ReportError::InvalidOption {
                option: "--leakage-threshold",
                value: self.leakage_threshold.to_string(),
                reason: "must be a positive number (a leakage ratio, e.g. 1e-3)",
            });
        }
        if !(self.r_threshold.is_finite() && self.r_threshold > 0.0) {
            return Err(ReportError::InvalidOption {
                option: "--r-threshold",
                value: self.r_threshold.to_string(),
                reason: "must be a positive number (a tensor-to-scalar ratio, e.g. 1e-3)",
            });
        }
        Ok(())
    }
}

/// Current UTC time as ISO 8601 (`2026-12-13T14:30:00Z`), without a date crate.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    bbi_results::rfc3339_utc(secs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_thresholds() {
        let inv = Invocation {
            command_line: String::new(),
            threads: 1,
            generated_at: String::new(),
        };
        let mut o = ReportOptions::new(inv);
        assert!(o.validate().is_ok());
        o.leakage_threshold = 0.0;
        assert!(
            o.validate()
                .unwrap_err()
                .to_string()
                .contains("--leakage-threshold")
        );
        o.leakage_threshold = 1e-3;
        for bad in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
            o.r_threshold = bad;
            let err = o.validate().unwrap_err();
            assert!(err.is_bad_input());
            assert!(
                err.to_string()
                    .starts_with(&format!("--r-threshold = {bad}: ")),
                "{err}"
            );
        }
    }
}
