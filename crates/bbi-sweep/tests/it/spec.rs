//! Spec parsing, validation errors and grid expansion.

use bbi_results::{BandShape, P, Shard, ShifterLaw, Spec, Value};
use bbi_sweep::{Grid, Members, ShardPlan, load_spec, parse_spec};

const EXAMPLE_SPEC: &str = r#"
name = "study-1"
seed = 42
stages = ["analytic", "mc"]          # "mc" optional
ell = { linspace = [20, 300, 15] }   # or an explicit list

[fixed]
nu0_ghz = 90
n_horns = 16
n_maps = 50

[axes]
bandwidth = [0.1, 0.2, 0.3]
fwhm_deg = { linspace = [7, 20, 3] }
n_subbands = [1, 2, 5]
phase_law = ["constant", "linear"]
bandpass = ["gaussian", "tophat"]

[[zip]]                              # axes that vary together
n_phases = [12, 15]
n_samples_factor = [4, 6]
"#;

fn err(text: &str) -> String {
    parse_spec(text, "t.toml").unwrap_err().to_string()
}

#[test]
fn example_spec_parses() {
    let spec = parse_spec(EXAMPLE_SPEC, "t.toml").unwrap();
    assert_eq!(spec.n_points(), 3 * 3 * 3 * 2 * 2 * 2);
    assert_eq!(spec.ell.len(), 15);
    assert_eq!(spec.ell[0], 20.0);
    assert_eq!(spec.ell[14], 300.0);
    assert!((spec.ell[1] - 40.0).abs() < 1e-12);
    assert!(spec.runs_mc() && spec.runs_analytic());
    assert_eq!(spec.fixed["nu0_ghz"], Value::Float(90.0));
    assert_eq!(spec.fixed["n_maps"], Value::Int(50));
    // Unset parameters get their defaults; swept ones are not in `fixed`.
    assert_eq!(spec.fixed["t_cmb_k"], Value::Float(2.725));
    assert!(!spec.fixed.contains_key("bandwidth"));
    // Canonical dimension order follows the registry: bandwidth, bandpass, n_subbands, ...
    let first: Vec<&str> = spec
        .dims
        .iter()
        .map(|d| d.keys().next().unwrap().as_str())
        .collect();
    assert_eq!(
        first,
        [
            "bandwidth",
            "bandpass",
            "n_subbands",
            "fwhm_deg",
            "phase_law",
            "n_phases"
        ]
    );
}

#[test]
fn grid_is_row_major_and_zip_varies_together() {
    let spec = parse_spec(EXAMPLE_SPEC, "t.toml").unwrap();
    let grid = Grid::new(&spec);
    assert_eq!(grid.len(), 216);
    let p0 = grid.point(0);
    let p1 = grid.point(1);
    assert_eq!(p0.i(P::NPhases), 12);
    assert_eq!(p0.f(P::NSamplesFactor), 4.0);
    assert_eq!(p1.i(P::NPhases), 15);
    assert_eq!(p1.f(P::NSamplesFactor), 6.0);
    assert_eq!(p1.choice::<ShifterLaw>(P::PhaseLaw), ShifterLaw::Constant);
    assert_eq!(
        grid.point(2).choice::<ShifterLaw>(P::PhaseLaw),
        ShifterLaw::Linear
    );
    assert_eq!(grid.point(215).f(P::Bandwidth), 0.3);
    assert_eq!(
        grid.point(215).choice::<BandShape>(P::Bandpass),
        BandShape::TopHat
    );
    assert_eq!(grid.point(215).f(P::FwhmDeg), 20.0);
    assert_eq!(grid.point(0).f(P::FwhmDeg), 7.0);
    // Every combination exactly once.
    let mut seen = std::collections::HashSet::new();
    for id in 0..grid.len() {
        let p = grid.point(id);
        assert!(seen.insert(format!("{:?}", p.values())));
    }
    // Seeds differ between points and do not depend on the point id.
    assert_ne!(grid.point(0).seed, grid.point(1).seed);
    let reordered =
        EXAMPLE_SPEC.replace("bandwidth = [0.1, 0.2, 0.3]", "bandwidth = [0.3, 0.2, 0.1]");
    let g2 = Grid::new(&parse_spec(&reordered, "t.toml").unwrap());
    assert_eq!(g2.point(215).f(P::Bandwidth), 0.1);
    let same = (0..216)
        .find(|&i| grid.point(i).params == g2.point(0).params)
        .unwrap();
    assert_eq!(grid.point(same).seed, g2.point(0).seed);
}

