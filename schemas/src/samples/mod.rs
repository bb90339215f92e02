//! The sample types, one module per sender.

pub mod clock;
pub mod common;
pub mod controller;
pub mod estimator;
pub mod plant;
pub mod sensors;
pub mod supervisor;
pub mod testkit;
