//! A small, fixed results folder written with polars, shaped like the sweep's store.
//!
//! The analytic columns follow the closed forms of physics.md (Gaussian κ1, top-hat κ1
//! with erf, K_sp = κ1^{3/2}, K_sp^SB) so that the figures look like the paper's; the
//! Monte-Carlo columns are synthetic but deterministic. The report must reproduce these
//! numbers, never recompute them.

use std::f64::consts::PI;
use std::fs::File;
use std::path::{Path, PathBuf};

use bbi_report::{Invocation, ReportOptions};
use polars::prelude::*;

pub const BANDWIDTHS: [f64; 4] = [0.1, 0.2, 0.3, 0.4];
pub const BANDPASSES: [&str; 2] = ["gaussian", "tophat"];
pub const N_SUBBANDS: [i64; 3] = [1, 2, 4];
pub const LAWS: [&str; 2] = ["constant", "linear"];
pub const FWHMS: [f64; 2] = [15.0, 20.0];
pub const ELLS: [f64; 15] = [
    20.0, 40.0, 60.0, 80.0, 100.0, 120.0, 140.0, 150.0, 160.0, 180.0, 200.0, 220.0, 250.0, 280.0,
    300.0,
];
/// The point whose MC is recorded as failed.
pub const FAILED_POINT: u64 = 29;

/// Beam solid angle Ω = 2πσ², σ = FWHM/√(8 ln 2).
pub fn omega(fwhm_deg: f64) -> f64 {
    let sigma = fwhm_deg.to_radians() / (8.0 * 2f64.ln()).sqrt();
    2.0 * PI * sigma * sigma
}

/// Abramowitz & Stegun 7.1.26 (|error| < 1.5e-7), enough for fixture data.
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let y = 1.0
        - (((((1.061_405_429 * t - 1.453_152_027) * t) + 1.421_413_741) * t - 0.284_496_736) * t
            + 0.254_829_592)
            * t
            * (-x * x).exp();
    y.copysign(x)
}

pub fn kappa1(bandpass: &str, b: f64, fwhm: f64, ell: f64) -> f64 {
    let om = omega(fwhm);
    if bandpass == "gaussian" {
        let s = b / (2.0 * PI).sqrt();
        (1.0 + om * s * s * ell * ell / (2.0 * PI)).sqrt()
    } else {
        let u0 = ell / (2.0 * PI);
        let a = (PI * om).sqrt() * u0 * b / 2.0;
        a / (PI.sqrt() / 2.0 * erf(a))
    }
}

/// One point of the fixture grid.
#[derive(Clone)]
pub struct Pt {
    pub id: u64,
    pub bandwidth: f64,
    pub bandpass: &'static str,
    pub n_subbands: i64,
    pub law: &'static str,
    pub fwhm: f64,
    pub kernel_model: &'static str,
}

impl Pt {
    /// The MC runs only at the paper's configuration (20% Gaussian band, 15° beam).
    pub fn has_mc(&self) -> bool {
        self.bandwidth == 0.2 && self.bandpass == "gaussian" && self.fwhm == 15.0
    }

    pub fn ok(&self) -> bool {
        self.id != FAILED_POINT
    }

    pub fn leakage(&self) -> f64 {
        if self.law == "constant" {
            3e-14
        } else {
            0.08 / (self.n_subbands * self.n_subbands * self.n_subbands) as f64
        }
    }
}

pub fn grid() -> Vec<Pt> {
    let mut pts = Vec::new();
    for &bandwidth in &BANDWIDTHS {
        for &bandpass in &BANDPASSES {
            for &n_subbands in &N_SUBBANDS {
                for &fwhm in &FWHMS {
                    for &law in &LAWS {
                        pts.push(Pt {
                            id: pts.len() as u64,
                            bandwidth,
                            bandpass,
                            n_subbands,
                            law,
                            fwhm,
                            kernel_model: "refined",
                        });
                    }
                }
            }
        }
    }
    assert!(
        pts[FAILED_POINT as usize].has_mc(),
        "the failed point is an MC point"
    );
    pts
}

/// Spec hash of the fixture's tables.
pub const SPEC_HASH: &str = "f1x7u5e";

/// The fixture's spec (no `dims`: the report then treats every swept column as its own
/// dimension).
const SPEC: &str = r#"{"name":"fixture","seed":42,"stages":["analytic","mc"]}"#;

/// The zipped fixture's spec: fwhm_deg and kernel_model swept as one `[[zip]]` dimension.
const ZIPPED_SPEC: &str = r#"{"name":"fixture","seed":42,"stages":["analytic","mc"],"dims":[{"bandwidth":[0.1,0.2,0.3,0.4]},{"bandpass":["gaussian","tophat"]},{"n_subbands":[1,2,4]},{"fwhm_deg":[15.0,20.0],"kernel_model":["approximate","refined"]},{"phase_law":["constant","linear"]}]}"#;

