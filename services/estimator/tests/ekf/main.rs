//! Behaviour tests of the estimator core: tracking, the step contract, statistical
//! consistency, and 1000 s runs (covariance health, aided vs unaided).

mod api;
mod common;
mod consistency;
mod long_run;
mod tracking;
