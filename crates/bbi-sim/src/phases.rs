//! Phase-shifter sequences (docs/physics.md, §Phase schemes).
//!
//! Phases are kept as integer steps m of the unwrapped nominal increment
//! φ0 = 2π·range_turns/N_φ, so a channel's phase at ν0 is m·φ0 and at x = ν/ν0 it is
//! m·φ0·f(x) for the shifter law f ([`bbi_physics::PhaseLaw::factor`]). Every product phase difference of a pair is an integer
//! δ ∈ [−(N_φ−1), N_φ−1] times φ0, which lets the sampler precompute the η̃ band integral
//! once per δ (paper §5, step 2: "for every phase difference").

use rand::RngExt;
use rand::rngs::StdRng;

use crate::PhaseScheme;
use crate::array::{BaselineClass, HornArray};

/// One modulated pair (or the coherent class stand-in) in one sample: it adds
/// `weight`·γ(φ0·δ) to its class's row entries. δ is ordered (∥∥, ⊥⊥, ∥⊥, ⊥∥).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Term {
    /// Baseline class index.
    pub class: u32,
    /// Number of pairs sharing these differences (N_eq for the coherent scheme).
    pub weight: f64,
    /// Integer phase differences of the four polarization products.
    pub delta: [i32; 4],
}

/// Same-horn ∥⊥ modulation of the auto terms in one sample: `weight` horns with the
/// difference ψ = φ0·δ between their two channels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutoTerm {
    /// Number of horns with this difference.
    pub weight: f64,
    /// Integer phase difference Φ_∥ − Φ_⊥.
    pub delta: i32,
}

/// The phase sequence of N_d samples, as per-sample lists of [`Term`]s.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseSequence {
    /// All terms; sample k owns `terms[starts[k]..starts[k + 1]]`.
    pub terms: Vec<Term>,
    /// Offsets into `terms`, length N_d + 1.
    pub starts: Vec<usize>,
    /// Auto terms; sample k owns `auto[auto_starts[k]..auto_starts[k + 1]]`.
    pub auto: Vec<AutoTerm>,
    /// Offsets into `auto`, length N_d + 1.
    pub auto_starts: Vec<usize>,
}

impl PhaseSequence {
    /// Number of samples N_d.
    pub fn n_samples(&self) -> usize {
        self.starts.len() - 1
    }

    /// Terms of sample k.
    pub fn sample(&self, k: usize) -> &[Term] {
        &self.terms[self.starts[k]..self.starts[k + 1]]
    }

    /// The largest |δ| of any term (N_φ − 1 at most).
    pub fn max_delta(&self) -> i32 {
        let terms = self.terms.iter().flat_map(|t| t.delta);
        let auto = self.auto.iter().map(|t| t.delta);
        terms.chain(auto).map(i32::abs).max().unwrap_or(0)
    }

    /// Auto terms of sample k.
    pub fn sample_auto(&self, k: usize) -> &[AutoTerm] {
        &self.auto[self.auto_starts[k]..self.auto_starts[k + 1]]
    }

