//! The integration tests, as one binary: each test binary links polars, so one saves
//! link time.

mod chromium;
mod exact;
mod report;
mod support;
