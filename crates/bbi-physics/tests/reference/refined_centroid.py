"""Independent brute-force reference for the refined kernel's window (paper §1.5).

beta_T(u0, w) = ∫ [∂_T B(ν)/∂_T B(ν0)] Ã_ν(x u0 − w) J_N(ν) dν,  x = ν/ν0,
Ã_ν(w) = Ω_ν exp(−π Ω_ν |w|²),  Ω_ν = Ω/x² (diffraction) or Ω (no scaling),
evaluated on a plain 2-D grid in w (w_par along u0, w_perp across) and integrated by
the trapezoid rule; the band integral uses Gauss–Legendre nodes on the band's support.

    ℓ_c = 2π ∫ w_par |beta_T|² d²w / ∫ |beta_T|² d²w,   shift = ℓ_c − ℓ,
    κ1 = Ω / beta_T(u0, w = u0).

Instrument: 15° FWHM power pattern (Ω = 2πσ², σ = FWHM/√(8 ln 2)), ν0 = 90 GHz,
paper bandwidth 20 % (Gaussian: σ_ν/ν0 = 0.2/√(2π); top-hat: full width 0.2 ν0),
black body at T = 2.725 K. Run: `python3 refined_centroid.py` (numpy only); it prints
the numbers pinned in `tests/paper.rs`.
"""

import numpy as np

H_OVER_K = 6.62607015e-34 / 1.380649e-23 * 1e9  # K per GHz
FWHM = np.radians(15.0)
OMEGA = 2.0 * np.pi * (FWHM / np.sqrt(8.0 * np.log(2.0))) ** 2
NU0, T, B = 90.0, 2.725, 0.2
X0 = H_OVER_K * NU0 / T


def planck_ratio(x):
    """∂_T B(ν)/∂_T B(ν0) with ∂_T B ∝ ν⁴ e^{hν/kT} / (e^{hν/kT} − 1)²."""
    def db(y):
        e = np.exp(X0 * y)
        return y**4 * e / (e - 1.0) ** 2
    return db(x) / db(1.0)


def band_nodes(shape, n=400):
    """(x, J_N(x) dx) on the support: ±9σ for a Gaussian, the edges for a top-hat."""
    if shape == "gaussian":
        s = B / np.sqrt(2.0 * np.pi)
        lo, hi = 1.0 - 9.0 * s, 1.0 + 9.0 * s
        density = lambda x: np.exp(-0.5 * ((x - 1.0) / s) ** 2) / (s * np.sqrt(2.0 * np.pi))
    else:
        lo, hi = 1.0 - B / 2.0, 1.0 + B / 2.0
        density = lambda x: np.full_like(x, 1.0 / B)
    t, w = np.polynomial.legendre.leggauss(n)
    x = 0.5 * (hi + lo) + 0.5 * (hi - lo) * t
    return x, 0.5 * (hi - lo) * w * density(x)


def omega_at(x, scaling):
    return OMEGA / x**2 if scaling else np.full_like(x, OMEGA)


def kernel(wpar, wperp, u0, x, jdx, scaling):
    """beta_T on the grid (wpar[:, None], wperp[None, :])."""
    om = omega_at(x, scaling)
    weight = jdx * planck_ratio(x) * om
    across = np.exp(-np.pi * om[:, None] * wperp[None, :] ** 2)  # (nx, nperp)
    along = np.exp(-np.pi * om[:, None] * (x[:, None] * u0 - wpar[None, :]) ** 2)  # (nx, npar)
    return (along * weight[:, None]).T @ across


def window(ell, shape, scaling, h=0.1):
    u0 = ell / (2.0 * np.pi)
    x, jdx = band_nodes(shape)
    sigma_w = x.max() / np.sqrt(2.0 * np.pi * OMEGA)  # widest beam transform
    reach = 12.0 * sigma_w
    wpar = np.arange(x.min() * u0 - reach, x.max() * u0 + reach + h, h)
    wperp = np.arange(-reach, reach + h, h)
    k2 = kernel(wpar, wperp, u0, x, jdx, scaling) ** 2
    power = np.trapezoid(np.trapezoid(k2, wperp, axis=1), wpar)
    moment = np.trapezoid(np.trapezoid(k2, wperp, axis=1) * wpar, wpar)
    shift = 2.0 * np.pi * moment / power - ell
    centre = kernel(np.array([u0]), np.array([0.0]), u0, x, jdx, scaling)[0, 0]
    return shift, OMEGA / centre


def main():
    ells = [50.0, 100.0, 150.0, 200.0]
    cases = [
        ("refined, gaussian, diffraction", "gaussian", True),
        ("refined, tophat, diffraction", "tophat", True),
        ("refined, gaussian, beam-scaling none", "gaussian", False),
    ]
    for label, shape, scaling in cases:
        results = [window(ell, shape, scaling) for ell in ells]
        print(f"{label}: shift " + " / ".join(f"{s:.6f}" for s, _ in results))
        if shape == "gaussian" and scaling:
            print(f"{label}: kappa1 " + " / ".join(f"{k:.7f}" for _, k in results))


if __name__ == "__main__":
    main()
