//! Building the report context: one module per section, sharing the grid, the reference
//! slice and the figure registry kept by [`Builder`].

mod leakage;
mod mc;
mod provenance;
mod smearing;
mod summary;

use polars::prelude::*;

use crate::columns as c;
use crate::context::{Figure, ReportContext, Section, Settings, Table};
use crate::dataset::{Dataset, TableKind, f64_column, near, num, str_column};
use crate::error::{ReportError, Result};
use crate::format::sig;
use crate::options::ReportOptions;
use crate::plot::{Plot, render_svg};

/// A rendered figure: file name and SVG text.
#[derive(Debug, Clone)]
pub struct Svg {
    /// File name beside the report (`fig2-ksp.svg`).
    pub file: String,
    /// The SVG document.
    pub svg: String,
}

/// Builds the context and the figures of a dataset.
pub fn build(ds: &Dataset, opts: &ReportOptions) -> Result<(ReportContext, Vec<Svg>)> {
    let mut b = Builder::new(ds, opts)?;
    let sections = vec![
        summary::section(&mut b)?,
        smearing::smearing(&mut b)?,
        smearing::kernels(&mut b)?,
        smearing::subbands(&mut b)?,
        leakage::section(&mut b)?,
        mc::section(&mut b)?,
        provenance::section(&mut b)?,
    ];
    let sweep_name = b.sweep_name();
    let ctx = ReportContext {
        title: format!("Design review: {sweep_name}"),
        sweep_name,
        generated_at: opts.invocation.generated_at.clone(),
        settings: Settings {
            reference_ell: opts.reference_ell,
            reference_ell_used: b.ref_ell,
            leakage_threshold: opts.leakage_threshold,
            summary_line: format!(
                "reference ℓ = {} · leakage threshold {}",
                b.ref_ell
                    .map_or_else(|| sig(opts.reference_ell, 4), |l| sig(l, 4)),
                sig(opts.leakage_threshold, 3)
            ),
        },
        sections,
    };
    Ok((ctx, b.svgs))
}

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

pub(crate) struct Builder<'a> {
    pub ds: &'a Dataset,
    pub opts: &'a ReportOptions,
    /// Parameters of the points table (swept or fixed), in table order.
    pub grid: Vec<GridParam>,
    /// Zip groups among the swept parameters (from the spec's `dims`).
    pub zips: Vec<Zip>,
    /// The reference multipole on the ℓ grid (nearest to the requested one).
    pub ref_ell: Option<f64>,
    /// Distinct ℓ of the ell table.
    pub ells: Vec<f64>,
    svgs: Vec<Svg>,
}

impl<'a> Builder<'a> {
    fn new(ds: &'a Dataset, opts: &'a ReportOptions) -> Result<Self> {
        let mut grid = read_grid(ds)?;
        let zips = read_zips(ds, &mut grid)?;
        let ells = match ds.scan(TableKind::Ell)? {
            Some(lf) => {
                let df = ds.collect(
                    TableKind::Ell,
                    lf.group_by([num(c::ELL)])
                        .agg([len()])
                        .sort([c::ELL], SortMultipleOptions::default()),
                )?;
                f64_column(&df, c::ELL).map_err(|e| table_err(ds, TableKind::Ell, e))?
            }
            None => Vec::new(),
        };
        let ref_ell = nearest(&ells, opts.reference_ell);
        Ok(Self {
            ds,
            opts,
            grid,
            zips,
            ref_ell,
            ells,
            svgs: Vec::new(),
        })
    }

    /// Sweep name: the spec's `name`, else the results folder's name.
    pub fn sweep_name(&self) -> String {
        self.ds
            .meta(c::META_SPEC)
            .and_then(spec_name)
            .or_else(|| {
                self.ds
                    .roots
                    .first()
                    .and_then(|p| p.file_name())
                    .map(|n| n.to_string_lossy().into_owned())
            })
            .unwrap_or_else(|| "sweep".to_string())
    }

    pub fn param(&self, name: &str) -> Option<&GridParam> {
        self.grid.iter().find(|p| p.name == name)
    }

