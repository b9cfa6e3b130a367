//! The `hclbf` command: a thin layer over the library. Exit codes (also in `--help` and the
//! README): 0 ok, 1 the check found a problem, 2 usage or input error.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(outcome) => ExitCode::from(outcome as u8),
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(cli::Outcome::InputError as u8)
        }
    }
}
