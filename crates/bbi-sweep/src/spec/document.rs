//! The top-level walk of a spec document: its keys in order, the grid's size checked
//! before any value list is built, and the defaults of the parameters left unset.

use std::collections::{BTreeMap, HashMap};
use std::ops::Range;

use bbi_results::{DEFAULT_ROW_GROUP_POINTS, MAX_POINTS, PARAMS, Spec, Value, param_index};
use toml::de::{DeTable, DeValue};

use super::{ELL_DEF, Parser, Val, floats};

const TOP_KEYS: &[&str] = &[
    "name",
    "description",
    "seed",
    "stages",
    "ell",
    "row_group_points",
    "kernels",
    "exact",
    "mc",
    "fixed",
    "axes",
    "zip",
];

/// Number of values a value list declares, without building them: an array's length, a
/// `linspace`/`logspace`'s n (0 when malformed: reported when the values are built).
fn declared_len(v: &Val<'_>) -> u64 {
    match v.get_ref() {
        DeValue::Array(items) => items.len() as u64,
        DeValue::Table(t) => t
            .iter()
            .next()
            .and_then(|(_, args)| args.get_ref().as_array()?.get(2).cloned())
            .and_then(|n| match n.get_ref() {
                DeValue::Integer(i) => u64::from_str_radix(i.as_str(), i.radix()).ok(),
                DeValue::Float(f) => f
                    .as_str()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x >= 0.0)
                    .map(|x| x as u64),
                _ => None,
            })
            .unwrap_or(0),
        _ => 0,
    }
}

/// The grid's dimensions as declared, `(key, number of values)`: one per `[axes]` entry
/// and one per `[[zip]]` group (its longest list), in file order.
fn declared_dims(axes: Option<&Val<'_>>, zip: Option<&Val<'_>>) -> Vec<(String, u64)> {
    let mut out: Vec<(String, u64)> = Vec::new();
    if let Some(t) = axes.and_then(|v| v.get_ref().as_table()) {
        for (k, v) in t {
            out.push((format!("axes.{}", k.get_ref()), declared_len(v)));
        }
    }
    if let Some(groups) = zip.and_then(|v| v.get_ref().as_array()) {
        for (gi, g) in groups.iter().enumerate() {
            if let Some(t) = g.get_ref().as_table() {
                let n = t.iter().map(|(_, v)| declared_len(v)).max().unwrap_or(0);
                out.push((format!("zip[{gi}]"), n));
            }
        }
    }
    out
}

/// Every parameter no axis or zip varies is fixed: to its `[fixed]` value, else its
/// registry default.
fn fill_defaults(fixed: &mut BTreeMap<String, Value>, owner: &HashMap<usize, String>) {
    for (i, def) in PARAMS.iter().enumerate() {
        if !owner.contains_key(&i) || fixed.contains_key(def.name) {
            fixed
                .entry(def.name.to_owned())
                .or_insert_with(|| def.default.value());
        }
    }
}

impl<'a> Parser<'a> {
    pub(super) fn document(&mut self) -> Option<Spec> {
        let (root_span, root) = self.root()?;
        let at_start = root_span.start..root_span.start;
        self.check_top_keys(&root);
        let name = self.name(root.get("name"), at_start.clone());
        let description = root
            .get("description")
            .and_then(|v| self.string(v, "description"))
            .unwrap_or_default();
        let seed = root
            .get("seed")
            .map_or(Some(0), |v| self.seed(v))
            .unwrap_or(0);
        let stages = self.stages(root.get("stages"));
        let ell = self.ell(root.get("ell"), &stages, at_start.clone());
        let row_group_points =
            root.get("row_group_points")
                .map_or(Some(DEFAULT_ROW_GROUP_POINTS), |v| {
                    self.int_in(v, "row_group_points", 1, 1_000_000)
                        .map(|i| i as usize)
                });
        let kernels = root.get("kernels").and_then(|v| self.kernels(v, &stages));
        let mc_where = root
            .get("mc")
            .map_or_else(Vec::new, |v| self.stage_table(v, &stages, "mc"));
        let exact_where = root
            .get("exact")
            .map_or_else(Vec::new, |v| self.stage_table(v, &stages, "exact"));
        let mut owner: HashMap<usize, String> = HashMap::new();
        let mut fixed = self.fixed(root.get("fixed"), &mut owner);
        if !self.grid_fits(root.get("axes"), root.get("zip"), at_start) {
            return None;
        }
        let dims = self.dims(root.get("axes"), root.get("zip"), &mut owner);
        fill_defaults(&mut fixed, &owner);
        let spec = Spec {
            name: name?,
            description,
            seed,
            stages,
            ell: ell?,
            row_group_points: row_group_points?,
            kernels,
            mc_where,
            exact_where,
            fixed,
            dims,
            locations: std::mem::take(&mut self.locations),
        };
        self.check_filter_hits(&spec);
        Some(spec)
    }

    /// The parsed TOML root table and its span; a syntax error ends the walk.
    fn root(&mut self) -> Option<(Range<usize>, DeTable<'a>)> {
        match DeTable::parse(self.src) {
            Ok(t) => Some((t.span(), t.into_inner())),
            Err(e) => {
                let span = e.span().unwrap_or(0..0);
                // toml names no key in "duplicate key": the text at the span does.
                let key = self
                    .src
                    .get(span.clone())
                    .map_or("", |t| t.split('=').next().unwrap_or("").trim());
                let mut msg = format!("invalid TOML: {}", e.message().trim());
                if !key.is_empty() && msg.ends_with("key") {
                    msg = format!("{msg} `{key}`");
                }
                self.err(span, "", msg);
                None
            }
        }
    }

