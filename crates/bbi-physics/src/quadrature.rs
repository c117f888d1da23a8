//! Gauss–Legendre rules: the one integration scheme of the crate (smooth integrands on
//! bounded panels; every kink of a bandpass is placed on a panel edge).

use std::borrow::Cow;
use std::sync::OnceLock;

/// Rules of up to this many nodes are computed once per process: the kernels rebuild
/// their grids for every instrument.
const CACHED_NODES: usize = 32;

type Rule = Vec<(f64, f64)>;

static LEGENDRE: [OnceLock<Rule>; CACHED_NODES + 1] = [const { OnceLock::new() }; CACHED_NODES + 1];
static HERMITE: [OnceLock<Rule>; CACHED_NODES + 1] = [const { OnceLock::new() }; CACHED_NODES + 1];

/// The rule of `n` nodes from `cache`, or computed afresh beyond [`CACHED_NODES`].
fn cached(
    cache: &'static [OnceLock<Rule>],
    n: usize,
    compute: fn(usize) -> Rule,
) -> Cow<'static, [(f64, f64)]> {
    match cache.get(n) {
        Some(cell) => Cow::Borrowed(cell.get_or_init(|| compute(n))),
        None => Cow::Owned(compute(n)),
    }
}

/// Nodes and weights of the n-point Gauss–Legendre rule on [−1, 1].
pub(crate) fn gauss_legendre(n: usize) -> Cow<'static, [(f64, f64)]> {
    cached(&LEGENDRE, n, compute_gauss_legendre)
}

/// Nodes and weights of the n-point Gauss–Hermite rule, ∫ f(t) e^{−t²} dt ≈ Σ w f(t).
pub(crate) fn gauss_hermite(n: usize) -> Cow<'static, [(f64, f64)]> {
    cached(&HERMITE, n, compute_gauss_hermite)
}

/// The Gauss–Legendre rule by Newton iteration on P_n from the Chebyshev-like initial
/// guess, converged to machine precision.
fn compute_gauss_legendre(n: usize) -> Rule {
    let mut rule = Vec::with_capacity(n);
    for i in 0..n {
        let mut t = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut derivative = 1.0;
        for _ in 0..100 {
            let (p, dp) = legendre_with_derivative(n, t);
            derivative = dp;
            let step = p / dp;
            t -= step;
            if step.abs() < 1e-16 {
                break;
            }
        }
        let (_, dp) = legendre_with_derivative(n, t);
        if dp.is_finite() {
            derivative = dp;
        }
        rule.push((t, 2.0 / ((1.0 - t * t) * derivative * derivative)));
    }
    rule.reverse();
    rule
}

/// The Gauss–Hermite rule by Newton iteration on the orthonormal Hermite recurrence
/// (Numerical Recipes' gauher initial guesses).
fn compute_gauss_hermite(n: usize) -> Rule {
    let pi_quarter = std::f64::consts::PI.powf(-0.25);
    let nf = n as f64;
    let mut roots = vec![0.0; n];
    let half = n.div_ceil(2);
    let mut t = 0.0;
    let mut rule = vec![(0.0, 0.0); n];
    for i in 0..half {
        t = match i {
            0 => (2.0 * nf + 1.0).sqrt() - 1.85575 * (2.0 * nf + 1.0).powf(-1.0 / 6.0),
            1 => t - 1.14 * nf.powf(0.426) / t,
            2 => 1.86 * t - 0.86 * roots[0],
            3 => 1.91 * t - 0.91 * roots[1],
            _ => 2.0 * t - roots[i - 2],
        };
        let mut derivative = 0.0;
        for _ in 0..100 {
            // Orthonormal recurrence: p_k = t√(2/k) p_{k−1} − √((k−1)/k) p_{k−2}.
            let (mut p1, mut p2) = (pi_quarter, 0.0);
            for k in 1..=n {
                let kf = k as f64;
                let p3 = p2;
                p2 = p1;
                p1 = t * (2.0 / kf).sqrt() * p2 - ((kf - 1.0) / kf).sqrt() * p3;
            }
            derivative = (2.0 * nf).sqrt() * p2;
            let step = p1 / derivative;
            t -= step;
            if step.abs() <= 1e-15 * t.abs().max(1.0) {
                break;
            }
        }
        roots[i] = t;
        let weight = 2.0 / (derivative * derivative);
        rule[i] = (-t, weight);
        rule[n - 1 - i] = (t, weight);
    }
    rule
}

