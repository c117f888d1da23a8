//! Integration tests of bbi-physics (one test binary): the paper's numbers and closed
//! forms, the continuous optima against brute-force scans, and the refined kernel against
//! a brute-force oracle.

mod focal;
mod optimum;
mod paper;
mod refined_oracle;
