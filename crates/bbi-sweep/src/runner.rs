//! The parallel point runner: validation, resume, batches of points on rayon, part
//! files, interruption, and the final compaction into the four tables.

use std::collections::{BTreeMap, HashSet};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Instant, SystemTime};

use arrow_array::RecordBatch;
use rayon::prelude::*;

use bbi_results::schema::Table;
use bbi_results::{
    KernelKind, MANIFEST, Manifest, P, PARAMS, ParamSet, Provenance, ResultsDir, RunRecord, Shard,
    Spec, SpecError, SpecErrors, host_name, rfc3339_utc, shell_join,
};
use bbi_sim::{McConfig, instrument};

use crate::arrow::ArrowSchema as _;
use crate::error::SweepError;
use crate::grid::Grid;
use crate::point::{Wants, evaluate, wants};
use crate::shards::{self, Members};
use crate::store::{
    TableBatches, batches, failures, point_ids, read_parts, read_table, remove_parts, write_part,
    write_tables,
};

/// Receives progress events from the runner (the library itself never prints).
pub trait Observer: Sync {
    /// Before the first point: how many will run now and how many were already done.
    fn started(&self, to_run: u64, already_done: u64) {
        let _ = (to_run, already_done);
    }
    /// After each point.
    fn point_done(&self, point_id: u64, ok: bool) {
        let _ = (point_id, ok);
    }
    /// Every point is done; the final tables are being written.
    fn writing(&self) {}
}

/// How to run a sweep.
pub struct RunOptions<'a> {
    /// Results folder.
    pub out_dir: PathBuf,
    /// Keep the completed points of an earlier run of the same spec.
    pub resume: bool,
    /// Run only this slice of the grid.
    pub shard: Option<Shard>,
    /// Stored in the tables' metadata.
    pub provenance: Provenance,
    /// Recorded in `sweep.json` only, never in the tables.
    pub invocation: Invocation,
    /// Set to stop: running points finish and are kept, no new point starts.
    pub cancel: Option<&'a AtomicBool>,
    /// Progress events.
    pub observer: Option<&'a dyn Observer>,
}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Points of the grid (or shard).
    pub n_points: u64,
    /// Points already completed by an earlier run.
    pub n_resumed: u64,
    /// Points evaluated by this run.
    pub n_run: u64,
    /// Failed points (id, error), over the whole dataset when complete.
    pub failures: Vec<(u64, String)>,
    /// The run stopped on the cancel flag; the final tables were not written.
    pub interrupted: bool,
    /// Wall time in s.
    pub elapsed_s: f64,
}

/// Who started a run and where: recorded in `sweep.json`, never in the tables (which
/// must not depend on who ran them).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Invocation {
    /// The command line, shell-quoted where needed.
    pub command_line: String,
    /// Host name, when known.
    pub host: Option<String>,
}

impl Invocation {
    /// This process: its arguments and the host name of the machine.
    pub fn current() -> Self {
        Self {
            command_line: shell_join(std::env::args_os().map(|a| a.to_string_lossy().into_owned())),
            host: host_name(),
        }
    }
}

/// Estimated size and cost of a sweep (for `--dry-run`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Points.
    pub n_points: u64,
    /// Points with the MC stage.
    pub n_mc_points: u64,
    /// Points with the exact stage.
    pub n_exact_points: u64,
    /// Rows of `ell.parquet`.
    pub n_ell_rows: u64,
    /// Rows of `kernels.parquet`.
    pub n_kernel_rows: u64,
    /// Estimated CPU time in core-seconds.
    pub core_seconds: f64,
    /// Estimated peak memory of the most demanding MC or exact point, in bytes (a point runs on
    /// one thread, so a sweep on T threads needs up to T times this).
    pub max_point_bytes: f64,
}

/// The configuration of a point's parameters for sizing and validation, which do not
/// depend on the seed (so the point's seed need not be hashed).
fn unseeded_config(p: &ParamSet) -> Result<McConfig, bbi_sim::SimError> {
    McConfig::from_params(p, 0).map_err(bbi_sim::SimError::from)
}

