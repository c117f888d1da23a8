//! The grid of a spec: point ids, their parameter values and seeds.

use std::ops::Deref;

use bbi_results::{Filter, PARAMS, ParamSet, Spec, Value, param_index};
use rayon::prelude::*;

use crate::shards::Members;
use sha2::{Digest, Sha256};

/// One point of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Index in the grid (row-major over the spec's dimensions).
    pub id: u64,
    /// Seed of the point's random draws: a hash of the master seed and the values.
    pub seed: u64,
    /// Values of every parameter.
    pub params: ParamSet,
}

impl Deref for Point {
    type Target = ParamSet;

    fn deref(&self) -> &ParamSet {
        &self.params
    }
}

/// Whether parameter values pass a `where` filter.
pub fn matches(params: &ParamSet, filter: &Filter) -> bool {
    let values = params.values();
    filter.iter().all(|(name, wanted)| {
        param_index(name).is_some_and(|i| wanted.iter().any(|w| w.matches(&values[i])))
    })
}

/// The expanded grid of a spec; points are generated on demand.
#[derive(Debug, Clone)]
pub struct Grid {
    seed: u64,
    base: Vec<Value>,
    /// Per dimension: parameter indices and rows of values.
    dims: Vec<(Vec<usize>, Vec<Vec<Value>>)>,
    n_points: u64,
}

impl Grid {
    /// The grid of a validated spec.
    pub fn new(spec: &Spec) -> Self {
        let base = PARAMS
            .iter()
            .map(|p| {
                spec.fixed
                    .get(p.name)
                    .cloned()
                    .unwrap_or_else(|| p.default.value())
            })
            .collect();
        let dims = spec
            .dims
            .iter()
            .map(|d| {
                let idx: Vec<usize> = d.keys().filter_map(|k| param_index(k)).collect();
                let len = d.values().next().map_or(0, Vec::len);
                let rows = (0..len)
                    .map(|r| d.values().map(|vs| vs[r].clone()).collect())
                    .collect();
                (idx, rows)
            })
            .collect();
        Self {
            seed: spec.seed,
            base,
            dims,
            n_points: spec.n_points(),
        }
    }

    /// Number of points.
    pub fn len(&self) -> u64 {
        self.n_points
    }

    /// Whether the grid is empty (never, for a validated spec).
    pub fn is_empty(&self) -> bool {
        self.n_points == 0
    }

    /// Point `id` (< [`Grid::len`]): the last dimension varies fastest.
    pub fn point(&self, id: u64) -> Point {
        let params = self.params(id);
        Point {
            id,
            seed: point_seed(self.seed, params.values()),
            params,
        }
    }

    /// The parameter values of point `id`, without its seed (hashing the values is most
    /// of the cost of a point: sizing and validating a grid need no seed).
    pub fn params(&self, id: u64) -> ParamSet {
        let mut values = self.base.clone();
        let mut rest = id;
        for (idx, rows) in self.dims.iter().rev() {
            let n = rows.len() as u64;
            let row = &rows[(rest % n) as usize];
            rest /= n;
            for (i, v) in idx.iter().zip(row) {
                values[*i] = v.clone();
            }
        }
        ParamSet::from_values(values)
    }

    /// Ids of the points of a shard (all points when `None`).
    pub fn ids(&self, shard: Option<&Members>) -> Vec<u64> {
        self.id_iter(shard.cloned()).collect()
    }

    /// The same ids, in order, without collecting them (a grid may hold 10⁸ points).
    pub fn id_iter(&self, shard: Option<Members>) -> impl Iterator<Item = u64> + use<> {
        (0..self.n_points).filter(move |id| shard.as_ref().is_none_or(|s| s.contains(*id)))
    }

    /// The same ids as a parallel iterator.
    pub fn par_ids(&self, shard: Option<Members>) -> impl ParallelIterator<Item = u64> + use<> {
        (0..self.n_points)
            .into_par_iter()
            .filter(move |id| shard.as_ref().is_none_or(|s| s.contains(*id)))
    }
}

/// Parameters that stay out of a point's seed: how it is computed (the solver, the exact
/// stage's classes) and where in the focal plane the bolometer looks from, so that both
/// solvers and every bolometer see the same skies.
const UNSEEDED: [&str; 5] = [
    "solver",
    "exact_bins",
    "bolometer_x_mm",
    "bolometer_y_mm",
    "focal_length_mm",
];

/// Seed of a point: SHA-256 of the master seed and every parameter's name and value
/// (except how it is computed and where the bolometer looks from), so it does not depend
/// on the point's id, the shard or the thread that runs it.
pub fn point_seed(master: u64, values: &[Value]) -> u64 {
    use std::fmt::Write;
    // Canonical text: name=value; with floats in Rust's shortest round-trip form.
    let mut text = String::with_capacity(512);
    for (p, v) in PARAMS.iter().zip(values) {
        if UNSEEDED.contains(&p.name) {
            continue;
        }
        let _ = match v {
            Value::Float(x) => write!(text, "{}={x:?};", p.name),
            other => write!(text, "{}={other};", p.name),
        };
    }
    let mut h = Sha256::new();
    h.update(b"bbi point seed v1\0");
    h.update(master.to_le_bytes());
    h.update(text.as_bytes());
    let d = h.finalize();
    u64::from_le_bytes(d[..8].try_into().expect("8 bytes"))
}
