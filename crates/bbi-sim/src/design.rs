//! Virtual sub-bands, design matrices (monochromatic, extended, full) and their
//! least-squares factorization (paper §2.2–§3.3; docs/physics.md, §Design matrices).

use bbi_physics::Bandpass;
use nalgebra::DMatrix;

use crate::phases::{PhaseSequence, gamma};
use crate::sky::FreqNode;
use crate::threads;
use crate::{Reconstruction, SimError};

/// Design matrices above this condition number are rejected: the reconstruction error
/// grows as cond × ε ≈ 1e−4 there, larger than the effects a design study looks for.
pub const MAX_CONDITION_NUMBER: f64 = 1e12;

/// Partition of the band's quadrature nodes into n_vsb virtual sub-bands of equal width
/// (Gaussian band: over ±3σ_ν, outer nodes join the outer sub-bands; top-hat: over the
/// band; tabulated: over the table's range).
#[derive(Debug, Clone, PartialEq)]
pub struct SubBands {
    /// Sub-band of every node.
    pub of_node: Vec<usize>,
    /// Barycentre x_m = Σ_{f∈F_m} w_f x_f / Σ_{f∈F_m} w_f of every sub-band.
    pub barycentre: Vec<f64>,
}

impl SubBands {
    /// Splits `nodes` of `bandpass` into `n` sub-bands; error when one would be empty.
    pub fn new(bandpass: &Bandpass, nodes: &[FreqNode], n: usize) -> Result<Self, SimError> {
        let (lo, hi) = match bandpass {
            Bandpass::Gaussian { .. } => {
                let sigma = bandpass.sigma_x().unwrap_or(0.0);
                (1.0 - 3.0 * sigma, 1.0 + 3.0 * sigma)
            }
            Bandpass::TopHat { bandwidth } => (1.0 - bandwidth / 2.0, 1.0 + bandwidth / 2.0),
            Bandpass::Tabulated { x, .. } => (x[0], x[x.len() - 1]),
        };
        let width = (hi - lo) / n as f64;
        let of_node: Vec<usize> = nodes
            .iter()
            .map(|node| (((node.x - lo) / width).floor().max(0.0) as usize).min(n - 1))
            .collect();
        let mut weight = vec![0.0; n];
        let mut moment = vec![0.0; n];
        for (node, &m) in nodes.iter().zip(&of_node) {
            weight[m] += node.w;
            moment[m] += node.w * node.x;
        }
        if let Some(empty) = weight.iter().position(|&w| w <= 0.0) {
            return Err(SimError::Config {
                parameter: "n_freq",
                value: nodes.len().to_string(),
                reason: format!(
                    "sub-band {} of {n} holds no frequency node; use more frequency points",
                    empty + 1
                ),
            });
        }
        let barycentre = moment.iter().zip(&weight).map(|(m, w)| m / w).collect();
        Ok(Self {
            of_node,
            barycentre,
        })
    }
}

/// Column layout of one reconstruction: which unknown is which visibility component.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Which design matrix.
    pub kind: Reconstruction,
    /// N_≠.
    pub n_classes: usize,
    /// n_vsb (1 for monochromatic).
    pub n_sub: usize,
    /// Three extra unknowns for the auto terms (offset N_h V_I(0), V_U(0), V_V(0)).
    pub auto_terms: bool,
}

impl Layout {
    /// Unknowns of one class: 8 (mono), 2 n_vsb + 6 (extended), 8 n_vsb (full).
    pub fn per_class(&self) -> usize {
        match self.kind {
            Reconstruction::Monochromatic => 8,
            Reconstruction::Extended => 2 * self.n_sub + 6,
            Reconstruction::Full => 8 * self.n_sub,
        }
    }

    /// Number of unknowns: [`Self::per_class`] × N_≠, plus 3 with auto terms.
    pub fn n_unknowns(&self) -> usize {
        self.per_class() * self.n_classes + if self.auto_terms { 3 } else { 0 }
    }

    /// First auto-term column.
    pub(crate) fn auto_column(&self) -> usize {
        self.n_unknowns() - 3
    }

    /// What the class's unknown `j` (0..per_class) is: its γ component (0..8: Re/Im of
    /// I, Q, U, V) and the sub-band whose shifter factor scales its phases (none: nominal
    /// phases at ν0).
    pub(crate) fn column_kind(&self, j: usize) -> ColumnKind {
        let nsub = self.n_sub;
        match self.kind {
            Reconstruction::Monochromatic => ColumnKind {
                component: j,
                sub_band: None,
            },
            Reconstruction::Extended if j < 2 * nsub => ColumnKind {
                component: j % 2,
                sub_band: Some(j / 2),
            },
            Reconstruction::Extended => ColumnKind {
                component: j - 2 * nsub + 2,
                sub_band: None,
            },
            Reconstruction::Full => ColumnKind {
                component: j % 8,
                sub_band: Some(j / 8),
            },
        }
    }

