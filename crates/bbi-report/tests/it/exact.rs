//! The exact stage in the report: the r section's ranking, figures and prose, and the
//! exact expectation drawn beside the Monte-Carlo spectra.

use bbi_report::{Dataset, Figure, ReportContext, Section, Table, build};

use crate::support::{ALL, options, tmp, write_fixture};

fn report(name: &str, r_threshold: f64) -> ReportContext {
    let dir = write_fixture(&tmp(name), 1, ALL);
    let ds = Dataset::open(&[dir]).unwrap();
    let mut opts = options();
    opts.r_threshold = r_threshold;
    build(&ds, &opts).unwrap().0
}

fn section<'c>(ctx: &'c ReportContext, id: &str) -> &'c Section {
    ctx.sections.iter().find(|s| s.id == id).unwrap()
}

fn fact(s: &Section, label: &str) -> String {
    s.facts
        .iter()
        .find(|f| f.label == label)
        .unwrap()
        .value
        .clone()
}

fn figure<'s>(s: &'s Section, slug: &str) -> &'s Figure {
    s.figures
        .iter()
        .find(|f| f.id.ends_with(slug))
        .unwrap_or_else(|| panic!("figure {slug}"))
}

/// The cell of `table` in the row whose first cell is `row` and the column `column`.
fn cell(table: &Table, row: &str, column: &str) -> String {
    let k = table
        .columns
        .iter()
        .position(|c| c == column)
        .unwrap_or_else(|| panic!("column {column} in {:?}", table.columns));
    table
        .rows
        .iter()
        .find(|r| r[0] == row)
        .unwrap_or_else(|| panic!("row {row}"))[k]
        .clone()
}

fn strings(cells: &[&str]) -> Vec<String> {
    cells.iter().map(ToString::to_string).collect()
}

#[test]
fn r_section_ranks_the_designs_under_the_threshold() {
    let ctx = report("r-ranking", 1e-3);
    let r = section(&ctx, "r");
    assert!(r.absent.is_none());
    // 48 points on the 15° beam ran the exact stage, one of them failed.
    assert_eq!(fact(r, "Designs with exact results"), "47");
    // Constant law: all 24; linear law: n = 4 at 10–30% (Gaussian) and 10–20% (top-hat).
    assert_eq!(fact(r, "Under the threshold"), "29 of 47");
    assert_eq!(
        fact(r, "Smallest σ(r) under it"),
        "0.1 (constant law, 40% gaussian band, n = 1, 2, 4)"
    );
    let best = &r.tables[0];
    assert_eq!(
        best.rows,
        [
            strings(&[
                "40%",
                "gaussian",
                "1, 2, 4",
                "constant",
                "auto",
                "-1.50e-16 to 1.50e-16",
                "0.1",
                "1"
            ]),
            // σ(r) = 0.04/0.3, r = −2·0.3²/4⁴, penalty 1 + 0.1·4·3·1.3.
            strings(&[
                "30%", "gaussian", "4", "linear", "auto", "-7.03e-4", "0.1333", "2.56"
            ]),
        ]
    );
    let ranked = &r.tables[1];
    assert!(
        ranked.caption.starts_with("The 29 of 47 designs"),
        "{}",
        ranked.caption
    );
    assert_eq!(
        ranked.rows.len(),
        13,
        "designs differing only in n share a row"
    );
    let order: Vec<(&str, &str, &str)> = ranked
        .rows
        .iter()
        .take(5)
        .map(|row| (row[1].as_str(), row[2].as_str(), row[4].as_str()))
        .collect();
    // By σ(r), the constant law first where σ(r) ties (smaller noise penalty).
    assert_eq!(
        order,
        [
            ("40%", "gaussian", "constant"),
            ("40%", "tophat", "constant"),
            ("30%", "gaussian", "constant"),
            ("30%", "gaussian", "linear"),
            ("30%", "tophat", "constant"),
        ]
    );
    assert!(!ranked.collapsed);
}

#[test]
fn r_section_says_which_design_to_choose_and_what_sigma_r_leaves_out() {
    let ctx = report("r-reading", 1e-3);
    let reading = &section(&ctx, "r").reading;
    for want in [
        "With the constant law, 24 of 24 designs keep |r_spurious| below 0.001; the smallest \
         σ(r) among them, 0.1, comes with a 40% gaussian band, n = 1, 2, 4 (these n give \
         the same σ(r) and noise penalty 1; r_spurious from -1.50e-16 to 1.50e-16).",
        "With the linear law, 5 of 23 designs keep |r_spurious| below 0.001; the smallest σ(r) \
         among them, 0.133, comes with a 30% gaussian band, n = 4 (r_spurious = -7.03e-4, \
         noise penalty 2.56). Bands wider than 30% exceed the threshold at every n swept (at \
         40% the smallest is r_spurious = -0.00125, n = 4).",
        "with NET_20% = 300 μK√s and t = 3.156e7 s ≈ 1 yr (the registry defaults, columns \
         net_bi_20_uk_sqrt_s and observing_time_s of points.parquet)",
        "Among the designs under the threshold it reaches 2.56 (linear law, 30% gaussian band, \
         n = 4)",
    ] {
        assert!(reading.contains(want), "{want}\nin\n{reading}");
    }
}

