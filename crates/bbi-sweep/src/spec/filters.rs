//! `where` filters, the `[mc]` / `[[mc]]` and `[exact]` / `[[exact]]` tables and
//! `[kernels]`, and the check that
//! every filter value matches some point of the grid.

use bbi_results::{DEFAULT_KERNEL_POINTS, Filter, KernelSpec, PARAMS, Spec, Value, param_index};

use super::{ELL_DEF, Parser, Val, floats};

impl Parser<'_> {
    fn filter(&mut self, v: &Val<'_>, prefix: &str) -> Filter {
        let mut out = Filter::new();
        for (k, v) in self.table_entries(v, prefix) {
            let key = format!("{prefix}.{}", k.get_ref());
            let Some(i) = param_index(k.get_ref()) else {
                self.unknown_parameter(&k, v, &key);
                continue;
            };
            let def = &PARAMS[i];
            let vals = if v.get_ref().is_array() || v.get_ref().is_table() {
                self.values(def, &key, v)
            } else {
                self.scalar(def, &key, v).map(|x| vec![x])
            };
            if let Some(vals) = vals {
                let loc = self.location(v.span(), &key);
                self.locations.insert(key, loc);
                out.insert(def.name.to_owned(), vals);
            }
        }
        out
    }

    /// `[stage]` (one filter) or `[[stage]]` tables (any of several filters) of the
    /// `mc` or `exact` stage.
    pub(super) fn stage_table(
        &mut self,
        v: &Val<'_>,
        stages: &[String],
        stage: &'static str,
    ) -> Vec<Filter> {
        if !stages.iter().any(|s| s == stage) {
            self.err(
                v.span(),
                stage,
                format!("given, but \"{stage}\" is not in stages"),
            );
        }
        let tables: Vec<(String, &Val<'_>)> = match v.get_ref().as_array() {
            Some(items) => {
                self.array_stages.push(stage);
                items
                    .iter()
                    .enumerate()
                    .map(|(i, t)| (format!("{stage}[{i}]"), t))
                    .collect()
            }
            None => vec![(stage.to_owned(), v)],
        };
        let mut filters = Vec::new();
        for (prefix, t) in tables {
            let mut filter = Filter::new();
            for (k, v) in self.table_entries(t, &prefix) {
                if k.get_ref() == "where" {
                    filter = self.filter(v, &format!("{prefix}.where"));
                } else {
                    self.err(
                        k.span(),
                        &format!("{prefix}.{}", k.get_ref()),
                        "unknown key; allowed: where",
                    );
                }
            }
            filters.push(filter);
        }
        filters
    }

    pub(super) fn kernels(&mut self, v: &Val<'_>, stages: &[String]) -> Option<KernelSpec> {
        if !stages.iter().any(|s| s == "analytic") {
            self.err(
                v.span(),
                "kernels",
                "given, but \"analytic\" is not in stages",
            );
        }
        let mut ell0 = None;
        let mut n_points = DEFAULT_KERNEL_POINTS;
        let mut filter = Filter::new();
        for (k, v) in self.table_entries(v, "kernels") {
            match k.get_ref().as_str() {
                "ell0" => ell0 = self.values(&ELL_DEF, "kernels.ell0", v).map(|x| floats(&x)),
                "n_points" => {
                    n_points = self.int_in(v, "kernels.n_points", 2, 100_000).unwrap_or(2) as usize;
                }
                "where" => filter = self.filter(v, "kernels.where"),
                other => self.err(
                    k.span(),
                    &format!("kernels.{other}"),
                    "unknown key; allowed: ell0, n_points, where",
                ),
            }
        }
        let Some(ell0) = ell0 else {
            self.err(v.span(), "kernels.ell0", "missing (required in [kernels])");
            return None;
        };
        Some(KernelSpec {
            ell0,
            n_points,
            filter,
        })
    }

    /// A `where` filter that matches no value of the grid is almost surely a typo.
    pub(super) fn check_filter_hits(&mut self, spec: &Spec) {
        let prefixes = |stage: &str, n: usize| -> Vec<String> {
            (0..n)
                .map(|i| {
                    if self.array_stages.contains(&stage) {
                        format!("{stage}[{i}].where")
                    } else {
                        format!("{stage}.where")
                    }
                })
                .collect()
        };
        let mc_prefixes = prefixes("mc", spec.mc_where.len());
        let exact_prefixes = prefixes("exact", spec.exact_where.len());
        let filters = spec
            .kernels
            .iter()
            .map(|k| ("kernels.where", &k.filter))
            .chain(mc_prefixes.iter().map(String::as_str).zip(&spec.mc_where))
            .chain(
                exact_prefixes
                    .iter()
                    .map(String::as_str)
                    .zip(&spec.exact_where),
            );
        let mut problems = Vec::new();
        for (prefix, filter) in filters {
            for (param, wanted) in filter {
                let present: Vec<&Value> = match spec.fixed.get(param) {
                    Some(v) => vec![v],
                    None => spec
                        .dims
                        .iter()
                        .filter_map(|d| d.get(param))
                        .flatten()
                        .collect(),
                };
                if !wanted.iter().any(|w| present.iter().any(|p| p.matches(w))) {
                    let shown: Vec<String> = present.iter().map(ToString::to_string).collect();
                    problems.push((
                        format!("{prefix}.{param}"),
                        format!(
                            "matches no point of the grid; {param} takes {}",
                            shown.join(", ")
                        ),
                    ));
                }
            }
        }
        for (key, msg) in problems {
            let e = spec.location_of(&key).error(msg);
            self.errors.push(e);
        }
    }
}
