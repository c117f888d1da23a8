//! Sweep specification files: TOML with spans → a validated, normalized [`Spec`], every
//! problem reported with its file, line, column, key and value.

use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::path::Path;

use bbi_results::{
    Allowed, DEFAULT_KERNEL_POINTS, DEFAULT_ROW_GROUP_POINTS, DefaultValue, Filter, KernelSpec,
    Kind, Location, MAX_POINTS, PARAMS, ParamDef, Spec, SpecError, SpecErrors, Stage, Value,
    param_index,
};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

use crate::error::SweepError;

/// Reads and validates a spec file.
pub fn load_spec(path: &Path) -> Result<Spec, SweepError> {
    let text = std::fs::read_to_string(path).map_err(|e| SweepError::io(path, e))?;
    Ok(parse_spec(&text, &path.display().to_string())?)
}

/// Parses and validates spec text; `file` names it in errors.
pub fn parse_spec(text: &str, file: &str) -> Result<Spec, SpecErrors> {
    let mut p = Parser {
        src: text,
        file,
        errors: Vec::new(),
        locations: HashMap::new(),
        mc_is_array: false,
    };
    let spec = p.document();
    match spec {
        Some(spec) if p.errors.is_empty() => Ok(spec),
        _ => Err(SpecErrors(p.errors)),
    }
}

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

const ELL_DEF: ParamDef = ParamDef {
    name: "ell",
    kind: Kind::Float,
    default: DefaultValue::F(100.0),
    allowed: Allowed::Float {
        lo: 0.0,
        hi: 100_000.0,
        open_lo: true,
        open_hi: false,
    },
    unit: "",
    stage: Stage::Analytic,
    doc: "multipole",
};

struct Parser<'a> {
    src: &'a str,
    file: &'a str,
    errors: Vec<SpecError>,
    locations: HashMap<String, Location>,
    mc_is_array: bool,
}

type Val<'i> = Spanned<DeValue<'i>>;

const TOP_KEYS: &[&str] = &[
    "name",
    "description",
    "seed",
    "stages",
    "ell",
    "row_group_points",
    "kernels",
    "mc",
    "fixed",
    "axes",
    "zip",
];

