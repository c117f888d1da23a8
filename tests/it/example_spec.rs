//! The example sweep spec of a first study (`tests/data/example-spec.toml`: the shape
//! users are expected to write) validates as a whole, Monte-Carlo stage included: every point of the grid, also the
//! constant law with several sub-bands (reconstructed with the monochromatic matrix).

use crate::support::{run_ok, text};

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/example-spec.toml");

#[test]
fn example_spec_validates_every_point() {
    // The dry run validates every point (physics and Monte-Carlo configuration) before
    // printing; 3 bandwidths × 3 FWHM × 3 sub-band counts × 2 laws × 2 bands × 2 zipped.
    let out = run_ok(&["sweep", EXAMPLE, "--dry-run"]);
    let s = text(&out.stdout);
    assert!(s.contains("sweep study-1: 216 points"), "{s}");
    assert!(s.contains("MC points 216"), "{s}");
}
