//! Section 1: the grid swept, point counts and the headline design numbers.

use polars::prelude::*;

use super::{Builder, Dim, leakage, smearing};
use crate::columns as c;
use crate::context::{Fact, Section, Table};
use crate::dataset::TableKind;
use crate::error::Result;
use crate::format::{pct, sig};

/// Failed points listed individually (the rest are counted).
const MAX_FAILURES: u32 = 20;

pub(crate) fn section(b: &mut Builder) -> Result<Section> {
    let mut s = Section::new(1, "summary", "Summary");
    let points = b.ds.points()?;
    let counts = b.collect(
        TableKind::Points,
        points
            .clone()
            .group_by([col(c::STATUS).cast(DataType::String)])
            .agg([len().alias("n")])
            .sort([c::STATUS], SortMultipleOptions::default()),
    )?;
    let status = b.strs(TableKind::Points, &counts, c::STATUS)?;
    let n = b.f64s(TableKind::Points, &counts, "n")?;
    let total: f64 = n.iter().sum();
    let ok: f64 = status
        .iter()
        .zip(&n)
        .filter(|(s, _)| *s == c::STATUS_OK)
        .map(|(_, n)| n)
        .sum();
    let failed = total - ok;

    s.facts.push(Fact::new("Points", total));
    s.facts.push(Fact::new("Completed", ok));
    s.facts.push(Fact::new("Failed", failed));
    let dims = b.dims();
    let axes: Vec<String> = dims
        .iter()
        .map(|d| match d {
            Dim::Axis(p) => format!("{} ({})", p.name, p.values.len()),
            Dim::Zip(z) => format!("{} zipped ({})", z.label(), z.tuples.len()),
        })
        .collect();
    s.facts.push(Fact::new(
        "Axes",
        if axes.is_empty() {
            "none (a single point)".to_string()
        } else {
            axes.join(" × ")
        },
    ));
    s.facts.push(Fact::new(
        "Reference ℓ",
        match b.ref_ell {
            Some(used) if (used - b.opts.reference_ell).abs() > 1e-9 => format!(
                "{} (nearest grid value to the requested {})",
                sig(used, 4),
                sig(b.opts.reference_ell, 4)
            ),
            Some(used) => sig(used, 4),
            None => "no ℓ grid".to_string(),
        },
    ));
    s.facts.push(Fact::new(
        "Leakage threshold",
        sig(b.opts.leakage_threshold, 3),
    ));

    let fixed: Vec<_> = b.grid.iter().filter(|p| p.values.len() == 1).collect();
    let mut axes_table = Table::new("Grid swept", &["parameter", "unit", "values", "count"]);
    axes_table.rows = dims
        .iter()
        .map(|d| match d {
            Dim::Axis(p) => vec![
                p.name.clone(),
                c::unit(&p.name).to_string(),
                p.values
                    .iter()
                    .map(ToString::to_string)
                    .collect::<Vec<_>>()
                    .join(", "),
                p.values.len().to_string(),
            ],
            Dim::Zip(z) => vec![
                format!("{} zipped", z.label()),
                if z.names.iter().all(|n| c::unit(n).is_empty()) {
                    String::new()
                } else {
                    let units: Vec<&str> = z
                        .names
                        .iter()
                        .map(|n| Some(c::unit(n)).filter(|u| !u.is_empty()).unwrap_or("—"))
                        .collect();
                    format!("({})", units.join(", "))
                },
                (0..z.tuples.len())
                    .map(|i| z.tuple_text(i))
                    .collect::<Vec<_>>()
                    .join(", "),
                z.tuples.len().to_string(),
            ],
        })
        .collect();
    let mut fixed_table = Table::new(
        format!("Fixed parameters ({})", fixed.len()),
        &["parameter", "unit", "value"],
    );
    fixed_table.rows = fixed
        .iter()
        .map(|p| {
            vec![
                p.name.clone(),
                c::unit(&p.name).to_string(),
                p.values[0].to_string(),
            ]
        })
        .collect();
    fixed_table.collapsed = true;
    s.tables.extend([axes_table, fixed_table]);

    let mut reading = vec![format!(
        "This sweep evaluated {} design points, {} of which completed{}.",
        total,
        ok,
        if failed > 0.0 {
            format!(" and {failed} failed (listed below)")
        } else {
            String::new()
        }
    )];

    if let Some(rows) = smearing::noise_rows(b)? {
        let ell = sig(b.ref_ell.unwrap_or(f64::NAN), 4);
        let mut t = Table::new(
            format!("Bandwidth minimizing the noise term (0.20/b)·K_sp at ℓ = {ell}"),
            &[
                "beam FWHM (deg)",
                "bandpass",
                "optimal b",
                "(0.20/b)·K_sp",
                "K_sp",
                "note",
            ],
        );
        let best = smearing::optima(&rows);
        for o in &best {
            t.rows.push(vec![
                sig(o.row.fwhm, 4),
                o.row.bandpass.clone(),
                pct(o.row.bandwidth),
                sig(o.row.noise(), 4),
                sig(o.row.k_sp, 4),
                if o.at_edge {
                    "at the edge of the swept range".to_string()
                } else {
                    String::new()
                },
            ]);
        }
        if !best.is_empty() {
            reading.push(
                format!(
                    "The noise term (0.20/b)·K_sp at ℓ = {ell} is lowest at {}. {}",
                    smearing::optima_text(b, &best),
                    smearing::edge_text(&best)
                )
                .trim_end()
                .to_string(),
            );
        }
        s.tables.push(t);
    }

    let reference_b = b.param(c::BANDWIDTH).map(|p| p.reference.to_string());
    if let (Some(at100), Some(at150)) = (smearing::ksp_at(b, 100.0)?, smearing::ksp_at(b, 150.0)?) {
        let bw = reference_b
            .as_deref()
            .and_then(|v| v.parse::<f64>().ok())
            .map_or_else(|| "20%".to_string(), pct);
        let mut t = Table::new(
            format!("Smearing penalty K_sp of the {bw} band"),
            &[
                "beam FWHM (deg)",
                "bandpass",
                &format!("K_sp at ℓ = {}", sig(at100.0, 4)),
                &format!("K_sp at ℓ = {}", sig(at150.0, 4)),
            ],
        );
        for ((fwhm, bp, k100), (_, _, k150)) in at100.1.iter().zip(&at150.1) {
            t.rows.push(vec![
                sig(*fwhm, 4),
                bp.clone(),
                sig(*k100, 4),
                sig(*k150, 4),
            ]);
        }
        // The reading quotes the reference beam and band shape.
        let reference = |name: &str| b.param(name).map(|p| p.reference.to_string());
        let (ref_fwhm, ref_bp) = (reference(c::FWHM_DEG), reference(c::BANDPASS));
        let pick = at100
            .1
            .iter()
            .position(|(f, bp, _)| {
                ref_fwhm.as_deref().is_none_or(|r| r == sig(*f, 6))
                    && ref_bp.as_deref().is_none_or(|r| r == bp)
            })
            .unwrap_or(0);
        if let (Some((fwhm, bp, k100)), Some((_, _, k150))) = (at100.1.get(pick), at150.1.get(pick))
        {
            reading.push(format!(
                "On the {}° beam, a {bw} {bp} band multiplies the noise by K_sp = {} at ℓ = {} \
                 and {} at ℓ = {}.",
                sig(*fwhm, 3),
                sig(*k100, 3),
                sig(at100.0, 4),
                sig(*k150, 3),
                sig(at150.0, 4)
            ));
        }
        s.tables.push(t);
    }

    let leaks = leakage::leak_rows(b)?;
    if leaks.is_empty() {
        reading.push("No Monte-Carlo was run, so leakage requirements are not available.".into());
    } else {
        let thr = b.opts.leakage_threshold;
        for (group, first, _) in leakage::requirement(&leaks, thr) {
            reading.push(match first {
                Some((n, _)) => format!(
                    "With the {group}, {} sub-band{} bring{} leakage below {}.",
                    sig(n, 3),
                    if n > 1.0 { "s" } else { "" },
                    if n > 1.0 { "" } else { "s" },
                    sig(thr, 3)
                ),
                None => format!(
                    "With the {group}, no swept number of sub-bands brings leakage below {}.",
                    sig(thr, 3)
                ),
            });
        }
        s.tables.push(leakage::requirement_table(&leaks, thr));
    }

    if failed > 0.0 {
        let df = b.collect(
            TableKind::Points,
            points
                .filter(col(c::STATUS).cast(DataType::String).neq(lit(c::STATUS_OK)))
                .select([col(c::POINT_ID), col(c::ERROR)])
                .sort([c::POINT_ID], SortMultipleOptions::default())
                .limit(MAX_FAILURES),
        )?;
        let ids = b.strs(TableKind::Points, &df, c::POINT_ID)?;
        let errors = b.strs(TableKind::Points, &df, c::ERROR)?;
        let mut t = Table::new(
            format!("Failed points (first {MAX_FAILURES} by point_id)"),
            &["point_id", "error"],
        );
        t.rows = ids
            .into_iter()
            .zip(errors)
            .map(|(i, e)| vec![i, e])
            .collect();
        s.tables.push(t);
    }
    s.reading = reading.join(" ");
    Ok(s)
}
