//! Gaussian CMB skies drawn directly in the uv plane, and their visibilities.
//!
//! # Why uv space and not a map + FFT
//! A visibility only sees the sky's Fourier modes within a few beam widths of x·u_β,
//! V_S(x u_β) = ∫ S̃(w) Ã_x(x u_β − w) d²w (docs/physics.md, §Conventions; paper eq.
//! broadvispower).
//! We therefore draw the modes S̃(w) only on the grid points w_j = δ·(i, k) inside those
//! discs and replace the integral by the Riemann sum Σ_j S̃(w_j) Ã_x(x u_β − w_j) δ².
//! Per cell, S̃ is complex Gaussian with ⟨|S̃|²⟩ = C_ℓ/δ², and the reality of the sky is
//! imposed by S̃(−w) = S̃*(w) (only one half-plane is drawn). A map + FFT would need a
//! field of view ≫ the beam (the uv resolution is 1/FoV) and a map resolution finer than
//! the longest x·u_β: a ~512² transform per Stokes per map, 2–3 orders of magnitude more
//! work than the ~10⁴ modes the kernels actually touch.
//!
//! The discretisation is exact in distribution for the discrete field and converges
//! spectrally to the continuum: the covariance ⟨V V'*⟩ = Σ_j C_j Ã Ã' δ² is a Riemann sum
//! of a Gaussian of width s = 1/√(2πΩ), whose relative error is ~exp(−π² s²/δ²)
//! (≈ 1e−11 for the default δ = 0.25/√Ω). The same sum gives the estimator weight W_β,
//! so the MC estimator is unbiased for the discrete field by construction.
//!
//! E/B → Q/U by the flat-sky rotation Q̃ = Ẽ cos2φ_w − B̃ sin2φ_w,
//! Ũ = Ẽ sin2φ_w + B̃ cos2φ_w; T and E correlated through C_TE.

use std::collections::{BTreeMap, HashMap};
use std::f64::consts::PI;

use bbi_physics::Beam;
use num_complex::Complex64;
use rand::RngExt;
use rand::rngs::StdRng;
use rand_distr::StandardNormal;

use crate::spectrum::Spectrum;

/// Kernels are truncated at this many Gaussian widths s_x (relative value e^{−18}).
pub(crate) const KERNEL_RADIUS_SIGMAS: f64 = 6.0;

/// A quadrature node of the band: x = ν/ν0 and weight w (Σ w = 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreqNode {
    /// x = ν/ν0.
    pub x: f64,
    /// Quadrature weight of J_N.
    pub w: f64,
}

/// Per-mode amplitudes (already multiplied by the cell size δ): T = t·g1,
/// E = e1·g1 + e2·g2, B = b·g3 for unit complex normals g, and the rotation angle 2φ_w.
#[derive(Debug, Clone, Copy)]
struct Mode {
    t: f64,
    e1: f64,
    e2: f64,
    b: f64,
    cos2: f64,
    sin2: f64,
    ell: f64,
}

/// Kernel samples of one target (a baseline point at one frequency node): entries
/// `start..split` use the drawn mode, `split..end` its mirror S̃(−w) = S̃*(w).
#[derive(Debug, Clone, Copy)]
struct Target {
    start: usize,
    split: usize,
    end: usize,
}

/// Expected squared visibility moduli of one baseline point for the input spectrum,
/// E|V|² in μK² sr²: intensity, the E-rotated and the B-rotated polarization.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExpectedPower {
    /// E|V_I|².
    pub tt: f64,
    /// E|V_E|² with V_E = cos2φ_u V_Q + sin2φ_u V_U.
    pub ee: f64,
    /// E|V_B|² with V_B = −sin2φ_u V_Q + cos2φ_u V_U.
    pub bb: f64,
    /// Σ_j β̃_j² δ² = ∫|β̃|² d²w in sr² (the same for any spectrum): E|V|² = C·kernel for a
    /// flat spectrum, so E|V|²/kernel is the kernel-smeared spectrum.
    pub kernel: f64,
}

