//! The results store: point outcomes → Arrow batches → part files (Arrow IPC, renamed
//! atomically into `.parts/`) → final Parquet tables (zstd, one row group per group of
//! `row_group_points` points in point-id order, written to a temporary name and renamed).
//!
//! The final layout is a function of the rows alone (sorted by point id, grouped by
//! count), so a run with any thread count, a resumed run and a merge of shards write the
//! same bytes, up to the `elapsed_s` column.

use std::collections::BTreeMap;
use std::fs::{self, File};
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{
    Array, ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray, UInt64Array,
};
use arrow_schema::{DataType, SchemaRef};
use bbi_physics::{EllRecord, KernelProfileRow};
use bbi_sim::{ExactResult, McResult};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::schema::types::ColumnPath;

use bbi_results::schema::{McScalar, SCHEMA_VERSION, STATUS_FAILED, STATUS_OK, Table, col, meta};
use bbi_results::{EXACT_BIN_COLUMNS, EXACT_SCALARS, Kind, P, Provenance, ResultsDir, Spec};

use crate::arrow::ArrowSchema as _;
use crate::error::SweepError;
use crate::grid::Point;

/// Everything one point produced.
#[derive(Debug, Clone)]
pub struct PointOutcome {
    /// The point.
    pub point: Point,
    /// Whether the MC stage was scheduled for it.
    pub mc_run: bool,
    /// Whether the exact stage was scheduled for it.
    pub exact_run: bool,
    /// Error text of the stages that failed (`None`: every stage succeeded).
    pub error: Option<String>,
    /// Wall time in s.
    pub elapsed_s: f64,
    /// Analytic rows.
    pub ell: Vec<EllRecord>,
    /// Per row of `ell`, at its ℓ, the power the point's bolometer keeps over the
    /// on-axis one's ([`bbi_physics::bolometer_power_ratio`]).
    pub bolometer_power_ratio: Vec<f64>,
    /// The multipole beyond which the point's sub-bands pay (see
    /// [`bbi_physics::subband_breakeven_ell`]; `None` where it is not defined).
    pub ell_subband_breakeven: Option<f64>,
    /// Kernel profile rows.
    pub kernels: Vec<KernelProfileRow>,
    /// MC result.
    pub mc: Option<McResult>,
    /// Exact result.
    pub exact: Option<ExactResult>,
    /// Condition number of the design matrix when the MC stage failed on it as singular
    /// (written to `condition_number`, which the MC result fills otherwise).
    pub singular_condition_number: Option<f64>,
}

/// One batch per table, in [`Table::ALL`] order.
pub(crate) type TableBatches = [RecordBatch; Table::ALL.len()];

/// The tables' batches for a set of outcomes, in [`Table::ALL`] order.
pub(crate) fn batches(outcomes: &[PointOutcome]) -> TableBatches {
    [
        points_batch(outcomes),
        ell_batch(outcomes),
        kernels_batch(outcomes),
        mc_batch(outcomes),
        exact_batch(outcomes),
    ]
}

fn floats(v: impl Iterator<Item = f64>) -> ArrayRef {
    Arc::new(Float64Array::from_iter_values(v))
}