#[test]
fn sizes_of_ranges_and_defaults() {
    let spec = parse_spec(
        r#"
name = "s"
ell = { logspace = [10, 1000, 3] }
[axes]
n_subbands = { linspace = [1, 8, 8] }
fwhm_deg = { logspace = [5, 20, 3] }
"#,
        "t.toml",
    )
    .unwrap();
    assert_eq!(spec.n_points(), 24);
    assert!((spec.ell[1] - 100.0).abs() < 1e-9);
    assert_eq!(spec.stages, ["analytic"]);
    assert_eq!(spec.seed, 0);
    let g = Grid::new(&spec);
    assert_eq!(g.point(23).i(P::NSubbands), 8);
    assert!((g.point(1).f(P::FwhmDeg) - 10.0).abs() < 1e-12);
    // No axes at all: one point.
    let one = parse_spec("name = \"x\"\nell = [100]\n", "t.toml").unwrap();
    assert_eq!(one.n_points(), 1);
}

#[test]
fn heavy_points_are_spread_evenly_over_the_shards() {
    let spec = parse_spec(
        r#"
name = "lopsided"
seed = 1
stages = ["analytic", "mc"]
ell = [100]
[mc]
where = { n_freq = [19] }
[fixed]
n_horns = 4
n_maps = 2
[axes]
bandwidth = [0.1, 0.2, 0.3, 0.4, 0.15, 0.25]
n_freq = [16, 17, 18, 19]
"#,
        "t.toml",
    )
    .unwrap();
    let grid = Grid::new(&spec);
    let heavy: Vec<u64> = grid
        .ids(None)
        .into_iter()
        .filter(|&id| grid.params(id).count(P::NFreq) == 19)
        .collect();
    // The Monte-Carlo points are every 4th id: interleaving by id would give them all to
    // one shard of 4.
    assert_eq!(heavy.len(), 6);
    assert!(heavy.iter().all(|id| id % 4 == heavy[0] % 4), "{heavy:?}");
    let plan = ShardPlan::new(&spec, &grid, 4);
    let counts = plan.heavy_counts();
    assert_eq!(counts.iter().sum::<usize>(), 6);
    assert!(
        counts.iter().max().unwrap() - counts.iter().min().unwrap() <= 1,
        "{counts:?}"
    );
    for &id in &heavy {
        let shard = Shard {
            index: plan.shard_of(id),
            count: 4,
        };
        assert!(Members::of(&spec, &grid, shard).contains(id));
    }
}

#[test]
fn shards_partition_the_grid() {
    let spec = parse_spec(EXAMPLE_SPEC, "t.toml").unwrap();
    let grid = Grid::new(&spec);
    let mut all: Vec<u64> = (0..5)
        .flat_map(|i| {
            grid.ids(Some(&Members::of(
                &spec,
                &grid,
                Shard { index: i, count: 5 },
            )))
        })
        .collect();
    all.sort_unstable();
    assert_eq!(all, grid.ids(None));
    assert_eq!(
        "2/5".parse::<Shard>().unwrap(),
        Shard { index: 2, count: 5 }
    );
    assert!("5/5".parse::<Shard>().is_err());
    assert!("1/0".parse::<Shard>().is_err());
    assert!("x".parse::<Shard>().is_err());
}

#[test]
fn hash_is_stable_and_sensitive() {
    let a = parse_spec(EXAMPLE_SPEC, "a.toml").unwrap();
    let b = parse_spec(&EXAMPLE_SPEC.replace("# or an explicit list", ""), "b.toml").unwrap();
    assert_eq!(a.hash(), b.hash(), "comments and file names do not matter");
    let c = parse_spec(&EXAMPLE_SPEC.replace("seed = 42", "seed = 43"), "a.toml").unwrap();
    assert_ne!(a.hash(), c.hash());
    let back = Spec::from_normalized_json(&a.normalized_json()).unwrap();
    assert_eq!(back.hash(), a.hash());
    assert_eq!(back.fixed["nu0_ghz"], Value::Float(90.0));
}

#[test]
fn out_of_range_names_file_line_key_value_and_range() {
    let text = EXAMPLE_SPEC.replace("bandwidth = [0.1, 0.2, 0.3]", "bandwidth = [0.1, 2.5, 0.3]");
    let e = err(&text);
    assert!(e.contains("t.toml:13:19:"), "{e}");
    assert!(e.contains("axes.bandwidth = 2.5"), "{e}");
    assert!(e.contains("allowed: (0, 2)"), "{e}");
}

