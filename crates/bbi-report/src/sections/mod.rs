//! The report's sections: [`SECTIONS`] lists them in order, [`build`] numbers them and
//! runs each one's builder. Each section is a file; `ell` and `optimum` hold what
//! several of them share.

mod ell;
mod focal;
mod kernels;
mod leakage;
mod mc;
mod optimum;
mod provenance;
mod rcost;
mod smearing;
mod subbands;
mod summary;

use crate::builder::{Builder, Svg};
use crate::context::{ReportContext, Section, Settings};
use crate::dataset::Dataset;
use crate::error::Result;
use crate::format::sig;
use crate::options::ReportOptions;

/// One section of the report.
pub(crate) struct Entry {
    /// HTML anchor.
    pub id: &'static str,
    /// Heading.
    pub title: &'static str,
    /// Fills the empty, numbered section; sets `absent` when its data is missing.
    pub build: fn(&mut Builder, &mut Section) -> Result<()>,
}

/// The sections in report order; their numbers are their positions.
pub(crate) static SECTIONS: &[Entry] = &[
    Entry {
        id: "summary",
        title: "Summary",
        build: summary::build,
    },
    Entry {
        id: "smearing",
        title: "Smearing penalty",
        build: smearing::build,
    },
    Entry {
        id: "kernels",
        title: "Kernels",
        build: kernels::build,
    },
    Entry {
        id: "subbands",
        title: "Sub-band inefficiency",
        build: subbands::build,
    },
    Entry {
        id: "leakage",
        title: "Leakage",
        build: leakage::build,
    },
    Entry {
        id: "r",
        title: "What bandwidth costs in r",
        build: rcost::build,
    },
    Entry {
        id: "mc",
        title: "Monte-Carlo validation",
        build: mc::build,
    },
    Entry {
        id: "focal",
        title: "Focal plane",
        build: focal::build,
    },
    Entry {
        id: "provenance",
        title: "Provenance",
        build: provenance::build,
    },
];

/// The 1-based number of section `id`, for cross-references in the prose.
fn number(id: &str) -> usize {
    SECTIONS
        .iter()
        .position(|e| e.id == id)
        .unwrap_or_else(|| panic!("no section {id} in SECTIONS"))
        + 1
}

/// Builds the context and the figures of a dataset.
pub fn build(ds: &Dataset, opts: &ReportOptions) -> Result<(ReportContext, Vec<Svg>)> {
    let mut b = Builder::new(ds, opts)?;
    let mut sections = Vec::with_capacity(SECTIONS.len());
    for (i, entry) in SECTIONS.iter().enumerate() {
        let mut s = Section::new(i + 1, entry.id, entry.title);
        (entry.build)(&mut b, &mut s)?;
        sections.push(s);
    }
    let sweep_name = b.sweep_name();
    let ctx = ReportContext {
        title: format!("Design review: {sweep_name}"),
        sweep_name,
        generated_at: opts.invocation.generated_at.clone(),
        settings: settings(opts, b.ref_ell),
        sections,
    };
    Ok((ctx, b.into_svgs()))
}

fn settings(opts: &ReportOptions, ref_ell: Option<f64>) -> Settings {
    Settings {
        reference_ell: opts.reference_ell,
        reference_ell_used: ref_ell,
        leakage_threshold: opts.leakage_threshold,
        r_threshold: opts.r_threshold,
        summary_line: format!(
            "reference ℓ = {} · leakage threshold {} · r threshold {}",
            sig(ref_ell.unwrap_or(opts.reference_ell), 4),
            sig(opts.leakage_threshold, 3),
            sig(opts.r_threshold, 3)
        ),
    }
}
