//! Input CMB power spectra: CAMB text files and the embedded default.

use std::f64::consts::PI;
use std::path::Path;
use std::sync::OnceLock;

use crate::SimError;

/// The default spectrum (WMAP-5 ΛCDM, lensed, tensors r = 0.1; CAMB `lensedtotCls`
/// layout), made by `data/make_spectra.py` and embedded so that nothing at run time
/// needs the file or Python.
const DEFAULT_SPECTRUM: &str = include_str!("../data/wmap5_lensedtotCls.dat");

/// Unlensed tensor spectra of the default cosmology scaled to r = 1 (same script).
const TENSOR_TEMPLATE_R1: &str = include_str!("../data/wmap5_tensCls_r1.dat");

/// Lensed scalar spectra of the default cosmology, r = 0 (same script).
const LENSING_TEMPLATE: &str = include_str!("../data/wmap5_lensedCls_r0.dat");

/// Column layout of a CAMB `.dat` file (every spectrum column holds D_ℓ = ℓ(ℓ+1)C_ℓ/2π
/// in μK²).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CambLayout {
    /// `*_lensedCls.dat`, `*_lensedtotCls.dat`, `*_totCls.dat`, `*_tensCls.dat`:
    /// ℓ, TT, EE, BB, TE.
    Lensed,
    /// `*_scalCls.dat`: ℓ, TT, EE, TE (then lensing-potential columns); no BB.
    Scalar,
}

impl CambLayout {
    /// The layout of CAMB text, from its content rather than its file name: a header
    /// comment naming the columns (`# L TT EE BB TE`) decides; without one, the column
    /// count (5: lensed ℓ TT EE BB TE; 4, 6 or 7: scalar ℓ TT EE TE [φφ φT φE]).
    pub fn detect(text: &str) -> Result<Self, SimError> {
        let header = text
            .lines()
            .filter_map(|l| l.trim().strip_prefix('#'))
            .find_map(|h| {
                let names: Vec<String> = h.split_whitespace().map(str::to_uppercase).collect();
                let at = |n: &str| names.iter().position(|x| x == n);
                Some((at("TT")?, at("EE")?, at("TE")?, at("BB")))
            });
        if let Some((_, _, te, bb)) = header {
            return Ok(if bb.is_some_and(|bb| bb < te) {
                Self::Lensed
            } else {
                Self::Scalar
            });
        }
        let first = text
            .lines()
            .map(|l| l.split('#').next().unwrap_or("").trim())
            .find(|l| !l.is_empty());
        match first.map(|l| l.split_whitespace().count()) {
            Some(5) => Ok(Self::Lensed),
            Some(4 | 6 | 7) => Ok(Self::Scalar),
            Some(n) => Err(SimError::Spectrum {
                source_name: "CAMB text".to_owned(),
                line: 0,
                reason: format!(
                    "{n} columns and no header naming them: expected ℓ TT EE BB TE (lensed) or \
                     ℓ TT EE TE [φφ φT φE] (scalar), or a `# L TT EE BB TE` header"
                ),
            }),
            None => Err(SimError::Spectrum {
                source_name: "CAMB text".to_owned(),
                line: 0,
                reason: "no data rows".to_owned(),
            }),
        }
    }
}

/// C_ℓ^{TT,EE,BB,TE} in μK² (flat-sky: ⟨X̃(w)X̃*(w')⟩ = C_ℓ δ²(w − w'), ℓ = 2π|w|),
/// tabulated at integer ℓ from 2 and linearly interpolated in D_ℓ between them.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    /// First tabulated ℓ.
    ell_min: usize,
    /// D_ℓ rows [TT, EE, BB, TE] in μK² for ℓ = ell_min, ell_min + 1, ...
    d_ell: Vec<[f64; 4]>,
}

/// C_ℓ of the four spectra at one (non-integer) ℓ.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cl {
    /// Temperature.
    pub tt: f64,
    /// E modes.
    pub ee: f64,
    /// B modes.
    pub bb: f64,
    /// Temperature–E cross spectrum.
    pub te: f64,
}

