//! The `hclbf` command: a thin layer over the library. Exit codes (also in `--help` and the
//! README): 0 ok, 1 the check found a problem, 2 usage or input error.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // Die quietly on a closed pipe (`hclbf audit --json | head`) like other Unix filters,
    // instead of panicking inside `println!`.
    // SAFETY: called first thing, before any other thread exists; SIG_DFL is always valid.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(outcome) => ExitCode::from(outcome as u8),
        Err(err) => {
            eprintln!("error: {}", cli::error_text(&err));
            ExitCode::from(cli::Outcome::InputError as u8)
        }
    }
}
