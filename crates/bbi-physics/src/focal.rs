//! The power an off-axis bolometer keeps (docs/physics.md, §Focal plane and geometrical
//! phases).
//!
//! The combiner adds to baseline u, for the bolometer at direction θ (rad), the phase
//! t·x with t = 2π u·θ at x = ν/ν0. The band-averaged kernel becomes
//! β̃_θ(w) = ∫ J(x) Ã_x(w − x u) e^{itx} dx, and with Gaussian primary beams
//! (Ã_x(w) = Ω_x e^{−πΩ_x|w|²}) its power is a double integral over the band:
//!
//! ```text
//! ∫|β̃_θ|² d²w = ∫∫ J(x) J(x') K(x, x') cos(t(x − x')) dx dx',
//! K(x, x') = Ω_xΩ_x'/(Ω_x + Ω_x') · exp(−π a²(x − x')² Ω_xΩ_x'/(Ω_x + Ω_x')),
//! ```
//!
//! a = |u|. The ratio of this to its value at t = 0 is the power the bolometer keeps on
//! a locally flat spectrum. For a Gaussian band of width σ_x and a fixed beam it is
//! exp(−t²/(1/σ_x² + 2πΩa²)) (the closed form the tests hold the quadrature to).

use std::f64::consts::PI;

use crate::bandpass::GAUSSIAN_CUT;
use crate::records::Instrument;

/// Pairs whose beam overlap is below e^{−40} of the diagonal's are left out.
const OVERLAP_CUT: f64 = 40.0;

/// The band's node pairs at one baseline length: Δx of each pair and its weight
/// J J' K (pairs f ≤ f', the off-diagonal ones counted twice).
struct Pairs {
    delta: Vec<f64>,
    weight: Vec<f64>,
    /// Σ W, the power on the axis.
    total: f64,
}

impl Pairs {
    /// Nodes on composite Gauss–Legendre panels no wider than the overlap's e-folding
    /// width in Δx, 1/(a√(πΩ_max/2)), nor than a quarter turn of the phase at `t_max`
    /// (and at most the band's panel limit). Ω_max is the beam at the band's lower edge
    /// (a Gaussian's at 6σ), or at x = 0.05 if that is lower: below, a diffraction-limited
    /// beam would need ever finer panels for nodes that carry no weight.
    fn new(instrument: &Instrument, u_len: f64, t_max: f64) -> Self {
        let beam = &instrument.beam;
        let (lowest, _) = instrument.bandpass.support(GAUSSIAN_CUT);
        let omega_max = beam.omega_at(lowest.max(0.05)).max(beam.omega_sr);
        let overlap_width = 1.0 / (u_len * (PI * omega_max / 2.0).sqrt());
        let panel = overlap_width.min(0.5 * PI / t_max).min(0.1);
        let nodes = instrument.bandpass.integration_nodes(panel);
        let a2 = u_len * u_len;
        let (mut delta, mut weight) = (Vec::new(), Vec::new());
        for (i, &(x, w)) in nodes.iter().enumerate() {
            for (j, &(x2, w2)) in nodes[i..].iter().enumerate() {
                let (o1, o2) = (beam.omega_at(x), beam.omega_at(x2));
                let reduced = o1 * o2 / (o1 + o2);
                let d = x - x2;
                // Nodes increase, and (x − x')²·Ω_xΩ_x'/(Ω_x + Ω_x') grows with x' > x
                // for a fixed or a diffraction-limited beam: no later pair is kept.
                let exponent = PI * a2 * d * d * reduced;
                if exponent > OVERLAP_CUT {
                    break;
                }
                let twice = if j == 0 { 1.0 } else { 2.0 };
                delta.push(d);
                weight.push(twice * w * w2 * reduced * (-exponent).exp());
            }
        }
        let total = weight.iter().sum();
        Self {
            delta,
            weight,
            total,
        }
    }

    /// Σ W cos(tΔ) / Σ W.
    fn ratio(&self, t: f64) -> f64 {
        let kept: f64 = self
            .delta
            .iter()
            .zip(&self.weight)
            .map(|(d, w)| w * (t * d).cos())
            .sum();
        kept / self.total
    }

    /// The largest |Δx| of a pair.
    fn span(&self) -> f64 {
        self.delta.iter().fold(0.0, |m, d| m.max(d.abs()))
    }
}

/// L(u, θ): the band-averaged kernel power that the bolometer at direction θ keeps on
/// baseline u, over the on-axis bolometer's, for a locally flat spectrum; `u_len` = |u|
/// in λ0 and `theta_along_u_rad` = θ·û. Dimensionless, in (0, 1].
pub fn bolometer_power_ratio_baseline(
    instrument: &Instrument,
    u_len: f64,
    theta_along_u_rad: f64,
) -> f64 {
    if theta_along_u_rad == 0.0 {
        return 1.0;
    }
    let t = 2.0 * PI * u_len * theta_along_u_rad;
    Pairs::new(instrument, u_len, t.abs()).ratio(t)
}

/// ⟨L⟩ at ℓ = 2π|u|: [`bolometer_power_ratio_baseline`] averaged over the baseline's
/// orientation φ with respect to θ (|θ| = `theta_rad`), i.e. over θ·û = |θ| cos φ.
/// Dimensionless, 1 on the axis. The estimator that averages |V|² over a bin's baselines
/// and corrects for the lost power multiplies the noise term of ΔC_ℓ (K_sp) by 1/⟨L⟩.
pub fn bolometer_power_ratio(instrument: &Instrument, ell: f64, theta_rad: f64) -> f64 {
    if theta_rad == 0.0 {
        return 1.0;
    }
    let u_len = ell / (2.0 * PI);
    let t_max = 2.0 * PI * u_len * theta_rad.abs();
    let pairs = Pairs::new(instrument, u_len, t_max);
    // cos(t cos φ Δ) is even and π-periodic in φ: the midpoint rule on a quarter period
    // is the trapezoid rule on the whole one, whose error falls like J_{4n}(t_max Δ).
    let n = 8 + (t_max * pairs.span() / 2.0).ceil() as usize;
    let sum: f64 = (0..n)
        .map(|k| {
            let phi = (k as f64 + 0.5) * PI / (2.0 * n as f64);
            pairs.ratio(t_max * phi.cos())
        })
        .sum();
    sum / n as f64
}
