//! A small, fixed results folder written with polars through the results contract:
//! every column of `points.parquet` from the schema (a test checks the written tables
//! against it), and a real normalized spec in the metadata.
//!
//! The analytic columns follow the closed forms of docs/physics.md (Gaussian κ1, top-hat
//! κ1 with erf, K_sp = κ1^{3/2}, K_sp^SB) so that the figures look like the paper's, the
//! continuous optima (b*, ℓ_×) are bbi-physics's own; the Monte-Carlo and exact columns
//! are synthetic but deterministic. The report must reproduce these numbers, never
//! recompute them.

use std::f64::consts::PI;
use std::fs::File;
use std::path::{Path, PathBuf};

use std::collections::BTreeMap;

use bbi_physics::{Bandpass, BandwidthOptimum, Beam, Instrument, subband_breakeven_ell};
use bbi_report::{Invocation, ReportOptions};
use bbi_results::schema::{ColumnType, McScalar, Table, col};
use bbi_results::{EXACT_BIN_COLUMNS, EXACT_SCALARS, P, PARAMS, ParamSet, Spec, Value};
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

    /// The point's beam and band for the continuous optima of bbi-physics (ν0 does not
    /// enter them).
    fn instrument(&self) -> Instrument {
        let beam = Beam {
            omega_sr: omega(self.fwhm),
            frequency_scaling: false,
        };
        let band = if self.bandpass == "tophat" {
            Bandpass::top_hat(self.bandwidth)
        } else {
            Bandpass::gaussian(self.bandwidth)
        };
        Instrument::new(beam, band.unwrap(), 90.0).unwrap()
    }

    /// b*(ℓ) = z*/(ℓ√Ω) of the band shape (z* = 2√2π Gaussian, 8.7168 top-hat), null at or
    /// above 2, from bbi-physics. Written whatever the kernel model (a sweep leaves refined
    /// rows null), so that the fixture's refined points show the report's use of it.
    pub fn optimal_bandwidth(&self, ell: f64) -> Option<f64> {
        BandwidthOptimum::new(&self.instrument())
            .unwrap()
            .and_then(|o| o.at(ell))
    }

    /// ℓ_× = z_×(n)/(√Ω b) of the band shape (Gaussian z_× = 2π√(n^{2/3}(n^{2/3} + 1)),
    /// top-hat 12.377 for n = 2), from bbi-physics; null for one sub-band and failed points;
    /// written whatever the kernel model, as [`Pt::optimal_bandwidth`].
    pub fn subband_breakeven(&self) -> Option<f64> {
        let n = u32::try_from(self.n_subbands).unwrap();
        self.ok()
            .then(|| subband_breakeven_ell(&self.instrument(), n).unwrap())
            .flatten()
    }

    /// The exact stage runs on the 15° beam (both band shapes).
    pub fn has_exact(&self) -> bool {
        self.fwhm == 15.0
    }

    fn linear(&self) -> bool {
        self.law == "linear"
    }

    /// Spurious r: rounding-level noise of both signs for achromatic shifters; for delay
    /// lines 2b² with one sub-band and −2b²/n⁴ with n, 1.5 times more for top-hat bands.
    pub fn r_spurious(&self) -> f64 {
        if !self.linear() {
            return 1e-16 * ((self.id / 4 % 4) as f64 - 1.5);
        }
        let shape = if self.bandpass == "tophat" { 1.5 } else { 1.0 };
        let r = 2.0 * self.bandwidth * self.bandwidth * shape;
        if self.n_subbands == 1 {
            r
        } else {
            -r / (self.n_subbands as f64).powi(4)
        }
    }

    /// σ(r) = 0.04/b, 10% higher for top-hat bands (the band only, as in ΔC_ℓ^BI).
    pub fn sigma_r(&self) -> f64 {
        let shape = if self.bandpass == "tophat" { 1.1 } else { 1.0 };
        0.04 / self.bandwidth * shape
    }

    /// 1 for achromatic shifters, 1 + 0.1 n (n − 1)(1 + b) for delay lines.
    pub fn noise_penalty(&self) -> f64 {
        let n = self.n_subbands as f64;
        if self.linear() {
            1.0 + 0.1 * n * (n - 1.0) * (1.0 + self.bandwidth)
        } else {
            1.0
        }
    }

    /// Relative bias of the exact EE and BB band powers: 24/n³ for delay lines.
    pub fn exact_pol_bias(&self) -> f64 {
        if self.linear() {
            24.0 / (self.n_subbands as f64).powi(3)
        } else {
            0.0
        }
    }

    /// The exact scalar of column `name` (`EXACT_SCALARS`).
    fn exact_scalar(&self, name: &str) -> f64 {
        let (b, n) = (self.bandwidth, self.n_subbands as f64);
        let eb = if self.linear() {
            0.1 * b * b / n
        } else {
            4e-31
        };
        let unknowns = if self.linear() {
            (2.0 * n + 6.0) * 24.0
        } else {
            192.0
        };
        match name {
            "exact_leakage" if self.linear() => 0.5 * b / n.powi(3),
            "exact_leakage" => 1e-15,
            "exact_eb_leakage" => eb + 0.01,
            "exact_eb_leakage_reconstruction" => eb,
            "exact_condition_number" => 10f64.powf(n),
            "exact_n_unknowns" => unknowns,
            "exact_n_samples" => 4.0 * unknowns,
            "noise_penalty_i" => self.noise_penalty() * n,
            "noise_penalty_pol" => 1.0,
            "noise_penalty_i_broadband" | "noise_penalty_pol_broadband" => self.noise_penalty(),
            "exact_bias_tt" => 0.002,
            "exact_bias_ee" | "exact_bias_bb" => self.exact_pol_bias(),
            "exact_vis_rel_err_i" => 1e-3,
            "exact_vis_rel_err_pol" => self.exact_pol_bias().sqrt(),
            "exact_pol_power_bias" => 1.0 + self.exact_pol_bias(),
            "r_spurious" => self.r_spurious(),
            "sigma_r" => self.sigma_r(),
            "sigma_r_reconstructed" => self.sigma_r() * self.noise_penalty(),
            other => panic!("the fixture does not write exact scalar {other}"),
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

/// Multipoles of the Monte-Carlo and exact ℓ bins.
pub const BIN_ELLS: [f64; 5] = [40.0, 80.0, 120.0, 160.0, 200.0];

/// The fixture's normalized spec: every swept parameter its own dimension, or, `zipped`,
/// fwhm_deg and kernel_model swept together as one `[[zip]]` dimension.
pub fn spec(zipped: bool) -> Spec {
    spec_of(zipped, ALL)
}

/// [`spec`] with the stages that write `tables`.
fn spec_of(zipped: bool, tables: Tables) -> Spec {
    let floats = |xs: &[f64]| xs.iter().map(|x| Value::Float(*x)).collect::<Vec<_>>();
    let names = |xs: &[&str]| xs.iter().map(|x| Value::Str((*x).to_owned())).collect();
    let one = |p: P, values: Vec<Value>| BTreeMap::from([(p.name().to_owned(), values)]);
    let fwhm = one(P::FwhmDeg, floats(&FWHMS));
    let mut dims = vec![
        one(P::Bandwidth, floats(&BANDWIDTHS)),
        one(P::Bandpass, names(&BANDPASSES)),
        one(
            P::NSubbands,
            N_SUBBANDS.iter().map(|n| Value::Int(*n)).collect(),
        ),
        fwhm,
        one(P::PhaseLaw, names(&LAWS)),
    ];
    if zipped {
        dims[3].insert(
            P::KernelModel.name().to_owned(),
            names(&["approximate", "refined"]),
        );
    }
    let swept: Vec<&String> = dims.iter().flat_map(BTreeMap::keys).collect();
    let fixed = PARAMS
        .iter()
        .zip(fixed_values().values())
        .filter(|(def, _)| !swept.iter().any(|s| *s == def.name))
        .map(|(def, v)| (def.name.to_owned(), v.clone()))
        .collect();
    let mut stages = vec!["analytic".to_owned()];
    if tables.exact {
        stages.push("exact".to_owned());
    }
    if tables.mc {
        stages.push("mc".to_owned());
    }
    Spec {
        name: "fixture".to_owned(),
        description: String::new(),
        seed: 42,
        stages,
        ell: ELLS.to_vec(),
        row_group_points: 256,
        kernels: None,
        mc_where: Vec::new(),
        exact_where: if tables.exact {
            vec![BTreeMap::from([(
                P::FwhmDeg.name().to_owned(),
                vec![Value::Float(15.0)],
            )])]
        } else {
            Vec::new()
        },
        fixed,
        dims,
        locations: std::collections::HashMap::new(),
    }
}

/// Values of the parameters the fixture does not sweep: the registry defaults, with a
/// 10-map Monte-Carlo and the refined kernel.
fn fixed_values() -> ParamSet {
    let mut p = ParamSet::defaults();
    p.set(P::NMaps, Value::Int(10)).unwrap();
    p.set(P::KernelModel, Value::Str("refined".to_owned()))
        .unwrap();
    p
}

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

/// The value of a parameter at a point: its swept value, else the fixed one.
fn param_value(p: &Pt, param: P) -> Value {
    match param {
        P::Bandwidth => Value::Float(p.bandwidth),
        P::Bandpass => Value::Str(p.bandpass.to_owned()),
        P::NSubbands => Value::Int(p.n_subbands),
        P::FwhmDeg => Value::Float(p.fwhm),
        P::PhaseLaw => Value::Str(p.law.to_owned()),
        P::KernelModel => Value::Str(p.kernel_model.to_owned()),
        other => fixed_values().get(other).clone(),
    }
}

/// A parameter column from the registry's kind.
fn param_column(name: &str, values: &[Value]) -> Column {
    let name = PlSmallStr::from(name);
    match values.first() {
        Some(Value::Float(_)) => Column::new(
            name,
            values
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect::<Vec<_>>(),
        ),
        Some(Value::Int(_)) => Column::new(
            name,
            values
                .iter()
                .map(|v| v.as_i64().unwrap())
                .collect::<Vec<_>>(),
        ),
        Some(Value::Bool(_)) => Column::new(
            name,
            values
                .iter()
                .map(|v| v.as_bool().unwrap())
                .collect::<Vec<_>>(),
        ),
        _ => Column::new(
            name,
            values
                .iter()
                .map(|v| v.as_str().unwrap().to_owned())
                .collect::<Vec<_>>(),
        ),
    }
}

/// An exact scalar column: the point's value where the exact stage completed, else null.
fn exact_column(pts: &[Pt], exact: bool, name: &str, count: bool) -> Column {
    let values: Vec<Option<f64>> = pts
        .iter()
        .map(|p| (exact && p.has_exact() && p.ok()).then(|| p.exact_scalar(name)))
        .collect();
    nullable_column(PlSmallStr::from(name), values, count)
}

/// A nullable numeric column: Int64 for a count, Float64 otherwise.
fn nullable_column(name: PlSmallStr, values: Vec<Option<f64>>, count: bool) -> Column {
    if count {
        Column::new(
            name,
            values
                .iter()
                .map(|v| v.map(|x| x as i64))
                .collect::<Vec<_>>(),
        )
    } else {
        Column::new(name, values)
    }
}

/// The points table: every column of the contract, in its order.
fn points_df(pts: &[Pt], tables: Tables) -> DataFrame {
    let mc = tables.mc;
    let mut columns: Vec<Column> = Vec::new();
    for c in Table::Points.columns() {
        let name = PlSmallStr::from(c.name);
        let column = if let Some(i) = bbi_results::param_index(c.name) {
            let values: Vec<Value> = pts.iter().map(|p| param_value(p, P::ALL[i])).collect();
            param_column(c.name, &values)
        } else if let Some(scalar) = McScalar::ALL.iter().find(|m| m.name() == c.name) {
            // The fixture records the leakage of its MC points; other MC scalars are null.
            let values: Vec<Option<f64>> = pts
                .iter()
                .map(|p| {
                    (*scalar == McScalar::Leakage && p.has_mc() && p.ok()).then(|| p.leakage())
                })
                .collect();
            nullable_column(name, values, scalar.is_count())
        } else if let Some(q) = EXACT_SCALARS.iter().find(|q| q.column == c.name) {
            exact_column(pts, tables.exact, q.column, q.count)
        } else {
            match c.name {
                col::POINT_ID => Column::new(name, pts.iter().map(|p| p.id).collect::<Vec<_>>()),
                col::SEED => Column::new(name, pts.iter().map(|p| 1000 + p.id).collect::<Vec<_>>()),
                col::ELL_SUBBAND_BREAKEVEN => Column::new(
                    name,
                    pts.iter().map(Pt::subband_breakeven).collect::<Vec<_>>(),
                ),
                col::MC_RUN => Column::new(
                    name,
                    pts.iter().map(|p| mc && p.has_mc()).collect::<Vec<_>>(),
                ),
                col::EXACT_RUN => Column::new(
                    name,
                    pts.iter()
                        .map(|p| tables.exact && p.has_exact())
                        .collect::<Vec<_>>(),
                ),
                col::STATUS => Column::new(
                    name,
                    pts.iter()
                        .map(|p| if p.ok() { "ok" } else { "failed" })
                        .collect::<Vec<_>>(),
                ),
                col::ERROR => Column::new(
                    name,
                    pts.iter()
                        .map(|p| {
                            (!p.ok()).then_some("singular design matrix (condition number 3.2e17)")
                        })
                        .collect::<Vec<_>>(),
                ),
                col::ELAPSED_S => Column::new(
                    name,
                    pts.iter()
                        .map(|p| 0.01 + 0.001 * p.id as f64)
                        .collect::<Vec<_>>(),
                ),
                other => panic!("the fixture does not write column {other}"),
            }
        };
        columns.push(column);
    }
    DataFrame::new_infer_height(columns).unwrap()
}

/// The polars type of a contract column type.
pub fn polars_type(ty: ColumnType) -> DataType {
    match ty {
        ColumnType::UInt64 => DataType::UInt64,
        ColumnType::Int64 => DataType::Int64,
        ColumnType::Float64 => DataType::Float64,
        ColumnType::Utf8 => DataType::String,
        ColumnType::Boolean => DataType::Boolean,
    }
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
    let n_rows = ell.len();
    let b_star: Vec<Option<f64>> = pts
        .iter()
        .filter(|p| p.ok())
        .flat_map(|p| ELLS.iter().map(move |&l| p.optimal_bandwidth(l)))
        .collect();
    df!(
        "point_id" => id, "ell" => ell, "kappa1" => k1, "omega_s_sr" => om_s, "k_sp" => ksp,
        "k_sp_subband" => ksb, "subband_inefficiency" => ineff, "ell_centroid_shift" => shift,
        "optimal_bandwidth" => b_star,
        // Every fixture point is on the axis.
        "bolometer_power_ratio" => vec![1.0; n_rows],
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
    let (mut id, mut rec, mut spec, mut classes) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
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
            for (j, l) in BIN_ELLS.into_iter().enumerate() {
                // A fixed pattern inside ±1.5σ; polarization biased when linear shifters
                // are inverted with a monochromatic matrix (the paper's Fig. 6).
                let pattern = ((p.id as usize * 7 + k * 3 + j * 5) % 7) as f64 / 3.0 - 1.0;
                let biased = p.law == "linear" && p.n_subbands == 1 && s != "TT";
                let r = if biased { 25.0 } else { 1.5 * sigma * pattern };
                let c = amp * (100.0 / l).powi(2);
                id.push(p.id);
                rec.push(recon);
                spec.push(s);
                classes.push(2 + j as i64);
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
        "n_classes" => classes,
    )
    .unwrap()
}

/// The exact band power of column `name` in bin `j` (ℓ = `l`): the true ones weighted 5%
/// above the Monte-Carlo's input spectrum (another kernel), the reconstructed ones biased
/// by 0.2% (TT) and [`Pt::exact_pol_bias`] (EE, BB).
fn bin_value(p: &Pt, j: usize, l: f64, name: &str) -> f64 {
    let shape = (100.0 / l).powi(2);
    let truth = |amp: f64| 1.05 * amp * shape;
    let pol = 1.0 + p.exact_pol_bias();
    match name {
        "ell" => l,
        "delta_ell" => 40.0,
        "n_classes" => 2.0 + j as f64,
        "n_eq" => 12.0 - 2.0 * j as f64,
        "kappa1" => kappa1(p.bandpass, p.bandwidth, p.fwhm, l),
        "cl_true_tt" => truth(2000.0),
        "cl_true_ee" => truth(20.0),
        "cl_true_bb" => truth(0.05),
        "cl_true_te" | "cl_rec_te" => truth(50.0),
        "cl_rec_tt" => truth(2000.0) * 1.002,
        "cl_rec_ee" => truth(20.0) * pol,
        "cl_rec_bb" => truth(0.05) * pol,
        "noise_tt" | "noise_ee" | "noise_bb" => 0.0,
        "tensor_bb_r1" => 0.02 * shape,
        "lensing_bb" => 0.005,
        "delta_cl_bi_bb" => 0.01,
        "delta_cl_bi_noise_bb" => 0.008,
        "heterodyne_ratio" => 0.3,
        "imager_ratio" => 0.2,
        other => panic!("the fixture does not write exact bin column {other}"),
    }
}

/// `exact_spectra.parquet`: the bins of the completed exact points, at the Monte-Carlo's ℓ.
fn exact_df(pts: &[Pt]) -> DataFrame {
    let pts: Vec<&Pt> = pts.iter().filter(|p| p.ok() && p.has_exact()).collect();
    let rows = || {
        pts.iter()
            .flat_map(|p| BIN_ELLS.iter().enumerate().map(move |(j, l)| (*p, j, *l)))
    };
    let mut columns = vec![Column::new(
        col::POINT_ID.into(),
        rows().map(|(p, _, _)| p.id).collect::<Vec<_>>(),
    )];
    for q in &EXACT_BIN_COLUMNS {
        let values: Vec<f64> = rows().map(|(p, j, l)| bin_value(p, j, l, q.name)).collect();
        columns.push(if q.count {
            Column::new(
                q.name.into(),
                values.iter().map(|v| *v as i64).collect::<Vec<_>>(),
            )
        } else {
            Column::new(q.name.into(), values)
        });
    }
    DataFrame::new_infer_height(columns).unwrap()
}

/// Which tables to write.
#[derive(Clone, Copy)]
pub struct Tables {
    pub kernels: bool,
    pub mc: bool,
    pub exact: bool,
}

pub const ALL: Tables = Tables {
    kernels: true,
    mc: true,
    exact: true,
};

/// Writes the fixture into `dir` (fresh), split over `dir/shards/<i>` when `shards` > 1.
pub fn write_fixture(dir: &Path, shards: usize, tables: Tables) -> PathBuf {
    write_fixture_hashed(dir, shards, tables, SPEC_HASH)
}

/// [`write_fixture`] with the tables recording `hash` as their spec hash.
pub fn write_fixture_hashed(dir: &Path, shards: usize, tables: Tables, hash: &str) -> PathBuf {
    write_points(
        dir,
        shards,
        tables,
        (hash, &spec_of(false, tables).normalized_json()),
        &grid(),
    )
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
    write_points(dir, 1, ALL, ("z1pp3d", &spec(true).normalized_json()), &pts)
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
        write(&part, "points.parquet", points_df(&mine, tables), meta);
        write(&part, "ell.parquet", ell_df(&mine), meta);
        if tables.kernels {
            write(&part, "kernels.parquet", kernels_df(&mine), meta);
        }
        if tables.mc {
            write(&part, "mc_spectra.parquet", mc_df(&mine), meta);
        }
        if tables.exact {
            write(&part, "exact_spectra.parquet", exact_df(&mine), meta);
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
