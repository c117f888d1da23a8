//! What a design costs in r: the Fisher error σ(r) on the tensor-to-scalar ratio and
//! the r that a spurious B-mode power would fake, from band powers in ℓ bins.
//!
//! Every binned power (template T_b, spurious δB_b, error ΔC_b) must be in one unit,
//! μK² in bbi, and one convention, C_ℓ or D_ℓ = ℓ(ℓ+1)C_ℓ/2π: both enter only through
//! T_b/ΔC_b and δB_b/ΔC_b, which a per-bin factor common to all three leaves unchanged.
//! r is dimensionless; T_b is the tensor BB at r = 1, so the model is C_b = r T_b + C_b⁰.

use crate::PhysicsError;
use crate::planck::check_positive;

/// σ(r) = (Σ_b T_b²/ΔC_b²)^(−1/2): the Fisher error on r from bins with independent
/// Gaussian errors ΔC_b (1σ, same units as T_b) and the r = 1 tensor BB T_b.
///
/// Errors on empty or mismatched inputs, a non-finite T_b, a ΔC_b that is not finite
/// and > 0, and a template with no weight (Σ T_b²/ΔC_b² zero or beyond double range).
pub fn sigma_r(template: &[f64], delta_cl: &[f64]) -> Result<f64, PhysicsError> {
    let w = weights(template, delta_cl)?;
    Ok(information(&w)?.sqrt().recip())
}

/// r_sp = Σ_b T_b δB_b/ΔC_b² / Σ_b T_b²/ΔC_b²: the r of the inverse-variance
/// least-squares fit of r T_b to a spurious BB δB_b (reconstructed − true, same units as
/// T_b and ΔC_b), i.e. the bias on r that δB_b would cause.
///
/// Errors as [`sigma_r`], and on a δB with another length, a non-finite δB_b, or a
/// result beyond double range.
pub fn r_spurious(
    template: &[f64],
    spurious: &[f64],
    delta_cl: &[f64],
) -> Result<f64, PhysicsError> {
    let w = weights(template, delta_cl)?;
    check_length("spurious length", spurious.len(), template.len())?;
    let mut projection = 0.0;
    for ((&wb, &db), &dc) in w.iter().zip(spurious).zip(delta_cl) {
        projection += wb * check_finite("spurious", db)? / dc;
    }
    let r = projection / information(&w)?;
    if r.is_finite() {
        Ok(r)
    } else {
        Err(PhysicsError::OutOfRange {
            parameter: "spurious",
            value: r,
            reason: "gives an r beyond double range (δB_b/ΔC_b too large)",
        })
    }
}

/// Δℓ of each bin, for bins centred on `ells` (finite, ≥ 0, strictly increasing) that
/// tile ℓ without overlap: an interior bin b spans the midpoints to its neighbours,
/// Δℓ_b = (ℓ_{b+1} − ℓ_{b−1})/2; an end bin, with one neighbour, is taken symmetric
/// about its centre, Δℓ = ℓ_1 − ℓ_0 and ℓ_n − ℓ_{n−1}. The widths add up to
/// ℓ_n − ℓ_0 + (ℓ_1 − ℓ_0)/2 + (ℓ_n − ℓ_{n−1})/2. One centre alone has no width.
pub fn bin_widths(ells: &[f64]) -> Result<Vec<f64>, PhysicsError> {
    if ells.len() < 2 {
        return Err(PhysicsError::OutOfRange {
            parameter: "bin centres",
            value: ells.len() as f64,
            reason: "at least two are needed: a bin's width comes from its neighbours",
        });
    }
    for &ell in ells {
        if !(ell.is_finite() && ell >= 0.0) {
            return Err(PhysicsError::OutOfRange {
                parameter: "ell",
                value: ell,
                reason: "bin centres must be finite and ≥ 0",
            });
        }
    }
    if let Some(pair) = ells.windows(2).find(|pair| pair[1] <= pair[0]) {
        return Err(PhysicsError::OutOfRange {
            parameter: "ell",
            value: pair[1],
            reason: "bin centres must be strictly increasing",
        });
    }
    let n = ells.len();
    let mut widths = Vec::with_capacity(n);
    widths.push(ells[1] - ells[0]);
    widths.extend(ells.windows(3).map(|w| 0.5 * (w[2] - w[0])));
    widths.push(ells[n - 1] - ells[n - 2]);
    Ok(widths)
}

