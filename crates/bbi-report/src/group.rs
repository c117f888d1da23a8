//! Grouping the rows of a collected query, which polars returns sorted but flat.

/// Row indices grouped by key, in first-seen order.
pub(crate) fn group_indices<K: PartialEq>(
    keys: impl IntoIterator<Item = K>,
) -> Vec<(K, Vec<usize>)> {
    let mut out: Vec<(K, Vec<usize>)> = Vec::new();
    for (i, k) in keys.into_iter().enumerate() {
        match out.iter_mut().find(|(key, _)| *key == k) {
            Some((_, rows)) => rows.push(i),
            None => out.push((k, vec![i])),
        }
    }
    out
}

/// Rows of `(key, x, y)` grouped into one point list per key, in first-seen order.
pub(crate) fn group_xy<K: PartialEq>(
    keys: impl IntoIterator<Item = K>,
    x: &[f64],
    y: &[f64],
) -> Vec<(K, Vec<(f64, f64)>)> {
    group_indices(keys)
        .into_iter()
        .map(|(k, rows)| (k, rows.into_iter().map(|i| (x[i], y[i])).collect()))
        .collect()
}
