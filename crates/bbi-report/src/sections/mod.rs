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

impl GridParam {
    fn filter(&self) -> Expr {
        match &self.reference {
            GridValue::Num(x) => near(&self.name, *x),
            GridValue::Text(s) => col(self.name.as_str())
                .cast(DataType::String)
                .eq(lit(s.clone())),
        }
    }
}

pub(crate) struct Builder<'a> {
    pub ds: &'a Dataset,
    pub opts: &'a ReportOptions,
    /// Parameters of the points table (swept or fixed), in table order.
    pub grid: Vec<GridParam>,
    /// The reference multipole on the ℓ grid (nearest to the requested one).
    pub ref_ell: Option<f64>,
    /// Distinct ℓ of the ell table.
    pub ells: Vec<f64>,
    svgs: Vec<Svg>,
}

impl<'a> Builder<'a> {
    fn new(ds: &'a Dataset, opts: &'a ReportOptions) -> Result<Self> {
        let grid = read_grid(ds)?;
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

    /// Completed points.
    pub fn ok_points(&self) -> Result<LazyFrame> {
        let points = self.ds.points()?;
        Ok(points.filter(col(c::STATUS).cast(DataType::String).eq(lit(c::STATUS_OK))))
    }

    /// Completed points, restricted to the reference value of every swept parameter
    /// except those in `free`.
    pub fn points_slice(&self, free: &[&str]) -> Result<LazyFrame> {
        let mut points = self.ok_points()?;
        for p in self.axes().filter(|p| !free.contains(&p.name.as_str())) {
            points = points.filter(p.filter());
        }
        Ok(points)
    }

    /// "at fwhm_deg = 15, nu0_ghz = 90": the reference values of the swept parameters
    /// not in `free` (empty when nothing else was swept).
    pub fn slice_text(&self, free: &[&str]) -> String {
        let fixed: Vec<String> = self
            .axes()
            .filter(|p| !free.contains(&p.name.as_str()))
            .map(|p| format!("{} = {}", p.name, p.reference))
            .collect();
        if fixed.is_empty() {
            String::new()
        } else {
            format!("Other swept parameters at {}.", fixed.join(", "))
        }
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
        let values: Vec<GridValue> = if dtype.is_primitive_numeric() {
            f64_column(&df, name)
                .map_err(|e| table_err(ds, TableKind::Points, e))?
                .into_iter()
                .map(GridValue::Num)
                .collect()
        } else {
            str_column(&df, name)
                .map_err(|e| table_err(ds, TableKind::Points, e))?
                .into_iter()
                .map(GridValue::Text)
                .collect()
        };
        let reference = reference_value(name, &values);
        grid.push(GridParam {
            name: name.to_string(),
            values,
            reference,
        });
    }
    Ok(grid)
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
    for s in &plot.series {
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
