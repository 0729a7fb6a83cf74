//! The tompc application, apart from the library crates: the paper's scenarios as files and
//! runs ([`scenarios`], with [`scenarios::RunSetup`], the one assembly of a run), the
//! controller as a process (`tompc control`, [`control`]), the paper-style PNG figures
//! (`plots`, feature `figures`) and the `tompc` command line (feature `cli`). The Python
//! wheel uses it without either feature: no plotting, argument parsing or progress bars.

#![warn(missing_docs)]

pub mod control;
#[cfg(feature = "figures")]
pub mod plots;
pub mod scenarios;

/// The process exit code of a `run()` result: an error is printed as one readable chain
/// (`error: ...`, Display with its causes), never in the Debug form a `main` returning
/// `Result` would print, and without a backtrace for a user's mistake.
pub fn exit_code<E: std::fmt::Display>(result: Result<(), E>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