    /// Swept parameters (more than one value), in table order.
    pub fn axes(&self) -> impl Iterator<Item = &GridParam> {
        self.grid.iter().filter(|p| p.values.len() > 1)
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

    /// Completed points.
    pub fn ok_points(&self) -> Result<LazyFrame> {
        let points = self.ds.points()?;
        Ok(points.filter(col(c::STATUS).cast(DataType::String).eq(lit(c::STATUS_OK))))
    }

    /// What a slice holds: every dimension with no member in `free` at its reference,
    /// except that `pin` (a parameter and a value) holds its dimension at that value —
    /// for a zip group, at the tuple holding it.
    fn held(&self, free: &[&str], pin: Option<(&str, &GridValue)>) -> Held {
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
                Dim::Zip(z) => {
                    let pinned = pin.and_then(|(name, v)| Some((z.member(name)?, v)));
                    match pinned {
                        Some((k, v)) => match z.tuples.iter().find(|t| t[k] == *v) {
                            Some(t) => held.push((z.names.clone(), t.clone())),
                            None => held.push((vec![z.names[k].clone()], vec![v.clone()])),
                        },
                        None => held.push((z.names.clone(), z.tuples[z.reference].clone())),
                    }
                }
            }
        }
        held
    }

    /// Completed points, restricted to the reference value of every swept dimension
    /// except those with a member in `free`.
    pub fn points_slice(&self, free: &[&str]) -> Result<LazyFrame> {
        self.points_at(free, None)
    }

    /// [`Builder::points_slice`] with `pin`'s dimension held at `pin`'s value (a zip group
    /// at the tuple holding it).
    pub fn points_at(&self, free: &[&str], pin: Option<(&str, &GridValue)>) -> Result<LazyFrame> {
        let mut points = self.ok_points()?;
        for (names, values) in self.held(free, pin) {
            for (name, value) in names.iter().zip(&values) {
                points = points.filter(value_filter(name, value));
            }
        }
        Ok(points)
    }

    /// "Other swept parameters at fwhm_deg = 15, (kernel_model, beam_frequency_scaling) =
    /// (approximate, false)." (empty when nothing else was swept).
    pub fn slice_text(&self, free: &[&str]) -> String {
        self.slice_text_at(free, None)
    }

    /// [`Builder::slice_text`] of [`Builder::points_at`].
    pub fn slice_text_at(&self, free: &[&str], pin: Option<(&str, &GridValue)>) -> String {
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
        // A zip member that is not free still varies, together with the free one.
        let coupled: Vec<String> = self
            .zips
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
                        (0..z.tuples.len())
                            .map(|i| z.tuple_text(i))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                })
            })
            .collect();
        let mut text = Vec::new();
        if !fixed.is_empty() {
            text.push(format!("Other swept parameters at {}.", fixed.join(", ")));
        }
        if !coupled.is_empty() {
            text.push(format!("{}.", coupled.join("; ")));
        }
        text.join(" ")
    }

    /// A table joined with the sliced points on `point_id`; `None` when the table was
    /// not written.
    pub fn joined(
        &self,
        table: TableKind,
        free: &[&str],
        keep: &[&str],
    ) -> Result<Option<LazyFrame>> {
        self.joined_with(table, self.points_slice(free)?, keep)
    }

    /// A table joined with `points` on `point_id`, adding the points' `keep` columns that
    /// the table does not already have.
    pub fn joined_with(
        &self,
        table: TableKind,
        points: LazyFrame,
        keep: &[&str],
    ) -> Result<Option<LazyFrame>> {
        let Some(lf) = self.ds.scan(table)? else {
            return Ok(None);
        };
        let own = self.ds.columns(table)?;
        let mut cols = vec![col(c::POINT_ID)];
        cols.extend(
            keep.iter()
                .filter(|k| !own.iter().any(|o| o == *k))
                .map(|k| col(*k)),
        );
        Ok(Some(lf.inner_join(
            points.select(cols),
            col(c::POINT_ID),
            col(c::POINT_ID),
        )))
    }

    /// Collects a query and maps polars errors to the table's files.
    pub fn collect(&self, table: TableKind, query: LazyFrame) -> Result<DataFrame> {
        self.ds.collect(table, query)
    }

    pub fn f64s(&self, table: TableKind, df: &DataFrame, name: &str) -> Result<Vec<f64>> {
        f64_column(df, name).map_err(|e| table_err(self.ds, table, e))
    }

    pub fn strs(&self, table: TableKind, df: &DataFrame, name: &str) -> Result<Vec<String>> {
        str_column(df, name).map_err(|e| table_err(self.ds, table, e))
    }

    /// Renders a figure, registers its SVG and appends it (with its table) to `section`.
    pub fn add_figure(
        &mut self,
        section: &mut Section,
        slug: &str,
        plot: &Plot,
        caption: String,
    ) -> Result<()> {
        self.add_figure_with(section, slug, plot, caption, Vec::new())
    }

    /// [`Builder::add_figure`] with small tables shown under the figure.
    pub fn add_figure_with(
        &mut self,
        section: &mut Section,
        slug: &str,
        plot: &Plot,
        caption: String,
        tables: Vec<Table>,
    ) -> Result<()> {
        let id = format!("fig{}-{}", section.number, slug);
        let file = format!("{id}.svg");
        let svg = render_svg(&id, plot)?;
        self.svgs.push(Svg {
            file: file.clone(),
            svg,
        });
        section.figures.push(Figure {
            id,
            file,
            title: plot.title.clone(),
            caption,
            table: wide_table(plot),
            tables,
        });
        Ok(())
    }
}

fn table_err(ds: &Dataset, table: TableKind, source: PolarsError) -> ReportError {
    ReportError::Table {
        table: ds
            .files(table)
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        source,
    }
}

/// The value of `values` nearest to `target`.
pub(crate) fn nearest(values: &[f64], target: f64) -> Option<f64> {
    values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .min_by(|a, b| (a - target).abs().total_cmp(&(b - target).abs()))
}