    /// Column of the design matrix that holds unknown `j` of `class`: sub-band partial
    /// sums of one sub-band are contiguous over classes (extended: sub-band I columns,
    /// then 6 monochromatic Q, U, V columns per class).
    pub(crate) fn class_column(&self, class: usize, j: usize) -> usize {
        let (n, nsub) = (self.n_classes, self.n_sub);
        match self.kind {
            Reconstruction::Monochromatic => 8 * class + j,
            Reconstruction::Extended if j < 2 * nsub => 2 * ((j / 2) * n + class) + j % 2,
            Reconstruction::Extended => 2 * nsub * n + 6 * class + j - 2 * nsub,
            Reconstruction::Full => 8 * ((j / 8) * n + class) + j % 8,
        }
    }

    /// Unknowns whose sum is component `comp` (0..8: Re/Im of I, Q, U, V) of the
    /// band-integrated visibility of `class` (sub-band partial sums add up, §3.2).
    pub fn broadband_columns(&self, class: usize, comp: usize) -> Vec<usize> {
        (0..self.per_class())
            .filter(|&j| self.column_kind(j).component == comp)
            .map(|j| self.class_column(class, j))
            .collect()
    }

    /// The N_d × N_unknowns design matrix of a phase sequence: nominal phases at ν0
    /// φ0·δ for monochromatic columns, φ0·δ·f(x_m) for sub-band columns (`band_factor[m]`
    /// = f(x_m) of the shifter law at the sub-band barycentres). Blocks of
    /// [`SAMPLE_BLOCK`] samples fill row by row in buffers of their own (in parallel for a
    /// run alone), then go into the column-major matrix column by column: written in place,
    /// every entry of a row would be a page apart from the next.
    pub fn design_matrix(
        &self,
        seq: &PhaseSequence,
        phi0: f64,
        band_factor: &[f64],
    ) -> DMatrix<f64> {
        let n_d = seq.n_samples();
        let rows = DesignRows::new(self, seq, phi0, band_factor);
        let blocks: Vec<_> = (0..n_d)
            .step_by(SAMPLE_BLOCK)
            .map(|k| k..(k + SAMPLE_BLOCK).min(n_d))
            .collect();
        let mut a = DMatrix::zeros(n_d, self.n_unknowns());
        for round in blocks.chunks(threads::run_threads()) {
            let filled = threads::map_all(round.to_vec(), |samples| rows.block(samples));
            for (samples, values) in round.iter().zip(filled) {
                copy_rows(&mut a, samples.clone(), &values);
            }
        }
        a
    }
}

/// Writes the row-major `values` of rows `samples` into the column-major `a`.
fn copy_rows(a: &mut DMatrix<f64>, samples: std::ops::Range<usize>, values: &[f64]) {
    let n = a.ncols();
    for (j, mut column) in a.column_iter_mut().enumerate() {
        let column = &mut column.as_mut_slice()[samples.clone()];
        for (i, x) in column.iter_mut().enumerate() {
            *x = values[i * n + j];
        }
    }
}

/// Samples whose design-matrix rows [`Layout::design_matrix`] fills at once.
const SAMPLE_BLOCK: usize = 256;

/// What filling the rows of a design matrix reads.
struct DesignRows<'a> {
    layout: &'a Layout,
    seq: &'a PhaseSequence,
    kinds: Vec<ColumnKind>,
    /// Row 0 the nominal phases, row 1 + m those of sub-band m.
    trig: TrigTable,
    /// Whether some column takes the phases of the trig row.
    used: Vec<bool>,
}

impl<'a> DesignRows<'a> {
    fn new(layout: &'a Layout, seq: &'a PhaseSequence, phi0: f64, band_factor: &[f64]) -> Self {
        let kinds: Vec<ColumnKind> = (0..layout.per_class())
            .map(|j| layout.column_kind(j))
            .collect();
        let factors: Vec<Option<f64>> = std::iter::once(None)
            .chain(band_factor.iter().copied().map(Some))
            .collect();
        let mut used = vec![false; factors.len()];
        for kind in &kinds {
            used[trig_row(kind)] = true;
        }
        Self {
            layout,
            seq,
            kinds,
            trig: TrigTable::new(phi0, seq.max_delta(), &factors),
            used,
        }
    }

