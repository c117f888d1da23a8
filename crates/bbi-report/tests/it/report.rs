//! The fixture dataset renders into a complete, self-contained report.

use std::fmt::Write as _;
use std::path::Path;

use bbi_report::{Dataset, Formats, ReportContext, Section, Svg, Templates, build, write_report};

use crate::support::{self, ALL, Tables, options, tmp, write_fixture};

fn report_of(dir: &Path) -> (ReportContext, Vec<Svg>) {
    let ds = Dataset::open(&[dir.to_path_buf()]).unwrap();
    build(&ds, &options()).unwrap()
}

fn section<'c>(ctx: &'c ReportContext, id: &str) -> &'c Section {
    ctx.sections.iter().find(|s| s.id == id).unwrap()
}

/// Every attribute value that names a resource (src=, href=, xlink:href=, url(...)).
fn resource_references(html: &str) -> Vec<String> {
    let mut refs = Vec::new();
    for attr in ["src=\"", "href=\"", "src='", "href='", "url("] {
        let mut rest = html;
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            let end = rest.find(['"', '\'', ')']).unwrap_or(rest.len());
            refs.push(rest[..end].to_string());
        }
    }
    refs
}

/// Checks that every element is closed in order (void and self-closing ones excepted):
/// the page parses as a tree. Returns the number of elements.
fn check_well_formed(html: &str) -> usize {
    const VOID: [&str; 6] = ["meta", "br", "hr", "img", "input", "link"];
    let mut stack: Vec<String> = Vec::new();
    let mut count = 0;
    let mut rest = html;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        let end = rest.find('>').expect("unterminated tag");
        let tag = &rest[..end];
        rest = &rest[end + 1..];
        if tag.starts_with('!') {
            continue; // doctype
        }
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack
                .pop()
                .unwrap_or_else(|| panic!("</{name}> closes nothing"));
            assert_eq!(open, name.trim(), "</{name}> closes <{open}>");
            continue;
        }
        let name: String = tag
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
            .collect();
        count += 1;
        if !(tag.ends_with('/') || VOID.contains(&name.as_str())) {
            stack.push(name);
        }
    }
    assert!(stack.is_empty(), "unclosed: {stack:?}");
    count
}

#[test]
fn fixture_html_is_complete_and_self_contained() {
    let dir = write_fixture(&tmp("html"), 1, ALL);
    let (ctx, svgs) = report_of(&dir);
    let out = tmp("html-out");
    let written = write_report(
        &ctx,
        &svgs,
        &Templates::embedded().unwrap(),
        &out,
        Formats::parse("html,md").unwrap(),
        true,
    )
    .unwrap();
    assert!(written.iter().any(|p| p.ends_with("index.html")));
    assert!(written.iter().any(|p| p.ends_with("report.md")));
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(check_well_formed(&html) > 1000);

    // The eight sections, in order, each with its heading.
    let ids = [
        "summary",
        "smearing",
        "kernels",
        "subbands",
        "leakage",
        "r",
        "mc",
        "provenance",
    ];
    let mut at = 0;
    for id in ids {
        let pos = html[at..]
            .find(&format!("<section id=\"{id}\""))
            .unwrap_or_else(|| panic!("section {id} missing or out of order"));
        at += pos;
    }
    // Every figure inlined as SVG, each with its collapsible table.
    let figures = ctx.sections.iter().map(|s| s.figures.len()).sum::<usize>();
    assert_eq!(svgs.len(), figures);
    // 5 smearing + 2 kernels + 2 sub-band + 1 leakage + 4 r + 2 × 5 MC runs (6 MC points,
    // one failed).
    assert_eq!(figures, 5 + 2 + 2 + 1 + 4 + 10);
    assert_eq!(html.matches("<svg").count(), figures);
    assert_eq!(html.matches("<figure").count(), figures);
    assert!(html.matches("<details").count() >= figures);
    for s in &svgs {
        assert!(out.join(&s.file).is_file(), "{} written", s.file);
    }
    // No resource is fetched: only in-page anchors. (xmlns is a namespace name, not a fetch.)
    let refs = resource_references(&html);
    assert!(!refs.is_empty(), "the table of contents links to anchors");
    for r in &refs {
        assert!(r.starts_with('#'), "external resource reference {r:?}");
    }
    assert!(!html.contains("<link"), "no stylesheet links");
    assert!(!html.contains("<script"), "no scripts");
    assert!(!html.contains("@import"));

    // The markdown references the SVG files beside it.
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for s in &svgs {
        assert!(
            md.contains(&format!("]({})", s.file)),
            "{} referenced",
            s.file
        );
    }
    // The context dump is the same context.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("context.json")).unwrap()).unwrap();
    assert_eq!(json["sweep_name"], "fixture");
    assert_eq!(json["sections"].as_array().unwrap().len(), 9);
}