/// The sky covariance of one grid mode (amplitudes already × δ, in μK²·(uv units)² δ²):
/// E|T|², E|E|², E|B|², E[T Ē], the mode's rotation angle (cos 2φ_w, sin 2φ_w) and its ℓ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeMoments {
    /// E|T̃|² δ².
    pub tt: f64,
    /// E|Ẽ|² δ².
    pub ee: f64,
    /// E|B̃|² δ².
    pub bb: f64,
    /// E[T̃ Ẽ*] δ².
    pub te: f64,
    /// cos 2φ_w.
    pub cos2: f64,
    /// sin 2φ_w.
    pub sin2: f64,
    /// ℓ = 2π|w|.
    pub ell: f64,
}

/// One kernel sample seen from its mode: target index (point · n_freq + node), kernel
/// value, and whether the target sees the mode's mirror S̃(−w) = S̃*(w).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModeEntry {
    /// Target (point, node) index.
    pub target: u32,
    /// Ã_x(x u − w).
    pub kernel: f64,
    /// The target sees S̃*(w).
    pub mirrored: bool,
}

/// One sky realization: (T̃, Q̃, Ũ)·δ on every drawn grid mode, in μK·(uv units).
#[derive(Debug, Clone)]
pub struct Sky {
    modes: Vec<[Complex64; 3]>,
}

/// Visibilities (V_I, V_Q, V_U) in μK·sr of every baseline point at every frequency node,
/// indexed `point * n_freq + node` (V_V = 0 for the CMB).
#[derive(Debug, Clone)]
pub struct Visibilities {
    /// Per (point, node).
    pub values: Vec<[Complex64; 3]>,
    /// Number of frequency nodes.
    pub n_freq: usize,
}

impl Visibilities {
    /// Band-integrated visibilities Σ_f w_f V(x_f u) of one point.
    pub fn broadband(&self, point: usize, nodes: &[FreqNode]) -> [Complex64; 3] {
        let mut out = [Complex64::default(); 3];
        for (node, v) in nodes
            .iter()
            .zip(&self.values[point * self.n_freq..(point + 1) * self.n_freq])
        {
            for s in 0..3 {
                out[s] += node.w * v[s];
            }
        }
        out
    }
}

/// The uv grid, its modes' spectral amplitudes and every kernel sample, built once per
/// configuration.
#[derive(Debug, Clone)]
pub struct UvEngine {
    modes: Vec<Mode>,
    targets: Vec<Target>,
    entry_mode: Vec<u32>,
    entry_kernel: Vec<f64>,
    n_freq: usize,
    expected: Vec<ExpectedPower>,
}

impl UvEngine {
    /// Grid of spacing `step` (uv units) covering the kernels Ã_x(x u_p − w) of every point
    /// `points[p]` (wavelengths at ν0) at every node.
    pub fn new(
        points: &[[f64; 2]],
        nodes: &[FreqNode],
        beam: &Beam,
        spectrum: &Spectrum,
        step: f64,
    ) -> Self {
        let mut index: HashMap<(i32, i32), u32> = HashMap::new();
        let mut modes = Vec::new();
        let mut targets = Vec::with_capacity(points.len() * nodes.len());
        let mut entry_mode = Vec::new();
        let mut entry_kernel = Vec::new();
        let mut expected = Vec::with_capacity(points.len());
        for u in points {
            // Band-averaged kernel β̃_j = Σ_f w_f Ã_x(x u − w_j) for the estimator weights;
            // a BTreeMap keeps the summation order (hence the result) deterministic.
            let mut band_kernel: BTreeMap<(i32, i32), f64> = BTreeMap::new();
            for node in nodes {
                let centre = [node.x * u[0], node.x * u[1]];
                let radius = KERNEL_RADIUS_SIGMAS / (2.0 * PI * beam.omega_at(node.x)).sqrt();
                let mut direct = Vec::new();
                let mut mirrored = Vec::new();
                let i_range = ((centre[0] - radius) / step).ceil() as i32
                    ..=((centre[0] + radius) / step).floor() as i32;
                for i in i_range {
                    let wx = f64::from(i) * step;
                    let half = (radius * radius - (wx - centre[0]).powi(2)).max(0.0).sqrt();
                    for k in ((centre[1] - half) / step).ceil() as i32
                        ..=((centre[1] + half) / step).floor() as i32
                    {
                        if i == 0 && k == 0 {
                            continue; // C_0 = 0: the monopole carries no power
                        }
                        let wy = f64::from(k) * step;
                        let d2 = (wx - centre[0]).powi(2) + (wy - centre[1]).powi(2);
                        let kernel = beam.transform(d2, node.x);
                        *band_kernel.entry((i, k)).or_insert(0.0) += node.w * kernel;
                        let canonical = i > 0 || (i == 0 && k > 0);
                        let key = if canonical { (i, k) } else { (-i, -k) };
                        let slot = *index.entry(key).or_insert_with(|| {
                            modes.push(Mode::new(key, step, spectrum));
                            (modes.len() - 1) as u32
                        });
                        if canonical {
                            direct.push((slot, kernel));
                        } else {
                            mirrored.push((slot, kernel));
                        }
                    }
                }
                let start = entry_mode.len();
                let split = start + direct.len();
                for (slot, kernel) in direct.into_iter().chain(mirrored) {
                    entry_mode.push(slot);
                    entry_kernel.push(kernel);
                }
                targets.push(Target {
                    start,
                    split,
                    end: entry_mode.len(),
                });
            }
            expected.push(expected_power(*u, &band_kernel, step, spectrum));
        }
        Self {
            modes,
            targets,
            entry_mode,
            entry_kernel,
            n_freq: nodes.len(),
            expected,
        }
    }