fn ids_repeated<'a, T: 'a>(
    outcomes: &'a [PointOutcome],
    rows: impl Fn(&'a PointOutcome) -> &'a [T],
) -> ArrayRef {
    Arc::new(UInt64Array::from_iter_values(
        outcomes
            .iter()
            .flat_map(|o| std::iter::repeat_n(o.point.id, rows(o).len())),
    ))
}

fn batch(table: Table, columns: Vec<ArrayRef>) -> RecordBatch {
    RecordBatch::try_new(table.schema(), columns).expect("columns match the table schema")
}

fn points_batch(outcomes: &[PointOutcome]) -> RecordBatch {
    let mut cols: Vec<ArrayRef> = vec![Arc::new(UInt64Array::from_iter_values(
        outcomes.iter().map(|o| o.point.id),
    ))];
    for p in P::ALL {
        let points = outcomes.iter().map(|o| &o.point);
        cols.push(match p.def().kind {
            Kind::Float => floats(points.map(|pt| pt.f(p))),
            Kind::Int => Arc::new(Int64Array::from_iter_values(points.map(|pt| pt.i(p)))),
            Kind::Str => Arc::new(StringArray::from_iter_values(points.map(|pt| pt.text(p)))),
            Kind::Bool => Arc::new(BooleanArray::from(
                points.map(|pt| pt.flag(p)).collect::<Vec<_>>(),
            )),
        });
    }
    cols.push(Arc::new(UInt64Array::from_iter_values(
        outcomes.iter().map(|o| o.point.seed),
    )));
    cols.push(Arc::new(
        outcomes
            .iter()
            .map(|o| o.ell_subband_breakeven)
            .collect::<Float64Array>(),
    ));
    cols.push(Arc::new(BooleanArray::from(
        outcomes.iter().map(|o| o.mc_run).collect::<Vec<_>>(),
    )));
    for scalar in McScalar::ALL {
        let vals = outcomes.iter().map(|o| match &o.mc {
            Some(m) => Some(m.summary.scalar(scalar)),
            None if scalar == McScalar::ConditionNumber => o.singular_condition_number,
            None => None,
        });
        cols.push(if scalar.is_count() {
            Arc::new(vals.map(|v| v.map(|x| x as i64)).collect::<Int64Array>())
        } else {
            Arc::new(vals.collect::<Float64Array>())
        });
    }
    cols.push(Arc::new(BooleanArray::from(
        outcomes.iter().map(|o| o.exact_run).collect::<Vec<_>>(),
    )));
    let exact: Vec<Option<[f64; EXACT_SCALARS.len()]>> = outcomes
        .iter()
        .map(|o| o.exact.as_ref().map(|e| e.summary.values()))
        .collect();
    for (i, q) in EXACT_SCALARS.iter().enumerate() {
        let vals = exact.iter().map(|v| v.map(|v| v[i]));
        cols.push(if q.count {
            Arc::new(vals.map(|v| v.map(|x| x as i64)).collect::<Int64Array>())
        } else {
            Arc::new(vals.collect::<Float64Array>())
        });
    }
    cols.push(Arc::new(StringArray::from_iter_values(
        outcomes.iter().map(|o| {
            if o.error.is_none() {
                STATUS_OK
            } else {
                STATUS_FAILED
            }
        }),
    )));
    cols.push(Arc::new(
        outcomes
            .iter()
            .map(|o| o.error.as_deref())
            .collect::<StringArray>(),
    ));
    cols.push(floats(outcomes.iter().map(|o| o.elapsed_s)));
    batch(Table::Points, cols)
}

fn ell_batch(outcomes: &[PointOutcome]) -> RecordBatch {
    let rows = || outcomes.iter().flat_map(|o| o.ell.iter());
    let fields: [fn(&EllRecord) -> f64; 7] = [
        |r| r.ell,
        |r| r.kappa1,
        |r| r.omega_s_sr,
        |r| r.k_sp,
        |r| r.k_sp_subband,
        |r| r.subband_inefficiency,
        |r| r.ell_centroid_shift,
    ];
    let mut cols = vec![ids_repeated(outcomes, |o| &o.ell)];
    cols.extend(fields.iter().map(|f| floats(rows().map(f))));
    cols.push(Arc::new(
        rows()
            .map(|r| r.optimal_bandwidth)
            .collect::<Float64Array>(),
    ));
    let ratios = outcomes.iter().flat_map(|o| o.bolometer_power_ratio.iter());
    cols.push(floats(ratios.copied()));
    batch(Table::Ell, cols)
}

fn kernels_batch(outcomes: &[PointOutcome]) -> RecordBatch {
    let rows = || outcomes.iter().flat_map(|o| o.kernels.iter());
    batch(
        Table::Kernels,
        vec![
            ids_repeated(outcomes, |o| &o.kernels),
            floats(rows().map(|r| r.ell0)),
            floats(rows().map(|r| r.w_over_u0)),
            Arc::new(StringArray::from_iter_values(rows().map(|r| r.kernel))),
            floats(rows().map(|r| r.value)),
        ],
    )
}

fn spectra(o: &PointOutcome) -> &[bbi_sim::SpectrumRow] {
    o.mc.as_ref().map_or(&[][..], |m| &m.spectra[..])
}

fn mc_batch(outcomes: &[PointOutcome]) -> RecordBatch {
    let rows = || outcomes.iter().flat_map(|o| spectra(o).iter());
    batch(
        Table::McSpectra,
        vec![
            ids_repeated(outcomes, spectra),
            Arc::new(StringArray::from_iter_values(
                rows().map(|r| r.reconstruction.as_str()),
            )),
            Arc::new(StringArray::from_iter_values(
                rows().map(|r| r.spectrum.as_str()),
            )),
            floats(rows().map(|r| r.ell)),
            floats(rows().map(|r| r.cl_in)),
            floats(rows().map(|r| r.cl_rec)),
            floats(rows().map(|r| r.rel_err)),
            floats(rows().map(|r| r.rel_err_expected)),
            Arc::new(Int64Array::from_iter_values(
                rows().map(|r| r.n_classes as i64),
            )),
        ],
    )
}

fn exact_bins(o: &PointOutcome) -> &[bbi_sim::ExactBin] {
    o.exact.as_ref().map_or(&[][..], |e| &e.bins[..])
}

fn exact_batch(outcomes: &[PointOutcome]) -> RecordBatch {
    let rows: Vec<_> = outcomes
        .iter()
        .flat_map(|o| exact_bins(o).iter().map(bbi_sim::ExactBin::values))
        .collect();
    let mut cols = vec![ids_repeated(outcomes, exact_bins)];
    for (i, q) in EXACT_BIN_COLUMNS.iter().enumerate() {
        cols.push(if q.count {
            Arc::new(Int64Array::from_iter_values(
                rows.iter().map(|r| r[i] as i64),
            ))
        } else {
            floats(rows.iter().map(|r| r[i]))
        });
    }
    batch(Table::ExactSpectra, cols)
}

// ---------------------------------------------------------------------------------
// Part files

/// A table's Arrow IPC file inside one part folder.
fn part_file(dir: &Path, table: Table) -> PathBuf {
    dir.join(format!("{}.arrow", table.name()))
}

/// Writes one part atomically: a temporary folder renamed into `.parts/part-<id>`.
pub(crate) fn write_part(
    out: &Path,
    first_id: u64,
    tables: &TableBatches,
) -> Result<(), SweepError> {
    let parts = ResultsDir::new(out).parts();
    let tmp = parts.join(format!("tmp-{first_id:012}"));
    let done = parts.join(format!("part-{first_id:012}"));
    fs::create_dir_all(&tmp).map_err(|e| SweepError::io(&tmp, e))?;
    for (table, b) in Table::ALL.iter().zip(tables) {
        let path = part_file(&tmp, *table);
        let file = File::create(&path).map_err(|e| SweepError::io(&path, e))?;
        let mut w = arrow_ipc::writer::FileWriter::try_new(BufWriter::new(file), &table.schema())
            .map_err(|e| SweepError::format(&path, e))?;
        w.write(b).map_err(|e| SweepError::format(&path, e))?;
        w.finish().map_err(|e| SweepError::format(&path, e))?;
    }
    fs::rename(&tmp, &done).map_err(|e| SweepError::io(&done, e))
}

/// Completed parts of a results folder, each as its four tables. Removes the temporary
/// folders an interrupted run left behind.
pub(crate) fn read_parts(out: &Path) -> Result<Vec<TableBatches>, SweepError> {
    let parts = ResultsDir::new(out).parts();
    if !parts.exists() {
        return Ok(Vec::new());
    }
    let mut dirs = Vec::new();
    for entry in fs::read_dir(&parts).map_err(|e| SweepError::io(&parts, e))? {
        let path = entry.map_err(|e| SweepError::io(&parts, e))?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with("tmp-") {
            fs::remove_dir_all(&path).map_err(|e| SweepError::io(&path, e))?;
        } else if name.starts_with("part-") {
            dirs.push(path);
        }
    }
    dirs.sort();
    dirs.iter()
        .map(|dir| {
            let read = |table: Table| -> Result<RecordBatch, SweepError> {
                let path = part_file(dir, table);
                let file = File::open(&path).map_err(|e| SweepError::io(&path, e))?;
                let reader = arrow_ipc::reader::FileReader::try_new_buffered(file, None)
                    .map_err(|e| SweepError::format(&path, e))?;
                let got: Result<Vec<RecordBatch>, _> = reader.collect();
                let got = got.map_err(|e| SweepError::format(&path, e))?;
                arrow_select::concat::concat_batches(&table.schema(), &got)
                    .map_err(|e| SweepError::format(&path, e))
            };
            let mut batches = Vec::with_capacity(Table::ALL.len());
            for table in Table::ALL {
                batches.push(read(table)?);
            }
            Ok(batches.try_into().expect("one batch per table"))
        })
        .collect()
}

pub(crate) fn remove_parts(out: &Path) -> Result<(), SweepError> {
    let parts = ResultsDir::new(out).parts();
    if parts.exists() {
        fs::remove_dir_all(&parts).map_err(|e| SweepError::io(&parts, e))?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------
// Final tables

/// Point ids of a points batch.
pub(crate) fn point_ids(b: &RecordBatch) -> &UInt64Array {
    b.column(0)
        .as_any()
        .downcast_ref::<UInt64Array>()
        .expect("column 0 is point_id (UInt64)")
}

/// Rows of many batches of one table reordered by point id (stable within a point)
/// and cut into row groups at the given point-id boundaries (`starts[k]` = first id of
/// group k).
fn regroup(
    schema: &SchemaRef,
    inputs: &[RecordBatch],
    starts: &[u64],
) -> Result<Vec<RecordBatch>, arrow_schema::ArrowError> {
    // Runs of equal point ids, each a contiguous slice of one input batch.
    let mut runs: Vec<(u64, usize, usize, usize)> = Vec::new();
    for (bi, b) in inputs.iter().enumerate() {
        let ids = point_ids(b).values();
        let mut start = 0;
        for i in 1..=ids.len() {
            if i == ids.len() || ids[i] != ids[start] {
                runs.push((ids[start], bi, start, i - start));
                start = i;
            }
        }
    }
    runs.sort_by_key(|r| (r.0, r.1, r.2));
    let mut groups = Vec::new();
    let mut next = 0;
    for (k, _) in starts.iter().enumerate() {
        let end = starts.get(k + 1).copied().unwrap_or(u64::MAX);
        let mut slices = Vec::new();
        while next < runs.len() && runs[next].0 < end {
            let (_, bi, s, n) = runs[next];
            slices.push(inputs[bi].slice(s, n));
            next += 1;
        }
        if !slices.is_empty() {
            groups.push(arrow_select::concat::concat_batches(schema, &slices)?);
        }
    }
    Ok(groups)
}

fn metadata(spec: &Spec, prov: &Provenance, table: Table) -> Vec<KeyValue> {
    let mut kv = vec![
        KeyValue::new(meta::SCHEMA_VERSION.to_owned(), SCHEMA_VERSION.to_owned()),
        KeyValue::new(meta::VERSION.to_owned(), prov.version.clone()),
    ];
    if let Some(sha) = &prov.git_sha {
        kv.push(KeyValue::new(meta::GIT_SHA.to_owned(), sha.clone()));
    }
    kv.push(KeyValue::new(meta::SPEC_HASH.to_owned(), spec.hash()));
    kv.push(KeyValue::new(meta::SPEC.to_owned(), spec.normalized_json()));
    kv.push(KeyValue::new(
        meta::TABLE.to_owned(),
        table.name().to_owned(),
    ));
    kv
}

fn writer_properties(table: Table, kv: Vec<KeyValue>) -> WriterProperties {
    let mut b = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::default()))
        .set_max_row_group_row_count(None)
        .set_max_row_group_bytes(None)
        // Floats are nearly all distinct: dictionary attempts only cost time.
        .set_dictionary_enabled(false)
        .set_key_value_metadata(Some(kv));
    for f in table.schema().fields() {
        if matches!(
            f.data_type(),
            DataType::Utf8 | DataType::Int64 | DataType::Boolean
        ) || (table == Table::Points && f.name() != col::ELAPSED_S)
        {
            b = b.set_column_dictionary_enabled(ColumnPath::from(f.name().as_str()), true);
        }
    }
    b.build()
}

/// Writes one row group per batch, encoding every (row group, column) chunk in
/// parallel on rayon, then appending them in order (the bytes do not depend on the
/// thread count).
fn write_parquet(
    path: &Path,
    table: Table,
    groups: &[RecordBatch],
    props: WriterProperties,
    schema_meta: Vec<(String, String)>,
) -> Result<(), SweepError> {
    use parquet::arrow::arrow_writer::{ArrowColumnChunk, compute_leaves};
    use rayon::prelude::*;
    let tmp = path.with_extension("parquet.tmp");
    let fmt = |e: parquet::errors::ParquetError| SweepError::format(&tmp, e);
    let file = File::create(&tmp).map_err(|e| SweepError::io(&tmp, e))?;
    let schema = table.schema();
    let with_meta = Arc::new(
        schema
            .as_ref()
            .clone()
            .with_metadata(schema_meta.into_iter().collect::<arrow_schema::Metadata>()),
    );
    let (mut writer, factory) = ArrowWriter::try_new(
        BufWriter::with_capacity(1 << 20, file),
        with_meta,
        Some(props),
    )
    .and_then(ArrowWriter::into_serialized_writer)
    .map_err(fmt)?;
    let mut jobs = Vec::new();
    for (k, g) in groups.iter().enumerate() {
        let writers = factory.create_column_writers(k).map_err(fmt)?;
        let mut writers = writers.into_iter();
        for (field, array) in schema.fields().iter().zip(g.columns()) {
            for leaf in compute_leaves(field, array).map_err(fmt)? {
                let w = writers.next().expect("one writer per leaf column");
                jobs.push((k, w, leaf));
            }
        }
    }
    let chunks: Vec<(usize, ArrowColumnChunk)> = jobs
        .into_par_iter()
        .with_max_len(1)
        .map(|(k, mut w, leaf)| {
            w.write(&leaf)?;
            Ok((k, w.close()?))
        })
        .collect::<Result<_, parquet::errors::ParquetError>>()
        .map_err(fmt)?;
    let mut chunks = chunks.into_iter().peekable();
    for k in 0..groups.len() {
        let mut rg = writer.next_row_group().map_err(fmt)?;
        while let Some((_, chunk)) = chunks.next_if(|(kk, _)| *kk == k) {
            chunk.append_to_row_group(&mut rg).map_err(fmt)?;
        }
        rg.close().map_err(fmt)?;
    }
    writer.close().map_err(fmt)?;
    fs::rename(&tmp, path).map_err(|e| SweepError::io(path, e))
}

/// Writes the four final tables of `out` from batches in any order and split. Returns
/// the sorted point ids of the points table. Errors on duplicated point ids. A table
/// without batches (an empty shard, a sweep without kernels) is written with zero rows,
/// its full schema and metadata.
pub(crate) fn write_tables(
    out: &Path,
    spec: &Spec,
    prov: &Provenance,
    inputs: &BTreeMap<Table, Vec<RecordBatch>>,
) -> Result<Vec<u64>, SweepError> {
    let batches_of = |t: Table| inputs.get(&t).map_or(&[][..], Vec::as_slice);
    let mut ids: Vec<u64> = batches_of(Table::Points)
        .iter()
        .flat_map(|b| point_ids(b).values().iter().copied())
        .collect();
    ids.sort_unstable();
    if let Some(&[id, _]) = ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(SweepError::Merge(format!(
            "point {id} appears more than once"
        )));
    }
    let starts: Vec<u64> = ids.chunks(spec.row_group_points).map(|c| c[0]).collect();
    let starts = if starts.is_empty() { vec![0] } else { starts };
    let results: Vec<Result<(), SweepError>> = {
        use rayon::prelude::*;
        Table::ALL
            .par_iter()
            .map(|&table| {
                let path = out.join(table.file_name());
                let schema = table.schema();
                let groups = regroup(&schema, batches_of(table), &starts)
                    .map_err(|e| SweepError::format(&path, e))?;
                let kv = metadata(spec, prov, table);
                // Also on the Arrow schema, where pyarrow's `schema.metadata` finds it;
                // DuckDB and polars read the file's key–value pairs.
                let schema_meta: Vec<(String, String)> = kv
                    .iter()
                    .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
                    .collect();
                let props = writer_properties(table, kv);
                write_parquet(&path, table, &groups, props, schema_meta)
            })
            .collect()
    };
    results.into_iter().collect::<Result<(), _>>()?;
    Ok(ids)
}

