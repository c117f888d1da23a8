//! The power an off-axis bolometer keeps against independent computations: the Gaussian
//! band's closed form, its orientation mean through the Bessel function I0, for a
//! top-hat band a one-dimensional integral over the band's autocorrelation, and for a
//! diffraction-limited beam the kernel itself integrated over a uv grid.

use std::f64::consts::PI;

use bbi_physics::{
    Bandpass, Beam, Instrument, T_CMB_K, bolometer_power_ratio, bolometer_power_ratio_baseline,
};

fn instrument(bandpass: Bandpass) -> Instrument {
    Instrument {
        beam: Beam::from_fwhm_deg(13.0, false).unwrap(),
        bandpass,
        nu0_ghz: 150.0,
        t_cmb_k: T_CMB_K,
    }
}

/// exp(−t²/(1/σ_x² + 2πΩa²)), t = 2π a θ∥: the Gaussian band's closed form.
fn gaussian_closed_form(inst: &Instrument, a: f64, theta: f64) -> f64 {
    let sigma = inst.bandpass.sigma_x().unwrap();
    let t = 2.0 * PI * a * theta;
    (-t * t / (1.0 / (sigma * sigma) + 2.0 * PI * inst.beam.omega_sr * a * a)).exp()
}

/// I0(z) by its power series (z ≤ 30 here).
fn bessel_i0(z: f64) -> f64 {
    let (mut term, mut sum) = (1.0, 1.0);
    for k in 1..200 {
        term *= (z / 2.0) * (z / 2.0) / f64::from(k * k);
        sum += term;
    }
    sum
}

#[test]
fn gaussian_band_matches_its_closed_form_and_the_beam_limit() {
    let inst = instrument(Bandpass::gaussian(0.25).unwrap());
    for a in [2.0, 20.0, 110.0] {
        for theta in [0.01, 0.05, 0.17] {
            let got = bolometer_power_ratio_baseline(&inst, a, theta);
            let want = gaussian_closed_form(&inst, a, theta);
            assert!(
                (got / want - 1.0).abs() < 1e-9,
                "a {a} θ {theta}: {got} vs {want}"
            );
        }
    }
    // Long baselines keep the primary beam's attenuation exp(−θ²/σ_b²), Ω = 2πσ_b².
    let sigma_b2 = inst.beam.omega_sr / (2.0 * PI);
    let got = bolometer_power_ratio_baseline(&inst, 2000.0, 0.05);
    assert!(
        (got / (-0.05f64.powi(2) / sigma_b2).exp() - 1.0).abs() < 1e-3,
        "{got}"
    );
    assert_eq!(bolometer_power_ratio_baseline(&inst, 20.0, 0.0), 1.0);
}

#[test]
fn orientation_mean_of_the_gaussian_band_is_the_bessel_form() {
    // ⟨exp(−A cos²φ)⟩_φ = e^{−A/2} I0(A/2).
    let inst = instrument(Bandpass::gaussian(0.25).unwrap());
    let sigma = inst.bandpass.sigma_x().unwrap();
    for ell in [60.0, 300.0, 700.0] {
        for theta in [0.02, 0.08, 0.17] {
            let a = ell / (2.0 * PI);
            let t = 2.0 * PI * a * theta;
            let big_a = t * t / (1.0 / (sigma * sigma) + 2.0 * PI * inst.beam.omega_sr * a * a);
            let want = (-big_a / 2.0).exp() * bessel_i0(big_a / 2.0);
            let got = bolometer_power_ratio(&inst, ell, theta);
            assert!(
                (got / want - 1.0).abs() < 1e-9,
                "ℓ {ell} θ {theta}: {got} vs {want}"
            );
        }
    }
    assert_eq!(bolometer_power_ratio(&inst, 300.0, 0.0), 1.0);
}

#[test]
fn top_hat_band_matches_the_autocorrelation_integral() {
    // ∫∫ J J' K cos(tΔ) over ∫∫ J J' K, J = 1/b on the band: with Δ = x − x' the double
    // integral is one over the triangle autocorrelation (b − |Δ|)/b² (fixed beam, so
    // K = Ω/2 · exp(−πΩa²Δ²/2)), done here by Simpson's rule.
    let b = 0.25;
    let inst = instrument(Bandpass::top_hat(b).unwrap());
    let omega = inst.beam.omega_sr;
    for (a, theta) in [(0.5, 1.0), (20.0, 0.05), (110.0, 0.17)] {
        let t = 2.0 * PI * a * theta;
        let f = |d: f64, phase: bool| {
            let g = (b - d.abs()) * (-PI * omega * a * a * d * d / 2.0).exp();
            if phase { g * (t * d).cos() } else { g }
        };
        let n = 20_000;
        let h = 2.0 * b / f64::from(n);
        let simpson = |phase: bool| {
            (0..=n)
                .map(|i| {
                    let w = if i == 0 || i == n {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    w * f(-b + f64::from(i) * h, phase)
                })
                .sum::<f64>()
        };
        let want = simpson(true) / simpson(false);
        let got = bolometer_power_ratio_baseline(&inst, a, theta);
        assert!(
            (got - want).abs() < 1e-8,
            "a {a} θ {theta}: {got} vs {want}"
        );
        if a < 1.0 {
            // Short baselines: the band's own decoherence, sinc²(t b/2).
            let s = (t * b / 2.0).sin() / (t * b / 2.0);
            assert!((got - s * s).abs() < 2e-3, "{got} vs sinc² {}", s * s);
        }
    }
}

#[test]
fn diffraction_limited_beam_matches_a_brute_force_kernel_integral() {
    // ∫|β̃_θ|² d²w with β̃_θ(w) = Σ_f w_f Ω_f e^{−πΩ_f|w − x_f u|²} e^{i t x_f}, Ω_f = Ω/x_f²,
    // summed on a uv grid (the band by a 400-node midpoint rule): no pair kernel.
    let b = 0.3;
    let inst = Instrument {
        beam: Beam::from_fwhm_deg(13.0, true).unwrap(),
        ..instrument(Bandpass::top_hat(b).unwrap())
    };
    let n = 400;
    let nodes: Vec<(f64, f64)> = (0..n)
        .map(|f| {
            let x = 1.0 - b / 2.0 + (f64::from(f) + 0.5) * b / f64::from(n);
            (x, inst.beam.omega_at(x))
        })
        .collect();
    let reach = 5.0 / (PI * inst.beam.omega_at(1.0 + b / 2.0)).sqrt();
    let h = 0.2;
    for (a, theta) in [(2.0, 0.4), (5.0, 0.1)] {
        let t = 2.0 * PI * a * theta;
        let power = |t: f64| {
            let mut sum = 0.0;
            let mut w_par = a * (1.0 - b / 2.0) - reach;
            while w_par < a * (1.0 + b / 2.0) + reach {
                let mut w_perp = -reach;
                while w_perp < reach {
                    let (mut re, mut im) = (0.0, 0.0);
                    for &(x, omega) in &nodes {
                        let d2 = (w_par - x * a).powi(2) + w_perp * w_perp;
                        let amp = omega * (-PI * omega * d2).exp();
                        re += amp * (t * x).cos();
                        im += amp * (t * x).sin();
                    }
                    sum += re * re + im * im;
                    w_perp += h;
                }
                w_par += h;
            }
            sum
        };
        let want = power(t) / power(0.0);
        let got = bolometer_power_ratio_baseline(&inst, a, theta);
        assert!(
            (got / want - 1.0).abs() < 1e-5,
            "a {a} θ {theta}: {got} vs {want}"
        );
    }
}