    /// Number of independent grid modes drawn per Stokes parameter and map.
    pub fn n_modes(&self) -> usize {
        self.modes.len()
    }

    /// Expected |V|² of point `p` (band-integrated visibility) for the input spectrum.
    pub fn expected_power(&self, p: usize) -> ExpectedPower {
        self.expected[p]
    }

    /// The covariance of every grid mode, in mode order.
    pub fn mode_moments(&self) -> Vec<ModeMoments> {
        self.modes
            .iter()
            .map(|m| ModeMoments {
                tt: m.t * m.t,
                ee: m.e1 * m.e1 + m.e2 * m.e2,
                bb: m.b * m.b,
                te: m.t * m.e1,
                cos2: m.cos2,
                sin2: m.sin2,
                ell: m.ell,
            })
            .collect()
    }

    /// Every kernel sample grouped by mode: `(starts, entries)` with mode j's samples at
    /// `entries[starts[j]..starts[j + 1]]` (a counting sort of the target-major layout).
    pub fn entries_by_mode(&self) -> (Vec<usize>, Vec<ModeEntry>) {
        let mut starts = vec![0usize; self.modes.len() + 1];
        for &m in &self.entry_mode {
            starts[m as usize + 1] += 1;
        }
        for j in 0..self.modes.len() {
            starts[j + 1] += starts[j];
        }
        let mut next = starts.clone();
        let mut entries = vec![ModeEntry::default(); self.entry_mode.len()];
        for (mode, entry) in self.samples() {
            let slot = &mut next[mode as usize];
            entries[*slot] = entry;
            *slot += 1;
        }
        (starts, entries)
    }

    /// Every kernel sample as (mode, sample), target-major.
    fn samples(&self) -> impl Iterator<Item = (u32, ModeEntry)> + '_ {
        self.targets
            .iter()
            .enumerate()
            .flat_map(move |(t, target)| {
                (target.start..target.end).map(move |e| {
                    (
                        self.entry_mode[e],
                        ModeEntry {
                            target: t as u32,
                            kernel: self.entry_kernel[e],
                            mirrored: e >= target.split,
                        },
                    )
                })
            })
    }

    /// Draws one Gaussian realization of every mode (6 standard normals per mode).
    pub fn draw_sky(&self, rng: &mut StdRng, polarized: bool) -> Sky {
        let modes = self
            .modes
            .iter()
            .map(|m| {
                let g1 = complex_normal(rng);
                let g2 = complex_normal(rng);
                let g3 = complex_normal(rng);
                let t = m.t * g1;
                if !polarized {
                    return [t, Complex64::default(), Complex64::default()];
                }
                let e = m.e1 * g1 + m.e2 * g2;
                let b = m.b * g3;
                [t, e * m.cos2 - b * m.sin2, e * m.sin2 + b * m.cos2]
            })
            .collect();
        Sky { modes }
    }

    /// Visibilities of one sky at every (point, node): the discrete kernel convolution.
    pub fn visibilities(&self, sky: &Sky) -> Visibilities {
        let values = self
            .targets
            .iter()
            .map(|t| {
                let sum = |range: std::ops::Range<usize>| {
                    let mut acc = [Complex64::default(); 3];
                    for e in range {
                        let m = &sky.modes[self.entry_mode[e] as usize];
                        let k = self.entry_kernel[e];
                        for s in 0..3 {
                            acc[s] += k * m[s];
                        }
                    }
                    acc
                };
                let direct = sum(t.start..t.split);
                let mirrored = sum(t.split..t.end);
                [0, 1, 2].map(|s| direct[s] + mirrored[s].conj())
            })
            .collect();
        Visibilities {
            values,
            n_freq: self.n_freq,
        }
    }
}

