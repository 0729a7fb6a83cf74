//! The tompc application, apart from the library crates: the paper's scenarios as files and
//! runs ([`scenarios`], with [`scenarios::RunSetup`], the one assembly of a run), the
//! sweeps of a scenario over many runs ([`sweep`]), the controller as a process (`tompc control`,
//! [`control`]), the paper-style PNG figures (`plots`, feature `figures`), the 3D replay page of a
//! run ([`replay`]) and the `tompc` command line (feature `cli`). The Python
//! wheel uses it without either feature: no plotting, argument parsing or progress bars.

#![warn(missing_docs)]

pub mod control;
#[cfg(feature = "figures")]
pub mod plots;
pub mod replay;
pub mod scenarios;
pub mod sweep;
pub mod warnings;

/// `"text"`, quoted and escaped (a newline as `\n`): how a message names a string the user gave.
pub fn quoted(text: &str) -> String {
    format!("\"{}\"", text.escape_debug())
}

/// `[a, b, c]`, each number as [`tompc_solvers::readable`] writes it.
pub fn numbers(values: &[f64]) -> String {
    let items: Vec<String> = values.iter().map(|&v| tompc_solvers::readable(v)).collect();
    format!("[{}]", items.join(", "))
}

/// `e` and its causes in one line, `outer: cause: ...`. A cause whose text the message before
/// it already contains (an error that shows its source, or a transparent wrapper) is not
/// repeated.
pub fn error_chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = e.to_string();
    let mut last = out.clone();
    let mut source = e.source();
    while let Some(s) = source {
        let text = s.to_string();
        if !last.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
        last = text;
        source = s.source();
    }
    out
}

/// The process exit code of a `run()` result: an error is printed as one readable chain
/// (`error: ...`, [`error_chain`]), never in the Debug form a `main` returning `Result` would
/// print, and without a backtrace for a user's mistake.
pub fn exit_code<E: AsRef<dyn std::error::Error + 'static>>(
    result: Result<(), E>,
) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_chain(e.as_ref()));
            std::process::ExitCode::FAILURE
        }
    }
}