    /// Draws N_d samples of `scheme` with N_φ phase values.
    ///
    /// - Coherent (idealized, default): every class behaves as one virtual pair with four
    ///   channel phases drawn uniformly per sample, so all N_eq pairs share the same four
    ///   differences (D1 + D2 = D3 + D4 as for a real pair). The auto terms get one
    ///   common ∥⊥ difference for all horns.
    /// - Affine (physical): Φ_{i,η} = φ0·[(a_η·p_i + c_η) mod N_φ] with a_η ∈ Z²_{N_φ},
    ///   c_η ∈ Z_{N_φ} drawn per sample and polarization; ∥∥ and ⊥⊥ are coherent at ν0,
    ///   ∥⊥ and ⊥∥ are not.
    /// - Random: every channel phase drawn independently.
    pub fn draw(
        scheme: PhaseScheme,
        array: &HornArray,
        classes: &[BaselineClass],
        n_phases: usize,
        n_samples: usize,
        rng: &mut StdRng,
    ) -> Self {
        let np = n_phases as i32;
        let n_h = array.n_horns();
        let mut seq = Self {
            terms: Vec::new(),
            starts: vec![0],
            auto: Vec::new(),
            auto_starts: vec![0],
        };
        let mut channel = vec![[0_i32; 2]; n_h];
        for _ in 0..n_samples {
            match scheme {
                PhaseScheme::Coherent => {
                    for (c, class) in classes.iter().enumerate() {
                        let [a_par, a_perp, b_par, b_perp] =
                            [(); 4].map(|()| rng.random_range(0..np));
                        seq.terms.push(Term {
                            class: c as u32,
                            weight: class.n_eq() as f64,
                            delta: [
                                a_par - b_par,
                                a_perp - b_perp,
                                a_par - b_perp,
                                a_perp - b_par,
                            ],
                        });
                    }
                    let psi = rng.random_range(0..np) - rng.random_range(0..np);
                    seq.auto.push(AutoTerm {
                        weight: n_h as f64,
                        delta: psi,
                    });
                }
                PhaseScheme::Affine => {
                    let mut coeffs = [[0_i32; 3]; 2];
                    for eta in &mut coeffs {
                        *eta = [(); 3].map(|()| rng.random_range(0..np));
                    }
                    for (i, ch) in channel.iter_mut().enumerate() {
                        let p = array.position(i);
                        *ch = coeffs.map(|[ax, ay, c]| (ax * p[0] + ay * p[1] + c).rem_euclid(np));
                    }
                    seq.push_channel_terms(classes, &channel);
                }
                PhaseScheme::Random => {
                    for ch in &mut channel {
                        *ch = [rng.random_range(0..np), rng.random_range(0..np)];
                    }
                    seq.push_channel_terms(classes, &channel);
                }
            }
            seq.starts.push(seq.terms.len());
            seq.auto_starts.push(seq.auto.len());
        }
        seq
    }

    /// Terms of one sample from explicit channel phases `channel[i] = [m_∥, m_⊥]`.
    fn push_channel_terms(&mut self, classes: &[BaselineClass], channel: &[[i32; 2]]) {
        for (c, class) in classes.iter().enumerate() {
            for &(i, j) in &class.pairs {
                let ([ip, is], [jp, js]) = (channel[i], channel[j]);
                self.terms.push(Term {
                    class: c as u32,
                    weight: 1.0,
                    delta: [ip - jp, is - js, ip - js, is - jp],
                });
            }
        }
        for &[p, s] in channel {
            self.auto.push(AutoTerm {
                weight: 1.0,
                delta: p - s,
            });
        }
    }
}

/// Row entries γ(D) of one pair for the unknowns
/// [ReV_I, ImV_I, ReV_Q, ImV_Q, ReV_U, ImV_U, ReV_V, ImV_V] (docs/physics.md,
/// §Row entries):
/// 2Re[Σ_p e^{iD_p} V_p] with V_∥∥ = (V_I+V_Q)/2, V_⊥⊥ = (V_I−V_Q)/2,
/// V_∥⊥ = (V_U−iV_V)/2, V_⊥∥ = (V_U+iV_V)/2.
/// Takes the (sin, cos) of the four differences D_p (tabulated by the callers).
pub fn gamma([(s1, c1), (s2, c2), (s3, c3), (s4, c4)]: [(f64, f64); 4]) -> [f64; 8] {
    [
        c1 + c2,
        -(s1 + s2),
        c1 - c2,
        -(s1 - s2),
        c3 + c4,
        -(s3 + s4),
        s3 - s4,
        c3 - c4,
    ]
}

