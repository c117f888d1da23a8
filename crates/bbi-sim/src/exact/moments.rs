//! Exact second moments of the band-integrated visibilities, true and reconstructed,
//! summed mode by mode over the discretized Gaussian sky.
//!
//! Every output is a real functional y = Re Σ_j χ_j·m_j of the sky modes m_j = (T̃, Q̃, Ũ)δ
//! (a target seeing a mirrored mode contributes conj of its weight, since Re z̄ = Re z).
//! For circular complex Gaussian modes E[y y'] = ½ Re Σ_j χ_jᵀ C_j χ̄'_j, and with
//! Q̃ = Ẽ cos2φ − B̃ sin2φ, Ũ = Ẽ sin2φ + B̃ cos2φ the mode covariance C_j splits into
//! its TT, EE, BB and TE parts, kept apart so that an unpolarized or an E-only sky is a
//! sum of the same terms.

use num_complex::Complex64;

use crate::exact::chi::{CHUNK, ChiChunk};
use crate::exact::operator::{Operator, ROWS_PER_CLASS};
use crate::exact::selection::Selection;
use crate::pipeline::Pipeline;
use crate::sky::{ModeEntry, ModeMoments};
use crate::spectrum::Spectrum;
use crate::threads;

/// Contributions of the TT, EE, BB and TE parts of the sky spectrum to one moment.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Parts(pub(crate) [f64; 4]);

impl Parts {
    pub(crate) fn total(&self) -> f64 {
        self.0.iter().sum()
    }

    pub(crate) fn tt(&self) -> f64 {
        self.0[0]
    }

    pub(crate) fn ee(&self) -> f64 {
        self.0[1]
    }
}

/// Exact moments of one class's band-integrated visibilities (μK² sr²), components
/// [I, E, B] with E/B rotated on the class's own angle.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct ClassMoments {
    /// E|V̂_X|².
    pub(crate) rec: [Parts; 3],
    /// E|V_X|².
    pub(crate) truth: [Parts; 3],
    /// E|V̂_X − V_X|².
    pub(crate) err: [Parts; 3],
    /// E Re(V̂_I V̂_E*).
    pub(crate) rec_te: Parts,
    /// E Re(V_I V_E*).
    pub(crate) truth_te: Parts,
    /// E|V_B|² for a sky holding only the r = 1 tensor BB.
    pub(crate) tensor_bb: f64,
    /// E|V_B|² for a sky holding only the lensing BB.
    pub(crate) lensing_bb: f64,
}

/// A functional's projections on the mode's T, E and B parts: (χ_I, ε·χ, β·χ).
type Projection = [Complex64; 3];

/// The B-mode templates seen by every mode (C_ℓ δ² of each).
pub(crate) struct Templates<'a> {
    pub(crate) tensor: &'a Spectrum,
    pub(crate) lensing: &'a Spectrum,
}

/// Mode blocks summed apart (in parallel for a run alone) and then added in order: a
/// fixed number, so that the sums do not depend on the threads, and enough to share out
/// evenly on up to 16 cores.
const MODE_BLOCKS: usize = 16;

/// Exact moments of the pipeline's configuration for each class of `selection` (the
/// classes of `operator`'s rows), in its order.
pub(crate) fn class_moments(
    pipeline: &Pipeline,
    operator: &Operator,
    templates: &Templates<'_>,
    selection: &Selection,
) -> Vec<ClassMoments> {
    let (starts, entries) = pipeline.engine.entries_by_mode();
    let context = Context {
        pipeline,
        operator,
        templates,
        selection,
        starts: &starts,
        entries: &entries,
        modes: pipeline.engine.mode_moments(),
        weights: pipeline.nodes.iter().map(|n| n.w).collect(),
        angles: (selection.classes().iter())
            .map(|&c| (2.0 * pipeline.classes[c].angle()).sin_cos())
            .collect(),
    };
    let n_modes = context.modes.len();
    // Whole chunks per block, so that the chunks are those of a single block.
    let per_block = n_modes.div_ceil(MODE_BLOCKS).div_ceil(CHUNK) * CHUNK;
    let blocks = (0..MODE_BLOCKS)
        .map(|b| (b * per_block).min(n_modes)..((b + 1) * per_block).min(n_modes))
        .collect();
    let blocks = threads::map_all(blocks, |modes| context.block_moments(modes));
    let mut out = vec![ClassMoments::default(); selection.len()];
    let mut sums = RowSums::new(operator.n_rows);
    for (block_out, block_sums) in blocks {
        for (total, part) in out.iter_mut().zip(&block_out) {
            *total += *part;
        }
        sums += &block_sums;
    }
    sums.finish(&mut out);
    out
}

