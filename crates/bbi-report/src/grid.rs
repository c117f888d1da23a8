//! The grid of a sweep as the report sees it: each parameter's distinct values, the zip
//! groups, and the reference values at which a figure holds what it does not vary.

use bbi_results::Spec;
use polars::prelude::*;

use crate::columns as c;
use crate::dataset::{Dataset, TableKind, f64_column, near, str_column};
use crate::error::Result;
use crate::format::sig;

/// A parameter value of the grid.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum GridValue {
    Num(f64),
    Text(String),
}

impl std::fmt::Display for GridValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Num(x) => f.write_str(&sig(*x, 6)),
            Self::Text(s) => f.write_str(s),
        }
    }
}

/// One parameter column of `points.parquet` with its distinct values (sorted).
#[derive(Debug, Clone)]
pub(crate) struct GridParam {
    pub name: String,
    pub values: Vec<GridValue>,
    /// The value figures use when they do not vary this parameter.
    pub reference: GridValue,
}

impl GridParam {
    /// The numeric values (text values skipped).
    pub fn numbers(&self) -> Vec<f64> {
        numbers(&self.values)
    }
}

/// A `[[zip]]` group of the spec: parameters swept together, one dimension of the grid.
#[derive(Debug, Clone)]
pub(crate) struct Zip {
    /// Member parameters, in table order.
    pub names: Vec<String>,
    /// The distinct tuples of the group (one value per member), sorted.
    pub tuples: Vec<Vec<GridValue>>,
    /// Index of the tuple figures use when they do not vary the group.
    pub reference: usize,
}

impl Zip {
    /// `(kernel_model, beam_frequency_scaling)`.
    pub fn label(&self) -> String {
        format!("({})", self.names.join(", "))
    }

    /// `(approximate, false)`.
    pub fn tuple_text(&self, i: usize) -> String {
        let values: Vec<String> = self.tuples[i].iter().map(ToString::to_string).collect();
        format!("({})", values.join(", "))
    }

