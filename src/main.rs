//! The `handeye` command: argument parsing and dispatch only; the work is in the library.
//! With no arguments it opens the app (the cargo feature `gui`, on by default).

#[cfg(feature = "gui")]
mod app;
mod cli;

#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    cli::run()
}