/// The cost models of the MC and exact stages a point gets (see [`McConfig::cost`],
/// [`McConfig::exact_cost`]): zero for a stage it does not get, or when its configuration
/// is invalid (validation reports it).
fn stage_costs(want: Wants, p: &ParamSet) -> [bbi_sim::Cost; 2] {
    let none = bbi_sim::Cost::default;
    if !want.mc && !want.exact {
        return [none(), none()];
    }
    unseeded_config(p).map_or_else(
        |_| [none(), none()],
        |c| {
            [
                if want.mc { c.cost() } else { none() },
                if want.exact { c.exact_cost() } else { none() },
            ]
        },
    )
}

/// The core-seconds of the MC and exact stages a point gets, and the larger of their
/// peak memories in bytes.
pub(crate) fn stage_cost(want: Wants, p: &ParamSet) -> (f64, f64) {
    let [mc, exact] = stage_costs(want, p);
    (
        mc.core_seconds + exact.core_seconds,
        mc.bytes.max(exact.bytes),
    )
}

fn analytic_cost_s(spec: &Spec, p: &ParamSet, kernels: bool) -> f64 {
    let per_row = match p.choice(P::KernelModel) {
        KernelKind::Refined => 2e-5,
        KernelKind::Approximate => 3e-7,
    };
    let kernel_rows = if kernels {
        spec.kernels
            .as_ref()
            .map_or(0.0, |k| (k.ell0.len() * k.n_points * 3) as f64)
    } else {
        0.0
    };
    5e-6 + spec.ell.len() as f64 * per_row + kernel_rows * 2e-6
}

impl Estimate {
    const ZERO: Self = Self {
        n_points: 0,
        n_mc_points: 0,
        n_exact_points: 0,
        n_ell_rows: 0,
        n_kernel_rows: 0,
        core_seconds: 0.0,
        max_point_bytes: 0.0,
    };

    /// The estimate of one point.
    pub(crate) fn of_point(spec: &Spec, p: &ParamSet) -> Self {
        let want = wants(spec, p);
        let mut e = Self {
            n_points: 1,
            ..Self::ZERO
        };
        if spec.runs_analytic() {
            e.n_ell_rows = spec.ell.len() as u64;
            e.core_seconds = analytic_cost_s(spec, p, want.kernels);
        }
        if want.kernels
            && let Some(k) = &spec.kernels
        {
            e.n_kernel_rows = (k.ell0.len() * k.n_points * 3) as u64;
        }
        e.n_mc_points = u64::from(want.mc);
        e.n_exact_points = u64::from(want.exact);
        let (core_seconds, bytes) = stage_cost(want, p);
        e.core_seconds += core_seconds;
        e.max_point_bytes = bytes;
        e
    }

    /// How many times longer than the cost model says work takes on this host now, from
    /// one timed run ([`bbi_sim::host_factor`]); `None` without MC or exact points, whose
    /// analytic stage is too cheap to be worth timing.
    pub fn host_factor(&self) -> Result<Option<f64>, bbi_sim::SimError> {
        if self.n_mc_points + self.n_exact_points == 0 {
            return Ok(None);
        }
        bbi_sim::host_factor().map(Some)
    }

    /// Two disjoint sets of points together.
    fn and(self, other: Self) -> Self {
        Self {
            n_points: self.n_points + other.n_points,
            n_mc_points: self.n_mc_points + other.n_mc_points,
            n_exact_points: self.n_exact_points + other.n_exact_points,
            n_ell_rows: self.n_ell_rows + other.n_ell_rows,
            n_kernel_rows: self.n_kernel_rows + other.n_kernel_rows,
            core_seconds: self.core_seconds + other.core_seconds,
            max_point_bytes: self.max_point_bytes.max(other.max_point_bytes),
        }
    }
}

/// Size and estimated cost of the points of `shard` (in parallel: the counts are exact,
/// the CPU time an estimate).
pub fn estimate(spec: &Spec, shard: Option<Shard>) -> Estimate {
    let grid = Grid::new(spec);
    grid.par_ids(members(spec, &grid, shard))
        .map(|id| Estimate::of_point(spec, &grid.params(id)))
        .reduce(|| Estimate::ZERO, Estimate::and)
}

