//! Locating and scanning the Parquet tables of a results folder (merged or sharded).

use std::fs::File;
use std::path::{Path, PathBuf};

use bbi_results::{ResultsDir, Spec};
use polars::prelude::*;

use crate::columns as c;
use crate::error::{ReportError, Result};

/// One of the results-store tables.
pub use bbi_results::schema::Table as TableKind;

/// The tables of one sweep, possibly spread over several shard folders.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// Folders given by the user.
    pub roots: Vec<PathBuf>,
    /// Folders that hold a `points.parquet` (one per shard, or one for a merged dataset).
    pub parts: Vec<PathBuf>,
    /// File key-value metadata of the first `points.parquet`, in file order.
    pub metadata: Vec<(String, String)>,
    /// Distinct `bbi.spec_hash` values over the parts (more than one means mixed sweeps).
    pub spec_hashes: Vec<String>,
    /// The normalized spec the tables record (`bbi.spec`), when they record one.
    pub spec: Option<Spec>,
    /// Latest modification time of the parts' `points.parquet`, in s since the Unix epoch
    /// (the tables hold no timestamps, so that reruns are byte-identical).
    pub written_at: Option<u64>,
}

impl Dataset {
    /// Finds the tables under `roots`: each root either holds the tables itself (a merged
    /// dataset or one shard) or is a sweep folder whose `shards/*` sub-folders do (the
    /// layout of `bbi slurm`). Refuses parts of different sweeps (different
    /// `bbi.spec_hash`).
    pub fn open(roots: &[PathBuf]) -> Result<Self> {
        let mut parts = Vec::new();
        for root in roots {
            if !root.is_dir() {
                return Err(ReportError::NotAFolder { path: root.clone() });
            }
            let found = find_parts(root)?;
            if found.is_empty() {
                if ResultsDir::new(root).is_unfinished() {
                    return Err(ReportError::Incomplete {
                        what: format!(
                            "{}: an unfinished run (its completed points are in .parts/, no \
                             table is written yet); finish it with `bbi sweep SPEC --out {} \
                             --resume`",
                            root.display(),
                            root.display()
                        ),
                    });
                }
                return Err(ReportError::NoResults { path: root.clone() });
            }
            parts.extend(found);
        }
        parts.sort();
        parts.dedup();
        let mut metadata = Vec::new();
        let mut spec_hashes: Vec<String> = Vec::new();
        let mut part_hashes: Vec<String> = Vec::new();
        let mut written_at = None;
        for (i, part) in parts.iter().enumerate() {
            let points = part.join(TableKind::Points.file_name());
            let modified = std::fs::metadata(&points)
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                .map(|d| d.as_secs());
            written_at = written_at.max(modified);
            let kv = read_key_value_metadata(&points)?;
            let hash = kv
                .iter()
                .find(|(k, _)| k == c::META_SPEC_HASH)
                .map_or_else(|| UNRECORDED.to_string(), |(_, h)| h.clone());
            if !spec_hashes.contains(&hash) {
                spec_hashes.push(hash.clone());
            }
            part_hashes.push(hash);
            if i == 0 {
                metadata = kv;
            }
        }
        if spec_hashes.len() > 1 {
            return Err(ReportError::MixedSweeps {
                parts: mixed_listing(&parts, &part_hashes, &spec_hashes),
            });
        }
        spec_hashes.retain(|h| h != UNRECORDED);
        let spec = recorded_spec(&parts[0], &metadata)?;
        let ds = Self {
            roots: roots.to_vec(),
            parts,
            metadata,
            spec_hashes,
            spec,
            written_at,
        };
        ds.check_disjoint()?;
        ds.check_complete()?;
        Ok(ds)
    }

