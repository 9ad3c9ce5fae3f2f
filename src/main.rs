//! The `tapas` binary: parses the command line and dispatches to the library; prints the error chain once.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = tapas::cli::Cli::parse();
    match tapas::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", tapas::cli::error_text(&e));
            std::process::ExitCode::FAILURE
        }
    }
}