#[test]
fn r_threshold_changes_the_choice() {
    let ctx = report("r-threshold", 1e-2);
    let r = section(&ctx, "r");
    // Delay lines at 40%: n = 4 fakes r = −2·0.4²/4⁴ = −1.25e-3, now under the threshold.
    assert_eq!(
        r.tables[0].rows[1],
        strings(&[
            "40%", "gaussian", "4", "linear", "auto", "-0.00125", "0.1", "2.68"
        ])
    );
    assert_eq!(fact(r, "r threshold"), "0.01");
    let ctx = report("r-threshold-tiny", 1e-20);
    let r = section(&ctx, "r");
    assert_eq!(fact(r, "Under the threshold"), "0 of 47");
    assert!(r.tables[0].rows.is_empty());
    assert!(
        r.reading.contains(
            "With the linear law, no design keeps |r_spurious| below 1.00e-20; at the widest \
             band the smallest is r_spurious = -0.00125 (40% gaussian band, n = 4)."
        ),
        "{}",
        r.reading
    );
}

#[test]
fn r_figures_are_small_multiples_per_phase_law() {
    let ctx = report("r-figures", 1e-3);
    let r = section(&ctx, "r");
    let ids: Vec<&str> = r.figures.iter().map(|f| f.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "fig6-r-spurious",
            "fig6-sigma-r",
            "fig6-exact-leakage",
            "fig6-eb-leakage"
        ]
    );
    let spurious = figure(r, "r-spurious");
    // The figures hold the band shape at its reference; the tables rank both.
    assert!(
        spurious
            .caption
            .contains("Other swept parameters at bandpass = gaussian."),
        "{}",
        spurious.caption
    );
    assert!(
        spurious.caption.contains(
            "In the constant law panel, |r_spurious| ≤ 1.5e-16 is rounding (no spurious B \
             modes), drawn as triangles on the bottom edge."
        ),
        "{}",
        spurious.caption
    );
    // |r_spurious| of the linear law at 20%, n = 4: 2·0.2²/4⁴.
    assert_eq!(
        cell(&spurious.table, "0.2", "linear law: n = 4"),
        "3.1250e-4"
    );
    assert_eq!(spurious.table.rows.len(), 4, "one row per bandwidth");
    let sigma = figure(r, "sigma-r");
    assert!(
        sigma
            .caption
            .contains("σ(r) is the same for every n and phase law")
    );
    assert_eq!(cell(&sigma.table, "0.1", "constant law: n = 2"), "0.4");
    let leakage = figure(r, "exact-leakage");
    // Linear law: 0.5·b/n³.
    assert_eq!(cell(&leakage.table, "0.4", "linear law: n = 2"), "0.025");
    let eb = figure(r, "eb-leakage");
    assert_eq!(cell(&eb.table, "0.3", "linear law: n = 1"), "0.009");
}

#[test]
fn mc_figures_draw_the_exact_expectation() {
    let ctx = report("mc-exact", 1e-3);
    let mc = section(&ctx, "mc");
    // Point 25: delay lines with the monochromatic matrix; the exact EE is 1 + 24 times
    // its true band power, drawn at the Monte-Carlo input 20·(100/40)² = 125 times that.
    let spectra = figure(mc, "p25-monochromatic-spectra");
    assert_eq!(cell(&spectra.table, "40", "EE exact expectation"), "3125");
    assert_eq!(cell(&spectra.table, "40", "EE reconstructed"), "3250");
    assert!(
        spectra
            .caption
            .contains("Dashed: the exact stage's expectation")
    );
    let errors = figure(mc, "p25-monochromatic-relerr");
    assert_eq!(cell(&errors.table, "40", "EE exact"), "24");
    assert_eq!(cell(&errors.table, "40", "TT exact"), "0.002");
    // The summary table: 24 in units of σ = 1/√10.
    let summary = &mc.tables[0];
    let row = summary
        .rows
        .iter()
        .find(|r| r[0] == "25" && r[3] == "EE")
        .unwrap();
    assert_eq!(row[6], "75.9");
    assert!(
        mc.reading
            .contains("5 of the 5 runs are of points that also ran the exact stage"),
        "{}",
        mc.reading
    );
}