/// The part of [`gamma`] that product `p` (0..4: ∥∥, ⊥⊥, ∥⊥, ⊥∥) contributes at phase
/// difference `d`: γ(D) = Σ_p γ_p(D_p), so a row entry is a sum of one function of each
/// product's difference (what the structured solver tabulates per δ).
pub fn gamma_product(p: usize, d: f64) -> [f64; 8] {
    let (s, c) = d.sin_cos();
    match p {
        0 => [c, -s, c, -s, 0.0, 0.0, 0.0, 0.0],
        1 => [c, -s, -c, s, 0.0, 0.0, 0.0, 0.0],
        2 => [0.0, 0.0, 0.0, 0.0, c, -s, s, c],
        _ => [0.0, 0.0, 0.0, 0.0, c, -s, -s, -c],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;
    use rand::SeedableRng;

    #[test]
    fn gamma_reproduces_the_pair_signal() {
        // 2 Re Σ_p e^{iD_p} V_p against γ·X for arbitrary Stokes visibilities.
        let v = [
            Complex64::new(1.3, -0.4),
            Complex64::new(0.2, 0.7),
            Complex64::new(-0.5, 0.1),
            Complex64::new(0.3, -0.9),
        ];
        let [vi, vq, vu, vv] = v;
        let i = Complex64::i();
        let products = [
            (vi + vq) / 2.0,
            (vi - vq) / 2.0,
            (vu - i * vv) / 2.0,
            (vu + i * vv) / 2.0,
        ];
        let d = [0.3, -1.7, 2.9, 4.4];
        let direct: f64 = d
            .iter()
            .zip(products)
            .map(|(&dp, p)| 2.0 * (Complex64::from_polar(1.0, dp) * p).re)
            .sum();
        let x = [vi.re, vi.im, vq.re, vq.im, vu.re, vu.im, vv.re, vv.im];
        let g = gamma(d.map(f64::sin_cos));
        let model: f64 = g.iter().zip(x).map(|(a, b)| a * b).sum();
        assert!((direct - model).abs() < 1e-14);
    }

    #[test]
    fn gamma_is_the_sum_of_its_product_parts() {
        let d = [0.3, -1.7, 2.9, 4.4];
        let sum = (0..4).fold([0.0; 8], |acc, p| {
            let g = gamma_product(p, d[p]);
            std::array::from_fn(|e| acc[e] + g[e])
        });
        for (a, b) in sum.iter().zip(gamma(d.map(f64::sin_cos))) {
            assert!((a - b).abs() < 1e-15, "{a} vs {b}");
        }
    }

    #[test]
    fn gamma_entries_have_zero_mean_and_unit_variance() {
        // The paper's footnote, for the coherent scheme's virtual-pair phases.
        let array = HornArray {
            side: 2,
            spacing_lambda: 1.0,
        };
        let classes = array.classes();
        let mut rng = StdRng::seed_from_u64(11);
        let n = 20000;
        let seq = PhaseSequence::draw(PhaseScheme::Coherent, &array, &classes, 12, n, &mut rng);
        let phi0 = 2.0 * std::f64::consts::PI / 12.0;
        let mut sum = [0.0; 8];
        let mut sum2 = [0.0; 8];
        for k in 0..n {
            let g = gamma(
                seq.sample(k)[0]
                    .delta
                    .map(|m| (f64::from(m) * phi0).sin_cos()),
            );
            for e in 0..8 {
                sum[e] += g[e];
                sum2[e] += g[e] * g[e];
            }
        }
        let nf = n as f64;
        for e in 0..8 {
            assert!((sum[e] / nf).abs() < 0.05, "mean of entry {e}");
            assert!((sum2[e] / nf - 1.0).abs() < 0.05, "variance of entry {e}");
        }
    }

    #[test]
    fn affine_scheme_is_coherent_for_parallel_products() {
        let array = HornArray {
            side: 3,
            spacing_lambda: 1.0,
        };
        let classes = array.classes();
        let mut rng = StdRng::seed_from_u64(5);
        let seq = PhaseSequence::draw(PhaseScheme::Affine, &array, &classes, 7, 50, &mut rng);
        for k in 0..50 {
            for (c, _) in classes.iter().enumerate() {
                let d: Vec<[i32; 4]> = seq
                    .sample(k)
                    .iter()
                    .filter(|t| t.class as usize == c)
                    .map(|t| t.delta)
                    .collect();
                // ∥∥ and ⊥⊥ phases agree mod N_φ across the class (coherent at ν0).
                for p in 0..2 {
                    assert!(d.iter().all(|x| (x[p] - d[0][p]).rem_euclid(7) == 0));
                }
            }
        }
        assert_eq!(seq.sample_auto(0).len(), 9);
    }
}
