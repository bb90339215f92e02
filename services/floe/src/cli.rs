//! Command-line definitions and dispatch.

use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::{Args, Parser, Subcommand, ValueEnum};

use crate::launch::Fault;

#[derive(Parser)]
#[command(
    name = "floe",
    version,
    about = "A distributed co-simulation of a REMUS 100 AUV under sea ice"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Cmd,
}

#[derive(Subcommand)]
pub enum Cmd {
    /// Runs a scenario: every service its own process over Zenoh (or `--in-process`).
    Run(crate::run::RunArgs),
    /// One service process of a distributed run (started by `floe run`); `floe service
    /// recorder` is the run's read-only recorder (recording.rrd).
    Service(crate::run::ServiceArgs),
    /// A run again from its bus.log: `--to-rrd OUT.rrd`, `--viewer [ADDR]`, `--bus`.
    Replay(crate::replay::ReplayArgs),
    /// A Zenoh router (router mode from a JSON5 config) for services on several hosts or in
    /// containers; with `--session` it exits with that run's status when the clock is gone.
    Router(crate::router::RouterArgs),
    /// Scenario files: `floe scenario write` regenerates scenarios/thesis/ from the presets;
    /// `floe scenario check FILE…` validates files.
    Scenario {
        /// `write` or `check`.
        action: String,
        /// Files to check, or the directory to write (default scenarios/thesis).
        paths: Vec<PathBuf>,
        /// With `write`: the directory for the open-loop manoeuvre presets.
        #[arg(long, default_value = "scenarios/manoeuvres")]
        manoeuvres: PathBuf,
        /// With `write`: the directory for the abort presets (one scenario per abort cause);
        /// default `aborts/` beside the thesis directory (scenarios/aborts).
        #[arg(long)]
        aborts: Option<PathBuf>,
    },
    /// A Monte Carlo study: N seeds (× a parameter grid) of a scenario, in parallel in-process
    /// runs; writes sweep.csv, summary.csv and sweep.json.
    Sweep(crate::sweep::SweepArgs),
    /// Benchmarks: `floe bench` (the whole suite: runs/bench.json) or `floe bench bus`.
    Bench(BenchArgs),
    /// The backbone's test chain: five seeded participants without physics.
    #[command(subcommand)]
    Testkit(TestkitCmd),
    /// Writes the schema description and golden vectors (`schemas/`) from the Rust types.
    Schemas {
        /// Directory to write to.
        #[arg(long, default_value = "schemas")]
        out: PathBuf,
    },
}

/// How to reach the bus (shared by every process of a run).
#[derive(Args, Clone, Debug)]
pub struct BusArgs {
    /// Session id (second key segment); default: random.
    #[arg(long)]
    pub session: Option<String>,
    /// A standard Zenoh JSON5 config file (e.g. client mode against a router).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// Zenoh endpoint(s) to connect to.
    #[arg(long)]
    pub connect: Vec<String>,
    /// Zenoh endpoint(s) to listen on.
    #[arg(long)]
    pub listen: Vec<String>,
    /// How the processes of a local run reach each other when neither `--listen` nor
    /// `--zenoh-config` is given: Unix-domain sockets in a private directory of the run, each
    /// process linked to every other over Zenoh's low-latency transport (`unix`, the shortest
    /// hops; samples up to 60,000 bytes), the same sockets with Zenoh's default transport
    /// (`unix-batched`; samples up to 1 MiB), or TCP on 127.0.0.1 (`tcp`).
    #[arg(long, value_enum, default_value_t = Loopback::Unix)]
    pub loopback: Loopback,
    /// Internal, set by `floe run` on the processes it starts: this process is part of a local
    /// run's explicit mesh (`--loopback unix`; see `floe_bus::BusOptions::mesh`).
    #[arg(long, hide = true)]
    pub mesh: bool,
    /// Join timeout [s]: how long to wait for every participant before tick 0.
    #[arg(long, default_value_t = 15.0)]
    pub join_timeout: f64,
    /// Tick timeout [s]: how long one tick may take before the run fails.
    #[arg(long, default_value_t = 3.0)]
    pub tick_timeout: f64,
}