fn metadata(hash: &str, spec: &str) -> Vec<(String, String)> {
    vec![
        ("bbi.schema_version".into(), "1".into()),
        ("bbi.version".into(), "0.1.0".into()),
        ("bbi.git_sha".into(), "0123abc".into()),
        ("bbi.spec_hash".into(), hash.into()),
        ("bbi.spec".into(), spec.into()),
    ]
}

fn write(dir: &Path, name: &str, mut df: DataFrame, (hash, spec): (&str, &str)) {
    std::fs::create_dir_all(dir).unwrap();
    let file = File::create(dir.join(name)).unwrap();
    ParquetWriter::new(file.try_clone().unwrap())
        .with_key_value_metadata(Some(KeyValueMetadata::from_static(metadata(hash, spec))))
        .finish(&mut df)
        .unwrap();
    // A fixed file time, so that the report's provenance is reproducible.
    file.set_modified(std::time::UNIX_EPOCH + std::time::Duration::from_secs(WRITTEN_AT))
        .unwrap();
}

/// File time of the fixture tables: 2026-12-13T11:00:00Z.
pub const WRITTEN_AT: u64 = 1_797_159_600;

fn points_df(pts: &[Pt]) -> DataFrame {
    let status: Vec<&str> = pts
        .iter()
        .map(|p| if p.ok() { "ok" } else { "failed" })
        .collect();
    let error: Vec<Option<&str>> = pts
        .iter()
        .map(|p| (!p.ok()).then_some("singular design matrix (condition number 3.2e17)"))
        .collect();
    let leakage: Vec<Option<f64>> = pts
        .iter()
        .map(|p| (p.has_mc() && p.ok()).then(|| p.leakage()))
        .collect();
    df!(
        "point_id" => pts.iter().map(|p| p.id).collect::<Vec<_>>(),
        "bandwidth" => pts.iter().map(|p| p.bandwidth).collect::<Vec<_>>(),
        "bandpass" => pts.iter().map(|p| p.bandpass).collect::<Vec<_>>(),
        "n_subbands" => pts.iter().map(|p| p.n_subbands).collect::<Vec<_>>(),
        "fwhm_deg" => pts.iter().map(|p| p.fwhm).collect::<Vec<_>>(),
        "nu0_ghz" => vec![90.0; pts.len()],
        "phase_law" => pts.iter().map(|p| p.law).collect::<Vec<_>>(),
        "n_horns" => vec![16i64; pts.len()],
        "n_maps" => vec![10i64; pts.len()],
        "kernel_model" => pts.iter().map(|p| p.kernel_model).collect::<Vec<_>>(),
        "mc_run" => pts.iter().map(Pt::has_mc).collect::<Vec<_>>(),
        "seed" => pts.iter().map(|p| 1000 + p.id).collect::<Vec<_>>(),
        "leakage" => leakage,
        "status" => status,
        "error" => error,
        "elapsed_s" => pts.iter().map(|p| 0.01 + 0.001 * p.id as f64).collect::<Vec<_>>(),
    )
    .unwrap()
}

fn ell_df(pts: &[Pt]) -> DataFrame {
    let mut id = Vec::new();
    let mut cols: [Vec<f64>; 7] = Default::default();
    for p in pts.iter().filter(|p| p.ok()) {
        for &l in &ELLS {
            let k = kappa1(p.bandpass, p.bandwidth, p.fwhm, l);
            let n = p.n_subbands as f64;
            let sb = n * (1.0 + (k * k - 1.0) / (n * n)).powf(0.75);
            let row = [
                l,
                k,
                omega(p.fwhm) / k,
                k.powf(1.5),
                sb,
                sb / k.powf(1.5),
                -0.02 * p.bandwidth * l,
            ];
            id.push(p.id);
            for (c, v) in cols.iter_mut().zip(row) {
                c.push(v);
            }
        }
    }
    let [ell, k1, om_s, ksp, ksb, ineff, shift] = cols;
    df!(
        "point_id" => id, "ell" => ell, "kappa1" => k1, "omega_s_sr" => om_s, "k_sp" => ksp,
        "k_sp_subband" => ksb, "subband_inefficiency" => ineff, "ell_centroid_shift" => shift,
    )
    .unwrap()
}

fn kernels_df(pts: &[Pt]) -> DataFrame {
    let (mut id, mut ell0, mut w, mut kind, mut value) = (vec![], vec![], vec![], vec![], vec![]);
    for p in pts.iter().filter(|p| p.ok() && p.bandwidth == 0.2) {
        let om = omega(p.fwhm);
        for l0 in [50.0, 100.0, 200.0] {
            let u0 = l0 / (2.0 * PI);
            let k = kappa1(p.bandpass, p.bandwidth, p.fwhm, l0);
            for i in 0..=40 {
                let x = 0.4 + 0.03 * f64::from(i);
                let wp = u0 * (1.0 - x);
                let mono = (-PI * om * wp * wp).exp();
                let approx = (-PI * om * wp * wp / (k * k)).exp() / k;
                for (name, v) in [
                    ("monochromatic", mono),
                    ("approximate", approx),
                    ("refined", approx * (1.0 + 0.03 * (x - 1.0))),
                ] {
                    id.push(p.id);
                    ell0.push(l0);
                    w.push(x);
                    kind.push(name);
                    value.push(v);
                }
            }
        }
    }
    df!("point_id" => id, "ell0" => ell0, "w_over_u0" => w, "kernel" => kind, "value" => value)
        .unwrap()
}