/// w_b = T_b/ΔC_b, after checking the bins: both non-empty, of one length, T_b finite,
/// ΔC_b finite and > 0.
fn weights(template: &[f64], delta_cl: &[f64]) -> Result<Vec<f64>, PhysicsError> {
    if template.is_empty() {
        return Err(PhysicsError::OutOfRange {
            parameter: "bins",
            value: 0.0,
            reason: "at least one bin is needed",
        });
    }
    check_length("delta_cl length", delta_cl.len(), template.len())?;
    template
        .iter()
        .zip(delta_cl)
        .map(|(&t, &dc)| Ok(check_finite("template", t)? / check_positive("delta_cl", dc)?))
        .collect()
}

/// Σ_b w_b², the Fisher information on r, refused when zero or infinite: a template
/// that vanishes in every bin constrains nothing.
fn information(weights: &[f64]) -> Result<f64, PhysicsError> {
    let fisher: f64 = weights.iter().map(|w| w * w).sum();
    if fisher.is_finite() && fisher > 0.0 {
        Ok(fisher)
    } else {
        Err(PhysicsError::OutOfRange {
            parameter: "template Σ T²/ΔC²",
            value: fisher,
            reason: "must be finite and > 0: the template must be non-zero in some bin, \
                     with T_b/ΔC_b within double range",
        })
    }
}

/// Refuses a binned input whose number of bins differs from the template's.
fn check_length(parameter: &'static str, len: usize, expected: usize) -> Result<(), PhysicsError> {
    if len == expected {
        Ok(())
    } else {
        Err(PhysicsError::OutOfRange {
            parameter,
            value: len as f64,
            reason: "must equal the template's number of bins",
        })
    }
}