    /// Every tuple: `(15, approximate), (20, refined)`.
    pub fn tuples_text(&self) -> String {
        (0..self.tuples.len())
            .map(|i| self.tuple_text(i))
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn member(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}

/// One dimension of the grid: a swept parameter or a zip group.
pub(crate) enum Dim<'g> {
    Axis(&'g GridParam),
    Zip(&'g Zip),
}

/// The values a slice holds: parameter names with one value each (several for a zip tuple).
type Held = Vec<(Vec<String>, Vec<GridValue>)>;

/// A parameter held at a given value (for a zip member: at the tuple holding it).
pub(crate) type Pin<'v> = Option<(&'v str, &'v GridValue)>;

/// The parameters of the points table and the zip groups among them.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    /// Parameters of the points table (swept or fixed), in table order.
    pub params: Vec<GridParam>,
    /// Zip groups among the swept parameters (from the spec's `dims`).
    pub zips: Vec<Zip>,
}

impl Grid {
    /// Reads the distinct values of the points table and the zip groups of the spec.
    pub fn read(ds: &Dataset) -> Result<Self> {
        Self::of(ds, &ds.points()?)
    }

    /// The grid of some of the points (e.g. those a stage ran on): what they sweep, with
    /// their own reference values.
    pub fn of(ds: &Dataset, points: &LazyFrame) -> Result<Self> {
        let mut params = read_params(ds, points)?;
        let zips = read_zips(ds, points, &mut params)?;
        Ok(Self { params, zips })
    }

    pub fn param(&self, name: &str) -> Option<&GridParam> {
        self.params.iter().find(|p| p.name == name)
    }

    /// Swept parameters (more than one value), in table order.
    pub fn axes(&self) -> impl Iterator<Item = &GridParam> {
        self.params.iter().filter(|p| p.values.len() > 1)
    }

    /// Parameters with a single value, in table order.
    pub fn fixed(&self) -> impl Iterator<Item = &GridParam> {
        self.params.iter().filter(|p| p.values.len() == 1)
    }

    fn zip_of(&self, name: &str) -> Option<&Zip> {
        self.zips.iter().find(|z| z.member(name).is_some())
    }

    /// The grid's dimensions in table order: a zip group where its first member stands.
    pub fn dims(&self) -> Vec<Dim<'_>> {
        let mut dims = Vec::new();
        for p in self.axes() {
            match self.zip_of(&p.name) {
                Some(z) if z.names[0] == p.name => dims.push(Dim::Zip(z)),
                Some(_) => {}
                None => dims.push(Dim::Axis(p)),
            }
        }
        dims
    }

    /// What a slice holds: every dimension with no member in `free` at its reference,
    /// except that `pin` holds its dimension at its value.
    fn held(&self, free: &[&str], pin: Pin) -> Held {
        let mut held = Vec::new();
        for dim in self.dims() {
            match dim {
                Dim::Axis(p) if free.contains(&p.name.as_str()) => {}
                Dim::Axis(p) => {
                    let value = match pin {
                        Some((name, v)) if name == p.name => v.clone(),
                        _ => p.reference.clone(),
                    };
                    held.push((vec![p.name.clone()], vec![value]));
                }
                Dim::Zip(z) if z.names.iter().any(|n| free.contains(&n.as_str())) => {}
                Dim::Zip(z) => held.push(held_tuple(z, pin)),
            }
        }
        held
    }

    /// `points` restricted to the values [`Grid::held`] holds.
    pub fn slice(&self, mut points: LazyFrame, free: &[&str], pin: Pin) -> LazyFrame {
        for (names, values) in self.held(free, pin) {
            for (name, value) in names.iter().zip(&values) {
                points = points.filter(value_filter(name, value));
            }
        }
        points
    }

    /// "Other swept parameters at fwhm_deg = 15, (kernel_model, beam_frequency_scaling) =
    /// (approximate, false)." (empty when nothing else was swept).
    pub fn slice_text(&self, free: &[&str], pin: Pin) -> String {
        let fixed: Vec<String> = self
            .held(free, pin)
            .into_iter()
            .map(|(names, values)| {
                if names.len() == 1 {
                    format!("{} = {}", names[0], values[0])
                } else {
                    let values: Vec<String> = values.iter().map(ToString::to_string).collect();
                    format!("({}) = ({})", names.join(", "), values.join(", "))
                }
            })
            .collect();
        let coupled = self.coupled_text(free);
        let mut text = Vec::new();
        if !fixed.is_empty() {
            text.push(format!("Other swept parameters at {}.", fixed.join(", ")));
        }
        if !coupled.is_empty() {
            text.push(format!("{}.", coupled.join("; ")));
        }
        text.join(" ")
    }

    /// A zip member that is not free still varies, together with the free one: says so.
    fn coupled_text(&self, free: &[&str]) -> Vec<String> {
        self.zips
            .iter()
            .filter_map(|z| {
                let (varied, along): (Vec<&String>, Vec<&String>) =
                    z.names.iter().partition(|n| free.contains(&n.as_str()));
                (!varied.is_empty() && !along.is_empty()).then(|| {
                    format!(
                        "{} varies with {} ({} zipped: {})",
                        join(&along),
                        join(&varied),
                        z.label(),
                        z.tuples_text()
                    )
                })
            })
            .collect()
    }
}

/// The tuple a held zip group takes: the reference one, or the one holding `pin`'s value
/// (the pinned member alone when no tuple holds it).
fn held_tuple(z: &Zip, pin: Pin) -> (Vec<String>, Vec<GridValue>) {
    match pin.and_then(|(name, v)| Some((z.member(name)?, v))) {
        Some((k, v)) => match z.tuples.iter().find(|t| t[k] == *v) {
            Some(t) => (z.names.clone(), t.clone()),
            None => (vec![z.names[k].clone()], vec![v.clone()]),
        },
        None => (z.names.clone(), z.tuples[z.reference].clone()),
    }
}

fn join(names: &[&String]) -> String {
    names
        .iter()
        .map(|n| n.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Rows whose parameter `name` has `value`.
fn value_filter(name: &str, value: &GridValue) -> Expr {
    match value {
        GridValue::Num(x) => near(name, *x),
        GridValue::Text(s) => col(name).cast(DataType::String).eq(lit(s.clone())),
    }
}

/// The numbers among `values`.
fn numbers(values: &[GridValue]) -> Vec<f64> {
    values
        .iter()
        .filter_map(|v| match v {
            GridValue::Num(x) => Some(*x),
            GridValue::Text(_) => None,
        })
        .collect()
}

/// The value of `values` nearest to `target`.
pub(crate) fn nearest(values: &[f64], target: f64) -> Option<f64> {
    values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .min_by(|a, b| (a - target).abs().total_cmp(&(b - target).abs()))
}

/// A parameter column of a points query as grid values (numbers or text).
fn grid_values(ds: &Dataset, df: &DataFrame, name: &str, numeric: bool) -> Result<Vec<GridValue>> {
    let err = |e| ds.table_error(TableKind::Points, e);
    Ok(if numeric {
        f64_column(df, name)
            .map_err(err)?
            .into_iter()
            .map(GridValue::Num)
            .collect()
    } else {
        str_column(df, name)
            .map_err(err)?
            .into_iter()
            .map(GridValue::Text)
            .collect()
    })
}

/// The distinct values of every parameter column of `points`.
fn read_params(ds: &Dataset, points: &LazyFrame) -> Result<Vec<GridParam>> {
    let schema = points
        .clone()
        .collect_schema()
        .map_err(|e| ds.table_error(TableKind::Points, e))?;
    let mut grid = Vec::new();
    for (name, dtype) in schema.iter() {
        if !c::is_parameter(name) {
            continue;
        }
        let df = ds.collect(
            TableKind::Points,
            points
                .clone()
                .group_by([col(name.as_str())])
                .agg([len()])
                .sort([name.as_str()], SortMultipleOptions::default()),
        )?;
        let values = grid_values(ds, &df, name, dtype.is_primitive_numeric())?;
        let reference = reference_value(name, &values);
        grid.push(GridParam {
            name: name.to_string(),
            values,
            reference,
        });
    }
    Ok(grid)
}

/// Names of the zip groups of the normalized spec (dimensions of several parameters).
fn spec_zip_names(spec: &Spec) -> Vec<Vec<String>> {
    spec.dims
        .iter()
        .filter(|dim| dim.len() > 1)
        .map(|dim| dim.keys().cloned().collect())
        .collect()
}

/// The zip groups among the swept parameters, with their tuples read from `points`; sets
/// each member's reference to its group's reference tuple.
fn read_zips(ds: &Dataset, points: &LazyFrame, grid: &mut [GridParam]) -> Result<Vec<Zip>> {
    let Some(spec) = &ds.spec else {
        return Ok(Vec::new());
    };
    let mut zips = Vec::new();
    for members in spec_zip_names(spec) {
        // Table order; members that the grid does not sweep are not part of the dimension.
        let names: Vec<String> = grid
            .iter()
            .filter(|p| p.values.len() > 1 && members.contains(&p.name))
            .map(|p| p.name.clone())
            .collect();
        if names.len() < 2 {
            continue;
        }
        let tuples = zip_tuples(ds, points, grid, &names)?;
        if tuples.is_empty() {
            continue;
        }
        let reference = reference_tuple(grid, &names, &tuples);
        for (k, name) in names.iter().enumerate() {
            if let Some(p) = grid.iter_mut().find(|p| p.name == *name) {
                p.reference = tuples[reference][k].clone();
            }
        }
        zips.push(Zip {
            names,
            tuples,
            reference,
        });
    }
    Ok(zips)
}

/// The distinct tuples of the parameters `names` in `points`, sorted.
fn zip_tuples(
    ds: &Dataset,
    points: &LazyFrame,
    grid: &[GridParam],
    names: &[String],
) -> Result<Vec<Vec<GridValue>>> {
    let keys: Vec<Expr> = names.iter().map(|n| col(n.as_str())).collect();
    let df = ds.collect(
        TableKind::Points,
        points
            .clone()
            .group_by(keys)
            .agg([len()])
            .sort(names.to_vec(), SortMultipleOptions::default()),
    )?;
    let mut columns = Vec::new();
    for name in names {
        let numeric = grid
            .iter()
            .find(|p| p.name == *name)
            .is_some_and(|p| matches!(p.values[0], GridValue::Num(_)));
        columns.push(grid_values(ds, &df, name, numeric)?);
    }
    Ok((0..df.height())
        .map(|i| columns.iter().map(|col| col[i].clone()).collect())
        .collect())
}

/// The tuple holding most of the members' own references (registry defaults), the
/// first on a tie.
fn reference_tuple(grid: &[GridParam], names: &[String], tuples: &[Vec<GridValue>]) -> usize {
    let defaults: Vec<GridValue> = names
        .iter()
        .map(|n| {
            let p = grid.iter().find(|p| p.name == *n).expect("a grid member");
            p.reference.clone()
        })
        .collect();
    let score = |t: &Vec<GridValue>| t.iter().zip(&defaults).filter(|(a, b)| a == b).count();
    (0..tuples.len())
        .rev()
        .max_by_key(|&i| score(&tuples[i]))
        .unwrap_or(0)
}

/// The registry default when swept, else (numbers) the value nearest to it, else the first.
fn reference_value(name: &str, values: &[GridValue]) -> GridValue {
    if let Some(d) = c::default_number(name)
        && let Some(x) = nearest(&numbers(values), d)
    {
        return GridValue::Num(x);
    }
    if let Some(d) = c::default_text(name) {
        let d = GridValue::Text(d);
        if values.contains(&d) {
            return d;
        }
    }
    values[0].clone()
}
