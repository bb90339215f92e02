//! `floe`: run, sweep, replay and benchmark the co-simulation; also the entry point of every
//! service process (`floe service NAME …`), so one binary serves the CLI and the services.

mod bench;
mod cli;
mod csvnum;
mod inject;
mod launch;
mod manoeuvre;
mod presets;
mod replay;
mod router;
mod run;
mod scenario;
mod services;
mod sweep;
mod testkit_cmd;

/// mimalloc instead of glibc's malloc (see docs/performance.md).
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    let code = cli::main();
    std::process::exit(code);
}