/// What every block of modes reads.
struct Context<'a> {
    pipeline: &'a Pipeline,
    operator: &'a Operator,
    templates: &'a Templates<'a>,
    selection: &'a Selection,
    /// Mode j's kernel samples are `entries[starts[j]..starts[j + 1]]`.
    starts: &'a [usize],
    entries: &'a [ModeEntry],
    /// The covariance of every mode, in mode order.
    modes: Vec<ModeMoments>,
    /// Band weights w_f of the nodes.
    weights: Vec<f64>,
    /// (sin 2φ_c, cos 2φ_c) of each evaluated class.
    angles: Vec<(f64, f64)>,
}

impl Context<'_> {
    fn entries_of(&self, j: usize) -> &[ModeEntry] {
        &self.entries[self.starts[j]..self.starts[j + 1]]
    }

    /// The truth's moments of `modes` per class and their row sums (not yet added into
    /// the classes: [`RowSums::finish`]).
    fn block_moments(&self, modes: std::ops::Range<usize>) -> (Vec<ClassMoments>, RowSums) {
        let Self {
            pipeline,
            operator,
            templates,
            selection,
            ..
        } = *self;
        let n_classes = selection.len();
        let n_freq = pipeline.nodes.len();
        let step2 = pipeline.uv_step * pipeline.uv_step;
        let mut out = vec![ClassMoments::default(); n_classes];
        let mut sums = RowSums::new(operator.n_rows);
        let mut projected = Projected::new(operator.n_rows);
        let mut chunk = ChiChunk::new(operator);
        let mut truth = vec![(0.0, 0.0); n_classes];
        let mut touched = Vec::new();
        for first in modes.clone().step_by(CHUNK) {
            let last = (first + CHUNK).min(modes.end);
            chunk.fill(operator, n_freq, (first..last).map(|j| self.entries_of(j)));
            for (j, mode) in (first..last).zip(&self.modes[first..last]) {
                projected.of(chunk.column(j - first), mode);
                truth_kernels(
                    self.entries_of(j),
                    n_freq,
                    selection,
                    &self.weights,
                    &mut truth,
                    &mut touched,
                );
                sums.mask(&touched, n_classes, 0.0);
                sums.add(&projected, mode);
                sums.mask(&touched, n_classes, 1.0);
                if touched.is_empty() {
                    continue;
                }
                let bb = [templates.tensor, templates.lensing].map(|t| t.cl(mode.ell).bb * step2);
                for &c in &touched {
                    let rec = projected.class_rows(c, n_classes);
                    let true_rows = true_rows(truth[c], self.angles[c], mode);
                    add_truth(&mut out[c], &rec, &true_rows, mode, bb);
                    truth[c] = (0.0, 0.0);
                }
            }
        }
        (out, sums)
    }
}

/// One mode's functionals of every output row projected on the mode's T, E and B
/// (structure of arrays over rows, so that the sums over classes vectorize).
struct Projected {
    re: [Vec<f64>; 3],
    im: [Vec<f64>; 3],
}

impl Projected {
    fn new(n_rows: usize) -> Self {
        let zeros = || [0, 1, 2].map(|_| vec![0.0; n_rows]);
        Self {
            re: zeros(),
            im: zeros(),
        }
    }

    /// From χ (the [`Operator`] layout): T = χ_I, E = cos2φ χ_Q + sin2φ χ_U,
    /// B = −sin2φ χ_Q + cos2φ χ_U on the mode's angle.
    fn of(&mut self, chi: &[f64], mode: &ModeMoments) {
        let n = self.re[0].len();
        let at = |s: usize, ri: usize| &chi[(s * 2 + ri) * n..(s * 2 + ri + 1) * n];
        for (ri, out) in [&mut self.re, &mut self.im].into_iter().enumerate() {
            let (i, q, u) = (at(0, ri), at(1, ri), at(2, ri));
            out[0].copy_from_slice(i);
            let [_, e, b] = out;
            for (((e, b), q), u) in e.iter_mut().zip(b.iter_mut()).zip(q).zip(u) {
                *e = mode.cos2 * q + mode.sin2 * u;
                *b = -mode.sin2 * q + mode.cos2 * u;
            }
        }
    }

    /// Class c's rows as [component x][part] projections.
    fn class_rows(&self, c: usize, n_classes: usize) -> [[Projection; 2]; 3] {
        [0, 1, 2].map(|x| {
            [0, 1].map(|part| {
                let r = (x * 2 + part) * n_classes + c;
                [0, 1, 2].map(|m| Complex64::new(self.re[m][r], self.im[m][r]))
            })
        })
    }
}

/// Sums over modes per output row of the TT, EE, BB and TE parts of E|χ|² (`rec`), of
/// the same where the row's class does not see the mode (`err`, whose other modes
/// [`add_truth`] adds), and of the I–E cross moment (`rec_te`, per I row).
struct RowSums {
    rec: [Vec<f64>; 4],
    err: [Vec<f64>; 4],
    rec_te: [Vec<f64>; 4],
    /// 1 for the rows of classes the current mode's truth does not touch, else 0.
    untouched: Vec<f64>,
}