/// A final table read back: its batches and key–value metadata.
pub(crate) struct ReadTable {
    pub batches: Vec<RecordBatch>,
    pub metadata: BTreeMap<String, String>,
}

/// Reads a final Parquet table.
pub(crate) fn read_table(path: &Path) -> Result<ReadTable, SweepError> {
    let file = File::open(path).map_err(|e| SweepError::io(path, e))?;
    let builder =
        ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| SweepError::format(path, e))?;
    let metadata = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .filter(|k| k.key.starts_with("bbi."))
                .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default();
    let reader = builder
        .with_batch_size(1 << 16)
        .build()
        .map_err(|e| SweepError::format(path, e))?;
    let batches: Result<Vec<RecordBatch>, _> = reader.collect();
    Ok(ReadTable {
        batches: batches.map_err(|e| SweepError::format(path, e))?,
        metadata,
    })
}

/// The `status`/`error` of failed points in a points batch.
pub(crate) fn failures(b: &RecordBatch) -> Vec<(u64, String)> {
    let schema = b.schema();
    let idx = |name: &str| schema.index_of(name).expect("points schema");
    let status = b
        .column(idx(col::STATUS))
        .as_any()
        .downcast_ref::<StringArray>();
    let error = b
        .column(idx(col::ERROR))
        .as_any()
        .downcast_ref::<StringArray>();
    let (Some(status), Some(error)) = (status, error) else {
        return Vec::new();
    };
    let ids = point_ids(b);
    (0..b.num_rows())
        .filter(|&i| status.value(i) == STATUS_FAILED)
        .map(|i| {
            let e = if error.is_null(i) { "" } else { error.value(i) };
            (ids.value(i), e.to_owned())
        })
        .collect()
}

