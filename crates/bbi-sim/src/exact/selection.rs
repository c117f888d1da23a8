//! The baseline classes an exact evaluation covers: every class, or the classes of a
//! number of ℓ bins spread evenly over the instrument's bins, so that the cost (which
//! grows with the classes evaluated) is set by the user on arrays too large for all.
//!
//! A class's exact moments do not depend on which other classes are evaluated: each
//! reconstructed visibility is its own rows of the pseudo-inverse against the same sky.
//! Whole bins are taken, so every bin reported is the full evaluation's bin. They are
//! evenly spaced in the ℓ-ordered bin list, the first and the last included (the
//! reconstruction's errors grow fastest at the highest ℓ), and each stands for the bins
//! around it: a trapezoid rule over the bin list, whose weights the array's sums and
//! means take.

use std::ops::Range;

use crate::BaselineClass;
use crate::estimate::bin_ranges;

/// The classes evaluated, by index into the pipeline's class list (increasing ℓ).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Selection {
    classes: Vec<usize>,
    /// The evaluated bins: their places in the instrument's bin list, the number of its
    /// bins each stands for, and their classes' places in `classes`.
    bins: Vec<usize>,
    bin_weights: Vec<f64>,
    ranges: Vec<Range<usize>>,
    /// Per pipeline class, its place in `classes` (None when not evaluated).
    local: Vec<Option<usize>>,
}

impl Selection {
    /// Every class of `wanted` of the n_b bins (runs of equal |u|) of `classes` (0, or
    /// `wanted` ≥ n_b: all of them): bins round(i (n_b − 1)/(wanted − 1)) for i < wanted
    /// (the middle one for `wanted` = 1), each weighted by half the distance between its
    /// neighbours in the list (a half bin more at either end), so the weights sum to n_b.
    pub(crate) fn new(classes: &[BaselineClass], wanted: usize) -> Self {
        let bins = bin_ranges(classes);
        let n_bins = bins.len();
        let (positions, bin_weights): (Vec<usize>, Vec<f64>) = if wanted == 0 || wanted >= n_bins {
            ((0..n_bins).collect(), vec![1.0; n_bins])
        } else if wanted == 1 {
            (vec![(n_bins - 1) / 2], vec![n_bins as f64])
        } else {
            let last = (n_bins - 1) as f64;
            let positions: Vec<usize> = (0..wanted)
                .map(|i| (i as f64 * last / (wanted - 1) as f64).round() as usize)
                .collect();
            let at = |i: usize| positions[i] as f64;
            let weights = (0..wanted)
                .map(|i| {
                    let lower = if i == 0 { at(0) - 1.0 } else { at(i - 1) };
                    let upper = if i + 1 == wanted {
                        at(i) + 1.0
                    } else {
                        at(i + 1)
                    };
                    (upper - lower) / 2.0
                })
                .collect();
            (positions, weights)
        };
        let mut chosen = Vec::new();
        let mut ranges = Vec::with_capacity(positions.len());
        for &b in &positions {
            let start = chosen.len();
            chosen.extend(bins[b].clone());
            ranges.push(start..chosen.len());
        }
        let mut local = vec![None; classes.len()];
        for (i, &c) in chosen.iter().enumerate() {
            local[c] = Some(i);
        }
        Self {
            classes: chosen,
            bins: positions,
            bin_weights,
            ranges,
            local,
        }
    }

    /// The evaluated bins' places in the instrument's ℓ-ordered bin list.
    pub(crate) fn bins(&self) -> &[usize] {
        &self.bins
    }

    /// The number of the instrument's bins each evaluated bin stands for (1 each when every
    /// bin is evaluated; they sum to the instrument's number of bins).
    pub(crate) fn bin_weights(&self) -> &[f64] {
        &self.bin_weights
    }

    /// Per evaluated bin, its classes' places among the evaluated ones (runs of equal |u|).
    pub(crate) fn ranges(&self) -> &[Range<usize>] {
        &self.ranges
    }

    /// Every evaluated class's place with the number of the instrument's bins its bin
    /// stands for (1 when every bin is evaluated), in order.
    pub(crate) fn weighted(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        (self.ranges.iter().zip(&self.bin_weights))
            .flat_map(|(r, &w)| r.clone().map(move |i| (i, w)))
    }

    /// Number of classes evaluated.
    pub(crate) fn len(&self) -> usize {
        self.classes.len()
    }

    /// The pipeline classes evaluated, in increasing ℓ.
    pub(crate) fn classes(&self) -> &[usize] {
        &self.classes
    }

    /// Where pipeline class `c` is among the evaluated ones (None: not evaluated, or `c`
    /// is no class, as the auto terms' zero baseline).
    pub(crate) fn local(&self, c: usize) -> Option<usize> {
        self.local.get(c).copied().flatten()
    }
}

#[cfg(test)]
mod tests {
    use super::Selection;
    use crate::HornArray;

    #[test]
    fn takes_whole_bins_spread_evenly_and_maps_them_back() {
        // 4×4 horns: 24 classes in 9 bins of 2, 2, 2, 4, 2, 2, 4, 4, 2 classes.
        let classes = HornArray {
            side: 4,
            spacing_lambda: 8.0,
        }
        .classes();
        let all = Selection::new(&classes, 0);
        assert_eq!(all.classes(), (0..24).collect::<Vec<_>>());
        assert_eq!(Selection::new(&classes, 9), all);
        let weights = |s: &Selection| s.weighted().map(|(_, w)| w).collect::<Vec<_>>();
        assert!(all.weighted().map(|(i, _)| i).eq(0..24));
        assert!(weights(&all).iter().all(|&w| w == 1.0));
        let some = Selection::new(&classes, 3);
        // Bins 0, 4 and 8, whose classes are 0..2, 10..12 and 22..24; bin 4 stands for
        // bins 2 to 6, the ends for 2.5 each (9 in all).
        assert_eq!(some.classes(), [0, 1, 10, 11, 22, 23]);
        assert_eq!(some.local(10), Some(2));
        assert_eq!(some.local(4), None);
        assert_eq!(some.local(24), None);
        assert_eq!(some.len(), 6);
        assert_eq!(some.bins(), [0, 4, 8]);
        assert_eq!(some.bin_weights(), [2.5, 4.0, 2.5]);
        assert_eq!(weights(&some), [2.5, 2.5, 4.0, 4.0, 2.5, 2.5]);
        assert_eq!(some.ranges(), [0..2, 2..4, 4..6]);
        let middle = Selection::new(&classes, 1);
        assert_eq!(middle.classes(), [10, 11]);
        assert_eq!(weights(&middle)[0], 9.0);
    }
}
