//! Integration tests of bbi-sim: the Monte-Carlo acceptance tests and the exact engine
//! against the Monte-Carlo (one test binary).

mod acceptance;
mod exact;
mod focal;
mod solver;
mod threads;