    /// The same completeness rules as `bbi merge`: no unfinished run, every table the
    /// sweep's stages write, and every point of the spec. A report over part of a sweep
    /// would state conclusions the full grid may contradict.
    fn check_complete(&self) -> Result<()> {
        let incomplete = |what: String| Err(ReportError::Incomplete { what });
        for part in &self.parts {
            let dir = ResultsDir::new(part);
            if dir.is_unfinished() {
                return incomplete(format!(
                    "{}: an unfinished or interrupted run (its .parts/ folder is still there); \
                     finish it with `bbi sweep SPEC --out {} --resume`",
                    part.display(),
                    part.display()
                ));
            }
            let mut needed = vec![TableKind::Points];
            if self.spec.as_ref().is_none_or(Spec::runs_analytic) {
                needed.push(TableKind::Ell);
            }
            if self.spec.as_ref().is_some_and(Spec::runs_exact) {
                needed.push(TableKind::ExactSpectra);
            }
            if self.spec.as_ref().is_some_and(Spec::runs_mc) {
                needed.push(TableKind::McSpectra);
            }
            if let Some(t) = needed.iter().find(|t| !dir.table(**t).is_file()) {
                return incomplete(format!(
                    "{}: {} is missing although the sweep's stages write it",
                    part.display(),
                    t.file_name()
                ));
            }
        }
        let Some(spec) = &self.spec else {
            return Ok(());
        };
        let expected = spec.n_points();
        let found = self.count_points()?;
        if found < expected {
            return incomplete(format!(
                "the folders hold {found} of the {expected} points of sweep {}: give every \
                 shard folder (or the sweep folder holding shards/), or merge them with \
                 `bbi merge` first",
                spec.name
            ));
        }
        Ok(())
    }

    /// Rows of the points tables over every part.
    fn count_points(&self) -> Result<u64> {
        let ids = self.points()?.select([col(c::POINT_ID)]);
        Ok(self.collect(TableKind::Points, ids)?.height() as u64)
    }