#[test]
fn unknown_key_and_wrong_type() {
    let e = err(&EXAMPLE_SPEC.replace("bandwidth = [", "bandwith = ["));
    assert!(
        e.contains("t.toml:13:1: axes.bandwith = [0.1, 0.2, 0.3]: unknown parameter"),
        "{e}"
    );
    assert!(e.contains("did you mean bandwidth?"), "{e}");
    let e = err(&EXAMPLE_SPEC.replace("n_horns = 16", "n_horns = \"16\""));
    assert!(
        e.contains("t.toml:9:11: fixed.n_horns = \"16\": expected an integer, got string"),
        "{e}"
    );
    let e = err(&EXAMPLE_SPEC.replace("n_horns = 16", "n_horns = 15"));
    assert!(e.contains("perfect squares in [4, 1024]"), "{e}");
    let e = err(&EXAMPLE_SPEC.replace("\"tophat\"]", "\"boxcar\"]"));
    assert!(
        e.contains("axes.bandpass = \"boxcar\": unknown value; allowed: one of gaussian, tophat"),
        "{e}"
    );
    let e = err(&EXAMPLE_SPEC.replace("seed = 42", "seed = 42\ncolour = 1"));
    assert!(e.contains("t.toml:4:1: colour"), "{e}");
    assert!(e.contains("unknown key"), "{e}");
    let e = err(&EXAMPLE_SPEC.replace("n_subbands = [1, 2, 5]", "n_subbands = [1, 2.5]"));
    assert!(
        e.contains("axes.n_subbands = 2.5: expected an integer, got float"),
        "{e}"
    );
}

#[test]
fn structural_errors() {
    let e = err(&EXAMPLE_SPEC.replace("n_samples_factor = [4, 6]", "n_samples_factor = [4, 6, 8]"));
    assert!(e.contains("zip[0].n_samples_factor"), "{e}");
    assert!(e.contains("has 3 values but n_phases has 2"), "{e}");
    let e = err(&EXAMPLE_SPEC.replace("n_maps = 50", "n_maps = 50\nbandwidth = 0.2"));
    assert!(e.contains("already set by"), "{e}");
    let e = err(&EXAMPLE_SPEC.replace("n_maps = 50", "n_maps = [50]"));
    assert!(e.contains("fixed values are scalars"), "{e}");
    let e = err(&EXAMPLE_SPEC.replace("[20, 300, 15]", "[20, 300]"));
    assert!(e.contains("linspace takes [start, stop, n]"), "{e}");
    let e = err(&EXAMPLE_SPEC.replace("{ linspace = [7, 20, 3] }", "{ linspace = [7, 20, 3.5] }"));
    assert!(e.contains("axes.fwhm_deg"), "{e}");
    let e = err(&EXAMPLE_SPEC.replace("[1, 2, 5]", "{ linspace = [1, 2, 3] }"));
    assert!(e.contains("not an integer"), "{e}");
    let e = err(&EXAMPLE_SPEC.replace("\"mc\"]", "\"mcmc\"]"));
    assert!(e.contains("unknown stage"), "{e}");
    let e = err("name = \"x\"\nell = [100]\n[mc]\nwhere = { bandwidth = 0.2 }\n");
    assert!(e.contains("\"mc\" is not in stages"), "{e}");
    let e = err(&format!(
        "{EXAMPLE_SPEC}\n[mc]\nwhere = {{ bandwidth = [0.25] }}\n"
    ));
    assert!(
        e.contains("mc.where.bandwidth = [0.25]: matches no point"),
        "{e}"
    );
    let e = err("name = \"x\"\nell = [100\n");
    assert!(e.contains("t.toml:2:"), "{e}");
    assert!(e.contains("invalid TOML"), "{e}");
    let e = err("ell = [100]\n");
    assert!(e.contains("name: missing"), "{e}");
    // All problems are reported, not just the first.
    let two = EXAMPLE_SPEC
        .replace("n_horns = 16", "n_horns = 15")
        .replace("[0.1, 0.2, 0.3]", "[0.1, 0.2, -1]");
    assert_eq!(parse_spec(&two, "t.toml").unwrap_err().0.len(), 2);
}

#[test]
fn mc_subsets_are_any_of_several_filters() {
    let text = r#"
name = "s"
stages = ["analytic", "mc"]
ell = [100]
[axes]
phase_law = ["constant", "linear"]
n_subbands = [1, 3, 5]
[[mc]]
where = { phase_law = "constant", n_subbands = 1 }
[[mc]]
where = { phase_law = ["linear"], n_subbands = [1, 5] }
"#;
    let spec = parse_spec(text, "t.toml").unwrap();
    assert_eq!(spec.mc_where.len(), 2);
    let e = bbi_sweep::estimate(&spec, None);
    assert_eq!((e.n_points, e.n_mc_points), (6, 3));
    let e = err(&text.replace("n_subbands = [1, 5] }", "n_subbands = [2] }"));
    assert!(
        e.contains("t.toml:11:48: mc[1].where.n_subbands = [2]: matches no point"),
        "{e}"
    );
}