/// `name = "..."` of the normalized spec (JSON or TOML text).
fn spec_name(spec: &str) -> Option<String> {
    if let Ok(serde_json::Value::Object(map)) = serde_json::from_str::<serde_json::Value>(spec) {
        return map.get("name").and_then(|v| v.as_str()).map(str::to_string);
    }
    spec.lines().find_map(|line| {
        let (key, value) = line.split_once('=')?;
        (key.trim() == "name").then(|| value.trim().trim_matches('"').to_string())
    })
}

/// A parameter column of a points query as grid values (numbers or text).
fn grid_values(ds: &Dataset, df: &DataFrame, name: &str, numeric: bool) -> Result<Vec<GridValue>> {
    let err = |e| table_err(ds, TableKind::Points, e);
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

/// The distinct values of every parameter column of the points table.
fn read_grid(ds: &Dataset) -> Result<Vec<GridParam>> {
    let points = ds.points()?;
    let schema = points
        .clone()
        .collect_schema()
        .map_err(|e| table_err(ds, TableKind::Points, e))?;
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

/// Names of the zip groups of the normalized spec (`dims` entries with several
/// parameters); empty when the spec is not recorded or has no `dims`.
fn spec_zip_names(spec: &str) -> Vec<Vec<String>> {
    let Ok(value) = serde_json::from_str::<serde_json::Value>(spec) else {
        return Vec::new();
    };
    value
        .get("dims")
        .and_then(|d| d.as_array())
        .into_iter()
        .flatten()
        .filter_map(|dim| dim.as_object())
        .filter(|dim| dim.len() > 1)
        .map(|dim| dim.keys().cloned().collect())
        .collect()
}

/// The zip groups among the swept parameters, with their tuples read from the points
/// table; sets each member's reference to the group's reference tuple (the one holding
/// most registry defaults, the first on a tie).
fn read_zips(ds: &Dataset, grid: &mut [GridParam]) -> Result<Vec<Zip>> {
    let Some(spec) = ds.meta(c::META_SPEC) else {
        return Ok(Vec::new());
    };
    let points = ds.points()?;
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
        let keys: Vec<Expr> = names.iter().map(|n| col(n.as_str())).collect();
        let df = ds.collect(
            TableKind::Points,
            points
                .clone()
                .group_by(keys)
                .agg([len()])
                .sort(names.clone(), SortMultipleOptions::default()),
        )?;
        let mut columns = Vec::new();
        for name in &names {
            let numeric = grid
                .iter()
                .find(|p| p.name == *name)
                .is_some_and(|p| matches!(p.values[0], GridValue::Num(_)));
            columns.push(grid_values(ds, &df, name, numeric)?);
        }
        let tuples: Vec<Vec<GridValue>> = (0..df.height())
            .map(|i| columns.iter().map(|col| col[i].clone()).collect())
            .collect();
        if tuples.is_empty() {
            continue;
        }
        let defaults: Vec<GridValue> = names
            .iter()
            .map(|n| {
                let p = grid.iter().find(|p| p.name == *n).expect("a grid member");
                p.reference.clone()
            })
            .collect();
        let score = |t: &Vec<GridValue>| t.iter().zip(&defaults).filter(|(a, b)| a == b).count();
        let reference = (0..tuples.len())
            .rev()
            .max_by_key(|&i| score(&tuples[i]))
            .unwrap_or(0);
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

/// The registry default when swept, else (numbers) the value nearest to it, else the first.
fn reference_value(name: &str, values: &[GridValue]) -> GridValue {
    if let Some(d) = c::default_number(name) {
        let nums: Vec<f64> = values
            .iter()
            .filter_map(|v| match v {
                GridValue::Num(x) => Some(*x),
                GridValue::Text(_) => None,
            })
            .collect();
        if let Some(x) = nearest(&nums, d) {
            return GridValue::Num(x);
        }
    }
    if let Some(d) = c::default_text(name) {
        let d = GridValue::Text(d);
        if values.contains(&d) {
            return d;
        }
    }
    values[0].clone()
}

/// The numbers of a plot as a table: one row per x, one column per series (and band).
fn wide_table(plot: &Plot) -> Table {
    let mut columns = vec![plot.x.label.clone()];
    let mut getters: Vec<Vec<(f64, f64)>> = Vec::new();
    for s in plot.series.iter().filter(|s| s.tabulated) {
        columns.push(s.label.clone());
        getters.push(s.points.clone());
    }
    for b in &plot.bands {
        columns.push(format!("{} (low)", b.label));
        getters.push(b.points.iter().map(|p| (p.0, p.1)).collect());
        columns.push(format!("{} (high)", b.label));
        getters.push(b.points.iter().map(|p| (p.0, p.2)).collect());
    }
    let mut xs: Vec<f64> = getters.iter().flatten().map(|p| p.0).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let rows = xs
        .iter()
        .map(|&x| {
            let mut row = vec![sig(x, 6)];
            row.extend(getters.iter().map(|pts| {
                pts.iter()
                    .find(|p| p.0 == x)
                    .map_or_else(String::new, |p| sig(p.1, 5))
            }));
            row
        })
        .collect();
    Table {
        caption: format!("Numbers plotted in “{}”", plot.title),
        columns,
        rows,
        collapsed: false,
    }
}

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