    /// Parts of one sweep must hold different points (shards), not the same ones twice
    /// (a merged folder beside its own shards).
    fn check_disjoint(&self) -> Result<()> {
        if self.parts.len() < 2 {
            return Ok(());
        }
        let df = self.collect(
            TableKind::Points,
            self.points()?.select([
                len().alias("rows"),
                col(c::POINT_ID).n_unique().alias("unique"),
            ]),
        )?;
        let count = |name: &str| {
            f64_column(&df, name)
                .map_err(|source| self.table_error(TableKind::Points, source))
                .map(|v| v.first().copied().unwrap_or(0.0))
        };
        let (rows, unique) = (count("rows")?, count("unique")?);
        if rows > unique {
            return Err(ReportError::OverlappingParts {
                repeated: (rows - unique) as u64,
                parts: self
                    .parts
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        Ok(())
    }

    /// Value of one file metadata key.
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// Files of one table over all parts; empty when the table was not written.
    pub fn files(&self, table: TableKind) -> Vec<PathBuf> {
        self.parts
            .iter()
            .map(|p| p.join(table.file_name()))
            .filter(|p| p.is_file())
            .collect()
    }

    /// Lazy scan of one table over all its files (shards concatenated), or `None` when
    /// no part has it.
    pub fn scan(&self, table: TableKind) -> Result<Option<LazyFrame>> {
        let files = self.files(table);
        if files.is_empty() {
            return Ok(None);
        }
        let scans = files
            .iter()
            .map(|f| {
                LazyFrame::scan_parquet(
                    PlRefPath::new(f.to_string_lossy().as_ref()),
                    ScanArgsParquet::default(),
                )
                .map_err(|source| ReportError::Table {
                    table: f.display().to_string(),
                    source,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let lf = if scans.len() == 1 {
            scans.into_iter().next().expect("one scan")
        } else {
            concat(scans, UnionArgs::default()).map_err(|source| self.table_error(table, source))?
        };
        Ok(Some(lf))
    }

    /// Lazy scan of `points.parquet`, which every dataset has ([`Dataset::open`] checks).
    pub fn points(&self) -> Result<LazyFrame> {
        Ok(self
            .scan(TableKind::Points)?
            .expect("Dataset::open found points.parquet in every part"))
    }

    /// Runs a query and wraps its error with the table's file names.
    pub fn collect(&self, table: TableKind, query: LazyFrame) -> Result<DataFrame> {
        query
            .collect()
            .map_err(|source| self.table_error(table, source))
    }

    /// Column names of a table (from the Parquet schema, without reading data).
    pub fn columns(&self, table: TableKind) -> Result<Vec<String>> {
        let Some(mut lf) = self.scan(table)? else {
            return Ok(Vec::new());
        };
        let schema = lf
            .collect_schema()
            .map_err(|source| self.table_error(table, source))?;
        Ok(schema.iter_names().map(ToString::to_string).collect())
    }

    pub(crate) fn table_error(&self, table: TableKind, source: PolarsError) -> ReportError {
        let names: Vec<String> = self
            .files(table)
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        ReportError::Table {
            table: names.join(", "),
            source,
        }
    }
}

/// The hash shown for a part whose tables do not record one.
const UNRECORDED: &str = "no spec hash";

/// Folders longest listed per spec hash in the mixed-sweeps error.
const MAX_LISTED: usize = 3;

/// `hash1 (12 chars): folder, folder (+N more); hash2: ...` for the mixed-sweeps error.
fn mixed_listing(parts: &[PathBuf], part_hashes: &[String], hashes: &[String]) -> String {
    hashes
        .iter()
        .map(|h| {
            let folders: Vec<String> = parts
                .iter()
                .zip(part_hashes)
                .filter(|(_, ph)| *ph == h)
                .map(|(p, _)| p.display().to_string())
                .collect();
            let more = folders.len().saturating_sub(MAX_LISTED);
            let listed = folders[..folders.len().min(MAX_LISTED)].join(", ");
            let listed = if more > 0 {
                format!("{listed} (+{more} more)")
            } else {
                listed
            };
            let short: String = h.chars().take(12).collect();
            format!("{listed} [{short}]")
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// `root` itself when it holds `points.parquet`, otherwise the folders of `root/shards/`
/// that do (sorted). No other sub-folder is searched.
fn find_parts(root: &Path) -> Result<Vec<PathBuf>> {
    let dir = ResultsDir::new(root);
    if dir.table(TableKind::Points).is_file() {
        return Ok(vec![root.to_path_buf()]);
    }
    let shards = dir.shards();
    if !shards.is_dir() {
        return Ok(Vec::new());
    }
    let io = |source| ReportError::Io {
        path: shards.clone(),
        source,
    };
    let mut parts = Vec::new();
    for entry in std::fs::read_dir(&shards).map_err(io)? {
        let path = entry.map_err(io)?.path();
        if path.join(TableKind::Points.file_name()).is_file() {
            parts.push(path);
        }
    }
    parts.sort();
    Ok(parts)
}

/// The typed spec of the `bbi.spec` metadata entry; a spec that is recorded but does not
/// read back is an error (the tables were not written by this version's contract).
fn recorded_spec(part: &Path, metadata: &[(String, String)]) -> Result<Option<Spec>> {
    let Some((_, json)) = metadata.iter().find(|(k, _)| k == c::META_SPEC) else {
        return Ok(None);
    };
    Spec::from_normalized_json(json)
        .map(Some)
        .map_err(|source| ReportError::Spec {
            path: ResultsDir::new(part).table(TableKind::Points),
            source,
        })
}

fn read_key_value_metadata(path: &Path) -> Result<Vec<(String, String)>> {
    let file = File::open(path).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut reader = ParquetReader::new(file);
    let meta = reader.get_metadata().map_err(|source| ReportError::Table {
        table: path.display().to_string(),
        source,
    })?;
    Ok(meta
        .key_value_metadata
        .iter()
        .flatten()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect())
}

/// A column as `f64` (any numeric type is cast; nulls become NaN).
pub fn f64_column(df: &DataFrame, name: &str) -> PolarsResult<Vec<f64>> {
    let col = df.column(name)?.cast(&DataType::Float64)?;
    Ok(col.f64()?.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
}

/// A column as strings (any type is cast; nulls become empty strings).
pub fn str_column(df: &DataFrame, name: &str) -> PolarsResult<Vec<String>> {
    let col = df.column(name)?.cast(&DataType::String)?;
    Ok(col
        .str()?
        .iter()
        .map(|v| v.unwrap_or_default().to_string())
        .collect())
}

/// `col(name)` cast to `f64`, so that integer and float encodings compare alike.
pub fn num(name: &str) -> Expr {
    col(name).cast(DataType::Float64)
}

/// Rows whose column `name` equals `value` within a relative 1e-9 (grid values are floats).
pub fn near(name: &str, value: f64) -> Expr {
    let tol = 1e-9 * value.abs().max(1.0);
    num(name)
        .gt_eq(lit(value - tol))
        .and(num(name).lt_eq(lit(value + tol)))
}