/// The parameters that vary between points, as `name=value` pairs.
pub fn describe(spec: &Spec, p: &ParamSet) -> String {
    PARAMS
        .iter()
        .enumerate()
        .filter(|(_, d)| spec.dims.iter().any(|dim| dim.contains_key(d.name)))
        .map(|(i, d)| format!("{}={}", d.name, p.values()[i]))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Builds every point's instrument (and MC configuration where the MC runs) before
/// any work, so that a value the physics rejects is reported against the spec.
pub fn validate_points(spec: &Spec, shard: Option<Shard>) -> Result<(), SpecErrors> {
    const MAX_ERRORS: usize = 20;
    let grid = Grid::new(spec);
    let found: Vec<(u64, &str, String)> = grid
        .par_ids(members(spec, &grid, shard))
        .flat_map_iter(|id| {
            let p = grid.params(id);
            let want = wants(spec, &p);
            let mut found: Vec<(u64, &str, String)> = Vec::new();
            if spec.runs_analytic()
                && let Err(e) = instrument(&p)
            {
                let param = match &e {
                    bbi_physics::PhysicsError::OutOfRange { parameter, .. } => *parameter,
                    bbi_physics::PhysicsError::Table { .. } => "bandpass",
                    bbi_physics::PhysicsError::NonFinite { .. } => "",
                };
                found.push((id, param, e.to_string()));
            }
            if want.mc || want.exact {
                let checked = unseeded_config(&p).and_then(|c| {
                    if want.mc {
                        c.validate()?;
                    }
                    if want.exact {
                        c.validate_exact()?;
                    }
                    Ok(())
                });
                if let Err(e) = checked {
                    found.push((id, e.parameter().unwrap_or(""), e.to_string()));
                }
            }
            found
        })
        .collect();
    let mut errors: Vec<SpecError> = Vec::new();
    let mut seen = HashSet::new();
    for (id, param, message) in found {
        let param = match param {
            "omega_sr" => "fwhm_deg",
            "bandpass" => "bandwidth",
            "n_samples" => "n_samples_factor",
            other => other,
        };
        if seen.insert((param.to_owned(), message.clone())) && errors.len() < MAX_ERRORS {
            let msg = format!(
                "point {id} ({}): {message}",
                describe(spec, &grid.params(id))
            );
            errors.push(spec.location_of(param).error(msg));
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(SpecErrors(errors))
    }
}

/// Batches of points: at most `row_group_points` points and about two core-seconds
/// each, so that an interruption loses little work and MC points spread over threads.
fn chunks(spec: &Spec, grid: &Grid, ids: &[u64]) -> Vec<Vec<u64>> {
    const CHUNK_COST_S: f64 = 2.0;
    if !spec.runs_mc() && !spec.runs_exact() {
        // Analytic points cost about the same: no need to build them to cost them.
        return ids
            .chunks(spec.row_group_points)
            .map(<[u64]>::to_vec)
            .collect();
    }
    let mut out = Vec::new();
    let mut cur = Vec::new();
    let mut cost = 0.0;
    for &id in ids {
        let p = grid.params(id);
        let want = wants(spec, &p);
        cost += analytic_cost_s(spec, &p, want.kernels) + stage_cost(want, &p).0;
        cur.push(id);
        if cur.len() >= spec.row_group_points || cost >= CHUNK_COST_S {
            out.push(std::mem::take(&mut cur));
            cost = 0.0;
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// The peak memory in bytes of the most demanding point of `shard`, and how many points
/// have an MC or exact stage (analytic points are small: none without those stages) in
/// the fullest of `slices` shards of it (the Slurm shards; 1 for one run).
fn peak_point_bytes(spec: &Spec, grid: &Grid, shard: Option<Shard>, slices: u64) -> (f64, usize) {
    if !spec.runs_mc() && !spec.runs_exact() {
        return (0.0, 0);
    }
    let bytes = grid
        .par_ids(members(spec, grid, shard))
        .map(|id| {
            let p = grid.params(id);
            stage_cost(wants(spec, &p), &p).1
        })
        .reduce(|| 0.0, f64::max);
    let fullest = match shard {
        // One shard of a run: its heavy points, all at once on the pool.
        Some(s) => shards::cached(spec, grid, s.count).heavy_counts()[s.index as usize],
        None => shards::cached(spec, grid, slices)
            .heavy_counts()
            .into_iter()
            .max()
            .unwrap_or(0),
    };
    (bytes, fullest)
}

/// The members of `shard` (all points when `None`).
fn members(spec: &Spec, grid: &Grid, shard: Option<Shard>) -> Option<Members> {
    shard.map(|s| Members::of(spec, grid, s))
}

/// Refuses a sweep of `shard` whose points, on the current pool's threads, could need
/// more than [`MAX_SWEEP_BYTES`](bbi_sim::MAX_SWEEP_BYTES) at once, naming a thread
/// count that fits (at most one MC or exact point per thread runs at a time); `flag` is
/// the option that sets the thread count (`--threads`, `--cpus-per-task`); `slices`
/// the number of separate runs the points are split into (Slurm shards; 1 for one run).
pub fn check_memory(
    spec: &Spec,
    shard: Option<Shard>,
    slices: u64,
    flag: &str,
) -> Result<(), SweepError> {
    let threads = rayon::current_num_threads();
    let (max_point_bytes, heavy) = peak_point_bytes(spec, &Grid::new(spec), shard, slices);
    let at_once = threads.min(heavy);
    let limit = bbi_sim::MAX_SWEEP_BYTES;
    let total = max_point_bytes * at_once as f64;
    if total <= limit {
        return Ok(());
    }
    let fits = (limit / max_point_bytes).floor().max(1.0);
    Err(SweepError::TooLarge(format!(
        "{flag} {threads}: {at_once} points at once may need {} ({} for the largest \
         point), more than the {} a sweep may use; use {flag} {fits} or fewer",
        bbi_sim::human_bytes(total),
        bbi_sim::human_bytes(max_point_bytes),
        bbi_sim::human_bytes(limit),
    )))
}

/// Batches of earlier runs: the parts if any (flag true), else complete final tables.
fn previous(out: &Path) -> Result<(Vec<TableBatches>, bool), SweepError> {
    let parts = read_parts(out)?;
    if !parts.is_empty() || !ResultsDir::new(out).has_all_tables() {
        return Ok((parts, true));
    }
    let mut tables = Vec::new();
    for t in Table::ALL {
        let read = read_table(&out.join(t.file_name()))?;
        tables.push(
            arrow_select::concat::concat_batches(&t.schema(), &read.batches)
                .map_err(|e| SweepError::format(out.join(t.file_name()), e))?,
        );
    }
    let tables: TableBatches = tables.try_into().expect("one batch per table");
    Ok((vec![tables], false))
}

/// A folder without `sweep.json` is not ours: refuse it unless it is empty (or absent),
/// rather than overwrite what it holds.
pub(crate) fn refuse_foreign_files(out: &Path) -> Result<(), SweepError> {
    const SHOWN: usize = 5;
    let mut names: Vec<String> = match fs::read_dir(out) {
        Ok(entries) => entries
            .map(|e| {
                e.map(|e| e.file_name().to_string_lossy().into_owned())
                    .map_err(|err| SweepError::io(out, err))
            })
            .collect::<Result<_, _>>()?,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(SweepError::io(out, e)),
    };
    names.retain(|n| !ResultsDir::is_layout_entry(n));
    if names.is_empty() {
        return Ok(());
    }
    names.sort();
    let more = names.len().saturating_sub(SHOWN);
    names.truncate(SHOWN);
    Err(SweepError::Conflict(format!(
        "{} is not empty and holds no {MANIFEST} (it holds {}{}), so it is not a results \
         folder of bbi sweep; choose another --out (a new or empty folder)",
        out.display(),
        names.join(", "),
        if more > 0 {
            format!(" and {more} more")
        } else {
            String::new()
        }
    )))
}

/// Checks the folder against the spec and records the spec in `sweep.json`; returns the
/// folder's manifest.
fn prepare(spec: &Spec, opts: &RunOptions<'_>) -> Result<Manifest, SweepError> {
    let out = &opts.out_dir;
    let new = Manifest::new(spec, opts.shard, &opts.provenance);
    if let Some(old) = Manifest::read(out)? {
        if !opts.resume {
            return Err(SweepError::Conflict(format!(
                "{} already holds sweep results (spec {}); pass --resume to finish them or \
                 choose another --out",
                out.display(),
                &old.spec_hash[..12.min(old.spec_hash.len())]
            )));
        }
        if old.spec_hash != new.spec_hash {
            return Err(SweepError::Conflict(format!(
                "refusing to resume {}: the spec changed since it was started ({}; normalized \
                 spec hash {} then, {} now); undo the change or run into a new --out folder",
                out.display(),
                changed_keys(&old.spec, &new.spec),
                &old.spec_hash[..12.min(old.spec_hash.len())],
                &new.spec_hash[..12]
            )));
        }
        if old.shard != new.shard {
            return Err(SweepError::Conflict(format!(
                "refusing to resume {}: it holds shard {}, not {}",
                out.display(),
                old.shard.as_deref().unwrap_or("(all points)"),
                new.shard.as_deref().unwrap_or("(all points)")
            )));
        }
        return Ok(old);
    }
    refuse_foreign_files(out)?;
    fs::create_dir_all(out).map_err(|e| SweepError::io(out, e))?;
    new.write(out)?;
    Ok(new)
}

/// The keys whose values differ between two normalized specs, one level into the
/// parameter maps (`fixed.nu0_ghz`, `dims`): "changed: description".
fn changed_keys(old: &serde_json::Value, new: &serde_json::Value) -> String {
    let (Some(old), Some(new)) = (old.as_object(), new.as_object()) else {
        return "changed: the whole spec".to_owned();
    };
    let mut keys: Vec<String> = Vec::new();
    for (key, value) in new {
        let before = old.get(key);
        if before == Some(value) {
            continue;
        }
        match (before.and_then(|v| v.as_object()), value.as_object()) {
            (Some(a), Some(b)) => keys.extend(
                a.keys()
                    .chain(b.keys())
                    .filter(|k| a.get(*k) != b.get(*k))
                    .map(|k| format!("{key}.{k}"))
                    .collect::<std::collections::BTreeSet<_>>(),
            ),
            _ => keys.push(key.clone()),
        }
    }
    keys.extend(old.keys().filter(|k| !new.contains_key(*k)).cloned());
    if keys.is_empty() {
        // Same values, different hash: a spec written by another version of bbi.
        return "written by another version of bbi".to_owned();
    }
    format!("changed: {}", keys.join(", "))
}

/// Runs a validated spec into `opts.out_dir` on the current rayon pool.
pub fn run_sweep(spec: &Spec, opts: &RunOptions<'_>) -> Result<RunSummary, SweepError> {
    let started_at = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let start = Instant::now();
    validate_points(spec, opts.shard)?;
    let grid = Grid::new(spec);
    let planned = grid.ids(members(spec, &grid, opts.shard).as_ref());
    check_memory(spec, opts.shard, 1, "--threads")?;
    // Held until the run returns: a second writer into the folder is refused, not mixed in.
    let _lock = ResultsDir::new(&opts.out_dir)
        .lock()
        .map_err(SweepError::locked)?;
    let mut manifest = prepare(spec, opts)?;
    let out = &opts.out_dir;
    let (mut done_batches, from_parts) = previous(out)?;
    let todo = still_to_run(out, &done_batches, &planned)?;
    let n_resumed = (planned.len() - todo.len()) as u64;
    if let Some(o) = opts.observer {
        o.started(todo.len() as u64, n_resumed);
    }
    let (new_parts, n_run) = run_points(spec, &grid, &todo, opts)?;
    done_batches.extend(new_parts);
    let interrupted = n_resumed + n_run < planned.len() as u64;
    if !interrupted {
        if let Some(o) = opts.observer {
            o.writing();
        }
        // Nothing new and no parts: the final tables already hold every point.
        if n_run > 0 || from_parts {
            write_tables(out, spec, &opts.provenance, &by_table(&done_batches))?;
        }
        remove_parts(out)?;
    }
    let mut failed: Vec<(u64, String)> =
        done_batches.iter().flat_map(|t| failures(&t[0])).collect();
    failed.sort_by_key(|x| x.0);
    let elapsed_s = start.elapsed().as_secs_f64();
    manifest.runs.push(RunRecord {
        shard: opts.shard.map(|s| s.to_string()),
        started_at: rfc3339_utc(started_at),
        command_line: opts.invocation.command_line.clone(),
        host: opts.invocation.host.clone(),
        threads: rayon::current_num_threads(),
        wall_time_s: elapsed_s,
        points_run: n_run,
        interrupted,
    });
    manifest.write(out)?;
    Ok(RunSummary {
        n_points: planned.len() as u64,
        n_resumed,
        n_run,
        failures: failed,
        interrupted,
        elapsed_s,
    })
}

/// The planned points not in `done_batches`, in plan order; a done point outside the
/// plan means the folder holds another run's points.
fn still_to_run(
    out: &Path,
    done_batches: &[TableBatches],
    planned: &[u64],
) -> Result<Vec<u64>, SweepError> {
    let done: HashSet<u64> = done_batches
        .iter()
        .flat_map(|t| point_ids(&t[0]).values().iter().copied())
        .collect();
    let planned_set: HashSet<u64> = planned.iter().copied().collect();
    if let Some(extra) = done.iter().find(|id| !planned_set.contains(id)) {
        return Err(SweepError::Conflict(format!(
            "{} holds point {extra}, which is not part of this run",
            out.display()
        )));
    }
    Ok(planned
        .iter()
        .copied()
        .filter(|id| !done.contains(id))
        .collect())
}

/// Evaluates `todo` in batches, each written as a part file as soon as it is done, until
/// the cancel flag is set; returns the batches' tables and how many points ran.
fn run_points(
    spec: &Spec,
    grid: &Grid,
    todo: &[u64],
    opts: &RunOptions<'_>,
) -> Result<(Vec<TableBatches>, u64), SweepError> {
    let cancelled = || opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    let new_parts: Mutex<Vec<TableBatches>> = Mutex::new(Vec::new());
    let n_run = std::sync::atomic::AtomicU64::new(0);
    let work = chunks(spec, grid, todo);
    work.par_iter()
        .with_max_len(1)
        .try_for_each(|chunk| -> Result<(), SweepError> {
            if cancelled() {
                return Ok(());
            }
            let outcomes: Vec<_> = chunk
                .par_iter()
                .with_max_len(1)
                .filter_map(|&id| {
                    if cancelled() {
                        return None;
                    }
                    let o = evaluate(spec, grid.point(id));
                    if let Some(obs) = opts.observer {
                        obs.point_done(id, o.error.is_none());
                    }
                    Some(o)
                })
                .collect();
            let Some(first) = outcomes.first() else {
                return Ok(());
            };
            let tables = batches(&outcomes);
            write_part(&opts.out_dir, first.point.id, &tables)?;
            n_run.fetch_add(outcomes.len() as u64, Ordering::Relaxed);
            new_parts
                .lock()
                .expect("no panics hold the lock")
                .push(tables);
            Ok(())
        })?;
    Ok((
        new_parts.into_inner().expect("no panics hold the lock"),
        n_run.into_inner(),
    ))
}

/// The batches of every part, gathered per table in part order.
fn by_table(done_batches: &[TableBatches]) -> BTreeMap<Table, Vec<RecordBatch>> {
    let mut inputs: BTreeMap<Table, Vec<RecordBatch>> = BTreeMap::new();
    for tables in done_batches {
        for (t, b) in Table::ALL.iter().zip(tables) {
            inputs.entry(*t).or_default().push(b.clone());
        }
    }
    inputs
}

/// A human-readable summary of failed points: counts per distinct error, then the first
/// `limit` points with their errors.
pub fn failure_report(failures: &[(u64, String)], limit: usize) -> String {
    let mut by_error: BTreeMap<&str, usize> = BTreeMap::new();
    for (_, e) in failures {
        *by_error.entry(e.as_str()).or_default() += 1;
    }
    let mut counts: Vec<(&str, usize)> = by_error.into_iter().collect();
    counts.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
    let mut lines = vec![format!("{} point(s) failed:", failures.len())];
    lines.extend(
        counts
            .iter()
            .take(limit)
            .map(|(e, n)| format!("  {n} x {e}")),
    );
    let ids: Vec<String> = failures
        .iter()
        .take(limit)
        .map(|f| f.0.to_string())
        .collect();
    lines.push(format!(
        "  point ids: {}{}",
        ids.join(", "),
        if failures.len() > limit { ", ..." } else { "" }
    ));
    lines.join("\n")
}
