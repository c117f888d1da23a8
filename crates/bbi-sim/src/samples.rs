//! Bolometer samples S_k = Σ_f w_f S_k^cross(x_f) (+ auto terms); docs/physics.md,
//! §Frequency grid and samples.
//!
//! The η̃ band integral is done once per map and per integer phase difference δ:
//! Y_β(δ) = Σ_f w_f e^{iφ0 δ f(x_f)} V_β(x_f u_β). A sample is then a sum of Re Y over
//! the sample's terms, O(terms) instead of O(terms × n_freq).

use bbi_physics::PhaseLaw;
use num_complex::Complex64;

use crate::phases::PhaseSequence;
use crate::sky::{FreqNode, Visibilities};

/// Samples of one map split by sky component, so the unpolarized-sky leakage run reuses
/// the same draw: `intensity` is the signal of the I part alone, `polarization` of Q, U.
#[derive(Debug, Clone, PartialEq)]
pub struct MapSamples {
    /// S_k of V_I (and the auto offset).
    pub intensity: Vec<f64>,
    /// S_k of V_Q, V_U.
    pub polarization: Vec<f64>,
}

/// Precomputed phasors w_f e^{iφ0 δ f(x_f)} for every δ ∈ [−(N_φ−1), N_φ−1].
#[derive(Debug, Clone)]
pub struct Sampler {
    phasor: Vec<Complex64>,
    n_freq: usize,
    max_delta: i32,
    n_classes: usize,
    /// Point index of the zero baseline when auto terms are simulated, and N_h.
    auto: Option<(usize, f64)>,
}

impl Sampler {
    /// Phasors for `law` on the band nodes; `auto` = (zero-baseline point, N_h).
    pub fn new(
        nodes: &[FreqNode],
        law: &PhaseLaw,
        phi0: f64,
        n_phases: usize,
        n_classes: usize,
        auto: Option<(usize, f64)>,
    ) -> Self {
        let max_delta = n_phases as i32 - 1;
        let phasor = (-max_delta..=max_delta)
            .flat_map(|d| {
                nodes.iter().map(move |node| {
                    Complex64::from_polar(node.w, phi0 * f64::from(d) * law.factor(node.x))
                })
            })
            .collect();
        Self {
            phasor,
            n_freq: nodes.len(),
            max_delta,
            n_classes,
            auto,
        }
    }

    /// Re Y(δ) for every δ of one point and Stokes component `s`, index δ + max_delta.
    fn band_integrals(&self, vis: &Visibilities, point: usize, s: usize) -> Vec<f64> {
        let v = &vis.values[point * self.n_freq..(point + 1) * self.n_freq];
        self.phasor
            .chunks_exact(self.n_freq)
            .map(|row| row.iter().zip(v).map(|(p, v)| (p * v[s]).re).sum())
            .collect()
    }

    /// Noise-free samples of one map for the phase sequence `seq`.
    pub fn samples(&self, seq: &PhaseSequence, vis: &Visibilities) -> MapSamples {
        let tables: Vec<[Vec<f64>; 3]> = (0..self.n_points())
            .map(|p| [0, 1, 2].map(|s| self.band_integrals(vis, p, s)))
            .collect();
        let off = self.max_delta;
        let n_d = seq.n_samples();
        let mut intensity = Vec::with_capacity(n_d);
        let mut polarization = Vec::with_capacity(n_d);
        for k in 0..n_d {
            let (mut si, mut sp) = (0.0, 0.0);
            self.for_each_coefficient(seq, k, |point, s, d, coeff| {
                let y = coeff * tables[point][s][(d + off) as usize];
                if s == 0 { si += y } else { sp += y }
            });
            intensity.push(si);
            polarization.push(sp);
        }
        MapSamples {
            intensity,
            polarization,
        }
    }

    /// Calls `f(point, stokes, δ, c)` for every term c·Re Y_{point,stokes}(δ) of sample
    /// `k`: the samples are linear in the band integrals Y, and this is that map (the
    /// exact engine builds its operator from it).
    ///
    /// Per term (weight c, differences δ1..δ4 of ∥∥, ⊥⊥, ∥⊥, ⊥∥) the cross signal is
    /// c·Re[Y_{I+Q}(δ1) + Y_{I−Q}(δ2) + Y_U(δ3) + Y_U(δ4)] (2Re Σ_p e^{iD_p}V_p with
    /// V_∥∥ = (V_I+V_Q)/2, ..., V_V = 0). Auto terms: N_h Σ_f w_f V_I(0) plus
    /// Σ_i Re[e^{iψ_i f(x)} V_U(0)] per horn.
    pub fn for_each_coefficient(
        &self,
        seq: &PhaseSequence,
        k: usize,
        mut f: impl FnMut(usize, usize, i32, f64),
    ) {
        for t in seq.sample(k) {
            let c = t.class as usize;
            let [d1, d2, d3, d4] = t.delta;
            f(c, 0, d1, t.weight);
            f(c, 0, d2, t.weight);
            f(c, 1, d1, t.weight);
            f(c, 1, d2, -t.weight);
            f(c, 2, d3, t.weight);
            f(c, 2, d4, t.weight);
        }
        if let Some((point, n_h)) = self.auto {
            f(point, 0, 0, n_h); // δ = 0 phasors are the weights
            for t in seq.sample_auto(k) {
                f(point, 2, t.delta, t.weight);
            }
        }
    }

    /// The phasor w_f e^{iφ0 δ f(x_f)} of difference δ at node `node`.
    pub fn phasor(&self, delta: i32, node: usize) -> Complex64 {
        self.phasor[(delta + self.max_delta) as usize * self.n_freq + node]
    }

    /// The largest phase difference N_φ − 1.
    pub fn max_delta(&self) -> i32 {
        self.max_delta
    }

    /// Number of baseline points: the classes, plus the zero baseline with auto terms.
    pub fn n_points(&self) -> usize {
        self.n_classes + usize::from(self.auto.is_some())
    }
}