impl RowSums {
    fn new(n_rows: usize) -> Self {
        let zeros = |n: usize| [0, 1, 2, 3].map(|_| vec![0.0; n]);
        Self {
            rec: zeros(n_rows),
            err: zeros(n_rows),
            rec_te: zeros(n_rows / 3),
            untouched: vec![1.0; n_rows],
        }
    }

    fn mask(&mut self, classes: &[usize], n_classes: usize, value: f64) {
        for &c in classes {
            for block in 0..ROWS_PER_CLASS {
                self.untouched[block * n_classes + c] = value;
            }
        }
    }

    fn add(&mut self, p: &Projected, mode: &ModeMoments) {
        let ([tr, er, br], [ti, ei, bi]) = (&p.re, &p.im);
        let [rtt, ree, rbb, rte] = &mut self.rec;
        let [ett, eee, ebb, ete] = &mut self.err;
        for r in 0..tr.len() {
            let tt = 0.5 * (tr[r] * tr[r] + ti[r] * ti[r]) * mode.tt;
            let ee = 0.5 * (er[r] * er[r] + ei[r] * ei[r]) * mode.ee;
            let bb = 0.5 * (br[r] * br[r] + bi[r] * bi[r]) * mode.bb;
            let te = (tr[r] * er[r] + ti[r] * ei[r]) * mode.te;
            let w = self.untouched[r];
            (rtt[r], ree[r], rbb[r], rte[r]) = (rtt[r] + tt, ree[r] + ee, rbb[r] + bb, rte[r] + te);
            (ett[r], eee[r], ebb[r], ete[r]) = (
                ett[r] + w * tt,
                eee[r] + w * ee,
                ebb[r] + w * bb,
                ete[r] + w * te,
            );
        }
        // Row r of I against row r + n of E (same class and part).
        let n = self.rec_te[0].len();
        let [xtt, xee, xbb, xte] = &mut self.rec_te;
        for r in 0..n {
            let s = r + n;
            xtt[r] += 0.5 * (tr[r] * tr[s] + ti[r] * ti[s]) * mode.tt;
            xee[r] += 0.5 * (er[r] * er[s] + ei[r] * ei[s]) * mode.ee;
            xbb[r] += 0.5 * (br[r] * br[s] + bi[r] * bi[s]) * mode.bb;
            let cross = tr[r] * er[s] + ti[r] * ei[s] + er[r] * tr[s] + ei[r] * ti[s];
            xte[r] += 0.5 * cross * mode.te;
        }
    }

    /// Adds the row sums into the classes' moments (Re + Im rows of each component).
    fn finish(&self, out: &mut [ClassMoments]) {
        let n = out.len();
        let parts = |sums: &[Vec<f64>; 4], row: usize| {
            Parts([0, 1, 2, 3].map(|k| sums[k][row] + sums[k][row + n]))
        };
        for (c, m) in out.iter_mut().enumerate() {
            for x in 0..3 {
                m.rec[x] += parts(&self.rec, 2 * x * n + c);
                m.err[x] += parts(&self.err, 2 * x * n + c);
            }
            m.rec_te += parts(&self.rec_te, c);
        }
    }
}

impl std::ops::AddAssign<&RowSums> for RowSums {
    fn add_assign(&mut self, other: &RowSums) {
        let pairs = (self.rec.iter_mut().zip(&other.rec))
            .chain(self.err.iter_mut().zip(&other.err))
            .chain(self.rec_te.iter_mut().zip(&other.rec_te));
        for (total, part) in pairs {
            for (x, y) in total.iter_mut().zip(part) {
                *x += y;
            }
        }
    }
}

impl std::ops::AddAssign for ClassMoments {
    fn add_assign(&mut self, other: Self) {
        // Destructured, so that a new field cannot be left out.
        let Self {
            rec,
            truth,
            err,
            rec_te,
            truth_te,
            tensor_bb,
            lensing_bb,
        } = other;
        for x in 0..3 {
            self.rec[x] += rec[x];
            self.truth[x] += truth[x];
            self.err[x] += err[x];
        }
        self.rec_te += rec_te;
        self.truth_te += truth_te;
        self.tensor_bb += tensor_bb;
        self.lensing_bb += lensing_bb;
    }
}