#[test]
fn exact_subsets_work_like_mc_subsets() {
    let text = r#"
name = "s"
stages = ["analytic", "exact", "mc"]
ell = [100]
[axes]
phase_law = ["constant", "linear"]
n_subbands = [1, 3, 5]
[mc]
where = { n_subbands = 1 }
[[exact]]
where = { phase_law = "constant" }
[[exact]]
where = { phase_law = ["linear"], n_subbands = [3, 5] }
"#;
    let spec = parse_spec(text, "t.toml").unwrap();
    assert_eq!(spec.stages, ["analytic", "exact", "mc"]);
    let e = bbi_sweep::estimate(&spec, None);
    assert_eq!((e.n_points, e.n_mc_points, e.n_exact_points), (6, 2, 5));
    let e = err(&text.replace("n_subbands = [3, 5] }", "n_subbands = [2] }"));
    assert!(
        e.contains("t.toml:13:48: exact[1].where.n_subbands = [2]: matches no point"),
        "{e}"
    );
    let e = err(&text.replace(r#""exact", "mc"]"#, r#""mc"]"#));
    assert!(
        e.contains(r#"t.toml:10:1: exact = [[exact]]: given, but "exact" is not in stages"#),
        "{e}"
    );
    // A spec without the exact stage has no exact filters in its normalized JSON.
    let without = text
        .split("[[exact]]")
        .next()
        .unwrap()
        .replace(r#""exact", "#, "");
    let json = parse_spec(&without, "t.toml").unwrap().normalized_json();
    assert!(!json.contains("exact_where"), "{json}");
    assert!(json.contains(r#""exact_bins":0"#), "{json}");
}

#[test]
fn the_documented_example_parses() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/sweeps.md");
    let doc = std::fs::read_to_string(path).unwrap();
    let block = doc
        .split("```toml\n")
        .nth(1)
        .unwrap()
        .split("```")
        .next()
        .unwrap();
    let spec = parse_spec(block, "docs/sweeps.md").unwrap();
    assert_eq!(spec.n_points(), 3 * 3 * 3 * 2);
    let e = bbi_sweep::estimate(&spec, None);
    // bandwidth 0.2 at ν0 = 90 (3 FWHM × 2 zip rows) + bandwidth 0.3 at 30 and 270 GHz.
    assert_eq!(e.n_mc_points, 6 + 12);
    assert_eq!(e.n_kernel_rows, 54 * 3 * 41 * 3);
}

#[test]
fn shipped_sweeps_parse() {
    for name in ["smoke", "default", "paper"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../../sweeps/{name}.toml"));
        let spec = load_spec(&path).unwrap();
        assert_eq!(spec.name, name);
        bbi_sweep::validate_points(&spec, None).unwrap();
    }
}

#[test]
fn oversized_grid_is_refused() {
    let text = "name = \"big\"\nell = [100]\n[axes]\nbandwidth = { linspace = [0.01, 1.0, 101] }\n\
                fwhm_deg = { linspace = [5, 25, 101] }\nnu0_ghz = { linspace = [30, 300, 101] }\n\
                t_cmb_k = { linspace = [2, 3, 101] }\n";
    let e = err(text);
    assert!(
        e.contains(
            "the grid has 104060401 points (axes.bandwidth: 101 × axes.fwhm_deg: 101 × \
             axes.nu0_ghz: 101 × axes.t_cmb_k: 101), more than the limit of 100000000 points"
        ),
        "{e}"
    );
    // Sized from the declared counts, before any value is built: two axes of 10^7 values
    // (10^14 points) and a zip group are refused at once instead of being enumerated.
    let text = "name = \"huge\"\nell = [100]\n[axes]\nbandwidth = { linspace = [0.05, 0.3, 1e7] }\n\
                fwhm_deg = { linspace = [5, 20, 10000000] }\n\
                [[zip]]\nn_phases = [12, 15]\nn_samples_factor = [4, 6]\n";
    let e = err(text);
    assert!(
        e.contains(
            "the grid has 200000000000000 points (axes.bandwidth: 10000000 × \
             axes.fwhm_deg: 10000000 × zip[0]: 2)"
        ),
        "{e}"
    );
    assert!(e.contains("split the sweep into several specs"), "{e}");
}