/// An embedded CAMB text, parsed on first use (every point of a sweep needs it).
fn embedded(cell: &'static OnceLock<Spectrum>, text: &str) -> &'static Spectrum {
    cell.get_or_init(|| {
        Spectrum::from_camb_text(text, CambLayout::Lensed).expect("embedded spectra parse")
    })
}

impl Spectrum {
    /// The embedded WMAP-5-like default.
    pub fn wmap5_default() -> Self {
        static PARSED: OnceLock<Spectrum> = OnceLock::new();
        embedded(&PARSED, DEFAULT_SPECTRUM).clone()
    }

    /// The embedded tensor template: unlensed tensor spectra of the default cosmology at
    /// r = 1, with the tensor tilt of its r = 0.1 (so its tensor part is 0.1 × this).
    /// The default stops its tensors at ℓ = 600; this template runs to ℓ = 2000.
    pub fn tensor_template_r1() -> &'static Self {
        static PARSED: OnceLock<Spectrum> = OnceLock::new();
        embedded(&PARSED, TENSOR_TEMPLATE_R1)
    }

    /// The embedded lensing template: lensed scalar spectra of the default cosmology with
    /// r = 0, whose BB is the lensing B modes alone.
    pub fn lensing_template() -> &'static Self {
        static PARSED: OnceLock<Spectrum> = OnceLock::new();
        embedded(&PARSED, LENSING_TEMPLATE)
    }

    /// Reads a CAMB `.dat` file; the layout follows from its header or column count.
    pub fn from_camb_file(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        CambLayout::detect(&text)
            .and_then(|layout| Self::from_camb_text(&text, layout))
            .map_err(|err| match err {
                SimError::Spectrum { line, reason, .. } => SimError::Spectrum {
                    source_name: path.display().to_string(),
                    line,
                    reason,
                },
                other => other,
            })
    }

    /// Parses CAMB text: whitespace-separated columns, `#` comments, consecutive integer ℓ.
    pub fn from_camb_text(text: &str, layout: CambLayout) -> Result<Self, SimError> {
        let bad = |line: usize, reason: String| SimError::Spectrum {
            source_name: "CAMB text".to_owned(),
            line,
            reason,
        };
        let mut ell_min = None;
        let mut d_ell = Vec::new();
        for (index, raw) in text.lines().enumerate() {
            let line_no = index + 1;
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let values: Vec<f64> = line
                .split_whitespace()
                .map(str::parse)
                .collect::<Result<_, _>>()
                .map_err(|e| bad(line_no, format!("unparsable number ({e})")))?;
            let needed = match layout {
                CambLayout::Lensed => 5,
                CambLayout::Scalar => 4,
            };
            if values.len() < needed {
                return Err(bad(
                    line_no,
                    format!("{} columns, expected at least {needed}", values.len()),
                ));
            }
            if values.iter().any(|v| !v.is_finite()) {
                return Err(bad(line_no, "non-finite value".to_owned()));
            }
            let ell = values[0];
            if ell.fract() != 0.0 || ell < 0.0 {
                return Err(bad(
                    line_no,
                    format!("ℓ = {ell} is not a non-negative integer"),
                ));
            }
            let ell = ell as usize;
            let expected = ell_min.map_or(ell, |first| first + d_ell.len());
            if ell != expected {
                return Err(bad(line_no, format!("ℓ = {ell}, expected {expected}")));
            }
            ell_min.get_or_insert(ell);
            let row = match layout {
                CambLayout::Lensed => [values[1], values[2], values[3], values[4]],
                CambLayout::Scalar => [values[1], values[2], 0.0, values[3]],
            };
            if row[0] < 0.0 || row[1] < 0.0 || row[2] < 0.0 {
                return Err(bad(line_no, "negative auto spectrum".to_owned()));
            }
            // A TE beyond √(TT·EE) is no covariance: refuse it rather than clamp silently
            // (a relative 1e-6 allows the rounding of printed tables).
            if row[3].abs() > (row[0] * row[1]).sqrt() * (1.0 + 1e-6) {
                return Err(bad(
                    line_no,
                    format!(
                        "|TE| = {} exceeds √(TT·EE) = {}: not a valid covariance",
                        row[3].abs(),
                        (row[0] * row[1]).sqrt()
                    ),
                ));
            }
            d_ell.push(row);
        }
        let Some(ell_min) = ell_min else {
            return Err(bad(0, "no data rows".to_owned()));
        };
        if d_ell.len() < 2 {
            return Err(bad(0, "fewer than 2 multipoles".to_owned()));
        }
        Ok(Self { ell_min, d_ell })
    }

    /// Largest tabulated ℓ.
    pub fn ell_max(&self) -> f64 {
        (self.ell_min + self.d_ell.len() - 1) as f64
    }

    /// Refuses a spectrum that stops before `ell_needed`: beyond its last row the power
    /// would be taken as zero and every estimate of the affected classes would be empty.
    pub fn check_covers(&self, ell_needed: f64, source: &str) -> Result<(), SimError> {
        if ell_needed <= self.ell_max() {
            return Ok(());
        }
        Err(SimError::Spectrum {
            source_name: source.to_owned(),
            line: 0,
            reason: format!(
                "tabulated up to ℓ = {}, but the instrument's kernels reach ℓ ≈ {:.0} (its \
                 longest baseline at the top of the band, plus 3 beam σ); give a spectrum \
                 that covers it",
                self.ell_max(),
                ell_needed.ceil()
            ),
        })
    }

    /// C_ℓ at a real ℓ; zero outside the tabulated range and below ℓ = 2 (no monopole or
    /// dipole). Rows are checked for |TE| ≤ √(TT·EE) when read; the clamp here only keeps
    /// the interpolation's rounding from breaking it.
    pub fn cl(&self, ell: f64) -> Cl {
        let lo = self.ell_min.max(2) as f64;
        if !(ell >= lo && ell <= self.ell_max()) {
            return Cl::default();
        }
        let pos = ell - self.ell_min as f64;
        let i = (pos.floor() as usize).min(self.d_ell.len() - 2);
        let t = pos - i as f64;
        let to_cl = 2.0 * PI / (ell * (ell + 1.0));
        let d = |k: usize| (1.0 - t) * self.d_ell[i][k] + t * self.d_ell[i + 1][k];
        let (tt, ee, bb) = (d(0) * to_cl, d(1) * to_cl, d(2) * to_cl);
        let bound = (tt * ee).sqrt();
        Cl {
            tt,
            ee,
            bb,
            te: (d(3) * to_cl).clamp(-bound, bound),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_spectrum_has_the_wmap5_shape() {
        let s = Spectrum::wmap5_default();
        assert_eq!(s.ell_max(), 2000.0);
        // First acoustic peak of D_ℓ^TT near ℓ ≈ 220 at ~5700 μK².
        let d_tt = |ell: f64| s.cl(ell).tt * ell * (ell + 1.0) / (2.0 * PI);
        let peak = (150..300)
            .map(f64::from)
            .max_by(|a, b| d_tt(*a).total_cmp(&d_tt(*b)))
            .unwrap();
        assert!((200.0..240.0).contains(&peak), "peak at {peak}");
        assert!((5000.0..6500.0).contains(&d_tt(peak)), "{}", d_tt(peak));
        // EE two to three orders below TT at ℓ = 100; BB below EE.
        let c = s.cl(100.0);
        assert!(c.ee / c.tt > 1e-4 && c.ee / c.tt < 1e-2);
        assert!(c.bb < c.ee && c.bb > 0.0);
        assert_eq!(s.cl(1.5), Cl::default());
    }

    /// D_ℓ^BB = ℓ(ℓ+1)C_ℓ^BB/2π in μK²; at integer ℓ it is the tabulated value.
    fn d_bb(s: &Spectrum, ell: f64) -> f64 {
        s.cl(ell).bb * ell * (ell + 1.0) / (2.0 * PI)
    }

    /// The integer ℓ in `range` where D_ℓ^BB is largest.
    fn bb_peak(s: &Spectrum, range: std::ops::RangeInclusive<u32>) -> f64 {
        range
            .map(f64::from)
            .max_by(|a, b| d_bb(s, *a).total_cmp(&d_bb(s, *b)))
            .unwrap()
    }

    #[test]
    fn default_bb_is_lensing_plus_a_tenth_of_the_tensor_template() {
        let total = Spectrum::wmap5_default();
        let lensing = Spectrum::lensing_template();
        let tensor = Spectrum::tensor_template_r1();
        for ell in (2..=2000).map(f64::from) {
            let (t, l, r1) = (total.cl(ell).bb, lensing.cl(ell).bb, tensor.cl(ell).bb);
            // CAMB's total is lensed scalars plus unlensed tensors, so the gap is not
            // lensing of the tensors: with the default's own tensor settings it is the
            // printed precision (< 1e-6). The template's tensors run to a higher ℓ and
            // k than the default's, which stop at ℓ = 600 (CAMB's max_l_tensor); that
            // moves them by up to 0.02% to ℓ = 100 and 12% at ℓ = 600, which is 1.4e-4
            // and 6.5e-4 of the total BB.
            let tolerance = if ell <= 100.0 { 2e-4 } else { 1e-3 };
            if ell <= 600.0 {
                let gap = (t - l - 0.1 * r1).abs() / t;
                assert!(gap <= tolerance, "ℓ = {ell}: gap {gap:e}");
            } else {
                // No tensors in the default: its BB is the lensing BB to 7 digits, and
                // the template's tail it lacks is up to 0.5% of it.
                assert!((t - l).abs() <= 1e-6 * t, "ℓ = {ell}: {t} vs {l}");
                assert!(0.1 * r1 > 1e-4 * t && 0.1 * r1 < 6e-3 * t, "ℓ = {ell}");
            }
        }
    }

    #[test]
    fn tensor_template_peaks_near_ell_90_at_r_1() {
        let s = Spectrum::tensor_template_r1();
        assert_eq!(s.ell_max(), 2000.0);
        assert!((2..=2000).map(f64::from).all(|ell| {
            let c = s.cl(ell);
            c.tt > 0.0 && c.ee > 0.0 && c.bb > 0.0
        }));
        // Recombination bump of D_ℓ^BB: 0.0709 μK² at ℓ = 88, 0.0699 μK² at ℓ = 80.
        let peak = bb_peak(s, 30..=300);
        assert!((80.0..=95.0).contains(&peak), "peak at {peak}");
        assert!((d_bb(s, peak) - 0.0709).abs() < 1e-4, "{}", d_bb(s, peak));
        assert!((d_bb(s, 80.0) - 0.0699).abs() < 1e-4, "{}", d_bb(s, 80.0));
        // The reionisation bump below ℓ ≈ 10 is lower; by ℓ = 2000 the tail is < 0.2%.
        assert!(d_bb(s, 5.0) < 0.5 * d_bb(s, peak));
        assert!(d_bb(s, 2000.0) < 2e-3 * d_bb(s, peak));
    }

    #[test]
    fn lensing_bb_is_white_at_low_ell_and_peaks_near_ell_900() {
        let s = Spectrum::lensing_template();
        assert_eq!(s.ell_max(), 2000.0);
        // Lensing turns E at ℓ' ~ 1000 into B; on large scales that is white noise,
        // C_ℓ^BB flat at the textbook ≈ 5 μK·arcmin.
        let white = s.cl(2.0).bb;
        for ell in (3..=30).map(f64::from) {
            let ratio = s.cl(ell).bb / white;
            assert!((ratio - 1.0).abs() < 0.05, "ℓ = {ell}: {ratio}");
        }
        let arcmin = PI / (180.0 * 60.0);
        let noise_uk_arcmin = white.sqrt() / arcmin;
        assert!((4.0..6.0).contains(&noise_uk_arcmin), "{noise_uk_arcmin}");
        assert!(d_bb(s, 2.0) < 1e-5);
        // D_ℓ^BB peaks at 0.0905 μK² at ℓ = 884.
        let peak = bb_peak(s, 2..=2000);
        assert!((800.0..=1000.0).contains(&peak), "peak at {peak}");
        assert!((d_bb(s, peak) - 0.0905).abs() < 1e-4, "{}", d_bb(s, peak));
        // At the tensor bump the lensing BB is that of r ≈ 0.03 (0.0019/0.0699).
        let r_equivalent = d_bb(s, 80.0) / d_bb(Spectrum::tensor_template_r1(), 80.0);
        assert!((0.02..0.04).contains(&r_equivalent), "{r_equivalent}");
    }

    #[test]
    fn interpolates_linearly_in_d_ell() {
        let text = "# L TT EE BB TE\n2 10 1 0.1 2\n3 20 2 0.2 4\n";
        let s = Spectrum::from_camb_text(text, CambLayout::Lensed).unwrap();
        let ell = 2.5_f64;
        let c = s.cl(ell);
        let to_cl = 2.0 * PI / (ell * (ell + 1.0));
        assert!((c.tt - 15.0 * to_cl).abs() < 1e-14);
        assert!((c.bb - 0.15 * to_cl).abs() < 1e-15);
        assert_eq!(s.cl(3.5), Cl::default());
    }

    #[test]
    fn scalar_layout_has_no_bb_and_reads_te() {
        let text = "2 10 1 3 7 8\n3 20 2 4 7 8\n";
        let s = Spectrum::from_camb_text(text, CambLayout::Scalar).unwrap();
        let c = s.cl(2.0);
        assert_eq!(c.bb, 0.0);
        assert!((c.te - 3.0 * 2.0 * PI / 6.0).abs() < 1e-14);
        assert_eq!(CambLayout::detect(text).unwrap(), CambLayout::Scalar);
        let lensed = "# L TT EE BB TE\n2 10 1 0.1 2\n";
        assert_eq!(CambLayout::detect(lensed).unwrap(), CambLayout::Lensed);
        assert_eq!(
            CambLayout::detect("2 1 1 1 1\n").unwrap(),
            CambLayout::Lensed
        );
        // A header decides over the file name and the column count.
        let scalar = "#    L    TT    EE    TE    PP\n2 10 1 3 7\n";
        assert_eq!(CambLayout::detect(scalar).unwrap(), CambLayout::Scalar);
        assert!(CambLayout::detect("2 1 1\n").is_err());
    }

    #[test]
    fn an_invalid_te_and_a_short_spectrum_are_refused() {
        let err = Spectrum::from_camb_text("2 1 1 0 1\n3 4 1 0 3\n", CambLayout::Lensed)
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2") && err.contains("exceeds"), "{err}");
        let s = Spectrum::wmap5_default();
        assert!(s.check_covers(2000.0, "built-in").is_ok());
        let err = s.check_covers(2500.4, "built-in").unwrap_err().to_string();
        assert!(
            err.contains("up to ℓ = 2000") && err.contains("2501"),
            "{err}"
        );
    }

    #[test]
    fn bad_text_names_the_line() {
        let err = Spectrum::from_camb_text("2 1 1 1 1\n4 1 1 1 1\n", CambLayout::Lensed)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("line 2") && err.contains("expected 3"),
            "{err}"
        );
        let err = Spectrum::from_camb_text("2 1 x 1 1\n", CambLayout::Lensed)
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 1"), "{err}");
        let err = Spectrum::from_camb_file(Path::new("/nonexistent/a_lensedCls.dat"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("/nonexistent/a_lensedCls.dat"), "{err}");
    }
}