/// P_n(t) and P_n'(t) by the three-term recurrence.
fn legendre_with_derivative(n: usize, t: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, t);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let k = k as f64;
        let p2 = ((2.0 * k - 1.0) * t * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
    }
    let n = n as f64;
    (p1, n * (t * p1 - p0) / (t * t - 1.0))
}

/// Composite Gauss–Legendre nodes (x, weight) over consecutive panels given by their
/// edges, `per_panel` nodes in each; weights integrate dx (not normalised).
pub(crate) fn composite(edges: &[f64], per_panel: usize) -> Vec<(f64, f64)> {
    let rule = gauss_legendre(per_panel);
    let mut nodes = Vec::with_capacity(rule.len() * edges.len().saturating_sub(1));
    for panel in edges.windows(2) {
        let (a, b) = (panel[0], panel[1]);
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        nodes.extend(rule.iter().map(|&(t, w)| (mid + half * t, half * w)));
    }
    nodes
}

/// Splits [a, b] into `n` equal panels and returns the n + 1 edges.
pub(crate) fn uniform_edges(a: f64, b: f64, n: usize) -> Vec<f64> {
    let n = n.max(1);
    (0..=n).map(|i| a + (b - a) * i as f64 / n as f64).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        // An n-point rule is exact up to degree 2n − 1: ∫_{-1}^{1} t^{2k} dt = 2/(2k+1).
        for n in [1, 2, 5, 16, 40] {
            let rule = gauss_legendre(n);
            assert_eq!(rule.len(), n);
            for k in 0..n {
                let exact = 2.0 / (2.0 * k as f64 + 1.0);
                let got: f64 = rule.iter().map(|&(t, w)| w * t.powi(2 * k as i32)).sum();
                assert!((got - exact).abs() < 1e-13, "n={n} k={k}: {got} vs {exact}");
            }
        }
    }

    #[test]
    fn gauss_hermite_integrates_moments_of_the_gaussian() {
        // ∫ t^{2k} e^{−t²} dt = Γ(k + 1/2) = √π (2k − 1)!!/2^k, exact to degree 2n − 1.
        for n in [1, 4, 16, 24] {
            let rule = gauss_hermite(n);
            assert_eq!(rule.len(), n);
            let mut exact = std::f64::consts::PI.sqrt();
            for k in 0..n {
                let got: f64 = rule.iter().map(|&(t, w)| w * t.powi(2 * k as i32)).sum();
                let odd: f64 = rule
                    .iter()
                    .map(|&(t, w)| w * t.powi(2 * k as i32 + 1))
                    .sum();
                assert!(
                    (got / exact - 1.0).abs() < 1e-12,
                    "n={n} k={k}: {got} vs {exact}"
                );
                assert!(odd.abs() < 1e-12 * exact.max(1.0), "n={n} k={k}: {odd}");
                exact *= (2 * k + 1) as f64 / 2.0;
            }
        }
    }

    #[test]
    fn composite_rule_integrates_gaussian() {
        // ∫_{-8}^{8} e^{-t²/2} dt = √(2π) erf(8/√2) = √(2π) to 1e-15.
        let nodes = composite(&uniform_edges(-8.0, 8.0, 8), 12);
        let got: f64 = nodes.iter().map(|&(t, w)| w * (-0.5 * t * t).exp()).sum();
        let exact = (2.0 * std::f64::consts::PI).sqrt();
        assert!((got / exact - 1.0).abs() < 1e-13, "{got}");
    }
}
