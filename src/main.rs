//! The `handeye` command: argument parsing and dispatch only; the work is in the library.

mod cli;

fn main() -> std::process::ExitCode {
    cli::run()
}
