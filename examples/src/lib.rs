//! Library part of the `tompc` examples crate: helpers shared by the CLI and the runnable
//! examples, currently the paper-style PNG figures and progress bars in [`plots`].

pub mod plots;
