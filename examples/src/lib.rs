//! Library part of the `tompc` examples crate: helpers shared by the CLI and the runnable
//! examples, the paper-style PNG figures and progress bars in [`plots`], and the paper's scenarios in
//! [`scenarios`].

pub mod plots;
pub mod scenarios;