/// The links between the processes of a local run (see [`BusArgs::loopback`]).
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Loopback {
    /// Zenoh's `unixsock-stream` links, a socket per process in a directory of mode 0700, with
    /// every process linked directly to every other (no gossip) over Zenoh's low-latency
    /// transport: no TX-thread hand-off per sample, no fragmentation (samples up to
    /// `floe_bus::MESH_MAX_SAMPLE_BYTES`).
    #[default]
    Unix,
    /// The same sockets with Zenoh's default transport (batching, fragmentation), the links
    /// found by gossip: samples up to 1 MiB.
    UnixBatched,
    /// Zenoh's TCP transport on 127.0.0.1, an ephemeral port per process, links by gossip.
    Tcp,
}

impl Loopback {
    /// The value as `--loopback` spells it.
    pub fn as_arg(self) -> &'static str {
        match self {
            Loopback::Unix => "unix",
            Loopback::UnixBatched => "unix-batched",
            Loopback::Tcp => "tcp",
        }
    }

    /// Whether the run's processes listen on Unix sockets in a [`crate::launch::SocketDir`].
    pub fn sockets(self) -> bool {
        matches!(self, Loopback::Unix | Loopback::UnixBatched)
    }

    /// Whether they form an explicit low-latency mesh (`floe_bus::BusOptions::mesh`).
    pub fn mesh(self) -> bool {
        self == Loopback::Unix
    }

    /// How a table names the link.
    pub fn describe(self) -> &'static str {
        match self {
            Loopback::Unix => "Unix socket mesh",
            Loopback::UnixBatched => "Unix socket, batched",
            Loopback::Tcp => "TCP loopback",
        }
    }

    /// The one `floe bench` compares it with in the same run: the mesh with the batched
    /// transport over the same sockets (what the mesh buys), the others with the mesh.
    pub fn other(self) -> Loopback {
        match self {
            Loopback::Unix => Loopback::UnixBatched,
            Loopback::UnixBatched | Loopback::Tcp => Loopback::Unix,
        }
    }
}

impl BusArgs {
    pub fn options(&self, session: &str) -> floe_bus::BusOptions {
        floe_bus::BusOptions {
            session: session.to_string(),
            zenoh_config: self.zenoh_config.clone(),
            listen: self.listen.clone(),
            connect: self.connect.clone(),
            join_timeout: Duration::from_secs_f64(self.join_timeout),
            tick_timeout: Duration::from_secs_f64(self.tick_timeout),
            mesh: self.mesh,
        }
    }
}

#[derive(Subcommand)]
pub enum TestkitCmd {
    /// Runs the chain and prints its digest.
    Chain(ChainArgs),
    /// One chain participant process (started by `floe testkit chain`).
    Participant {
        /// Which participant (chain0 … chain4).
        name: String,
        #[arg(long)]
        seed: u64,
        #[arg(long)]
        decimate: bool,
        #[arg(long, default_value_t = 0)]
        pad: usize,
        #[command(flatten)]
        bus: BusArgs,
    },
}

