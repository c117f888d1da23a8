//! Integration tests of bbi-physics (one test binary): the paper's numbers and closed
//! forms, and the refined kernel against a brute-force oracle.

mod paper;
mod refined_oracle;
