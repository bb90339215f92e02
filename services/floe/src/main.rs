//! `floe`: run, sweep, replay and benchmark the co-simulation; also the entry point of every
//! service process (`floe service NAME …`), so one binary serves the CLI and the services.

mod bench;
mod cli;
mod cpu;
mod csvnum;
mod inject;
mod launch;
mod manoeuvre;
mod placement;
mod presets;
mod replay;
mod router;
mod run;
mod scenario;
mod services;
mod sink_threads;
mod sweep;
mod testkit_cmd;

/// mimalloc instead of glibc's malloc (see docs/performance.md).
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// `RUST_LOG=zenoh_transport=debug floe …` writes Zenoh's own log (any `tracing` target) on
/// stderr, where a run's child processes write theirs too (they inherit the variable; their
/// stdout is not kept). Without `RUST_LOG` nothing is installed.
fn init_log() {
    if let Ok(filter) = tracing_subscriber::EnvFilter::try_from_default_env() {
        let _ = tracing_subscriber::fmt()
            .with_env_filter(filter)
            .with_writer(std::io::stderr)
            .with_ansi(false)
            .with_thread_names(true)
            .try_init();
    }
}

fn main() {
    let missing = cpu::missing_features();
    if !missing.is_empty() {
        eprintln!(
            "floe: this build uses CPU instructions this machine lacks ({}): it was compiled for \
             x86-64-v3 (.cargo/config.toml). Rebuild for any x86-64 CPU with \
             `RUSTFLAGS= cargo build --release` (same results, slower).",
            missing.join(", ")
        );
        std::process::exit(2);
    }
    init_log();
    let code = cli::main();
    std::process::exit(code);
}
