//! Values of a spec: typed scalars, parameter keys, value lists (arrays, `linspace`,
//! `logspace`), axes and `[[zip]]` groups, each checked against the parameter registry.

use std::collections::{BTreeMap, HashMap};
use std::ops::Range;

use bbi_results::{Allowed, Kind, PARAMS, ParamDef, Value, param_index};
use toml::Spanned;
use toml::de::DeValue;

use super::{Parser, Val};

impl Parser<'_> {
    pub(super) fn string(&mut self, v: &Val<'_>, key: &str) -> Option<String> {
        if let Some(s) = v.get_ref().as_str() {
            Some(s.to_owned())
        } else {
            self.err(
                v.span(),
                key,
                format!("expected a string, got {}", v.get_ref().type_str()),
            );
            None
        }
    }

    pub(super) fn seed(&mut self, v: &Val<'_>) -> Option<u64> {
        let parsed = v
            .get_ref()
            .as_integer()
            .and_then(|i| u64::from_str_radix(i.as_str(), i.radix()).ok());
        if parsed.is_none() {
            self.err(v.span(), "seed", "expected an integer in [0, 2^64)");
        }
        parsed
    }

    pub(super) fn int_in(&mut self, v: &Val<'_>, key: &str, lo: i64, hi: i64) -> Option<i64> {
        let parsed = v
            .get_ref()
            .as_integer()
            .and_then(|i| i64::from_str_radix(i.as_str(), i.radix()).ok());
        match parsed {
            Some(i) if (lo..=hi).contains(&i) => Some(i),
            _ => {
                self.err(
                    v.span(),
                    key,
                    format!("expected an integer in [{lo}, {hi}]"),
                );
                None
            }
        }
    }

    pub(super) fn table_entries<'v, 'i>(
        &mut self,
        v: &'v Val<'i>,
        key: &str,
    ) -> Vec<(Spanned<String>, &'v Val<'i>)> {
        if let Some(t) = v.get_ref().as_table() {
            t.iter()
                .map(|(k, v)| (Spanned::new(k.span(), k.get_ref().to_string()), v))
                .collect()
        } else {
            self.err(
                v.span(),
                key,
                format!("expected a table, got {}", v.get_ref().type_str()),
            );
            Vec::new()
        }
    }

    /// Resolves a parameter key, rejecting unknown names and second settings.
    pub(super) fn param(
        &mut self,
        k: &Spanned<String>,
        v: &Val<'_>,
        key: &str,
        owner: &mut HashMap<usize, String>,
    ) -> Option<&'static ParamDef> {
        let name = k.get_ref();
        let Some(i) = param_index(name) else {
            self.unknown_parameter(k, v, key);
            return None;
        };
        if let Some(first) = owner.get(&i) {
            let msg = format!("{name} is already set by {first}; set each parameter once");
            self.err_kv(k.span(), v.span(), key, msg);
            return None;
        }
        owner.insert(i, key.to_owned());
        let loc = self.location(v.span(), key);
        self.locations.insert(name.clone(), loc);
        Some(&PARAMS[i])
    }

    pub(super) fn scalar(&mut self, def: &ParamDef, key: &str, v: &Val<'_>) -> Option<Value> {
        let raw = v.get_ref();
        let value = match (def.kind, raw) {
            (Kind::Float, DeValue::Integer(i)) => i64::from_str_radix(i.as_str(), i.radix())
                .ok()
                .map(|n| Value::Float(n as f64)),
            (Kind::Float, DeValue::Float(f)) => f.as_str().parse().ok().map(Value::Float),
            (Kind::Int, DeValue::Integer(i)) => i64::from_str_radix(i.as_str(), i.radix())
                .ok()
                .map(Value::Int),
            (Kind::Str, DeValue::String(s)) => Some(Value::Str(s.to_string())),
            (Kind::Bool, DeValue::Boolean(b)) => Some(Value::Bool(*b)),
            _ => None,
        };
        let Some(value) = value else {
            let want = match def.kind {
                Kind::Float => "a number",
                Kind::Int => "an integer",
                Kind::Str => "a string",
                Kind::Bool => "a boolean",
            };
            self.err(
                v.span(),
                key,
                format!(
                    "expected {want}, got {}; allowed: {}",
                    raw.type_str(),
                    def.allowed
                ),
            );
            return None;
        };
        self.check_range(def, key, v.span(), value)
    }

    fn check_range(
        &mut self,
        def: &ParamDef,
        key: &str,
        span: Range<usize>,
        value: Value,
    ) -> Option<Value> {
        if def.allowed.contains(&value) {
            Some(value)
        } else {
            let what = if matches!(def.allowed, Allowed::Choice(_)) {
                "unknown value"
            } else {
                "out of range"
            };
            self.err(span, key, format!("{what}; allowed: {}", def.allowed));
            None
        }
    }

    /// A value list: explicit array, `{ linspace = [a, b, n] }` or `{ logspace = [a, b, n] }`
    /// (geometric spacing from a to b).
    pub(super) fn values(&mut self, def: &ParamDef, key: &str, v: &Val<'_>) -> Option<Vec<Value>> {
        match v.get_ref() {
            DeValue::Array(items) => {
                if items.is_empty() {
                    self.err(v.span(), key, "empty list");
                    return None;
                }
                let vals: Vec<Option<Value>> =
                    items.iter().map(|it| self.scalar(def, key, it)).collect();
                vals.into_iter().collect()
            }
            DeValue::Table(t) if t.len() == 1 => {
                let (k, args) = t.iter().next()?;
                let kind = k.get_ref().as_ref();
                if kind != "linspace" && kind != "logspace" {
                    self.err(
                        k.span(),
                        key,
                        format!("unknown range {kind:?}; use linspace or logspace"),
                    );
                    return None;
                }
                self.range(def, key, kind == "logspace", args)
            }
            _ => {
                self.err(
                    v.span(),
                    key,
                    "expected a list of values, { linspace = [start, stop, n] } or \
                     { logspace = [start, stop, n] }",
                );
                None
            }
        }
    }

    fn range(
        &mut self,
        def: &ParamDef,
        key: &str,
        log: bool,
        args: &Val<'_>,
    ) -> Option<Vec<Value>> {
        let span = args.span();
        let nums: Option<Vec<f64>> = args.get_ref().as_array().and_then(|a| {
            (a.len() == 3)
                .then(|| {
                    a.iter()
                        .map(|x| match x.get_ref() {
                            DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
                                .ok()
                                .map(|n| n as f64),
                            DeValue::Float(f) => f.as_str().parse().ok(),
                            _ => None,
                        })
                        .collect()
                })
                .flatten()
        });
        let form = if log { "logspace" } else { "linspace" };
        let Some([a, b, n]) = nums.as_deref().map(|s| [s[0], s[1], s[2]]) else {
            self.err(span, key, format!("{form} takes [start, stop, n] numbers"));
            return None;
        };
        if !(n >= 1.0 && n.fract() == 0.0 && n <= 1e7 && a.is_finite() && b.is_finite()) {
            self.err(
                span,
                key,
                format!("{form}: n must be an integer in [1, 1e7], start and stop finite"),
            );
            return None;
        }
        if matches!(def.kind, Kind::Str | Kind::Bool) {
            self.err(span, key, format!("{form} needs a numeric parameter"));
            return None;
        }
        if log && (a <= 0.0 || b <= 0.0) {
            self.err(span, key, "logspace: start and stop must be > 0");
            return None;
        }
        let n = n as usize;
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let t = if n == 1 {
                0.0
            } else {
                i as f64 / (n - 1) as f64
            };
            let x = if i + 1 == n && n > 1 {
                b
            } else if log {
                (a.ln() + t * (b.ln() - a.ln())).exp()
            } else {
                a + t * (b - a)
            };
            // 12 significant digits: 0.05 + 0.05 gives 0.1, not 0.09999999999999999.
            let x: f64 = format!("{x:.11e}").parse().unwrap_or(x);
            let value = if def.kind == Kind::Int {
                if (x - x.round()).abs() > 1e-9 * x.abs().max(1.0) {
                    self.err(
                        span.clone(),
                        key,
                        format!(
                            "{form} gives {x}, not an integer ({} is an integer parameter)",
                            def.name
                        ),
                    );
                    return None;
                }
                Value::Int(x.round() as i64)
            } else {
                Value::Float(x)
            };
            out.push(self.check_range(def, key, span.clone(), value)?);
        }
        Some(out)
    }

    pub(super) fn axis(&mut self, def: &ParamDef, key: &str, v: &Val<'_>) -> Option<Vec<Value>> {
        let vals = self.values(def, key, v)?;
        for (i, x) in vals.iter().enumerate() {
            if vals[..i].iter().any(|y| y.matches(x)) {
                self.err(v.span(), key, format!("value {x} listed twice"));
                return None;
            }
        }
        Some(vals)
    }

    pub(super) fn zips(
        &mut self,
        v: &Val<'_>,
        owner: &mut HashMap<usize, String>,
        dims: &mut Vec<BTreeMap<String, Vec<Value>>>,
    ) {
        let Some(groups) = v.get_ref().as_array() else {
            self.err(v.span(), "zip", "expected [[zip]] tables");
            return;
        };
        for (gi, group) in groups.iter().enumerate() {
            let gkey = format!("zip[{gi}]");
            let mut dim: BTreeMap<String, Vec<Value>> = BTreeMap::new();
            let mut first_len: Option<(String, usize)> = None;
            for (k, v) in self.table_entries(group, &gkey) {
                let key = format!("{gkey}.{}", k.get_ref());
                let Some(def) = self.param(&k, v, &key, owner) else {
                    continue;
                };
                let Some(vals) = self.values(def, &key, v) else {
                    continue;
                };
                match &first_len {
                    Some((other, n)) if *n != vals.len() => {
                        let msg = format!(
                            "has {} values but {other} has {n}; zipped parameters vary \
                             together and need equally long lists",
                            vals.len()
                        );
                        self.err(v.span(), &key, msg);
                        continue;
                    }
                    Some(_) => {}
                    None => first_len = Some((def.name.to_owned(), vals.len())),
                }
                dim.insert(def.name.to_owned(), vals);
            }
            if let Some((_, n)) = first_len {
                for i in 0..n {
                    let row: Vec<&Value> = dim.values().map(|vs| &vs[i]).collect();
                    if (0..i).any(|j| dim.values().zip(&row).all(|(vs, x)| vs[j].matches(x))) {
                        self.err(
                            group.span(),
                            &gkey,
                            format!("row {i} repeats an earlier row"),
                        );
                        break;
                    }
                }
            }
            if !dim.is_empty() {
                dims.push(dim);
            }
        }
    }
}

impl Parser<'_> {
    /// Reports an unknown parameter name, with the nearest registered one as a hint.
    pub(super) fn unknown_parameter(&mut self, k: &Spanned<String>, v: &Val<'_>, key: &str) {
        let hint = closest(k.get_ref())
            .map(|c| format!(" (did you mean {c}?)"))
            .unwrap_or_default();
        self.err_kv(
            k.span(),
            v.span(),
            key,
            format!(
                "unknown parameter{hint}; parameters: {}",
                bbi_results::param_names().join(", ")
            ),
        );
    }
}

/// The registered parameter closest to a misspelt name (edit distance ≤ 3).
fn closest(name: &str) -> Option<&'static str> {
    fn distance(a: &str, b: &str) -> usize {
        let b: Vec<char> = b.chars().collect();
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut prev = row[0];
            row[0] = i + 1;
            for (j, cb) in b.iter().enumerate() {
                let cur = row[j + 1];
                row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
                prev = cur;
            }
        }
        row[b.len()]
    }
    PARAMS
        .iter()
        .map(|p| (distance(name, p.name), p.name))
        .filter(|(d, _)| *d <= 3)
        .min()
        .map(|(_, n)| n)
}