#[test]
fn headline_numbers_come_from_the_tables() {
    let dir = write_fixture(&tmp("headline"), 1, ALL);
    let (ctx, _) = report_of(&dir);
    let summary = section(&ctx, "summary");
    let fact = |label: &str| {
        summary
            .facts
            .iter()
            .find(|f| f.label == label)
            .unwrap()
            .value
            .clone()
    };
    assert_eq!(fact("Points"), "96");
    assert_eq!(fact("Failed"), "1");
    assert_eq!(fact("Reference ℓ"), "100");

    // Optimum bandwidth per beam: the argmin over the fixture's rows of (0.20/b)·K_sp at ℓ = 100,
    // recomputed here from the fixture's closed forms.
    let optimum = summary
        .tables
        .iter()
        .find(|t| t.caption.starts_with("Bandwidth minimizing"))
        .unwrap();
    assert_eq!(optimum.rows.len(), 4, "two beams × two band shapes");
    for row in &optimum.rows {
        let fwhm: f64 = row[0].parse().unwrap();
        let best = support::BANDWIDTHS
            .iter()
            .copied()
            .min_by(|a, b| {
                let n = |x: f64| 0.2 / x * support::kappa1(&row[1], x, fwhm, 100.0).powf(1.5);
                n(*a).total_cmp(&n(*b))
            })
            .unwrap();
        assert_eq!(row[3], format!("{}%", best * 100.0), "{row:?}");
        // The continuous b* is the table's (the fixture's closed form), not the grid's.
        let pt = support::Pt {
            id: 0,
            bandwidth: 0.2,
            bandpass: if row[1] == "tophat" {
                "tophat"
            } else {
                "gaussian"
            },
            n_subbands: 1,
            law: "constant",
            fwhm,
            kernel_model: "approximate",
        };
        let b_star = pt.optimal_bandwidth(100.0).unwrap();
        assert_eq!(row[2], format!("{:.1}%", b_star * 100.0), "{row:?}");
    }
    // K_sp of the 20% band at ℓ = 100 and 150, 15° Gaussian: κ1^{3/2}.
    let ksp = summary
        .tables
        .iter()
        .find(|t| t.caption.contains("Smearing penalty K_sp of the 20% band"))
        .unwrap();
    let row = ksp
        .rows
        .iter()
        .find(|r| r[0] == "15" && r[1] == "gaussian")
        .unwrap();
    let expect = |l: f64| support::kappa1("gaussian", 0.2, 15.0, l).powf(1.5);
    assert!((row[2].parse::<f64>().unwrap() - expect(100.0)).abs() < 1e-3);
    assert!((row[3].parse::<f64>().unwrap() - expect(150.0)).abs() < 1e-3);

    // Sub-bands needed: linear law leaks 0.08/n³ → n = 1 (0.08), 2 (0.01), 4 (1.25e-3):
    // never below 1e-3; constant law: n = 1 already.
    let req = summary
        .tables
        .iter()
        .find(|t| t.caption.starts_with("Smallest number of sub-bands"))
        .unwrap();
    assert_eq!(req.rows[0], vec!["constant law", "1", "3.00e-14"]);
    assert_eq!(
        req.rows[1],
        vec!["linear law", "not reached", "lowest 0.00125"]
    );
}

#[test]
fn threshold_changes_the_requirement() {
    let dir = write_fixture(&tmp("threshold"), 1, ALL);
    let ds = Dataset::open(&[dir]).unwrap();
    let mut opts = options();
    // Linear law: 0.08 at n = 1; n = 2 failed; 1.25e-3 at n = 4.
    opts.leakage_threshold = 0.01;
    let (ctx, _) = build(&ds, &opts).unwrap();
    assert_eq!(
        section(&ctx, "leakage").tables[0].rows[1],
        vec!["linear law", "4", "0.00125"]
    );
    opts.leakage_threshold = 0.1;
    let (ctx, _) = build(&ds, &opts).unwrap();
    assert_eq!(
        section(&ctx, "leakage").tables[0].rows[1],
        vec!["linear law", "1", "0.08"]
    );
}