/// Refuses NaN and ±∞.
fn check_finite(parameter: &'static str, value: f64) -> Result<f64, PhysicsError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(PhysicsError::OutOfRange {
            parameter,
            value,
            reason: "must be finite",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |a − b| ≤ tol·|b|.
    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs()
    }

    #[test]
    fn one_bin_gives_delta_cl_over_t_and_n_equal_bins_divide_it_by_root_n() {
        let (t, dc) = (0.0699, 0.0123);
        assert!(close(sigma_r(&[t], &[dc]).unwrap(), dc / t, 1e-15));
        for n in [2_usize, 7, 100] {
            let sigma = sigma_r(&vec![t; n], &vec![dc; n]).unwrap();
            let expected = dc / t / (n as f64).sqrt();
            assert!(
                close(sigma, expected, 1e-14),
                "n = {n}: {sigma} vs {expected}"
            );
        }
    }

    #[test]
    fn three_bins_by_hand() {
        // w = T/ΔC = (1, 2, 2): Σ w² = 9, σ = 1/3. δB/ΔC = (0.5, −1, 1): Σ w δB/ΔC = 0.5,
        // r = 0.5/9.
        let template = [0.02, 0.06, 0.04];
        let delta_cl = [0.02, 0.03, 0.02];
        let spurious = [0.01, -0.03, 0.02];
        assert!(close(
            sigma_r(&template, &delta_cl).unwrap(),
            1.0 / 3.0,
            1e-15
        ));
        let r = r_spurious(&template, &spurious, &delta_cl).unwrap();
        assert!(close(r, 0.5 / 9.0, 1e-14), "{r}");
    }

    #[test]
    fn a_spurious_power_shaped_like_the_template_is_recovered_for_any_weights() {
        let template = [0.0287, 0.0472, 0.0699, 0.0684, 0.0132, 0.0070];
        let delta_cl = [3.1e-3, 7.0e-4, 2.2e-2, 1.0e-5, 5.5e-1, 4.0e-3];
        for r0 in [0.1, -0.037, 1e-4] {
            let spurious: Vec<f64> = template.iter().map(|t| r0 * t).collect();
            let r = r_spurious(&template, &spurious, &delta_cl).unwrap();
            assert!(close(r, r0, 1e-14), "{r} vs {r0}");
        }
    }

    #[test]
    fn r_spurious_does_not_depend_on_the_scale_of_the_errors() {
        let template = [0.0287, 0.0472, 0.0699, 0.0684];
        let spurious = [1.0e-3, -2.0e-4, 5.0e-4, 3.0e-3];
        let delta_cl = [3.1e-3, 7.0e-4, 2.2e-2, 1.0e-5];
        let r = r_spurious(&template, &spurious, &delta_cl).unwrap();
        for scale in [1e-6, 0.5, 3.0, 1e8] {
            let scaled: Vec<f64> = delta_cl.iter().map(|d| scale * d).collect();
            let rs = r_spurious(&template, &spurious, &scaled).unwrap();
            assert!(close(rs, r, 1e-14), "scale {scale}: {rs} vs {r}");
            // σ(r) scales with the errors.
            let sigma = sigma_r(&template, &scaled).unwrap();
            let expected = scale * sigma_r(&template, &delta_cl).unwrap();
            assert!(close(sigma, expected, 1e-14));
        }
    }

    #[test]
    fn bad_bins_are_refused() {
        let param = |e: PhysicsError| match e {
            PhysicsError::OutOfRange { parameter, .. } => parameter,
            other => panic!("{other}"),
        };
        assert_eq!(param(sigma_r(&[], &[]).unwrap_err()), "bins");
        assert_eq!(
            param(sigma_r(&[1.0, 2.0], &[1.0]).unwrap_err()),
            "delta_cl length"
        );
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(param(sigma_r(&[1.0], &[bad]).unwrap_err()), "delta_cl");
        }
        assert_eq!(param(sigma_r(&[f64::NAN], &[1.0]).unwrap_err()), "template");
        let no_weight = sigma_r(&[0.0, 0.0], &[1.0, 2.0]).unwrap_err();
        assert_eq!(param(no_weight), "template Σ T²/ΔC²");
        assert!(sigma_r(&[1e200], &[1e-200]).is_err());
        assert_eq!(
            param(r_spurious(&[1.0], &[1.0, 2.0], &[1.0]).unwrap_err()),
            "spurious length"
        );
        let spurious_nan = r_spurious(&[1.0], &[f64::NAN], &[1.0]).unwrap_err();
        assert_eq!(param(spurious_nan), "spurious");
        let overflow = r_spurious(&[1e-10], &[1e300], &[1e-10]).unwrap_err();
        assert_eq!(param(overflow), "spurious");
    }

    #[test]
    fn uniform_bins_are_as_wide_as_their_spacing() {
        let ells = [20.0, 40.0, 60.0, 80.0, 100.0];
        assert_eq!(bin_widths(&ells).unwrap(), vec![20.0; 5]);
        // Sum = ℓ_n − ℓ_0 + half of each end width: 80 + 10 + 10.
        assert_eq!(bin_widths(&ells).unwrap().iter().sum::<f64>(), 100.0);
        assert_eq!(bin_widths(&[10.0, 25.0]).unwrap(), vec![15.0, 15.0]);
    }

    #[test]
    fn non_uniform_bins_span_the_midpoints() {
        // Interior: (50 − 20)/2 = 15, (90 − 30)/2 = 30; ends 30 − 20 = 10, 90 − 50 = 40.
        let widths = bin_widths(&[20.0, 30.0, 50.0, 90.0]).unwrap();
        assert_eq!(widths, vec![10.0, 15.0, 30.0, 40.0]);
        // Sum = (90 − 20) + 10/2 + 40/2 = 95.
        assert_eq!(widths.iter().sum::<f64>(), 95.0);
    }

    #[test]
    fn bad_bin_centres_are_refused() {
        let err = bin_widths(&[80.0]).unwrap_err().to_string();
        assert!(
            err.contains("bin centres = 1") && err.contains("at least two"),
            "{err}"
        );
        assert!(bin_widths(&[]).is_err());
        for bad in [
            [20.0, 20.0, 40.0],
            [20.0, 40.0, 30.0],
            [20.0, f64::NAN, 40.0],
            [20.0, 40.0, f64::INFINITY],
            [-10.0, 20.0, 40.0],
        ] {
            let err = bin_widths(&bad).unwrap_err();
            assert!(
                matches!(
                    err,
                    PhysicsError::OutOfRange {
                        parameter: "ell",
                        ..
                    }
                ),
                "{bad:?}: {err}"
            );
        }
    }
}