/// SHA-256 (hex) of a final table's decoded content without the `ignore` columns, and
/// its number of rows: compares datasets "up to wall times" (`elapsed_s`).
pub fn table_fingerprint(path: &Path, ignore: &[&str]) -> Result<(String, usize), SweepError> {
    use sha2::{Digest, Sha256};
    let read = read_table(path)?;
    let schema = read.batches.first().map_or_else(
        || Arc::new(arrow_schema::Schema::empty()),
        RecordBatch::schema,
    );
    let all = arrow_select::concat::concat_batches(&schema, &read.batches)
        .map_err(|e| SweepError::format(path, e))?;
    let keep: Vec<usize> = (0..schema.fields().len())
        .filter(|&i| !ignore.contains(&schema.field(i).name().as_str()))
        .collect();
    let projected = all
        .project(&keep)
        .map_err(|e| SweepError::format(path, e))?;
    let mut bytes = Vec::new();
    {
        let mut w = arrow_ipc::writer::StreamWriter::try_new(&mut bytes, &projected.schema())
            .map_err(|e| SweepError::format(path, e))?;
        w.write(&projected)
            .map_err(|e| SweepError::format(path, e))?;
        w.finish().map_err(|e| SweepError::format(path, e))?;
    }
    let mut h = Sha256::new();
    h.update(&bytes);
    for (k, v) in &read.metadata {
        h.update(k.as_bytes());
        h.update(v.as_bytes());
    }
    Ok((bbi_results::hex(&h.finalize()), projected.num_rows()))
}