#[test]
fn sharded_dataset_gives_the_same_report() {
    let merged = write_fixture(&tmp("merged"), 1, ALL);
    let sharded = write_fixture(&tmp("sharded"), 3, ALL);
    let (a, svg_a) = report_of(&merged);
    let (b, svg_b) = report_of(&sharded);
    // Only provenance (folder names, part count) differs.
    for (sa, sb) in a
        .sections
        .iter()
        .zip(&b.sections)
        .filter(|(s, _)| s.id != "provenance")
    {
        assert_eq!(
            serde_json::to_string(sa).unwrap(),
            serde_json::to_string(sb).unwrap(),
            "section {}",
            sa.id
        );
    }
    assert_eq!(svg_a.len(), svg_b.len());
    let parts = section(&b, "provenance")
        .facts
        .iter()
        .find(|f| f.label == "Results")
        .unwrap()
        .value
        .clone();
    assert!(parts.contains("3 parts, sharded"), "{parts}");
}

#[test]
fn absent_data_is_stated_in_one_line() {
    let dir = write_fixture(
        &tmp("analytic-only"),
        1,
        Tables {
            kernels: false,
            mc: false,
            exact: false,
        },
    );
    let (ctx, _) = report_of(&dir);
    let kernels = section(&ctx, "kernels");
    assert!(
        kernels
            .absent
            .as_deref()
            .unwrap()
            .contains("kernels.parquet absent")
    );
    assert!(
        section(&ctx, "mc")
            .absent
            .as_deref()
            .unwrap()
            .contains("did not run the mc stage")
    );
    // The leakage scalars are still in points.parquet, so the leakage section stays.
    assert!(section(&ctx, "leakage").absent.is_none());
    assert_eq!(
        section(&ctx, "r").absent.as_deref(),
        Some("No exact results in this dataset (the sweep did not run the exact stage).")
    );
    let md = Templates::embedded().unwrap().markdown(&ctx).unwrap();
    let mc = section(&ctx, "mc");
    let heading = format!("## {}. {}\n\n", mc.number, mc.title);
    assert!(md.contains(&format!("{heading}*No Monte-Carlo spectra in this dataset")));
}

#[test]
fn missing_folder_is_a_clear_error() {
    let err = Dataset::open(&[tmp("does-not-exist")])
        .unwrap_err()
        .to_string();
    assert!(err.contains("does-not-exist"), "{err}");
    let empty = tmp("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let err = Dataset::open(&[empty]).unwrap_err().to_string();
    assert!(err.contains("no results found"), "{err}");
}

/// The fixture's markdown report; the fixture lives under the target dir, whose absolute
/// path differs between machines, so it reads `[FIXTURE]`.
fn fixture_markdown(name: &str) -> (ReportContext, String) {
    let dir = write_fixture(&tmp(name), 1, ALL);
    let (ctx, _) = report_of(&dir);
    let md = Templates::embedded().unwrap().markdown(&ctx).unwrap();
    let md = md.replace(&dir.display().to_string(), "[FIXTURE]");
    (ctx, md)
}

/// Where the heading of section `s` starts in `md` (at the start of a line).
fn heading_at(md: &str, s: &Section) -> usize {
    let heading = format!("\n## {}. {}\n", s.number, s.title);
    md.find(&heading)
        .unwrap_or_else(|| panic!("no heading {heading:?}"))
        + 1
}

/// The markdown cut at the section headings: the frame (title, the blank lines between
/// sections, footer) with a line `[section <id>]` in place of each section, and each
/// section's text. A section's trailing blank lines stay in the frame, because insta
/// ignores trailing whitespace.
fn split_sections(md: &str, ctx: &ReportContext) -> (String, Vec<(String, String)>) {
    let mut frame = String::new();
    let mut parts = Vec::new();
    let mut rest = md;
    for (i, s) in ctx.sections.iter().enumerate() {
        let start = heading_at(rest, s);
        frame.push_str(&rest[..start]);
        rest = &rest[start..];
        let end = match ctx.sections.get(i + 1) {
            Some(next) => heading_at(rest, next),
            // The footer starts at its horizontal rule.
            None => rest.rfind("\n---\n").map_or(rest.len(), |at| at + 1),
        };
        let text = rest[..end].trim_end();
        let _ = write!(frame, "[section {}]", s.id);
        parts.push((s.id.clone(), text.to_string()));
        rest = &rest[text.len()..];
    }
    frame.push_str(rest);
    (frame, parts)
}

/// The frame with each `[section <id>]` replaced by that section's text, in order.
fn join_sections(frame: &str, parts: &[(String, String)]) -> String {
    let mut whole = String::new();
    let mut rest = frame;
    for (id, text) in parts {
        let (before, after) = rest
            .split_once(&format!("[section {id}]"))
            .unwrap_or_else(|| panic!("no [section {id}] in the frame"));
        whole.push_str(before);
        whole.push_str(text);
        rest = after;
    }
    whole.push_str(rest);
    whole
}

#[test]
fn markdown_snapshots_one_per_section() {
    let (ctx, md) = fixture_markdown("snapshot");
    let (frame, parts) = split_sections(&md, &ctx);
    assert_eq!(parts.len(), ctx.sections.len());
    // Together the snapshots are the whole document, byte for byte.
    assert_eq!(join_sections(&frame, &parts), md);
    // Every snapshot is compared (and a changed one written as `.snap.new`) before the
    // test fails.
    let changed: Vec<&str> = std::iter::once(("frame", frame.as_str()))
        .chain(parts.iter().map(|(id, text)| (id.as_str(), text.as_str())))
        .filter(|(id, text)| {
            std::panic::catch_unwind(|| {
                insta::assert_snapshot!(format!("fixture_md_{id}"), text);
            })
            .is_err()
        })
        .map(|(id, _)| id)
        .collect();
    assert!(
        changed.is_empty(),
        "changed markdown snapshots: {changed:?}"
    );
}

#[test]
fn templates_folder_overrides_the_embedded_templates() {
    let dir = write_fixture(&tmp("templates"), 1, ALL);
    let (ctx, _) = report_of(&dir);
    let custom = tmp("custom-templates");
    std::fs::create_dir_all(&custom).unwrap();
    std::fs::write(
        custom.join("report.md"),
        "Custom: {{ ctx.sweep_name }} has {{ ctx.sections | length }} sections\n",
    )
    .unwrap();
    let md = Templates::from_dir(&custom)
        .unwrap()
        .markdown(&ctx)
        .unwrap();
    assert_eq!(md, "Custom: fixture has 9 sections\n");
    // The files it does not override come from the embedded set.
    let html = Templates::from_dir(&custom).unwrap().html(&ctx, &[]);
    assert!(html.is_err(), "the embedded page needs every figure's SVG");
    let err = Templates::from_dir(&custom.join("nope"))
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("nope"), "{err}");
}