impl Parser<'_> {
    fn location(&self, span: Range<usize>, key: &str) -> Location {
        let start = span.start.min(self.src.len());
        let before = &self.src[..start];
        let line = before.matches('\n').count() + 1;
        let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
        let mut value: String = self
            .src
            .get(span)
            .unwrap_or("")
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        if value.chars().count() > 60 {
            value = value.chars().take(57).collect::<String>() + "...";
        }
        Location {
            file: self.file.to_owned(),
            line,
            column,
            key: key.to_owned(),
            value,
        }
    }

    fn err(&mut self, span: Range<usize>, key: &str, message: impl Into<String>) {
        let e = self.location(span, key).error(message);
        self.errors.push(e);
    }

    /// An error located at a key, showing its value.
    fn err_kv(&mut self, k: Range<usize>, v: Range<usize>, key: &str, message: impl Into<String>) {
        let mut loc = self.location(k, key);
        loc.value = self.location(v, key).value;
        self.errors.push(loc.error(message));
    }

    fn document(&mut self) -> Option<Spec> {
        let root = match DeTable::parse(self.src) {
            Ok(t) => t,
            Err(e) => {
                let span = e.span().unwrap_or(0..0);
                let msg = format!("invalid TOML: {}", e.message().trim());
                self.err(span, "", msg);
                return None;
            }
        };
        let root_span = root.span();
        let root = root.into_inner();
        for (k, v) in &root {
            if !TOP_KEYS.contains(&k.get_ref().as_ref()) {
                self.err_kv(
                    k.span(),
                    v.span(),
                    k.get_ref(),
                    format!("unknown key; allowed: {}", TOP_KEYS.join(", ")),
                );
            }
        }
        let name = if let Some(v) = root.get("name") {
            self.string(v, "name")
        } else {
            self.err(
                root_span.start..root_span.start,
                "name",
                "missing (required)",
            );
            None
        };
        if let Some(n) = &name
            && (n.is_empty()
                || !n
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
                || n.starts_with('.'))
        {
            let span = root.get("name").map_or(0..0, Spanned::span);
            self.err(
                span,
                "name",
                "must be a non-empty folder name of letters, digits, '-', '_' or '.'",
            );
        }
        let description = root
            .get("description")
            .and_then(|v| self.string(v, "description"))
            .unwrap_or_default();
        let seed = root
            .get("seed")
            .map_or(Some(0), |v| self.seed(v))
            .unwrap_or(0);
        let stages = self.stages(root.get("stages"));
        let ell = if let Some(v) = root.get("ell") {
            self.values(&ELL_DEF, "ell", v).map(|vs| floats(&vs))
        } else {
            if stages.iter().any(|s| s == "analytic") {
                self.err(
                    root_span.start..root_span.start,
                    "ell",
                    "missing (required)",
                );
            }
            Some(Vec::new())
        };
        let row_group_points =
            root.get("row_group_points")
                .map_or(Some(DEFAULT_ROW_GROUP_POINTS), |v| {
                    self.int_in(v, "row_group_points", 1, 1_000_000)
                        .map(|i| i as usize)
                });
        let kernels = root.get("kernels").and_then(|v| self.kernels(v, &stages));
        let mc_where = match root.get("mc") {
            Some(v) => {
                if !stages.iter().any(|s| s == "mc") {
                    self.err(v.span(), "mc", "given, but \"mc\" is not in stages");
                }
                self.mc_table(v)
            }
            None => Vec::new(),
        };
        let mut owner: HashMap<usize, String> = HashMap::new();
        let mut fixed = BTreeMap::new();
        if let Some(v) = root.get("fixed") {
            for (k, v) in self.table_entries(v, "fixed") {
                let key = format!("fixed.{}", k.get_ref());
                let Some(def) = self.param(&k, v, &key, &mut owner) else {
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
        }
        // Sized before any value is built: a huge grid is refused at once.
        let declared = declared_dims(root.get("axes"), root.get("zip"));
        let total = declared
            .iter()
            .fold(1u128, |p, (_, n)| p.saturating_mul(u128::from(*n)));
        if total > u128::from(MAX_POINTS) {
            let sizes: Vec<String> = declared.iter().map(|(k, n)| format!("{k}: {n}")).collect();
            let largest = declared.iter().max_by_key(|(_, n)| *n).map_or("", |d| &d.0);
            self.err(
                root_span.start..root_span.start,
                "axes",
                format!(
                    "the grid has {total} points ({}), more than the limit of {MAX_POINTS} \
                     points per spec; shards do not lift it (every shard belongs to the same \
                     grid): split the sweep into several specs, e.g. over sub-ranges of {largest}",
                    sizes.join(" × ")
                ),
            );
            return None;
        }
        let mut dims: Vec<BTreeMap<String, Vec<Value>>> = Vec::new();
        if let Some(v) = root.get("axes") {
            for (k, v) in self.table_entries(v, "axes") {
                let key = format!("axes.{}", k.get_ref());
                let Some(def) = self.param(&k, v, &key, &mut owner) else {
                    continue;
                };
                if let Some(vs) = self.axis(def, &key, v) {
                    dims.push(BTreeMap::from([(def.name.to_owned(), vs)]));
                }
            }
        }
        if let Some(v) = root.get("zip") {
            self.zips(v, &mut owner, &mut dims);
        }
        dims.sort_by_key(|d| d.keys().filter_map(|k| param_index(k)).min());
        for (i, def) in PARAMS.iter().enumerate() {
            if !owner.contains_key(&i) || fixed.contains_key(def.name) {
                fixed
                    .entry(def.name.to_owned())
                    .or_insert_with(|| def.default.value());
            }
        }
        let spec = Spec {
            name: name?,
            description,
            seed,
            stages,
            ell: ell?,
            row_group_points: row_group_points?,
            kernels,
            mc_where,
            fixed,
            dims,
            locations: std::mem::take(&mut self.locations),
        };
        self.check_filter_hits(&spec);
        Some(spec)
    }

    /// A `where` filter that matches no value of the grid is almost surely a typo.
    fn check_filter_hits(&mut self, spec: &Spec) {
        let mc_prefixes: Vec<String> = (0..spec.mc_where.len())
            .map(|i| {
                if self.mc_is_array {
                    format!("mc[{i}].where")
                } else {
                    "mc.where".to_owned()
                }
            })
            .collect();
        let filters = spec
            .kernels
            .iter()
            .map(|k| ("kernels.where", &k.filter))
            .chain(mc_prefixes.iter().map(String::as_str).zip(&spec.mc_where));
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

    fn string(&mut self, v: &Val<'_>, key: &str) -> Option<String> {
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

    fn seed(&mut self, v: &Val<'_>) -> Option<u64> {
        let parsed = v
            .get_ref()
            .as_integer()
            .and_then(|i| u64::from_str_radix(i.as_str(), i.radix()).ok());
        if parsed.is_none() {
            self.err(v.span(), "seed", "expected an integer in [0, 2^64)");
        }
        parsed
    }

    fn int_in(&mut self, v: &Val<'_>, key: &str, lo: i64, hi: i64) -> Option<i64> {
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

    fn stages(&mut self, v: Option<&Val<'_>>) -> Vec<String> {
        const ALLOWED: [&str; 2] = ["analytic", "mc"];
        let Some(v) = v else {
            return vec!["analytic".to_owned()];
        };
        let mut seen = [false; 2];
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
                            "unknown stage; allowed: \"analytic\", \"mc\"",
                        ),
                    }
                }
            }
            _ => self.err(
                v.span(),
                "stages",
                "expected a non-empty list of \"analytic\", \"mc\"",
            ),
        }
        ALLOWED
            .iter()
            .zip(seen)
            .filter(|(_, s)| *s)
            .map(|(a, _)| (*a).to_owned())
            .collect()
    }

    fn table_entries<'v, 'i>(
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
    fn param(
        &mut self,
        k: &Spanned<String>,
        v: &Val<'_>,
        key: &str,
        owner: &mut HashMap<usize, String>,
    ) -> Option<&'static ParamDef> {
        let name = k.get_ref();
        let Some(i) = param_index(name) else {
            let hint = closest(name)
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

    fn scalar(&mut self, def: &ParamDef, key: &str, v: &Val<'_>) -> Option<Value> {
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
    fn values(&mut self, def: &ParamDef, key: &str, v: &Val<'_>) -> Option<Vec<Value>> {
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

    fn axis(&mut self, def: &ParamDef, key: &str, v: &Val<'_>) -> Option<Vec<Value>> {
        let vals = self.values(def, key, v)?;
        for (i, x) in vals.iter().enumerate() {
            if vals[..i].iter().any(|y| y.matches(x)) {
                self.err(v.span(), key, format!("value {x} listed twice"));
                return None;
            }
        }
        Some(vals)
    }

    fn zips(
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

    fn filter(&mut self, v: &Val<'_>, prefix: &str) -> Filter {
        let mut out = Filter::new();
        for (k, v) in self.table_entries(v, prefix) {
            let key = format!("{prefix}.{}", k.get_ref());
            let Some(i) = param_index(k.get_ref()) else {
                self.err_kv(
                    k.span(),
                    v.span(),
                    &key,
                    format!(
                        "unknown parameter; parameters: {}",
                        bbi_results::param_names().join(", ")
                    ),
                );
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

    /// `[mc]` (one filter) or `[[mc]]` tables (any of several filters).
    fn mc_table(&mut self, v: &Val<'_>) -> Vec<Filter> {
        let tables: Vec<(String, &Val<'_>)> = match v.get_ref().as_array() {
            Some(items) => {
                self.mc_is_array = true;
                items
                    .iter()
                    .enumerate()
                    .map(|(i, t)| (format!("mc[{i}]"), t))
                    .collect()
            }
            None => vec![("mc".to_owned(), v)],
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

    fn kernels(&mut self, v: &Val<'_>, stages: &[String]) -> Option<KernelSpec> {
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
}

fn floats(vals: &[Value]) -> Vec<f64> {
    vals.iter().filter_map(Value::as_f64).collect()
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
