//! Tests of the sweep crate: spec parsing and grids, the runner and the results store.

mod spec;
mod store;