#[test]
fn zip_group_is_one_dimension_and_pins_its_tuple() {
    let dir = support::write_zipped_fixture(&tmp("zipped"));
    let (ctx, _) = report_of(&dir);
    let summary = section(&ctx, "summary");
    let axes = &summary
        .facts
        .iter()
        .find(|f| f.label == "Axes")
        .unwrap()
        .value;
    assert_eq!(
        axes,
        "bandwidth (4) × bandpass (2) × n_subbands (3) × (fwhm_deg, kernel_model) zipped (2) × phase_law (2)"
    );
    let grid = summary
        .tables
        .iter()
        .find(|t| t.caption == "Grid swept")
        .unwrap();
    assert!(
        grid.rows.contains(&vec![
            "(fwhm_deg, kernel_model) zipped".to_string(),
            "(deg, —)".to_string(),
            "(15, approximate), (20, refined)".to_string(),
            "2".to_string(),
        ]),
        "{:?}",
        grid.rows
    );
    let smearing = section(&ctx, "smearing");
    let caption = |slug: &str| {
        smearing
            .figures
            .iter()
            .find(|f| f.id.ends_with(slug))
            .unwrap_or_else(|| panic!("figure {slug}"))
            .caption
            .clone()
    };
    // K_sp at the reference tuple; the ℓ shift at the tuple holding kernel_model = refined.
    assert!(
        caption("ksp").contains("(fwhm_deg, kernel_model) = (15, approximate)"),
        "{}",
        caption("ksp")
    );
    assert!(
        caption("ell-shift").contains("(fwhm_deg, kernel_model) = (20, refined)"),
        "{}",
        caption("ell-shift")
    );
    // The shift plotted is the refined points' (fixture: −0.02·b·ℓ at the 20° beam).
    let shift = smearing
        .figures
        .iter()
        .find(|f| f.id.ends_with("ell-shift"))
        .unwrap();
    let row = shift.table.rows.iter().find(|r| r[0] == "100").unwrap();
    let col = shift
        .table
        .columns
        .iter()
        .position(|c| c == "Gaussian bands: b = 20%")
        .unwrap();
    assert_eq!(row[col], "-0.4");
    // Freeing fwhm_deg (trade-off figure) lets kernel_model vary with it, and says so.
    assert!(
        caption("tradeoff").contains("kernel_model varies with fwhm_deg"),
        "{}",
        caption("tradeoff")
    );
}