/// Band-weighted kernels (Σ w_f K direct, Σ w_f K mirrored) of the true broadband
/// visibility of each evaluated class touching the mode, and those classes (their places
/// in `selection`).
fn truth_kernels(
    here: &[ModeEntry],
    n_freq: usize,
    selection: &Selection,
    weights: &[f64],
    truth: &mut [(f64, f64)],
    touched: &mut Vec<usize>,
) {
    touched.clear();
    for e in here {
        let (point, node) = (e.target as usize / n_freq, e.target as usize % n_freq);
        // Not evaluated, or the zero baseline of the auto terms, which is no class.
        let Some(point) = selection.local(point) else {
            continue;
        };
        // A zero weight (a node in a gap of a tabulated band) leaves the sum at zero: the
        // list, not the sum, says whether the class was seen.
        if !touched.contains(&point) {
            touched.push(point);
        }
        let slot = &mut truth[point];
        if e.mirrored {
            slot.1 += weights[node] * e.kernel;
        } else {
            slot.0 += weights[node] * e.kernel;
        }
    }
}

/// (χ_I, cos2φ χ_Q + sin2φ χ_U, −sin2φ χ_Q + cos2φ χ_U) on the mode's angle.
fn stokes_projection(v: [Complex64; 3], mode: &ModeMoments) -> Projection {
    [
        v[0],
        mode.cos2 * v[1] + mode.sin2 * v[2],
        -mode.sin2 * v[1] + mode.cos2 * v[2],
    ]
}

/// a cos + b sin, element-wise: E = c2 Q + s2 U and B = c2 U − s2 Q on the class angle.
fn rotate(a: Projection, b: Projection, cos: f64, sin: f64) -> Projection {
    [0, 1, 2].map(|k| cos * a[k] + sin * b[k])
}

/// Projections of the true [I, E, B] × [Re, Im] rows from the band kernels (τ_d, τ_m):
/// Re V_s has χ = (τ_d + τ_m) on Stokes s, Im V_s has χ = i(τ_m − τ_d).
fn true_rows(
    (direct, mirrored): (f64, f64),
    (s2c, c2c): (f64, f64),
    mode: &ModeMoments,
) -> [[Projection; 2]; 3] {
    let parts = [
        Complex64::new(direct + mirrored, 0.0),
        Complex64::new(0.0, mirrored - direct),
    ];
    [0, 1]
        .map(|part| {
            let tau = parts[part];
            let zero = Complex64::default();
            let q = stokes_projection([zero, tau, zero], mode);
            let u = stokes_projection([zero, zero, tau], mode);
            let i = stokes_projection([tau, zero, zero], mode);
            [i, rotate(q, u, c2c, s2c), rotate(u, q, c2c, -s2c)]
        })
        .transpose3()
}

/// [part][component] → [component][part].
trait Transpose3 {
    fn transpose3(self) -> [[Projection; 2]; 3];
}

impl Transpose3 for [[Projection; 3]; 2] {
    fn transpose3(self) -> [[Projection; 2]; 3] {
        [0, 1, 2].map(|x| [self[0][x], self[1][x]])
    }
}

/// ½ Re(a C b̄) split into the TT, EE, BB, TE parts of the mode covariance.
fn cross(a: &Projection, b: &Projection, mode: &ModeMoments) -> Parts {
    let re = |x: Complex64, y: Complex64| (x * y.conj()).re;
    Parts([
        0.5 * re(a[0], b[0]) * mode.tt,
        0.5 * re(a[1], b[1]) * mode.ee,
        0.5 * re(a[2], b[2]) * mode.bb,
        0.5 * (re(a[0], b[1]) + re(a[1], b[0])) * mode.te,
    ])
}

/// Σ over the Re and Im rows of [`cross`].
fn moment(rows: &[Projection; 2], other: &[Projection; 2], mode: &ModeMoments) -> Parts {
    let (a, b) = (
        cross(&rows[0], &other[0], mode),
        cross(&rows[1], &other[1], mode),
    );
    Parts([0, 1, 2, 3].map(|k| a.0[k] + b.0[k]))
}

impl std::ops::AddAssign for Parts {
    fn add_assign(&mut self, other: Self) {
        for (x, y) in self.0.iter_mut().zip(other.0) {
            *x += y;
        }
    }
}

/// Adds the truth's moments of a mode the class's true visibility sees, and the error
/// E|V̂ − V|² of that mode.
fn add_truth(
    moments: &mut ClassMoments,
    rec: &[[Projection; 2]; 3],
    truth: &[[Projection; 2]; 3],
    mode: &ModeMoments,
    [tensor, lensing]: [f64; 2],
) {
    for (x, (rows, true_rows)) in rec.iter().zip(truth).enumerate() {
        moments.truth[x] += moment(true_rows, true_rows, mode);
        let err = [0, 1].map(|part| [0, 1, 2].map(|k| rows[part][k] - true_rows[part][k]));
        moments.err[x] += moment(&err, &err, mode);
    }
    moments.truth_te += moment(&truth[0], &truth[1], mode);
    for row in &truth[2] {
        let b = row[2].norm_sqr();
        moments.tensor_bb += 0.5 * b * tensor;
        moments.lensing_bb += 0.5 * b * lensing;
    }
}
