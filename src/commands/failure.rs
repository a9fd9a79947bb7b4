//! How a command fails, and the exit status each kind of failure gives.

use std::process::ExitCode;

/// Exit status 2: the input was wrong; 1: the run itself failed.
pub enum Failure {
    Input(anyhow::Error),
    Run(anyhow::Error),
}

/// Prints a failure as `error: …` and maps a command's result to its exit status.
pub fn exit_code(result: Result<(), Failure>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
        Err(Failure::Run(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