    fn check_top_keys(&mut self, root: &DeTable<'_>) {
        for (k, v) in root {
            if !TOP_KEYS.contains(&k.get_ref().as_ref()) {
                self.err_kv(
                    k.span(),
                    v.span(),
                    k.get_ref(),
                    format!("unknown key; allowed: {}", TOP_KEYS.join(", ")),
                );
            }
        }
    }

    /// `name` is required and names the results folder, so it must be a plain folder name.
    fn name(&mut self, v: Option<&Val<'_>>, at_start: Range<usize>) -> Option<String> {
        let Some(v) = v else {
            self.err(at_start, "name", "missing (required)");
            return None;
        };
        let n = self.string(v, "name")?;
        if n.is_empty()
            || !n
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
            || n.starts_with('.')
        {
            self.err(
                v.span(),
                "name",
                "must be a non-empty folder name of letters, digits, '-', '_' or '.'",
            );
        }
        Some(n)
    }

    /// The multipoles of the analytic stage: required only when that stage runs.
    fn ell(
        &mut self,
        v: Option<&Val<'_>>,
        stages: &[String],
        at_start: Range<usize>,
    ) -> Option<Vec<f64>> {
        if let Some(v) = v {
            return self.values(&ELL_DEF, "ell", v).map(|vs| floats(&vs));
        }
        if stages.iter().any(|s| s == "analytic") {
            self.err(at_start, "ell", "missing (required)");
        }
        Some(Vec::new())
    }

    /// `[fixed]`: one scalar per parameter, each claimed in `owner`.
    fn fixed(
        &mut self,
        v: Option<&Val<'_>>,
        owner: &mut HashMap<usize, String>,
    ) -> BTreeMap<String, Value> {
        let mut fixed = BTreeMap::new();
        let Some(v) = v else {
            return fixed;
        };
        for (k, v) in self.table_entries(v, "fixed") {
            let key = format!("fixed.{}", k.get_ref());
            let Some(def) = self.param(&k, v, &key, owner) else {
                continue;
            };
            if v.get_ref().is_array() || v.get_ref().is_table() {
                self.err(
                    v.span(),
                    &key,
                    "fixed values are scalars; put value lists under [axes] or [[zip]]",
                );
            } else if let Some(x) = self.scalar(def, &key, v) {
                fixed.insert(def.name.to_owned(), x);
            }
        }
        fixed
    }

    /// Sized before any value is built: a huge grid is refused at once.
    fn grid_fits(
        &mut self,
        axes: Option<&Val<'_>>,
        zip: Option<&Val<'_>>,
        at_start: Range<usize>,
    ) -> bool {
        let declared = declared_dims(axes, zip);
        let total = declared
            .iter()
            .fold(1u128, |p, (_, n)| p.saturating_mul(u128::from(*n)));
        if total <= u128::from(MAX_POINTS) {
            return true;
        }
        let sizes: Vec<String> = declared.iter().map(|(k, n)| format!("{k}: {n}")).collect();
        let largest = declared.iter().max_by_key(|(_, n)| *n).map_or("", |d| &d.0);
        self.err(
            at_start,
            "axes",
            format!(
                "the grid has {total} points ({}), more than the limit of {MAX_POINTS} \
                 points per spec; shards do not lift it (every shard belongs to the same \
                 grid): split the sweep into several specs, e.g. over sub-ranges of {largest}",
                sizes.join(" × ")
            ),
        );
        false
    }

    /// The grid's dimensions: one per `[axes]` entry, one per `[[zip]]` group, in
    /// parameter order.
    fn dims(
        &mut self,
        axes: Option<&Val<'_>>,
        zip: Option<&Val<'_>>,
        owner: &mut HashMap<usize, String>,
    ) -> Vec<BTreeMap<String, Vec<Value>>> {
        let mut dims: Vec<BTreeMap<String, Vec<Value>>> = Vec::new();
        if let Some(v) = axes {
            for (k, v) in self.table_entries(v, "axes") {
                let key = format!("axes.{}", k.get_ref());
                let Some(def) = self.param(&k, v, &key, owner) else {
                    continue;
                };
                if let Some(vs) = self.axis(def, &key, v) {
                    dims.push(BTreeMap::from([(def.name.to_owned(), vs)]));
                }
            }
        }
        if let Some(v) = zip {
            self.zips(v, owner, &mut dims);
        }
        dims.sort_by_key(|d| d.keys().filter_map(|k| param_index(k)).min());
        dims
    }

    fn stages(&mut self, v: Option<&Val<'_>>) -> Vec<String> {
        const ALLOWED: [&str; 3] = ["analytic", "exact", "mc"];
        let Some(v) = v else {
            return vec!["analytic".to_owned()];
        };
        let mut seen = [false; 3];
        match v.get_ref().as_array() {
            Some(items) if !items.is_empty() => {
                for item in items {
                    match item
                        .get_ref()
                        .as_str()
                        .and_then(|s| ALLOWED.iter().position(|a| *a == s))
                    {
                        Some(i) if !seen[i] => seen[i] = true,
                        Some(_) => self.err(item.span(), "stages", "listed twice"),
                        None => self.err(
                            item.span(),
                            "stages",
                            "unknown stage; allowed: \"analytic\", \"exact\", \"mc\"",
                        ),
                    }
                }
            }
            _ => self.err(
                v.span(),
                "stages",
                "expected a non-empty list of \"analytic\", \"exact\", \"mc\"",
            ),
        }
        ALLOWED
            .iter()
            .zip(seen)
            .filter(|(_, s)| *s)
            .map(|(a, _)| (*a).to_owned())
            .collect()
    }
}