fn mc_df(pts: &[Pt]) -> DataFrame {
    let (mut id, mut rec, mut spec) = (Vec::new(), Vec::new(), Vec::new());
    let mut cols: [Vec<f64>; 5] = Default::default();
    let sigma = 1.0 / 10f64.sqrt();
    for p in pts.iter().filter(|p| p.ok() && p.has_mc()) {
        let recon = if p.n_subbands == 1 {
            "monochromatic"
        } else {
            "extended"
        };
        for (k, (s, amp)) in [("TT", 2000.0_f64), ("EE", 20.0), ("BB", 0.05)]
            .into_iter()
            .enumerate()
        {
            for (j, l) in [40.0_f64, 80.0, 120.0, 160.0, 200.0]
                .into_iter()
                .enumerate()
            {
                // A fixed pattern inside ±1.5σ; polarization biased when linear shifters
                // are inverted with a monochromatic matrix (the paper's Fig. 6).
                let pattern = ((p.id as usize * 7 + k * 3 + j * 5) % 7) as f64 / 3.0 - 1.0;
                let biased = p.law == "linear" && p.n_subbands == 1 && s != "TT";
                let r = if biased { 25.0 } else { 1.5 * sigma * pattern };
                let c = amp * (100.0 / l).powi(2);
                id.push(p.id);
                rec.push(recon);
                spec.push(s);
                for (col, v) in cols.iter_mut().zip([l, c, c * (1.0 + r), r, sigma]) {
                    col.push(v);
                }
            }
        }
    }
    let [ell, cin, crec, rel, exp] = cols;
    df!(
        "point_id" => id, "reconstruction" => rec, "spectrum" => spec, "ell" => ell,
        "cl_in" => cin, "cl_rec" => crec, "rel_err" => rel, "rel_err_expected" => exp,
    )
    .unwrap()
}

/// Which tables to write.
#[derive(Clone, Copy)]
pub struct Tables {
    pub kernels: bool,
    pub mc: bool,
}

pub const ALL: Tables = Tables {
    kernels: true,
    mc: true,
};

/// Writes the fixture into `dir` (fresh), split over `dir/shards/<i>` when `shards` > 1.
pub fn write_fixture(dir: &Path, shards: usize, tables: Tables) -> PathBuf {
    write_fixture_hashed(dir, shards, tables, SPEC_HASH)
}

/// [`write_fixture`] with the tables recording `hash` as their spec hash.
pub fn write_fixture_hashed(dir: &Path, shards: usize, tables: Tables, hash: &str) -> PathBuf {
    write_points(dir, shards, tables, (hash, SPEC), &grid())
}

/// The fixture with fwhm_deg and kernel_model zipped: (15, approximate), (20, refined).
pub fn write_zipped_fixture(dir: &Path) -> PathBuf {
    let mut pts = grid();
    for p in &mut pts {
        p.kernel_model = if p.fwhm == 15.0 {
            "approximate"
        } else {
            "refined"
        };
    }
    write_points(dir, 1, ALL, ("z1pp3d", ZIPPED_SPEC), &pts)
}

fn write_points(
    dir: &Path,
    shards: usize,
    tables: Tables,
    meta: (&str, &str),
    pts: &[Pt],
) -> PathBuf {
    if dir.exists() {
        std::fs::remove_dir_all(dir).unwrap();
    }
    for shard in 0..shards {
        let mine: Vec<Pt> = pts
            .iter()
            .filter(|p| p.id as usize % shards == shard)
            .cloned()
            .collect();
        let part = if shards == 1 {
            dir.to_path_buf()
        } else {
            dir.join("shards").join(shard.to_string())
        };
        write(&part, "points.parquet", points_df(&mine), meta);
        write(&part, "ell.parquet", ell_df(&mine), meta);
        if tables.kernels {
            write(&part, "kernels.parquet", kernels_df(&mine), meta);
        }
        if tables.mc {
            write(&part, "mc_spectra.parquet", mc_df(&mine), meta);
        }
    }
    dir.to_path_buf()
}

/// A fresh folder under the test target dir.
pub fn tmp(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("bbi-report")
        .join(name)
}

/// Options with a fixed invocation, so that the output is reproducible.
pub fn options() -> ReportOptions {
    ReportOptions::new(Invocation {
        command_line: "bbi report results/fixture".to_string(),
        threads: 2,
        generated_at: "2026-12-13T12:00:00Z".to_string(),
    })
}
