//! Square horn array, baselines and their equivalence classes (docs/physics.md,
//! §Horn array and baseline classes).

use std::f64::consts::PI;

/// One equivalence class of baselines: every horn pair separated by the same grid vector.
#[derive(Debug, Clone, PartialEq)]
pub struct BaselineClass {
    /// Canonical separation in grid steps (dx > 0, or dx = 0 and dy > 0).
    pub step: [i32; 2],
    /// Baseline u_β at ν0 in wavelengths: spacing × step.
    pub u: [f64; 2],
    /// Horn pairs (i, j), oriented so that position(i) − position(j) = `step`.
    pub pairs: Vec<(usize, usize)>,
}

impl BaselineClass {
    /// Number of equivalent baselines N_eq = (n − |dx|)(n − |dy|).
    pub fn n_eq(&self) -> usize {
        self.pairs.len()
    }

    /// |u_β| in wavelengths.
    pub fn u_norm(&self) -> f64 {
        self.u[0].hypot(self.u[1])
    }

    /// Multipole ℓ = 2π|u_β|.
    pub fn ell(&self) -> f64 {
        2.0 * PI * self.u_norm()
    }

    /// Position angle φ_u of the baseline (radians), used to rotate Q, U into E, B.
    pub fn angle(&self) -> f64 {
        self.u[1].atan2(self.u[0])
    }
}

/// N_h = n² identical horns on a square grid of spacing d (in λ0).
#[derive(Debug, Clone, PartialEq)]
pub struct HornArray {
    /// Horns per side n.
    pub side: usize,
    /// Grid spacing d in wavelengths at ν0.
    pub spacing_lambda: f64,
}

impl HornArray {
    /// Number of horns N_h = n².
    pub fn n_horns(&self) -> usize {
        self.side * self.side
    }

    /// Grid position (ix, iy) of horn `i` (row-major).
    pub fn position(&self, i: usize) -> [i32; 2] {
        [(i % self.side) as i32, (i / self.side) as i32]
    }

    /// Number of distinct baselines N_≠ = ((2n − 1)² − 1)/2.
    pub fn n_classes(&self) -> usize {
        let m = 2 * self.side - 1;
        (m * m - 1) / 2
    }

    /// Every baseline class, sorted by |step| then by angle so that classes of equal ℓ
    /// are adjacent. Σ N_eq = N_h (N_h − 1)/2.
    pub fn classes(&self) -> Vec<BaselineClass> {
        let n = self.side as i32;
        let mut classes = Vec::with_capacity(self.n_classes());
        for dx in 0..n {
            for dy in (1 - n)..n {
                if dx == 0 && dy <= 0 {
                    continue;
                }
                let step = [dx, dy];
                let mut pairs = Vec::new();
                for i in 0..self.n_horns() {
                    let p = self.position(i);
                    let q = [p[0] - dx, p[1] - dy];
                    if (0..n).contains(&q[0]) && (0..n).contains(&q[1]) {
                        pairs.push((i, (q[1] * n + q[0]) as usize));
                    }
                }
                let u = [
                    self.spacing_lambda * f64::from(dx),
                    self.spacing_lambda * f64::from(dy),
                ];
                classes.push(BaselineClass { step, u, pairs });
            }
        }
        classes.sort_by(|a, b| {
            let na = a.step[0] * a.step[0] + a.step[1] * a.step[1];
            let nb = b.step[0] * b.step[0] + b.step[1] * b.step[1];
            na.cmp(&nb).then(a.angle().total_cmp(&b.angle()))
        });
        classes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_by_four_has_24_classes_and_all_pairs() {
        let array = HornArray {
            side: 4,
            spacing_lambda: 8.0,
        };
        let classes = array.classes();
        assert_eq!(classes.len(), 24);
        assert_eq!(array.n_classes(), 24);
        let total: usize = classes.iter().map(BaselineClass::n_eq).sum();
        assert_eq!(total, 16 * 15 / 2);
        for c in &classes {
            let expected = (4 - c.step[0].unsigned_abs()) * (4 - c.step[1].unsigned_abs());
            assert_eq!(c.n_eq(), expected as usize, "class {:?}", c.step);
            for &(i, j) in &c.pairs {
                let (p, q) = (array.position(i), array.position(j));
                assert_eq!([p[0] - q[0], p[1] - q[1]], c.step);
            }
        }
        // Shortest class: ℓ = 2π d; longest: ℓ = 2π d 3√2.
        assert!((classes[0].ell() - 2.0 * PI * 8.0).abs() < 1e-12);
        let last = classes.last().unwrap();
        assert!((last.ell() - 2.0 * PI * 8.0 * 18f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn every_unordered_pair_appears_once() {
        let array = HornArray {
            side: 3,
            spacing_lambda: 1.0,
        };
        let mut seen = std::collections::HashSet::new();
        for c in array.classes() {
            for (i, j) in c.pairs {
                assert!(seen.insert((i.min(j), i.max(j))));
            }
        }
        assert_eq!(seen.len(), 9 * 8 / 2);
    }
}
