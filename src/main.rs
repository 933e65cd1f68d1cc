//! The `handeye` command: argument parsing and dispatch only; the work is in the library.
//! With no arguments it opens the app (the cargo feature `gui`, on by default).

#[cfg(feature = "gui")]
mod app;
mod cli;

// glibc hands each large vector (motions, indices, LBG's passes) back to the system when it is
// freed and faults the next one in page by page: a fifth of a calibration's time at 1,500
// frames. mimalloc keeps them for the next allocation (docs/PERFORMANCE.md).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    cli::run()
}
