use thiserror::Error;

/// Invalid input to a physics function: names the parameter, the value and the rule.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PhysicsError {
    /// A scalar parameter outside its allowed range.
    #[error("invalid {parameter} = {value}: {reason}")]
    OutOfRange {
        /// Parameter name as the user spells it (`bandwidth`, `fwhm_deg`, `ell`, ...).
        parameter: &'static str,
        /// The offending value.
        value: f64,
        /// The rule it breaks, e.g. "must be in (0, 2)".
        reason: &'static str,
    },
    /// A computed quantity is not a finite number: the configuration lies outside the
    /// range where the kernels can be evaluated in double precision.
    #[error(
        "{quantity} = {value} at ℓ = {} is not a finite number: the kernels cannot be \
         evaluated for this configuration (check bandwidth, nu0_ghz, t_cmb_k and ℓ)",
        readable(*ell)
    )]
    NonFinite {
        /// The quantity's name (an ell-table column).
        quantity: &'static str,
        /// Its value (NaN or ±∞).
        value: f64,
        /// The multipole where it occurred.
        ell: f64,
    },
    /// A tabulated bandpass or phase law that cannot be used.
    #[error("invalid {what} table{}: {reason}", at_line(*line))]
    Table {
        /// `bandpass` or `phase law`.
        what: &'static str,
        /// 1-based line number (0 when the table as a whole is wrong).
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

/// A number in plain notation, or scientific beyond 1e15 (ℓ = 1e300 is not 301 digits).
fn readable(x: f64) -> String {
    if x.abs() >= 1e15 {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// ", line N" for an error on one row; nothing for the table as a whole (line 0).
fn at_line(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(", line {line}")
    }
}