#[derive(Args, Clone, Debug)]
pub struct ChainArgs {
    /// `zenoh` (separate processes) or `in-process`.
    #[arg(long, default_value = "zenoh")]
    pub transport: String,
    /// Ticks to run (0 … ticks−1).
    #[arg(long, default_value_t = 1000)]
    pub ticks: u64,
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// chain3 runs every 2nd tick.
    #[arg(long)]
    pub decimate: bool,
    /// Payload padding bytes per sample.
    #[arg(long, default_value_t = 0)]
    pub pad: usize,
    /// SIGKILL a participant when the clock reaches a tick: NAME@TICK.
    #[arg(long)]
    pub kill: Vec<Fault>,
    /// SIGSTOP a participant when the clock reaches a tick: NAME@TICK.
    #[arg(long)]
    pub stop: Vec<Fault>,
    /// Publish hostile input from a foreign peer when the clock reaches a tick:
    /// KIND[:PARTICIPANT]@TICK (kinds: garbage, truncated, oversized, version, foreign-session,
    /// unknown-sender, mismatch, stale, replay, flood, off-key; outcomes:
    /// services/floe/src/inject.rs).
    #[arg(long)]
    pub inject: Vec<crate::inject::Injection>,
    /// Do not start this participant (the run must fail at the join timeout).
    #[arg(long)]
    pub absent: Vec<String>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Which CPUs the chain's processes use (as `floe run --placement`): `auto` puts all five
    /// on one CPU and the clock on a second; `off` leaves them to the scheduler.
    #[arg(long, value_enum, default_value_t = crate::placement::PlacementMode::Auto)]
    pub placement: crate::placement::PlacementMode,
    #[command(flatten)]
    pub bus: BusArgs,
}

#[derive(Args)]
pub struct BenchArgs {
    /// What to benchmark: nothing (or `all`) for the whole suite, `bus` for the bus floor.
    pub what: Option<String>,
    /// The suite: the folder of the thesis scenarios.
    #[arg(long, default_value = "scenarios/thesis")]
    pub scenarios: PathBuf,
    /// The suite: seeds of the `--jobs 1` vs `--jobs 2` sweep.
    #[arg(long, default_value_t = 20)]
    pub sweep_seeds: u64,
    /// The suite: mission duration override of the sweep [s] (default: the scenario's).
    #[arg(long)]
    pub sweep_duration: Option<f64>,
    /// The suite: pairs of that sweep (`--jobs 1`, `--jobs 2`), back to back with the order
    /// alternating; the speed-up reported is the median over the pairs.
    #[arg(long, default_value_t = 3)]
    pub sweep_pairs: usize,
    /// The suite: with/without-recorder pairs of uhi-general, distributed (each pair ≈ 70 s);
    /// in-process runs twice as many. The cost reported is the median over the pairs. As many
    /// placed / `--placement off` pairs of the distributed run without the recorder.
    #[arg(long, default_value_t = 3)]
    pub recorder_pairs: usize,
    /// The suite: where the runs and bench.json go.
    #[arg(long, default_value = "runs/bench")]
    pub out: PathBuf,
    /// Ticks of the chain run.
    #[arg(long, default_value_t = 5000)]
    pub ticks: u64,
    /// Ping-pong round trips.
    #[arg(long, default_value_t = 5000)]
    pub pings: u64,
    /// Payload bytes per sample.
    #[arg(long, default_value_t = 256)]
    pub payload: usize,
    /// Write the table as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// The links of the distributed runs and the chain (see `floe run --loopback`); the raw
    /// hop is measured over both, the ratios are against this one.
    #[arg(long, value_enum, default_value_t = Loopback::Unix)]
    pub loopback: Loopback,
    /// Internal: run as the echo side of the ping-pong.
    #[arg(long, hide = true)]
    pub echo: Option<String>,
}

/// A random session id (16 hex digits) from the clock and the process id, never reused by
/// concurrent runs on one machine.
pub fn new_session_id() -> String {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    format!(
        "{:016x}",
        floe_bus::testkit::splitmix64(t ^ (u64::from(std::process::id()) << 32))
    )
}