#[test]
fn folders_of_different_sweeps_are_refused() {
    let a = write_fixture(&tmp("sweep-a"), 1, ALL);
    let b = support::write_fixture_hashed(&tmp("sweep-b"), 2, ALL, "0ther5weep");
    let err = Dataset::open(&[a.clone(), b.clone()]).unwrap_err();
    assert!(err.is_bad_input());
    let text = err.to_string();
    assert_eq!(text.lines().count(), 1, "{text}");
    for want in [
        a.display().to_string(),
        b.join("shards").join("0").display().to_string(),
        "[f1x7u5e]".to_string(),
        "[0ther5weep]".to_string(),
    ] {
        assert!(text.contains(&want), "{want} in {text}");
    }
    // Shards of one sweep given explicitly still open as one dataset.
    let shards = [b.join("shards").join("0"), b.join("shards").join("1")];
    assert_eq!(Dataset::open(&shards).unwrap().parts.len(), 2);
    // The same sweep twice (a merged folder beside its own shards) would count points twice.
    let a_shards = write_fixture(&tmp("sweep-a-shards"), 2, ALL);
    let err = Dataset::open(&[a.clone(), a_shards]).unwrap_err();
    assert!(err.is_bad_input());
    assert!(
        err.to_string()
            .starts_with("96 point(s) appear in more than one"),
        "{err}"
    );
    // A folder of unrelated results folders is not searched.
    let parent = tmp("unrelated");
    std::fs::create_dir_all(&parent).unwrap();
    write_fixture(&parent.join("one"), 1, ALL);
    let err = Dataset::open(&[parent]).unwrap_err().to_string();
    assert!(err.contains("no results found"), "{err}");
}

#[test]
fn fixture_tables_follow_the_results_contract() {
    use bbi_results::schema::Table;
    use polars::prelude::{DataType, ParquetReader, SerReader as _};
    let dir = write_fixture(&tmp("contract"), 1, ALL);
    for table in Table::ALL {
        let path = dir.join(table.file_name());
        let file = std::fs::File::open(&path).unwrap();
        let df = ParquetReader::new(file).finish().unwrap();
        let written: Vec<(String, DataType)> = df
            .schema()
            .iter()
            .map(|(name, dtype)| (name.to_string(), dtype.clone()))
            .collect();
        let contract: Vec<(String, DataType)> = table
            .columns()
            .iter()
            .map(|c| (c.name.to_owned(), support::polars_type(c.ty)))
            .collect();
        assert_eq!(written, contract, "{}", table.name());
    }
    let ds = Dataset::open(&[dir]).unwrap();
    assert_eq!(
        ds.spec,
        Some(support::spec(false)),
        "the recorded spec reads back"
    );
}

/// The error of opening `roots`, as text.
fn open_error(roots: &[std::path::PathBuf]) -> String {
    Dataset::open(roots).unwrap_err().to_string()
}

#[test]
fn part_of_a_sweep_is_refused_as_merge_would() {
    let dir = write_fixture(&tmp("two-of-three"), 3, ALL);
    let shards = dir.join("shards");
    let err = open_error(&[shards.join("0"), shards.join("1")]);
    assert!(err.contains("of the 96 points of sweep fixture"), "{err}");
    assert!(err.contains("bbi merge"), "{err}");

    let unfinished = write_fixture(&tmp("unfinished"), 1, ALL);
    std::fs::create_dir_all(unfinished.join(".parts")).unwrap();
    let err = open_error(&[unfinished]);
    assert!(err.contains("unfinished or interrupted run"), "{err}");
    assert!(err.contains("--resume"), "{err}");

    for table in ["mc_spectra.parquet", "exact_spectra.parquet"] {
        let dir = write_fixture(&tmp(&format!("deleted-{table}")), 1, ALL);
        std::fs::remove_file(dir.join(table)).unwrap();
        let err = open_error(&[dir]);
        assert!(err.contains(&format!("{table} is missing")), "{err}");
    }
}

#[test]
fn a_folder_the_report_did_not_write_is_not_overwritten() {
    let dir = write_fixture(&tmp("foreign-out"), 1, ALL);
    let ds = Dataset::open(std::slice::from_ref(&dir)).unwrap();
    let (ctx, svgs) = build(&ds, &options()).unwrap();
    let templates = Templates::embedded().unwrap();
    // The results folder itself: its tables are not the report's.
    let err = write_report(
        &ctx,
        &svgs,
        &templates,
        &dir,
        Formats::parse("md").unwrap(),
        false,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("did not write"), "{err}");
    assert!(err.contains("points.parquet"), "{err}");
    // A report folder is rewritten in place.
    let out = dir.join("report");
    for _ in 0..2 {
        write_report(
            &ctx,
            &svgs,
            &templates,
            &out,
            Formats::parse("md").unwrap(),
            false,
        )
        .unwrap();
    }
}
