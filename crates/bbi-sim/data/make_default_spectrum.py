#!/usr/bin/env python3
"""Regenerates bbi-sim's default CMB spectrum, `wmap5_lensedtotCls.dat`.

WMAP-5 ΛCDM (Komatsu et al. 2009, WMAP5+BAO+SN best fit) with tensor modes at
r = 0.1 so that the B-mode spectrum has a primordial bump for the B-mode design
studies (WMAP-5 itself only bounds r < 0.22). Output is CAMB's `lensedtotCls`
layout: ell, D_ell^TT, D_ell^EE, D_ell^BB, D_ell^TE in μK², D = ell(ell+1)C/2π,
for 2 <= ell <= LMAX.

Usage: pip install camb && python3 make_default_spectrum.py   (camb 2.0.5 was used)
Nothing in bbi needs Python at run time: the file is embedded in the binary.
"""
import pathlib

import camb
import numpy as np

LMAX = 2000
R_TENSOR = 0.1

pars = camb.CAMBparams()
pars.set_cosmology(H0=70.5, ombh2=0.02265, omch2=0.1143, tau=0.084, TCMB=2.725)
pars.InitPower.set_params(As=2.445e-9, ns=0.960, r=R_TENSOR, pivot_scalar=0.002, pivot_tensor=0.002)
pars.WantTensors = True
pars.set_for_lmax(LMAX + 500, lens_potential_accuracy=1)
results = camb.get_results(pars)
# total = lensed scalar + tensor, D_ell in μK².
cls = results.get_total_cls(lmax=LMAX, CMB_unit="muK", raw_cl=False)
ell = np.arange(cls.shape[0])
rows = np.column_stack([ell, cls[:, 0], cls[:, 1], cls[:, 2], cls[:, 3]])[2:]

out = pathlib.Path(__file__).with_name("wmap5_lensedtotCls.dat")
header = (
    f"WMAP-5 LCDM (H0=70.5, ombh2=0.02265, omch2=0.1143, tau=0.084, ns=0.960, "
    f"As=2.445e-9) + tensors r={R_TENSOR}, lensed; camb {camb.__version__}\n"
    "L TT EE BB TE  (D_ell = ell(ell+1)C_ell/2pi in muK^2)"
)
np.savetxt(out, rows, fmt=["%5d"] + ["%.6e"] * 4, header=header)
print(f"wrote {out} ({len(rows)} rows)")
