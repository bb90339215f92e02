//! Behaviour tests of the estimator core: tracking, consistency, long runs, aiding.

mod common;
mod probe;