    /// The rows of `samples`, row-major.
    fn block(&self, samples: std::ops::Range<usize>) -> Vec<f64> {
        let (layout, trig) = (self.layout, &self.trig);
        let n = layout.n_unknowns();
        let mut out = vec![0.0; samples.len() * n];
        let mut gammas = vec![[0.0; 8]; self.used.len()];
        for (k, row) in samples.zip(out.chunks_exact_mut(n)) {
            for term in self.seq.sample(k) {
                let c = term.class as usize;
                for (t, g) in gammas.iter_mut().enumerate().filter(|(t, _)| self.used[*t]) {
                    *g = gamma(term.delta.map(|d| trig.sin_cos(t, d)));
                }
                for (j, kind) in self.kinds.iter().enumerate() {
                    let g = &gammas[trig_row(kind)];
                    row[layout.class_column(c, j)] += term.weight * g[kind.component];
                }
            }
            if layout.auto_terms {
                let col = layout.auto_column();
                row[col] = 1.0;
                for t in self.seq.sample_auto(k) {
                    let (s, c) = trig.sin_cos(0, t.delta);
                    row[col + 1] += t.weight * c;
                    row[col + 2] += t.weight * s;
                }
            }
        }
        out
    }
}

/// The row of [`TrigTable`] whose phases a column takes.
fn trig_row(kind: &ColumnKind) -> usize {
    kind.sub_band.map_or(0, |m| m + 1)
}

/// sin and cos of φ0·δ (·f) for every integer difference δ ∈ [−max, max], one row per
/// phase factor: a design matrix needs a few hundred of them, not 4(1 + n_vsb) per term. The angle is formed as in the per-term formula, so the entries are the same
/// to the last bit.
struct TrigTable {
    max_delta: i32,
    values: Vec<(f64, f64)>,
}

impl TrigTable {
    /// `factors`: none for the nominal phases φ0·δ, Some(f) for φ0·δ·f.
    fn new(phi0: f64, max_delta: i32, factors: &[Option<f64>]) -> Self {
        let values = factors
            .iter()
            .flat_map(|&f| {
                (-max_delta..=max_delta).map(move |d| {
                    let nominal = phi0 * f64::from(d);
                    f.map_or(nominal, |f| nominal * f).sin_cos()
                })
            })
            .collect();
        Self { max_delta, values }
    }

    fn sin_cos(&self, row: usize, delta: i32) -> (f64, f64) {
        let n = 2 * self.max_delta as usize + 1;
        self.values[row * n + (delta + self.max_delta) as usize]
    }
}

/// What one unknown of a class is (see [`Layout::column_kind`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct ColumnKind {
    /// γ component, 0..8.
    pub(crate) component: usize,
    /// Sub-band of the shifter factor; none for nominal phases.
    pub(crate) sub_band: Option<usize>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PhaseScheme;
    use crate::array::HornArray;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    #[test]
    fn unknown_counts_follow_the_paper() {
        let layout = |kind, n_sub| Layout {
            kind,
            n_classes: 24,
            n_sub,
            auto_terms: false,
        };
        assert_eq!(layout(Reconstruction::Monochromatic, 1).n_unknowns(), 192);
        assert_eq!(layout(Reconstruction::Extended, 5).n_unknowns(), 16 * 24);
        assert_eq!(layout(Reconstruction::Full, 5).n_unknowns(), 40 * 24);
        let mut cols: Vec<usize> = (0..24)
            .flat_map(|c| {
                (0..8)
                    .flat_map(move |e| layout(Reconstruction::Extended, 5).broadband_columns(c, e))
            })
            .collect();
        cols.sort_unstable();
        cols.dedup();
        assert_eq!(
            cols.len(),
            16 * 24,
            "every unknown enters one broadband component"
        );
    }

    #[test]
    fn coherent_monochromatic_normal_matrix_is_n_d_n_eq_squared() {
        // Paper §2.5: AᵀA ≈ N_d N_eq² I for uniform phases (entries of variance N_eq²).
        let array = HornArray {
            side: 3,
            spacing_lambda: 1.0,
        };
        let classes = array.classes();
        let layout = Layout {
            kind: Reconstruction::Monochromatic,
            n_classes: classes.len(),
            n_sub: 1,
            auto_terms: false,
        };
        let n_d = 4000;
        let mut rng = StdRng::seed_from_u64(2);
        let seq = PhaseSequence::draw(PhaseScheme::Coherent, &array, &classes, 15, n_d, &mut rng);
        let a = layout.design_matrix(&seq, 2.0 * std::f64::consts::PI / 15.0, &[1.0]);
        let ata = a.transpose() * &a;
        for (c, class) in classes.iter().enumerate() {
            let expected = (n_d * class.n_eq() * class.n_eq()) as f64;
            for e in 0..8 {
                let i = 8 * c + e;
                assert!((ata[(i, i)] / expected - 1.0).abs() < 0.1, "diag {i}");
            }
        }
        // Columns are nearly orthogonal with norms ∝ N_eq: cond ≈ max N_eq / min N_eq.
        let n_eq: Vec<f64> = classes.iter().map(|c| c.n_eq() as f64).collect();
        let spread = n_eq.iter().copied().fold(0.0, f64::max)
            / n_eq.iter().copied().fold(f64::INFINITY, f64::min);
        let cond = crate::solver::DenseQr::new(&a).unwrap().condition_number();
        assert!(cond > spread && cond < 1.2 * spread, "{cond} vs {spread}");
    }
}
