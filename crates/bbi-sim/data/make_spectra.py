#!/usr/bin/env python3
"""Regenerates bbi-sim's embedded CMB spectra from one cosmology.

WMAP-5 ΛCDM (Komatsu et al. 2009, WMAP5+BAO+SN best fit) with tensor modes at
r = 0.1 so that the B-mode spectrum has a primordial bump for the B-mode design
studies (WMAP-5 itself only bounds r < 0.22). Every file has CAMB's
`lensedtotCls` layout: ell, D_ell^TT, D_ell^EE, D_ell^BB, D_ell^TE in μK²,
D = ell(ell+1)C/2π, for 2 <= ell <= LMAX, under a `# L TT EE BB TE` header.

- `wmap5_lensedtotCls.dat`: the default sky, lensed scalars + tensors at r = 0.1.
  Its tensors stop at ell = 600 (CAMB's default max_l_tensor); the file is kept
  as it was first made, so the settings of that run are not changed here.
- `wmap5_lensedCls_r0.dat`: lensed scalars alone (r = 0); its BB is the lensing
  B modes. Scalars do not depend on r, so they come from the same run.
- `wmap5_tensCls_r1.dat`: unlensed tensors alone, scaled to r = 1 with the tilt
  of the r = 0.1 model (nt, ntrun from inflation consistency at r = 0.1), so
  that the default's tensor part is 0.1 × this template. Computed to
  max_l_tensor = LMAX + 500 so that it does not stop at ell = 600.

Usage: pip install camb && python3 make_spectra.py   (camb 2.0.5 was used)
Nothing in bbi needs Python at run time: the files are embedded in the binary.
"""

import pathlib

import camb
import numpy as np

LMAX = 2000
R_TENSOR = 0.1
# Written as text so that the headers print the values exactly as given.
COSMOLOGY = {"H0": "70.5", "ombh2": "0.02265", "omch2": "0.1143", "tau": "0.084"}
PRIMORDIAL = {"ns": "0.960", "As": "2.445e-9"}
T_CMB_K = 2.725
PIVOT_MPC = 0.002
LABEL = "WMAP-5 LCDM ({})".format(
    ", ".join(f"{k}={v}" for k, v in {**COSMOLOGY, **PRIMORDIAL}.items())
)
COLUMNS = "L TT EE BB TE  (D_ell = ell(ell+1)C_ell/2pi in muK^2)"
DATA = pathlib.Path(__file__).parent


def params(max_l_tensor=None):
    """CAMB parameters of the one cosmology; `max_l_tensor` None keeps CAMB's default."""
    pars = camb.CAMBparams()
    pars.set_cosmology(**{k: float(v) for k, v in COSMOLOGY.items()}, TCMB=T_CMB_K)
    pars.InitPower.set_params(
        **{k: float(v) for k, v in PRIMORDIAL.items()},
        r=R_TENSOR,
        pivot_scalar=PIVOT_MPC,
        pivot_tensor=PIVOT_MPC,
    )
    pars.WantTensors = True
    pars.set_for_lmax(LMAX + 500, lens_potential_accuracy=1)
    if max_l_tensor is not None:
        # The k range set_for_lmax gives the scalars (k_eta_fac = 2.5).
        pars.max_l_tensor = max_l_tensor
        pars.max_eta_k_tensor = 2.5 * max_l_tensor
    return pars


def write(name, cls, what):
    """Writes D_ell rows [TT, EE, BB, TE] (μK², index ell) for 2 <= ell <= LMAX."""
    ell = np.arange(cls.shape[0])
    rows = np.column_stack([ell, cls[:, 0], cls[:, 1], cls[:, 2], cls[:, 3]])[2:]
    header = f"{LABEL} {what}; camb {camb.__version__}\n{COLUMNS}"
    out = DATA / name
    np.savetxt(out, rows, fmt=["%5d"] + ["%.6e"] * 4, header=header)
    print(f"wrote {out} ({len(rows)} rows)")
    # The checks read the file back, so they see the printed precision.
    return np.loadtxt(out)[:, 1:]


def check(total, lensing, tensor):
    """Prints how far the default's BB is from lensing + r × template, and the peaks.

    CAMB's total is lensed scalars + unlensed tensors, so with the default's own
    tensor settings the gap is the printed precision (< 1e-6); the template's
    larger max_l_tensor moves the tensors near ell = 600 and the gap with them.
    """
    ell = np.arange(2, LMAX + 1)
    gap = np.abs(total[:, 2] - lensing[:, 2] - R_TENSOR * tensor[:, 2]) / total[:, 2]
    low, high = ell <= 600, ell > 600
    assert gap[low].max() < 1e-3, "the default is no longer lensing + r × template"
    print(
        f"|BB - lensing - r T| / BB: max {gap[low].max():.2e} for ell <= 600, "
        f"{gap[high].max():.2e} above (the default has no tensors there)"
    )
    peak = np.argmax(tensor[:, 2])
    print(
        f"template D_BB peak {tensor[peak, 2]:.4f} muK^2 at ell = {ell[peak]}, "
        f"{tensor[80 - 2, 2]:.4f} at ell = 80"
    )
    lens_peak = np.argmax(lensing[:, 2])
    print(
        f"lensing D_BB peak {lensing[lens_peak, 2]:.4f} muK^2 at ell = {ell[lens_peak]}"
    )


def main():
    fiducial = camb.get_results(params())
    unit = {"lmax": LMAX, "CMB_unit": "muK", "raw_cl": False}
    total = write(
        "wmap5_lensedtotCls.dat",
        fiducial.get_total_cls(**unit),
        f"+ tensors r={R_TENSOR}, lensed",
    )
    lensing = write(
        "wmap5_lensedCls_r0.dat",
        fiducial.get_lensed_scalar_cls(**unit),
        "scalars only (r=0), lensed",
    )
    tensors = camb.get_results(params(max_l_tensor=LMAX + 500)).get_tensor_cls(**unit)
    tensor = write(
        "wmap5_tensCls_r1.dat",
        tensors / R_TENSOR,
        f"tensors only, r=1 (tilt of r={R_TENSOR}), unlensed",
    )
    check(total, lensing, tensor)


if __name__ == "__main__":
    main()