impl Mode {
    fn new((i, k): (i32, i32), step: f64, spectrum: &Spectrum) -> Self {
        let (wx, wy) = (f64::from(i) * step, f64::from(k) * step);
        let cl = spectrum.cl(2.0 * PI * wx.hypot(wy));
        let phi = wy.atan2(wx);
        // Cholesky factor of [[TT, TE], [TE, EE]]; the clamp in `Spectrum::cl` keeps it real.
        let t = cl.tt.sqrt();
        let e1 = if t > 0.0 { cl.te / t } else { 0.0 };
        let e2 = (cl.ee - e1 * e1).max(0.0).sqrt();
        // ⟨|S̃|²⟩ = C/δ² per cell and the Riemann sum's δ²: amplitude √C·δ.
        Self {
            t: t * step,
            e1: e1 * step,
            e2: e2 * step,
            b: cl.bb.sqrt() * step,
            cos2: (2.0 * phi).cos(),
            sin2: (2.0 * phi).sin(),
            ell: 2.0 * PI * wx.hypot(wy),
        }
    }
}

/// Unit complex normal: E|g|² = 1, real and imaginary parts N(0, 1/2).
fn complex_normal(rng: &mut StdRng) -> Complex64 {
    let re: f64 = rng.sample(StandardNormal);
    let im: f64 = rng.sample(StandardNormal);
    Complex64::new(re, im) * std::f64::consts::FRAC_1_SQRT_2
}

