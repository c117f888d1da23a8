//! Rendering the context through the minijinja templates and writing the report folder.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use minijinja::value::Serde;
use minijinja::{Environment, context};

use crate::builder::Svg;
use crate::context::ReportContext;
use crate::error::{ReportError, Result};

/// The templates, embedded so that the binary works from any directory.
const EMBEDDED: &[(&str, &str)] = &[
    (
        "report.html",
        include_str!("../../../templates/report.html"),
    ),
    ("report.md", include_str!("../../../templates/report.md")),
    (
        "partials/html.html",
        include_str!("../../../templates/partials/html.html"),
    ),
    (
        "partials/markdown.md",
        include_str!("../../../templates/partials/markdown.md"),
    ),
    (
        "partials/style.css",
        include_str!("../../../templates/partials/style.css"),
    ),
];

/// Which documents to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Formats {
    /// `index.html`, self-contained.
    pub html: bool,
    /// `report.md` with the SVGs beside it.
    pub markdown: bool,
}

impl Formats {
    /// Parses a comma-separated list of `html` and `md`.
    pub fn parse(list: &str) -> Result<Self> {
        let mut f = Self {
            html: false,
            markdown: false,
        };
        for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            match item {
                "html" => f.html = true,
                "md" | "markdown" => f.markdown = true,
                _ => {
                    return Err(ReportError::InvalidOption {
                        option: "--format",
                        value: item.to_string(),
                        reason: "allowed formats: html, md",
                    });
                }
            }
        }
        if !(f.html || f.markdown) {
            return Err(ReportError::InvalidOption {
                option: "--format",
                value: list.to_string(),
                reason: "name at least one format: html, md",
            });
        }
        Ok(f)
    }
}

/// The template environment.
pub struct Templates {
    env: Environment<'static>,
}

impl Templates {
    /// The templates compiled into the binary.
    pub fn embedded() -> Result<Self> {
        Self::build(
            EMBEDDED
                .iter()
                .map(|(n, s)| (*n, (*s).to_string()))
                .collect(),
        )
    }

    /// Templates read from `dir` (same file names as `templates/`); a file missing there
    /// falls back to the embedded one.
    pub fn from_dir(dir: &Path) -> Result<Self> {
        if !dir.is_dir() {
            return Err(ReportError::Io {
                path: dir.to_path_buf(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "not a directory"),
            });
        }
        let mut sources = Vec::new();
        for (name, embedded) in EMBEDDED {
            let path = dir.join(name);
            let text = if path.is_file() {
                std::fs::read_to_string(&path).map_err(|source| ReportError::Io { path, source })?
            } else {
                (*embedded).to_string()
            };
            sources.push((*name, text));
        }
        Self::build(sources)
    }

    fn build(sources: Vec<(&'static str, String)>) -> Result<Self> {
        let mut env = Environment::new();
        env.set_syntax(
            minijinja::syntax::SyntaxConfig::builder()
                .trim_blocks(true)
                .lstrip_blocks(true)
                .keep_trailing_newline(true)
                .build()
                .expect("default delimiters are valid"),
        );
        env.set_undefined_behavior(minijinja::UndefinedBehavior::Strict);
        env.add_filter("cell", markdown_cell);
        env.add_filter("rule", markdown_rule);
        for (name, text) in sources {
            env.add_template_owned(name, text)
                .map_err(|source| ReportError::Template {
                    name: name.to_string(),
                    source,
                })?;
        }
        Ok(Self { env })
    }

    fn render(&self, name: &str, ctx: minijinja::Value) -> Result<String> {
        let err = |source| ReportError::Template {
            name: name.to_string(),
            source,
        };
        self.env
            .get_template(name)
            .map_err(err)?
            .render(ctx)
            .map_err(err)
    }

    /// The self-contained HTML page (SVGs inlined).
    pub fn html(&self, ctx: &ReportContext, svgs: &[Svg]) -> Result<String> {
        let map: BTreeMap<&str, &str> = svgs
            .iter()
            .map(|s| (s.file.as_str(), s.svg.as_str()))
            .collect();
        self.render(
            "report.html",
            context! { ctx => Serde(ctx), svgs => Serde(&map) },
        )
    }

    /// The markdown document (SVGs referenced as files beside it).
    pub fn markdown(&self, ctx: &ReportContext) -> Result<String> {
        self.render("report.md", context! { ctx => Serde(ctx) })
    }
}

/// The header rule of a markdown table with these columns: `| --- | --- |`.
fn markdown_rule(columns: &minijinja::Value) -> String {
    format!("|{}", " --- |".repeat(columns.len().unwrap_or(0)))
}

/// Escapes a markdown table cell.
fn markdown_cell(value: &str) -> String {
    value.replace('|', "\\|").replace('\n', " ")
}

/// A report folder holds only what a report writes: its pages, its figures and the
/// context dump. Anything else (a results folder, someone's files) is not overwritten.
fn refuse_foreign_output(out: &Path, svgs: &[Svg]) -> Result<()> {
    let io = |source| ReportError::Io {
        path: out.to_path_buf(),
        source,
    };
    let entries = match std::fs::read_dir(out) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io(e)),
    };
    let ours = |name: &str| {
        matches!(name, "index.html" | "report.md" | "context.json")
            || std::path::Path::new(name)
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("svg"))
            || svgs.iter().any(|s| s.file == name)
    };
    let mut foreign = Vec::new();
    for entry in entries {
        let name = entry
            .map_err(io)?
            .file_name()
            .to_string_lossy()
            .into_owned();
        if !ours(&name) {
            foreign.push(name);
        }
    }
    if foreign.is_empty() {
        return Ok(());
    }
    foreign.sort();
    foreign.truncate(5);
    Err(ReportError::ForeignOutput {
        path: out.to_path_buf(),
        found: foreign.join(", "),
    })
}

/// Writes the report folder: the SVGs, then `index.html` and/or `report.md`, and
/// `context.json` when asked. Returns the files written, in that order. Refuses a folder
/// holding anything else.
pub fn write_report(
    ctx: &ReportContext,
    svgs: &[Svg],
    templates: &Templates,
    out: &Path,
    formats: Formats,
    dump_context: bool,
) -> Result<Vec<PathBuf>> {
    refuse_foreign_output(out, svgs)?;
    std::fs::create_dir_all(out).map_err(|source| ReportError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    // Render first, so that a template error leaves no half-written report.
    let html = formats
        .html
        .then(|| templates.html(ctx, svgs))
        .transpose()?;
    let md = formats
        .markdown
        .then(|| templates.markdown(ctx))
        .transpose()?;
    let mut written = Vec::new();
    let mut write = |name: &str, text: &str| -> Result<()> {
        let path = out.join(name);
        std::fs::write(&path, text).map_err(|source| ReportError::Io {
            path: path.clone(),
            source,
        })?;
        written.push(path);
        Ok(())
    };
    for s in svgs {
        write(&s.file, &s.svg)?;
    }
    if let Some(html) = html {
        write("index.html", &html)?;
    }
    if let Some(md) = md {
        write("report.md", &md)?;
    }
    if dump_context {
        let path = out.join("context.json");
        let json = serde_json::to_string_pretty(ctx).map_err(|source| ReportError::Json {
            path: path.clone(),
            source,
        })?;
        write("context.json", &json)?;
    }
    Ok(written)
}