pub fn main() -> i32 {
    let cli = Cli::parse();
    let result = match cli.command {
        Cmd::Testkit(TestkitCmd::Chain(a)) => crate::testkit_cmd::chain(a),
        Cmd::Testkit(TestkitCmd::Participant {
            name,
            seed,
            decimate,
            pad,
            bus,
        }) => crate::testkit_cmd::participant(&name, seed, decimate, pad, &bus),
        Cmd::Bench(a) => crate::bench::bench(a),
        Cmd::Sweep(a) => crate::sweep::run(a),
        Cmd::Run(a) => crate::run::run(a),
        Cmd::Service(a) => crate::run::service(a),
        Cmd::Replay(a) => crate::replay::replay(a),
        Cmd::Router(a) => crate::router::router(a),
        Cmd::Scenario {
            action,
            paths,
            manoeuvres,
            aborts,
        } => scenario_cmd(&action, &paths, &manoeuvres, aborts.as_deref()),
        Cmd::Schemas { out } => write_schemas(&out),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("floe: error: {e:#}");
            2
        }
    }
}

fn write_schemas(out: &std::path::Path) -> anyhow::Result<i32> {
    use anyhow::Context;
    std::fs::create_dir_all(out.join("golden"))?;
    std::fs::write(out.join("schema.json"), floe_schemas::description_json())
        .with_context(|| format!("writing {}", out.display()))?;
    for (name, bytes, value) in floe_schemas::golden::all() {
        std::fs::write(out.join("golden").join(format!("{name}.bin")), bytes)?;
        std::fs::write(
            out.join("golden").join(format!("{name}.json")),
            serde_json::to_string_pretty(&value)? + "\n",
        )?;
    }
    println!(
        "wrote {}/schema.json and {}/golden/",
        out.display(),
        out.display()
    );
    Ok(0)
}

fn scenario_cmd(
    action: &str,
    paths: &[PathBuf],
    manoeuvres: &Path,
    aborts: Option<&Path>,
) -> anyhow::Result<i32> {
    use crate::presets;
    use crate::scenario::Scenario;
    match action {
        "write" => {
            let dir = paths
                .first()
                .cloned()
                .unwrap_or_else(|| PathBuf::from("scenarios/thesis"));
            std::fs::create_dir_all(&dir)?;
            for (stem, _, source) in presets::ALL {
                let s = presets::preset(stem).expect("preset exists");
                let header = format!(
                    "# floe scenario `{stem}` — {source}.\n# Written by `floe scenario write` from the cores' thesis constructors; every value is explicit.\n\n"
                );
                let path = dir.join(format!("{stem}.toml"));
                std::fs::write(&path, header + &s.to_toml())?;
                println!("wrote {}", path.display());
            }
            std::fs::create_dir_all(manoeuvres)?;
            for (stem, _, source) in presets::MANOEUVRES {
                let s = presets::manoeuvre_preset(stem).expect("preset exists");
                let header = format!(
                    "# floe scenario `{stem}` — {source}.\n# Written by `floe scenario write` from the manoeuvre presets on the cores' thesis constructors; every value is explicit.\n\n"
                );
                let path = manoeuvres.join(format!("{stem}.toml"));
                std::fs::write(&path, header + &s.to_toml())?;
                println!("wrote {}", path.display());
            }
            let aborts = aborts
                .map(Path::to_path_buf)
                .unwrap_or_else(|| dir.parent().unwrap_or(Path::new("")).join("aborts"));
            std::fs::create_dir_all(&aborts)?;
            for (stem, _, source) in presets::ABORTS {
                let s = presets::abort_preset(stem).expect("preset exists");
                let header = format!(
                    "# floe scenario `{stem}` — {source}.\n# Written by `floe scenario write` from the abort presets on the cores' thesis constructors; every value is explicit.\n\n"
                );
                let path = aborts.join(format!("{stem}.toml"));
                std::fs::write(&path, header + &s.to_toml())?;
                println!("wrote {}", path.display());
            }
            Ok(0)
        }
        "check" => {
            let mut bad = 0;
            for p in paths {
                match Scenario::load(p) {
                    Ok(_) => println!("ok    {}", p.display()),
                    Err(e) => {
                        println!("error {e}");
                        bad += 1;
                    }
                }
            }
            Ok(if bad == 0 { 0 } else { 1 })
        }
        other => anyhow::bail!("floe scenario {other}: expected `write` or `check`"),
    }
}