/// E|V|² = Σ_j C(w_j) β̃_j² δ² over the full plane, with the E/B projection on the
/// baseline's angle: a mode at angle φ_w enters V_E with cos 2(φ_w − φ_u) of its E part and
/// −sin 2(φ_w − φ_u) of its B part.
fn expected_power(
    u: [f64; 2],
    band_kernel: &BTreeMap<(i32, i32), f64>,
    step: f64,
    spectrum: &Spectrum,
) -> ExpectedPower {
    let phi_u = u[1].atan2(u[0]);
    let mut out = ExpectedPower::default();
    for (&(i, k), &kernel) in band_kernel {
        let (wx, wy) = (f64::from(i) * step, f64::from(k) * step);
        let cl = spectrum.cl(2.0 * PI * wx.hypot(wy));
        let weight = kernel * kernel * step * step;
        let delta = 2.0 * (wy.atan2(wx) - phi_u);
        let (c2, s2) = (delta.cos().powi(2), delta.sin().powi(2));
        out.kernel += weight;
        out.tt += weight * cl.tt;
        out.ee += weight * (cl.ee * c2 + cl.bb * s2);
        out.bb += weight * (cl.bb * c2 + cl.ee * s2);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use std::fmt::Write as _;

    fn beam() -> Beam {
        // Ω of a 15° FWHM beam (docs/physics.md, §Conventions), written out so this test
        // does not depend on the physics crate's constructor.
        Beam {
            omega_sr: 0.077661,
            frequency_scaling: false,
        }
    }

    fn flat_spectrum() -> Spectrum {
        let mut text = String::new();
        for ell in 2..=2000 {
            let d = f64::from(ell) * f64::from(ell + 1) / (2.0 * PI); // C_ℓ = 1 μK²
            writeln!(text, "{ell} {d} {} {} 0", 0.5 * d, 0.25 * d).unwrap();
        }
        Spectrum::from_camb_text(&text, crate::spectrum::CambLayout::Lensed).expect("flat spectrum")
    }

    /// Band-integrated kernel on the MC grid against the physics crate: for a flat C_ℓ,
    /// E|V|² = C ∫|β̃|² d²w = C Ω_s/2 = C Ω/(2κ1) (docs/physics.md, §Kernels), κ1 from
    /// `bbi_physics`.
    #[test]
    fn smeared_visibility_power_matches_kappa1() {
        let spectrum = flat_spectrum();
        let b = beam();
        let band = bbi_physics::Bandpass::gaussian(0.2).unwrap();
        let nodes: Vec<FreqNode> = band
            .quadrature(48)
            .into_iter()
            .map(|(x, w)| FreqNode { x, w })
            .collect();
        let u = [24.0, 8.0];
        let engine = UvEngine::new(&[u], &nodes, &b, &spectrum, 0.25 / b.omega_sr.sqrt());
        let ell = 2.0 * PI * u[0].hypot(u[1]);
        let kappa1 = bbi_physics::kappa1(&b, &band, ell).unwrap();
        assert!(kappa1 > 1.3, "a smeared case: κ1 = {kappa1}");
        let expected = b.omega_sr / (2.0 * kappa1);
        let got = engine.expected_power(0).tt;
        assert!((got / expected - 1.0).abs() < 1e-4, "{got} vs {expected}");
    }

    /// Flat C_ℓ: ⟨|V|²⟩ = C ∫Ã² d²w = C Ω/2 exactly (Gaussian integral), the continuum
    /// value the Riemann sum must reproduce; the MC scatter is 1/√N.
    #[test]
    fn visibility_variance_matches_the_continuum_integral() {
        let spectrum = flat_spectrum();
        let b = beam();
        let step = 0.25 / b.omega_sr.sqrt();
        let nodes = [FreqNode { x: 1.0, w: 1.0 }];
        let engine = UvEngine::new(&[[20.0, 5.0]], &nodes, &b, &spectrum, step);
        let exact = b.omega_sr / 2.0;
        let e = engine.expected_power(0);
        // Tolerance: linear interpolation of D_ℓ = ℓ(ℓ+1)/2π between integers overshoots a
        // flat C_ℓ by up to 1/(8π D_ℓ) ≈ 2e−5 here; the Riemann sum itself is exact to 1e−11.
        assert!((e.tt / exact - 1.0).abs() < 3e-5, "{} vs {exact}", e.tt);
        // Polarized parts: E and B each pick up (1 ± rotation leakage); sum is exact.
        assert!(((e.ee + e.bb) / (0.75 * exact) - 1.0).abs() < 3e-5);
        let mut rng = StdRng::seed_from_u64(7);
        let n = 4000;
        let (mut p_i, mut p_pol) = (0.0, 0.0);
        for _ in 0..n {
            let v = engine.visibilities(&engine.draw_sky(&mut rng, true));
            p_i += v.values[0][0].norm_sqr();
            p_pol += v.values[0][1].norm_sqr() + v.values[0][2].norm_sqr();
        }
        let (p_i, p_pol) = (p_i / f64::from(n), p_pol / f64::from(n));
        // 4σ for an exponential variable's mean; Q + U power = (EE + BB) Ω/2.
        let tol = 4.0 / f64::from(n).sqrt();
        assert!((p_i / exact - 1.0).abs() < tol, "{p_i} vs {exact}");
        assert!((p_pol / (0.75 * exact) - 1.0).abs() < tol * 2f64.sqrt());
    }

    #[test]
    fn unpolarized_sky_has_no_q_u_and_mirrored_modes_keep_the_sky_real() {
        let spectrum = Spectrum::wmap5_default();
        let b = beam();
        // A point at the origin sees w and −w alike: V(0) = ∫ S A dn is real.
        let nodes = [FreqNode { x: 1.0, w: 1.0 }];
        let engine = UvEngine::new(&[[0.0, 0.0], [8.0, 0.0]], &nodes, &b, &spectrum, 0.9);
        let mut rng = StdRng::seed_from_u64(3);
        let sky = engine.draw_sky(&mut rng, false);
        let v = engine.visibilities(&sky);
        assert!(v.values[0][0].im.abs() < 1e-12 * v.values[0][0].re.abs().max(1.0));
        assert!(v.values[0][0].norm() > 0.0);
        assert_eq!(v.values[1][1], Complex64::default());
        assert_eq!(v.values[1][2], Complex64::default());
    }
}
