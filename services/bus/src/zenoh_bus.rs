//! The Zenoh transport: each participant its own process, the clock in the `floe` process.
//!
//! Protocol (the Python helper implements the same):
//! 1. **Join.** Every process declares its subscribers, then the liveliness token
//!    `floe/<s>/<name>/alive`. When it has seen the `alive` token of every roster member and of
//!    the clock, it declares `floe/<s>/<name>/ready`. A token declared after the subscribers
//!    travels behind them on the same link, so once A sees B's token, B's subscriptions are
//!    known to A and nothing A publishes to B is lost. The clock starts tick 0 only when every
//!    member is ready (bounded by the join timeout; the error lists who is missing).
//! 2. **Ticks.** The clock publishes a [`StepGrant`] on `floe/<s>/clock/step` allowing ticks up
//!    to `through_tick` (a sliding window). A participant computes tick k once it is granted and
//!    every input the roster prescribes for k has arrived, then publishes its outputs for k.
//!    All lockstep traffic uses congestion control *Block* and express delivery. Samples are
//!    keyed by tick, so repeats and late duplicates are harmless.
//! 3. **Completion.** The clock subscribes to the session's keys ([`clock_sample_keys`]: what
//!    `floe/<s>/**` matches, declared once every member is ready). It takes a member's samples
//!    either from those keys or, on a local run's mesh, from the member's batches
//!    ([`BATCH_TOPIC`]: a Rust member's `put`s on its outputs do not go to the clock there, an
//!    egress rule of its access control naming the clock's id [`mesh_clock_zid`]; the Python
//!    helper does not batch, and the clock reads its samples from the keys). It completes ticks
//!    in order (a tick is complete when every scheduled participant published every declared
//!    output), feeds
//!    them to the digest and the sinks, and ends the run at the last tick or after a tick that
//!    carries FLAG_END_OF_RUN, by publishing a `Finished` grant. When the roster has observers
//!    (the recorder), the clock also sends them every tick it completes in a [`TickJournal`]
//!    on `floe/<s>/clock/ticks` ([`JOURNAL_TICKS`], [`JOURNAL_BYTES`] or [`JOURNAL_PERIOD`],
//!    whichever comes first); its last journal carries the `Finished` or `Failed` grant and goes
//!    out just before that grant. Observers subscribe to `floe/<s>/clock/ticks` only, so no
//!    participant publishes to them and they do not wake for the running grants.
//! 4. **Failure.** A member's `alive` token disappearing (process exit, kill), a tick that does
//!    not complete within the tick timeout (a frozen participant), a sample on a member's key
//!    that does not decode or has another schema version, or two different payloads for one
//!    tick end the run with a [`BusError`] naming the participant and tick; the clock then
//!    publishes a `Failed` grant and participants exit. On a tick timeout the clock first
//!    queries `floe/<s>/*/status` ([`STATUS`]; every participant declares that queryable) for
//!    [`STATUS_QUERY_TIMEOUT`]: a participant that does not answer is frozen and is named as
//!    the culprit (a missing one first, else any other), ahead of one that answers
//!    `stepping tick k` (hung in its own code) and of those that answer which inputs they
//!    still wait for. A sample can reach the clock and not a peer when its sender is frozen
//!    mid-publication, so the frozen one need not be missing at the clock, and the clock's
//!    own view of who has its inputs cannot tell it from the blocked ones. On a mesh the
//!    clock's view also lags by the batches the members hold, so the members that say they
//!    are blocked at the stalled tick are listed too; the error names the clock's first
//!    incomplete tick, where the run's record ends. A lost participant is reported after
//!    [`LOSS_GRACE`] (300 ms), in which no grant goes out but ticks still complete (the
//!    others send their batches as soon as they see a member's `alive` token go), so that
//!    when it died of a bad sample that reaches the clock later (a large one), the bad sample
//!    is what the run reports, and the record keeps what the others finished. A member that
//!    fails (its step, a bad input, the clock gone) still sends the clock its unsent batch
//!    as its loop ends, so the record ends at its failure; only a member killed on a mesh
//!    (SIGKILL) takes its unsent batch with it: the record ends at most [`BATCH_TICKS`]
//!    before the tick it died at. Samples from unknown senders, other sessions, or mismatched
//!    keys are rejected and counted, never used.
//! 5. **Links.** A local run's processes are either a mesh ([`BusOptions::mesh`], `floe run`'s
//!    default: each process connects to the clock and to every process started before it,
//!    gossip off, Zenoh's low-latency transport, so every message must fit in
//!    [`MESH_MAX_MESSAGE_BYTES`]: a participant refuses to publish a sample over
//!    [`MESH_MAX_SAMPLE_BYTES`], the clock splits its journals at [`JOURNAL_MAX_BYTES`] and clips
//!    a `Failed` grant's reason) or peers that find each other by gossip over Zenoh's default
//!    transport (`--loopback unix-batched` or `tcp`, a router or a config file: samples up to
//!    [`floe_schemas::MAX_SAMPLE_BYTES`]). The protocol above is the same on both.

use crate::inbox::{inbox, Inbox, InboxSender, RecvTimeoutError};
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use floe_schemas::{
    encode, encoding_schema, BusSample, ClockState, Envelope, JournalSample, JournalTick,
    OutputBatch, StepGrant, TickJournal, SCHEMA_VERSION,
};
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;
use zenoh::sample::{Locality, SampleKind};
use zenoh::Wait;

use crate::{
    BusError, ClockDeliveries, Inputs, Offer, Participant, Rejections, Roster, RunSummary,
    SampleStore, TickCollector, TickSample, TickSink,
};

/// How a process reaches the bus.
#[derive(Debug, Clone)]
pub struct BusOptions {
    /// Session id: the second key segment; isolates concurrent runs.
    pub session: String,
    /// A standard Zenoh JSON5 config file (e.g. client mode against a router). When set,
    /// `listen`/`connect` below are only applied if non-empty.
    pub zenoh_config: Option<PathBuf>,
    /// Endpoints to listen on (default: the loopback, an ephemeral port).
    pub listen: Vec<String>,
    /// Endpoints to connect to (default: the clock's loopback endpoint).
    pub connect: Vec<String>,
    /// Bound on the wait for every member before tick 0.
    pub join_timeout: Duration,
    /// Bound on the wait for one tick.
    pub tick_timeout: Duration,
    /// A local run's explicit mesh (`floe run`'s default over Unix sockets): gossip off, since
    /// `connect` names the clock and every process started before this one, so each pair of
    /// processes has exactly one link; Zenoh's low-latency transport on it (a sample is written
    /// to the socket by the publishing thread, without the TX task's hand-off; QoS off; no
    /// fragmentation, so every message must fit in [`MESH_MAX_MESSAGE_BYTES`]); and a 20 ms
    /// connect retry for a socket not bound yet. Every process of the run must agree (the
    /// transport is negotiated per link). Ignored with `zenoh_config`.
    pub mesh: bool,
}

/// The largest message a mesh link carries (a low-latency link has no fragmentation: one
/// message is one frame of at most 65,535 bytes, Zenoh's batch size), with room for Zenoh's
/// own header (key, encoding) and a journal's framing.
pub const MESH_MAX_MESSAGE_BYTES: usize = 64_000;

/// Why a sample cannot go on a mesh (the Python helper words it the same).
pub fn mesh_too_large(topic: &str, bytes: usize) -> String {
    format!(
        "its `{topic}` sample is {bytes} bytes, over the {MESH_MAX_SAMPLE_BYTES} bytes a local run's low-latency links carry (run with --loopback unix-batched or tcp for samples up to {} bytes)",
        floe_schemas::MAX_SAMPLE_BYTES
    )
}

/// The largest sample (its whole envelope) a participant may publish on a mesh: small enough
/// that the clock's journal can carry it to the observers in one message. A larger one is
/// refused at its sender with [`BusError::ParticipantFailed`] naming the size and the limit;
/// `--loopback unix-batched` or `tcp` carry samples up to [`floe_schemas::MAX_SAMPLE_BYTES`].
pub const MESH_MAX_SAMPLE_BYTES: usize = 60_000;

/// The name the clock uses on the bus.
pub const CLOCK: &str = "clock";

/// How much longer than the join timeout a participant waits for the others (the Python
/// helper waits as long): the clock is the one that reports who is missing, and a participant
/// starts its wait before the clock starts its own (the clock's begins once every process is
/// started). With the same bound the first participant's wait ran out first under load; it
/// left, its `alive` token went with it, and the clock then listed it as missing beside the
/// one that really was (3 runs of 40 with both cores busy).
pub const PARTICIPANT_JOIN_GRACE: Duration = Duration::from_secs(2);

fn zerr(e: impl std::fmt::Display) -> BusError {
    BusError::Zenoh(e.to_string())
}

/// Opens a Zenoh session: peer mode on the loopback with multicast scouting off, unless a
/// config file says otherwise.
pub fn open_session(opts: &BusOptions) -> Result<zenoh::Session, BusError> {
    open_session_as(opts, MeshRole::Other)
}

/// Opens the clock's session ([`open_session`]; on a mesh with the id
/// [`mesh_clock_zid`], which the members' access control names).
pub fn open_clock_session(opts: &BusOptions) -> Result<zenoh::Session, BusError> {
    open_session_as(opts, MeshRole::Clock)
}

/// What a process is on a local run's mesh, for what its session adds to the config there.
enum MeshRole<'a> {
    /// The clock: its Zenoh id is [`mesh_clock_zid`].
    Clock,
    /// A member publishing these keys: an egress rule keeps its `put`s on them from the
    /// clock's link (they reach the clock batched, [`BATCH_TOPIC`]).
    Member(&'a [String]),
    /// Anyone else (injectors, observers, benches): nothing added.
    Other,
}

/// The Zenoh id of the clock of a local run's mesh for session `session`: 128 bits of
/// SHA-256 over the session id, with the top bit set (so it is never zero and always 32
/// lowercase hex digits, as Zenoh's config parses it). Every member derives it from the
/// session id it was started with, so it can name the clock in its access control before it
/// opens its session.
pub fn mesh_clock_zid(session: &str) -> String {
    use sha2::{Digest as _, Sha256};
    let h = Sha256::digest(format!("floe clock of session {session}").as_bytes());
    let mut b = [0u8; 16];
    b.copy_from_slice(&h[..16]);
    b[0] |= 0x80;
    hex::encode(b)
}

/// The access control of a member of a mesh: its `put`s on `keys` do not go out on the link to
/// the clock (the clock has them from its batches), while every other receiver, and every
/// other message to the clock (tokens, batches, status replies), is untouched.
fn member_acl(session: &str, keys: &[String]) -> String {
    format!(
        r#"{{"enabled": true, "default_permission": "allow",
            "rules": [{{"id": "batched", "messages": ["put"], "flows": ["egress"], "permission": "deny", "key_exprs": {}}}],
            "subjects": [{{"id": "clock", "zids": ["{}"]}}],
            "policies": [{{"rules": ["batched"], "subjects": ["clock"]}}]}}"#,
        json_list(keys),
        mesh_clock_zid(session)
    )
}

fn open_session_as(opts: &BusOptions, role: MeshRole) -> Result<zenoh::Session, BusError> {
    if opts.mesh && opts.zenoh_config.is_none() {
        one_zenoh_runtime();
    }
    let mut config = match &opts.zenoh_config {
        Some(path) => zenoh::Config::from_file(path)
            .map_err(|e| BusError::Zenoh(format!("zenoh config {}: {e}", path.display())))?,
        None => {
            let mut c = zenoh::Config::default();
            c.insert_json5("mode", "\"peer\"").map_err(zerr)?;
            c.insert_json5("scouting/multicast/enabled", "false")
                .map_err(zerr)?;
            c.insert_json5("scouting/gossip/enabled", json_bool(!opts.mesh))
                .map_err(zerr)?;
            if opts.mesh {
                c.insert_json5("transport/unicast/lowlatency", "true")
                    .map_err(zerr)?;
                c.insert_json5("transport/unicast/qos/enabled", "false")
                    .map_err(zerr)?;
                c.insert_json5(
                    "connect/retry",
                    r#"{"period_init_ms": 20, "period_max_ms": 500, "period_increase_factor": 2}"#,
                )
                .map_err(zerr)?;
                match role {
                    MeshRole::Clock => {
                        c.insert_json5("id", &format!("{:?}", mesh_clock_zid(&opts.session)))
                            .map_err(zerr)?;
                    }
                    MeshRole::Member(keys) if !keys.is_empty() => {
                        c.insert_json5("access_control", &member_acl(&opts.session, keys))
                            .map_err(zerr)?;
                    }
                    _ => {}
                }
            }
            let listen = if opts.listen.is_empty() {
                vec!["tcp/127.0.0.1:0".to_string()]
            } else {
                opts.listen.clone()
            };
            c.insert_json5("listen/endpoints", &json_list(&listen))
                .map_err(zerr)?;
            c
        }
    };
    if opts.zenoh_config.is_some() && !opts.listen.is_empty() {
        config
            .insert_json5("listen/endpoints", &json_list(&opts.listen))
            .map_err(zerr)?;
    }
    if !opts.connect.is_empty() {
        config
            .insert_json5("connect/endpoints", &json_list(&opts.connect))
            .map_err(zerr)?;
    }
    zenoh::open(config).wait().map_err(zerr)
}

/// The environment variable through which Zenoh lays out its runtimes (the `zenoh-runtime`
/// crate reads it once, when the process first needs a runtime).
pub const ZENOH_RUNTIME_ENV: &str = "ZENOH_RUNTIME";

/// How a process of a local run's mesh lays out Zenoh's runtimes: the RX, TX, accept and
/// network runtimes are handed over to the application runtime, so that one runtime, on two
/// worker threads, runs them all.
///
/// With Zenoh's default layout a received sample crosses threads inside the receiving process
/// before our callback even sees it: the socket is registered with the runtime that opened the
/// link, whose thread wakes in `epoll` and then wakes the RX runtime's thread that reads it,
/// and a process has up to six such threads (`app`, `acc`, `net`, `tx`, two `rx`). A lockstep
/// run is a chain of small messages, one or two in flight per process, and on a 2-core virtual
/// machine each extra wake-up costs more than the work it hands over. Measured on the thesis
/// mission over the mesh (docs/performance.md): 1.05–1.7× faster in interleaved pairs with a
/// sixth to a third less CPU, same digest.
///
/// **Two workers, not one.** With a single worker a process could hang at start-up for good
/// (about one chain run in 3,000 with both cores busy; CI met it as a service that never
/// joined). gdb showed the cycle: the main thread, declaring a subscriber, holds Zenoh's
/// routing lock (`ctrl_lock`) while it writes the declaration to a low-latency link, and is
/// parked in `block_on` on that write, which only the runtime's worker can complete (the
/// socket's readiness comes from the I/O driver the worker turns, and a task holding the
/// link runs there); the one worker is in an RX task blocked on the same routing lock (a
/// peer's declaration arriving). A second worker turns the driver while the first is
/// blocked, so the write completes and the lock is released; a hang then needs both workers
/// blocked on the lock at once during that write. Measured: 0 hangs in 12,000 chain runs
/// with two workers against 2 in 6,000 with one (docs/performance.md).
///
/// Only for the mesh ([`BusOptions::mesh`]), whose low-latency links write from the
/// publishing thread: with Zenoh's default transport the TX task that drains a link's queue
/// would share the runtime with the RX task that may wait for room in that queue (a router
/// forwarding to its clients with congestion control *Block*), and a compose run through a
/// router lost its clients that way. A user's own `ZENOH_RUNTIME` wins; `ZENOH_RUNTIME='()'`
/// restores Zenoh's defaults. (The late joins once blamed on this layout were a participant's
/// join wait running out before the clock's, more often when processes start faster: see
/// [`PARTICIPANT_JOIN_GRACE`].)
pub const ZENOH_RUNTIME_LAYOUT: &str =
    "(rx: (handover: app), acc: (handover: app), tx: (handover: app), net: (handover: app), app: (worker_threads: 2))";

/// Whether [`one_zenoh_runtime`] put [`ZENOH_RUNTIME_LAYOUT`] in this process's environment
/// (rather than finding a `ZENOH_RUNTIME` there).
static LAYOUT_SET_HERE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Puts [`ZENOH_RUNTIME_LAYOUT`] in this process's environment unless `ZENOH_RUNTIME` is
/// already set, and says whether it did. [`open_session`] calls it for a mesh session: Zenoh
/// reads the variable once, when the process first needs a runtime, so the process's first
/// session decides its layout.
pub fn one_zenoh_runtime() -> bool {
    if std::env::var_os(ZENOH_RUNTIME_ENV).is_some() {
        return false;
    }
    std::env::set_var(ZENOH_RUNTIME_ENV, ZENOH_RUNTIME_LAYOUT);
    LAYOUT_SET_HERE.store(true, std::sync::atomic::Ordering::SeqCst);
    true
}

/// Whether this process set `ZENOH_RUNTIME` itself ([`one_zenoh_runtime`]): a child it starts
/// must then not inherit it (`Command::env_remove`), since the child's own first session
/// decides whether it is part of a mesh.
pub fn zenoh_runtime_set_here() -> bool {
    LAYOUT_SET_HERE.load(std::sync::atomic::Ordering::SeqCst)
}

fn json_bool(b: bool) -> &'static str {
    if b {
        "true"
    } else {
        "false"
    }
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|s| format!("{s:?}")).collect();
    format!("[{}]", quoted.join(","))
}

/// What the Zenoh callbacks queue for the owning thread (callbacks do nothing else).
enum Event {
    Sample {
        key: String,
        encoding: String,
        bytes: Vec<u8>,
    },
    Token {
        key: String,
        present: bool,
    },
}

/// `floe/<s>/<name>/<topic>` → (name, topic).
fn split_key<'a>(key: &'a str, session: &str) -> Option<(&'a str, &'a str)> {
    let rest = key
        .strip_prefix("floe/")?
        .strip_prefix(session)?
        .strip_prefix('/')?;
    let (name, topic) = rest.split_once('/')?;
    if topic.contains('/') {
        return None;
    }
    Some((name, topic))
}

/// What the clock subscribes to, once every member is ready: `floe/<s>` and `floe/<s>/*/**`,
/// which between them match what `floe/<s>/**` matches (a test checks it), so the clock still
/// sees every sample on the session's keys, a foreign one included.
///
/// Why not `floe/<s>/**` itself, declared at the start. Zenoh sends a `put` to its
/// destinations in the order of the publisher's routing table: the resources matching the key
/// in the order they entered the table (a breadth-first walk of the key tree for those present
/// when the key's own resource was made, each later one appended), and the faces of each. Every
/// process has a `floe/<s>/**` resource from the liveliness subscriptions of the join, and it
/// is shallower than `floe/<s>/<name>/<topic>`, so with the clock's data subscription on it
/// every participant sent the clock its copy first and its consumers theirs after: on a mesh
/// the sender pays each receiver's wake-up in its `sendto` (≈ 21 µs on the 2-core VM,
/// docs/performance.md), so each hop of the tick's critical path waited for one to the clock
/// (seen with `strace -e sendto` on all five services). A resource no one else uses, declared
/// after every member is ready, is appended behind the consumers' in every table: the clock's
/// copy goes out last.
pub fn clock_sample_keys(session: &str) -> [String; 2] {
    [format!("floe/{session}"), format!("floe/{session}/*/**")]
}

fn subscribe(
    session: &zenoh::Session,
    key: &str,
    tx: &InboxSender<Event>,
) -> Result<zenoh::pubsub::Subscriber<()>, BusError> {
    let tx = tx.clone();
    session
        .declare_subscriber(key)
        .callback(move |s| {
            let _ = tx.send(Event::Sample {
                key: s.key_expr().as_str().to_string(),
                encoding: s.encoding().to_string(),
                bytes: s.payload().to_bytes().into_owned(),
            });
        })
        .wait()
        .map_err(zerr)
}

fn watch_tokens(
    session: &zenoh::Session,
    sess: &str,
    tx: &InboxSender<Event>,
) -> Result<zenoh::pubsub::Subscriber<()>, BusError> {
    let tx = tx.clone();
    session
        .liveliness()
        .declare_subscriber(format!("floe/{sess}/**"))
        .history(true)
        .callback(move |s| {
            let _ = tx.send(Event::Token {
                key: s.key_expr().as_str().to_string(),
                present: s.kind() == SampleKind::Put,
            });
        })
        .wait()
        .map_err(zerr)
}

/// Liveliness bookkeeping: who is alive and who is ready.
#[derive(Default)]
struct Presence {
    alive: BTreeSet<String>,
    ready: BTreeSet<String>,
}

impl Presence {
    /// Applies a token event; returns Some(name) when an `alive` token disappeared.
    fn apply(&mut self, session: &str, key: &str, present: bool) -> Option<String> {
        let (name, kind) = split_key(key, session)?;
        let set = match kind {
            "alive" => &mut self.alive,
            "ready" => &mut self.ready,
            _ => return None,
        };
        if present {
            set.insert(name.to_string());
            None
        } else {
            set.remove(name);
            (kind == "alive").then(|| name.to_string())
        }
    }
}

fn publish_envelope(
    publisher: &zenoh::pubsub::Publisher<'_>,
    env: &Envelope,
    type_name: &str,
) -> Result<(), BusError> {
    let bytes = env.to_bytes().map_err(|e| BusError::Zenoh(e.to_string()))?;
    publish_bytes(publisher, bytes, type_name)
}

fn publish_bytes(
    publisher: &zenoh::pubsub::Publisher<'_>,
    bytes: Vec<u8>,
    type_name: &str,
) -> Result<(), BusError> {
    publisher
        .put(bytes)
        .encoding(Encoding::APPLICATION_OCTET_STREAM.with_schema(encoding_schema(type_name)))
        .wait()
        .map_err(zerr)
}

fn declare_publisher<'a>(
    session: &'a zenoh::Session,
    key: String,
    type_name: &str,
) -> Result<zenoh::pubsub::Publisher<'a>, BusError> {
    session
        .declare_publisher(key)
        .congestion_control(CongestionControl::Block)
        .express(true)
        .encoding(Encoding::APPLICATION_OCTET_STREAM.with_schema(encoding_schema(type_name)))
        .wait()
        .map_err(zerr)
}

/// The topic of a participant's status queryable, `floe/<s>/<name>/status`: a diagnostic
/// (UTF-8 text for people and for the clock's choice of culprit), not a lockstep sample. The
/// clock queries it when a tick times out: a frozen process does not answer, a process hung
/// in its own `step` answers `stepping tick k`, and one blocked on its inputs names them.
pub const STATUS: &str = "status";

/// How long the clock waits for status replies after a tick timeout.
pub const STATUS_QUERY_TIMEOUT: Duration = Duration::from_millis(300);

/// What a participant is doing, as its status queryable reports it.
#[derive(Debug, Clone, PartialEq)]
enum Activity {
    Joining,
    /// Inside `step` for this tick.
    Stepping(u64),
    /// Waiting for events before this tick (just now: no detail yet).
    Waiting(u64),
    /// Blocked for at least 100 ms before this tick.
    Blocked {
        tick: u64,
        granted: bool,
        missing: Vec<String>,
    },
}

impl std::fmt::Display for Activity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Activity::Joining => write!(f, "joining"),
            Activity::Stepping(k) => write!(f, "stepping tick {k}"),
            Activity::Waiting(k) => write!(f, "waiting for tick {k}"),
            Activity::Blocked {
                tick,
                granted,
                missing,
            } => {
                write!(f, "waiting for tick {tick}:")?;
                if !granted {
                    write!(f, " the clock's grant")?;
                }
                if !missing.is_empty() {
                    write!(
                        f,
                        "{} input {}",
                        if *granted { "" } else { " and" },
                        missing.join(", ")
                    )?;
                }
                Ok(())
            }
        }
    }
}

fn set_activity(status: &Mutex<Activity>, a: Activity) {
    *status.lock().unwrap_or_else(|e| e.into_inner()) = a;
}

fn declare_status(
    session: &zenoh::Session,
    key: String,
    status: Arc<Mutex<Activity>>,
) -> Result<zenoh::query::Queryable<()>, BusError> {
    let reply_key = key.clone();
    session
        .declare_queryable(key)
        .callback(move |q| {
            let text = status.lock().unwrap_or_else(|e| e.into_inner()).to_string();
            let _ = q.reply(reply_key.as_str(), text).wait();
        })
        .wait()
        .map_err(zerr)
}

/// Asks every participant of the session for its status; returns name → text for those that
/// answered within `timeout` (a frozen process does not).
fn query_status(session: &zenoh::Session, s: &str, timeout: Duration) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let Ok(replies) = session
        .get(format!("floe/{s}/*/{STATUS}"))
        .target(zenoh::query::QueryTarget::All)
        .consolidation(zenoh::query::ConsolidationMode::None)
        .timeout(timeout)
        .wait()
    else {
        return out;
    };
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result() {
            if let Some((name, STATUS)) = split_key(sample.key_expr().as_str(), s) {
                let text = String::from_utf8_lossy(&sample.payload().to_bytes()).into_owned();
                out.insert(name.to_string(), text);
            }
        }
    }
    out
}

/// The tick a participant's status says it is blocked before, and whether on an input (`waiting
/// for tick k: … input …`, [`Activity::Blocked`]); `None` for any other status.
fn blocked_at(status: &str) -> Option<(u64, bool)> {
    let (k, what) = status.strip_prefix("waiting for tick ")?.split_once(':')?;
    Some((k.parse().ok()?, what.contains(" input ")))
}

/// Picks the culprit of a tick timeout and orders the participants still missing after it.
/// The culprit is, in this order of preference: a missing participant that did not answer the
/// status query (frozen); any other participant that did not answer (frozen after its sample
/// reached the clock but not its peers); a missing one that answers `stepping` (hung in its
/// own code); the first missing one. `participants` is the roster in causal order; returns
/// (name, what is known of it), the culprit first, then the other missing ones.
fn rank_missing(
    participants: &[String],
    missing: &[String],
    status: &BTreeMap<String, String>,
) -> Vec<(String, String)> {
    let what = |n: &String| {
        status
            .get(n)
            .cloned()
            .unwrap_or_else(|| "no answer to a status query".to_string())
    };
    let silent = |n: &&String| !status.contains_key(*n);
    let culprit = missing
        .iter()
        .find(silent)
        .or_else(|| participants.iter().find(silent))
        .or_else(|| {
            missing
                .iter()
                .find(|n| status.get(*n).is_some_and(|t| t.starts_with("stepping")))
        })
        .or_else(|| missing.first());
    let Some(culprit) = culprit else {
        return vec![];
    };
    let mut out = vec![(culprit.clone(), what(culprit))];
    out.extend(
        missing
            .iter()
            .filter(|n| *n != culprit)
            .map(|n| (n.clone(), what(n))),
    );
    out
}

/// How a participant process ended.
#[derive(Debug, Clone, PartialEq)]
pub struct ParticipantExit {
    /// Ticks it computed.
    pub ticks: u64,
    /// Samples it ignored (foreign, repeated, stale).
    pub ignored: u64,
}

/// Runs one participant over Zenoh until the clock says the run is over.
pub fn run_participant(
    opts: &BusOptions,
    roster: &Roster,
    name: &str,
    participant: &mut dyn Participant,
    dt_ns: u64,
) -> Result<ParticipantExit, BusError> {
    roster.validate()?;
    let spec = roster
        .get(name)
        .ok_or_else(|| BusError::Roster(format!("`{name}` is not a participant of this run")))?
        .clone();
    let s = opts.session.as_str();
    // On a mesh the clock gets this member's samples batched ([`BATCH_TOPIC`]), not one by one.
    let batched = opts.mesh && opts.zenoh_config.is_none();
    let output_keys: Vec<String> = spec
        .outputs
        .iter()
        .map(|t| floe_schemas::key(s, name, t))
        .collect();
    let session = if batched {
        open_session_as(opts, MeshRole::Member(&output_keys))?
    } else {
        open_session(opts)?
    };
    let (tx, rx) = inbox();
    let mut subs = Vec::new();
    let mut keys: BTreeSet<String> = spec
        .inputs
        .iter()
        .map(|i| floe_schemas::key(s, &i.from, &i.topic))
        .collect();
    keys.insert(floe_schemas::key(s, CLOCK, StepGrant::TOPIC));
    for k in &keys {
        subs.push(subscribe(&session, k, &tx)?);
    }
    let _tokens_sub = watch_tokens(&session, s, &tx)?;
    let mut publishers = BTreeMap::new();
    for t in &spec.outputs {
        publishers.insert(
            t.clone(),
            declare_publisher(&session, floe_schemas::key(s, name, t), "ParticipantOutput")?,
        );
    }
    let mut batch = if batched {
        Some(Batcher {
            publisher: declare_publisher(
                &session,
                floe_schemas::key(s, name, BATCH_TOPIC),
                OutputBatch::NAME,
            )?,
            ticks: Vec::new(),
            bytes: 0,
            encodings: Vec::new(),
            session_id: s.to_string(),
            sender: name.to_string(),
            dt_ns,
        })
    } else {
        None
    };
    let status = Arc::new(Mutex::new(Activity::Joining));
    let _status = declare_status(&session, floe_schemas::key(s, name, STATUS), status.clone())?;
    let _alive = session
        .liveliness()
        .declare_token(floe_schemas::key(s, name, "alive"))
        .wait()
        .map_err(zerr)?;

    // Join: wait for everyone's `alive`, then say `ready`.
    let mut presence = Presence::default();
    let mut needed: BTreeSet<String> = roster.members().into_iter().collect();
    needed.insert(CLOCK.to_string());
    let waits = opts.join_timeout + PARTICIPANT_JOIN_GRACE;
    let deadline = Instant::now() + waits;
    let mut early: Vec<Event> = Vec::new();
    while !needed.is_subset(&presence.alive) {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            let missing: Vec<String> = needed.difference(&presence.alive).cloned().collect();
            return Err(BusError::JoinTimeout {
                missing,
                waiting: vec![],
                timeout_s: waits.as_secs_f64(),
            });
        }
        match rx.recv_timeout(left) {
            Ok(Event::Token { key, present }) => {
                presence.apply(s, &key, present);
            }
            Ok(ev) => early.push(ev),
            Err(_) => {}
        }
    }
    let _ready = session
        .liveliness()
        .declare_token(floe_schemas::key(s, name, "ready"))
        .wait()
        .map_err(zerr)?;

    let mut store = SampleStore::new();
    let mut grant: Option<StepGrant> = None;
    let mut next_k = 0u64;
    let mut ignored = 0u64;
    let mut ticks = 0u64;
    let idle_limit = opts.join_timeout + opts.tick_timeout * 4;
    let mut last_event = Instant::now();
    let mut pending: std::collections::VecDeque<Event> = early.into();
    loop {
        // Compute every tick that is granted and has its inputs.
        let ticks_before = ticks;
        while let Some(g) = &grant {
            if next_k > g.through_tick {
                break;
            }
            let Some(payloads) = store.gather(roster, &spec.inputs, next_k) else {
                break;
            };
            let inputs = Inputs {
                specs: &spec.inputs,
                payloads: &payloads,
            };
            set_activity(&status, Activity::Stepping(next_k));
            let outputs = participant
                .step(next_k, next_k * dt_ns, &inputs)
                .map_err(|e| BusError::ParticipantFailed {
                    participant: name.to_string(),
                    tick: next_k,
                    reason: e.to_string(),
                })?;
            for o in outputs {
                let Some(publisher) = publishers.get(&o.topic) else {
                    return Err(BusError::ParticipantFailed {
                        participant: name.to_string(),
                        tick: next_k,
                        reason: format!("produced undeclared topic `{}`", o.topic),
                    });
                };
                let env = Envelope {
                    schema_version: SCHEMA_VERSION,
                    session: s.to_string(),
                    sender: name.to_string(),
                    topic: o.topic.clone(),
                    tick: next_k,
                    sim_time_ns: next_k * dt_ns,
                    flags: o.flags,
                    payload: o.payload,
                };
                let bytes = env.to_bytes().map_err(|e| BusError::Zenoh(e.to_string()))?;
                if opts.mesh && opts.zenoh_config.is_none() && bytes.len() > MESH_MAX_SAMPLE_BYTES {
                    return Err(BusError::ParticipantFailed {
                        participant: name.to_string(),
                        tick: next_k,
                        reason: mesh_too_large(&o.topic, bytes.len()),
                    });
                }
                publish_bytes(publisher, bytes, o.type_name)?;
                if let Some(b) = &mut batch {
                    let encoding = b.encoding(o.type_name);
                    b.add(
                        next_k,
                        JournalSample {
                            sender: name.to_string(),
                            topic: o.topic,
                            encoding,
                            flags: o.flags,
                            payload: env.payload,
                        },
                    )?;
                }
            }
            store.prune_before(next_k);
            ticks += 1;
            next_k += spec.every;
        }
        if let Some(b) = &mut batch {
            // Out when it spans BATCH_TICKS, or when this member is about to wait for a grant
            // (the clock grants on the ticks it completes, so it must have them).
            let blocked = grant.as_ref().is_none_or(|g| next_k > g.through_tick);
            if b.spans(next_k) >= BATCH_TICKS || (blocked && !b.ticks.is_empty()) {
                b.flush()?;
            }
        }
        if let Some(g) = &grant {
            match g.state {
                ClockState::Finished if next_k > g.through_tick => {
                    return Ok(ParticipantExit { ticks, ignored });
                }
                ClockState::Failed => return Err(BusError::ClockFailed(g.reason.clone())),
                _ => {}
            }
        }
        if ticks != ticks_before {
            set_activity(&status, Activity::Waiting(next_k));
        }
        let ev = match pending.pop_front() {
            Some(ev) => ev,
            None => match rx.recv_timeout(Duration::from_millis(100)) {
                Ok(ev) => ev,
                Err(RecvTimeoutError::Timeout) => {
                    // Blocked for a while: the clock gets what this member computed (so a
                    // failing run records it) ...
                    if let Some(b) = &mut batch {
                        b.flush()?;
                    }
                    // ... and the status says on what, for the clock's status query.
                    let granted = grant.as_ref().is_some_and(|g| next_k <= g.through_tick);
                    let missing = store.missing(roster, &spec.inputs, next_k);
                    set_activity(
                        &status,
                        Activity::Blocked {
                            tick: next_k,
                            granted,
                            missing,
                        },
                    );
                    if last_event.elapsed() > idle_limit {
                        return Err(BusError::ClockFailed(format!(
                            "nothing heard for {:.0} s while waiting for tick {next_k}",
                            idle_limit.as_secs_f64()
                        )));
                    }
                    continue;
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(BusError::Zenoh("channel closed".into()))
                }
            },
        };
        last_event = Instant::now();
        // Something arrived: what is missing may have changed (the detail comes back after
        // 100 ms without events).
        set_activity(&status, Activity::Waiting(next_k));
        match ev {
            Event::Token { key, present } => {
                if let Some(gone) = presence.apply(s, &key, present) {
                    if gone == CLOCK {
                        return Err(BusError::ClockLost { tick: next_k });
                    }
                    // A member is gone and the run will fail: the clock gets what this one
                    // computed, so the run's record keeps every tick the others finished.
                    if let Some(b) = &mut batch {
                        b.flush()?;
                    }
                }
            }
            Event::Sample { key, bytes, .. } => {
                let Some((sender, topic)) = split_key(&key, s) else {
                    ignored += 1;
                    continue;
                };
                let env = match Envelope::from_bytes(&bytes) {
                    Ok(env) => env,
                    Err(error) => {
                        return Err(BusError::BadSample {
                            sender: sender.to_string(),
                            topic: topic.to_string(),
                            tick: next_k,
                            error,
                        })
                    }
                };
                if env.session != s || env.sender != sender || env.topic != topic {
                    ignored += 1;
                    continue;
                }
                if sender == CLOCK {
                    let g: StepGrant = env.open().map_err(|error| BusError::BadSample {
                        sender: CLOCK.into(),
                        topic: topic.to_string(),
                        tick: next_k,
                        error,
                    })?;
                    let newer = match &grant {
                        None => true,
                        Some(old) => {
                            g.through_tick >= old.through_tick || g.state != ClockState::Running
                        }
                    };
                    if newer {
                        grant = Some(g);
                    }
                    continue;
                }
                match store.offer(sender, topic, env.tick, &env.payload)? {
                    Offer::Kept => {}
                    _ => ignored += 1,
                }
            }
        }
    }
}

/// The topic on which a member of a mesh sends the clock its own samples, batched:
/// `floe/<s>/<name>/batch`, an [`OutputBatch`] of its consecutive ticks (each with the samples
/// it published for that tick, exactly as published). The member's `put`s on its
/// output keys do not go out on the clock's link (an egress rule of its access control,
/// naming [`mesh_clock_zid`]), so the clock has one delivery per batch instead of one per
/// sample. A member sends a batch when it spans [`BATCH_TICKS`], when it is about to wait for
/// a grant, and when it has waited 100 ms for anything. Off a mesh (a router, a config file)
/// and for the Python helper nothing is batched: the clock subscribes to every key and takes
/// samples from either path, keyed by tick, so the two never disagree.
pub const BATCH_TOPIC: &str = OutputBatch::TOPIC;

/// A member's batch goes out once it spans this many ticks (a quarter of [`GRANT_WINDOW`]: the
/// clock completes ticks and grants on them while the members still have ticks granted).
pub const BATCH_TICKS: u64 = 16;

/// What a member of a mesh sends the clock ([`BATCH_TOPIC`]).
struct Batcher<'a> {
    publisher: zenoh::pubsub::Publisher<'a>,
    ticks: Vec<JournalTick>,
    bytes: usize,
    /// The Zenoh encoding string of each sample type this member published (made once).
    encodings: Vec<(&'static str, String)>,
    session_id: String,
    sender: String,
    dt_ns: u64,
}

impl Batcher<'_> {
    /// The encoding a sample of `type_name` travelled with, as the clock would read it.
    fn encoding(&mut self, type_name: &'static str) -> String {
        if let Some((_, e)) = self.encodings.iter().find(|(t, _)| *t == type_name) {
            return e.clone();
        }
        let e = encoding_of(type_name);
        self.encodings.push((type_name, e.clone()));
        e
    }

    /// How many ticks the batch spans once tick `next` is computed (0 when empty).
    fn spans(&self, next: u64) -> u64 {
        self.ticks.first().map_or(0, |t| next - t.tick)
    }

    fn add(&mut self, tick: u64, sample: JournalSample) -> Result<(), BusError> {
        let size = sample.payload.len()
            + sample.sender.len()
            + sample.topic.len()
            + sample.encoding.len()
            + JOURNAL_SAMPLE_OVERHEAD;
        if self.bytes + size > JOURNAL_MAX_BYTES {
            self.flush()?;
        }
        self.bytes += size;
        match self.ticks.last_mut() {
            Some(t) if t.tick == tick => t.samples.push(sample),
            _ => self.ticks.push(JournalTick {
                tick,
                samples: vec![sample],
            }),
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), BusError> {
        let Some(last) = self.ticks.last().map(|t| t.tick) else {
            return Ok(());
        };
        let batch = OutputBatch {
            ticks: std::mem::take(&mut self.ticks),
        };
        self.bytes = 0;
        let env = Envelope {
            schema_version: SCHEMA_VERSION,
            session: self.session_id.clone(),
            sender: self.sender.clone(),
            topic: BATCH_TOPIC.into(),
            tick: last,
            sim_time_ns: last * self.dt_ns,
            flags: 0,
            payload: encode(&batch).map_err(|e| BusError::Zenoh(e.to_string()))?,
        };
        publish_envelope(&self.publisher, &env, OutputBatch::NAME)
    }
}

impl Drop for Batcher<'_> {
    /// However the member's loop ends (a failed step, a bad input, the clock gone), the clock
    /// still gets the ticks this member computed and published, so the run's record keeps them
    /// up to the failure, as off the mesh. (A SIGKILL runs no drop: then the record ends at
    /// most [`BATCH_TICKS`] before the kill.)
    fn drop(&mut self) {
        let _ = self.flush();
    }
}

/// The Zenoh encoding a sample of type `type_name` travels with, as a receiver reads it.
fn encoding_of(type_name: &str) -> String {
    Encoding::APPLICATION_OCTET_STREAM
        .with_schema(encoding_schema(type_name))
        .to_string()
}

/// How long the clock keeps reading after it lost a participant before it reports the loss
/// (a bad sample found in that time is reported instead: it is the cause).
pub const LOSS_GRACE: Duration = Duration::from_millis(300);

/// How the clock runs.
#[derive(Debug, Clone)]
pub struct ClockConfig {
    /// Last tick of the run (inclusive) unless a participant ends it earlier.
    pub last_tick: u64,
    /// Base step Δt [ns].
    pub dt_ns: u64,
    /// How many ticks ahead of the last complete tick participants may run.
    pub window: u64,
}

/// The grant window of a run ([`ClockConfig::window`]): a grant goes out every half window, so
/// a wide one means fewer grant messages (one to every participant) per tick. The loop's
/// delayed edges keep the participants within a tick or two of each other whatever the
/// window, so it only bounds how far they compute past an end of run they have not heard of.
/// 64 against 8 before: 1.05–1.10× faster missions in three interleaved pairs, same digests
/// (`docs/performance.md`).
pub const GRANT_WINDOW: u64 = 64;

/// Called by the clock about every 50 ms with the current tick: returns an error to end the
/// run (e.g. the process supervisor saw a child exit).
pub trait Watchdog {
    fn check(&mut self, tick: u64) -> Option<BusError>;
}

/// A watchdog that never fires.
pub struct NoWatchdog;
impl Watchdog for NoWatchdog {
    fn check(&mut self, _: u64) -> Option<BusError> {
        None
    }
}

/// Runs the lockstep clock over Zenoh. On failure the summary covers the complete ticks.
// The error carries the summary of what completed before the failure (nothing recorded is
// lost); it is returned once per run, so its size does not matter.
#[allow(clippy::result_large_err)]
pub fn run_clock(
    opts: &BusOptions,
    roster: &Roster,
    cfg: &ClockConfig,
    sink: &mut dyn TickSink,
    watchdog: &mut dyn Watchdog,
) -> Result<RunSummary, (BusError, RunSummary)> {
    match open_clock_session(opts) {
        Ok(session) => run_clock_on(session, opts, roster, cfg, sink, watchdog),
        Err(e) => Err((e, empty_summary(cfg))),
    }
}

/// The summary of a run that failed before tick 0 (e.g. its session did not open).
pub fn empty_summary(cfg: &ClockConfig) -> RunSummary {
    TickCollector::new(cfg.last_tick, cfg.dt_ns).summary(&Rejections::default())
}

/// [`run_clock`] on a session the caller has already opened, e.g. before starting the
/// participants so that the clock's listener is bound before anyone needs it (`floe run`
/// picks a free port and binds it here, before a concurrent process can take it).
#[allow(clippy::result_large_err)]
pub fn run_clock_on(
    session: zenoh::Session,
    opts: &BusOptions,
    roster: &Roster,
    cfg: &ClockConfig,
    sink: &mut dyn TickSink,
    watchdog: &mut dyn Watchdog,
) -> Result<RunSummary, (BusError, RunSummary)> {
    let mut rej = Rejections::default();
    let mut collector = TickCollector::new(cfg.last_tick, cfg.dt_ns);
    let mut deliveries = ClockDeliveries::default();
    let result = clock_loop(
        session,
        opts,
        roster,
        cfg,
        sink,
        watchdog,
        &mut collector,
        (&mut rej, &mut deliveries),
    );
    let mut summary = collector.summary(&rej);
    summary.deliveries = deliveries;
    match result {
        Ok(()) => Ok(summary),
        Err(e) => Err((e, summary)),
    }
}

/// The longest reason a `Failed` grant carries to the participants and observers (the run's
/// report keeps the whole error): a grant must fit in one message of a mesh link.
const MAX_GRANT_REASON_BYTES: usize = 4096;

/// `s` cut to at most `max` bytes at a character boundary, marked with "…" when cut.
fn clip(s: &str, max: usize) -> String {
    if s.len() <= max {
        return s.to_string();
    }
    let mut end = max.saturating_sub('…'.len_utf8());
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}…", &s[..end])
}

struct ClockBus<'a> {
    publisher: zenoh::pubsub::Publisher<'a>,
    /// `floe/<s>/clock/ticks`, declared when the roster has observers.
    journal: Option<zenoh::pubsub::Publisher<'a>>,
    session_id: String,
}

/// A journal is sent once it holds this many ticks ([`TickJournal`])…
pub const JOURNAL_TICKS: usize = 250;
/// …or this many payload bytes…
pub const JOURNAL_BYTES: usize = 48 * 1024;
/// …and never more than this (a tick's samples then span two journals; an observer completes
/// a tick from whatever journals bring it): one journal fits in one message of a mesh link
/// ([`MESH_MAX_MESSAGE_BYTES`]) with any sample up to [`MESH_MAX_SAMPLE_BYTES`].
pub const JOURNAL_MAX_BYTES: usize = 62_000;
/// What a journaled sample costs beyond its payload and names (lengths, flags, tick).
const JOURNAL_SAMPLE_OVERHEAD: usize = 48;
/// …or when its oldest tick has waited this long (what a live viewer lags at most).
pub const JOURNAL_PERIOD: Duration = Duration::from_millis(50);

/// The clock's sink: every complete tick goes to the run's sink and, when the roster has
/// observers, into the journal the clock sends them (so no participant publishes to an
/// observer: one message per journal instead of one per sample and observer).
struct Journaling<'a> {
    inner: &'a mut dyn TickSink,
    /// `None` without observers.
    ticks: Option<Vec<JournalTick>>,
    bytes: usize,
    oldest: Option<Instant>,
    /// Journals closed at [`JOURNAL_MAX_BYTES`], not sent yet.
    full: Vec<Vec<JournalTick>>,
}

impl TickSink for Journaling<'_> {
    fn on_tick(&mut self, tick: u64, sim_time_ns: u64, samples: &crate::TickSamples) {
        self.on_tick_owned(tick, sim_time_ns, samples.clone());
    }

    /// The inner sink reads the tick, then the journal takes its samples (no copy).
    fn on_tick_owned(&mut self, tick: u64, sim_time_ns: u64, samples: crate::TickSamples) {
        self.inner.on_tick(tick, sim_time_ns, &samples);
        let Some(ticks) = &mut self.ticks else {
            return;
        };
        let mut cur = JournalTick {
            tick,
            samples: Vec::with_capacity(samples.len()),
        };
        for s in samples.into_values() {
            let size = s.payload.len()
                + s.sender.len()
                + s.topic.len()
                + s.encoding.len()
                + JOURNAL_SAMPLE_OVERHEAD;
            if self.bytes + size > JOURNAL_MAX_BYTES
                && (!ticks.is_empty() || !cur.samples.is_empty())
            {
                if !cur.samples.is_empty() {
                    let part = JournalTick {
                        tick,
                        samples: Vec::new(),
                    };
                    ticks.push(std::mem::replace(&mut cur, part));
                }
                self.full.push(std::mem::take(ticks));
                self.bytes = 0;
            }
            self.bytes += size;
            cur.samples.push(JournalSample {
                sender: s.sender,
                topic: s.topic,
                encoding: s.encoding,
                flags: s.flags,
                payload: s.payload,
            });
        }
        ticks.push(cur);
        self.oldest.get_or_insert_with(Instant::now);
    }
}

impl Journaling<'_> {
    fn due(&self) -> bool {
        let n = self.ticks.as_ref().map_or(0, Vec::len);
        !self.full.is_empty()
            || n >= JOURNAL_TICKS
            || self.bytes >= JOURNAL_BYTES
            || self.oldest.is_some_and(|t| t.elapsed() >= JOURNAL_PERIOD)
    }
}

impl ClockBus<'_> {
    /// Sends what the journal holds, with `end` when it is the last (nothing when it is empty
    /// and not the last, or when there are no observers).
    fn send_journal(
        &self,
        j: &mut Journaling,
        dt_ns: u64,
        end: Option<&StepGrant>,
    ) -> Result<(), BusError> {
        let (Some(publisher), Some(ticks)) = (&self.journal, &mut j.ticks) else {
            return Ok(());
        };
        for full in std::mem::take(&mut j.full) {
            self.publish_journal(publisher, full, None, dt_ns)?;
        }
        let ticks = std::mem::take(ticks);
        let with_end = end.is_none_or(|g| j.bytes + g.reason.len() <= JOURNAL_MAX_BYTES);
        j.bytes = 0;
        j.oldest = None;
        if with_end {
            self.publish_journal(publisher, ticks, end, dt_ns)
        } else {
            // The end's reason does not fit beside the ticks: the end goes alone, after them.
            self.publish_journal(publisher, ticks, None, dt_ns)?;
            self.publish_journal(publisher, Vec::new(), end, dt_ns)
        }
    }

    fn publish_journal(
        &self,
        publisher: &zenoh::pubsub::Publisher<'_>,
        ticks: Vec<JournalTick>,
        end: Option<&StepGrant>,
        dt_ns: u64,
    ) -> Result<(), BusError> {
        let last = match (ticks.last(), end) {
            (Some(t), _) => t.tick,
            (None, Some(g)) => g.through_tick,
            (None, None) => return Ok(()),
        };
        let journal = TickJournal {
            ticks,
            end: end.cloned(),
        };
        let env = Envelope {
            schema_version: SCHEMA_VERSION,
            session: self.session_id.clone(),
            sender: CLOCK.into(),
            topic: TickJournal::TOPIC.into(),
            tick: last,
            sim_time_ns: last * dt_ns,
            flags: 0,
            payload: encode(&journal).map_err(|e| BusError::Zenoh(e.to_string()))?,
        };
        publish_envelope(publisher, &env, TickJournal::NAME)
    }

    /// Ends the run: the last journal carries the end grant to the observers, then the grant
    /// goes to the participants.
    fn end(
        &self,
        j: &mut Journaling,
        through_tick: u64,
        state: ClockState,
        reason: &str,
        dt_ns: u64,
    ) -> Result<(), BusError> {
        let g = StepGrant {
            through_tick,
            state,
            reason: clip(reason, MAX_GRANT_REASON_BYTES),
        };
        let journal = self.send_journal(j, dt_ns, Some(&g));
        self.publish_grant(&g, dt_ns)?;
        journal
    }

    /// Grants the participants the ticks up to `through_tick`.
    fn grant(&self, through_tick: u64, dt_ns: u64) -> Result<(), BusError> {
        let g = StepGrant {
            through_tick,
            state: ClockState::Running,
            reason: String::new(),
        };
        self.publish_grant(&g, dt_ns)
    }

    fn publish_grant(&self, g: &StepGrant, dt_ns: u64) -> Result<(), BusError> {
        let env = Envelope {
            schema_version: SCHEMA_VERSION,
            session: self.session_id.clone(),
            sender: CLOCK.into(),
            topic: StepGrant::TOPIC.into(),
            tick: g.through_tick,
            sim_time_ns: g.through_tick * dt_ns,
            flags: 0,
            payload: encode(g).map_err(|e| BusError::Zenoh(e.to_string()))?,
        };
        publish_envelope(&self.publisher, &env, StepGrant::NAME)
    }
}

#[allow(clippy::too_many_arguments)]
fn clock_loop(
    session: zenoh::Session,
    opts: &BusOptions,
    roster: &Roster,
    cfg: &ClockConfig,
    sink: &mut dyn TickSink,
    watchdog: &mut dyn Watchdog,
    collector: &mut TickCollector,
    (rej, deliveries): (&mut Rejections, &mut ClockDeliveries),
) -> Result<(), BusError> {
    roster.validate()?;
    let s = opts.session.as_str();
    let (tx, rx): (InboxSender<Event>, Inbox<Event>) = inbox();
    let _tokens = watch_tokens(&session, s, &tx)?;
    let observed = !roster.observers.is_empty();
    let bus = ClockBus {
        publisher: declare_publisher(
            &session,
            floe_schemas::key(s, CLOCK, StepGrant::TOPIC),
            StepGrant::NAME,
        )?,
        journal: if !observed {
            None
        } else {
            Some(
                session
                    .declare_publisher(floe_schemas::key(s, CLOCK, TickJournal::TOPIC))
                    .congestion_control(CongestionControl::Block)
                    .allowed_destination(Locality::Remote)
                    .encoding(
                        Encoding::APPLICATION_OCTET_STREAM
                            .with_schema(encoding_schema(TickJournal::NAME)),
                    )
                    .wait()
                    .map_err(zerr)?,
            )
        },
        session_id: s.to_string(),
    };
    let mut sink = Journaling {
        ticks: observed.then(Vec::new),
        inner: sink,
        bytes: 0,
        oldest: None,
        full: Vec::new(),
    };
    let _alive = session
        .liveliness()
        .declare_token(floe_schemas::key(s, CLOCK, "alive"))
        .wait()
        .map_err(zerr)?;
    let members: BTreeSet<String> = roster.members().into_iter().collect();
    let mut presence = Presence::default();
    let deadline = Instant::now() + opts.join_timeout;
    while !members.is_subset(&presence.ready) {
        if let Some(e) = watchdog.check(0) {
            return Err(e);
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            let (waiting, missing): (Vec<String>, Vec<String>) = members
                .iter()
                .filter(|m| !presence.ready.contains(*m))
                .cloned()
                .partition(|m| presence.alive.contains(m));
            return Err(BusError::JoinTimeout {
                missing,
                waiting,
                timeout_s: opts.join_timeout.as_secs_f64(),
            });
        }
        if let Ok(Event::Token { key, present }) =
            rx.recv_timeout(left.min(Duration::from_millis(50)))
        {
            presence.apply(s, &key, present);
        }
    }

    // Every member is ready, so every member's routing table holds its consumers'
    // subscriptions: the clock's go in behind them (see `clock_sample_keys`), before the first
    // grant on the same links.
    let _all = clock_sample_keys(s)
        .iter()
        .map(|k| subscribe(&session, k, &tx))
        .collect::<Result<Vec<_>, _>>()?;
    let window = cfg.window.max(1);
    let mut through = collector.final_tick.min(window - 1);
    bus.grant(through, cfg.dt_ns)?;
    collector.started = Some(Instant::now());
    let mut last_progress = Instant::now();
    let mut last_watch = Instant::now();
    // Observers get every complete tick, and the end, in the last journal (`ClockBus::end`).
    let fail =
        |bus: &ClockBus, j: &mut Journaling, e: BusError, tick: u64| -> Result<(), BusError> {
            let _ = bus.end(j, tick, ClockState::Failed, &e.to_string(), cfg.dt_ns);
            // As after `Finished`: a moment for both to leave before the session closes.
            std::thread::sleep(Duration::from_millis(20));
            Err(e)
        };
    // A lost participant (exit, kill, lost liveliness) is reported after LOSS_GRACE, during
    // which no tick completes: a participant that died of a bad sample is found before the
    // clock has the same sample (a large one arrives later), and the bad sample, the cause,
    // is what the run must report.
    let mut loss: Option<(BusError, Instant)> = None;
    while !collector.finished() {
        if let Some((_, at)) = &loss {
            if at.elapsed() >= LOSS_GRACE {
                let (mut e, _) = loss.take().expect("a pending loss");
                // The run stopped where the ticks completed in the grace end.
                if let BusError::LostLiveliness { tick, .. }
                | BusError::Exited { tick, .. }
                | BusError::Interrupted { tick, .. } = &mut e
                {
                    *tick = collector.next;
                }
                return fail(&bus, &mut sink, e, collector.next);
            }
        } else if last_watch.elapsed() >= Duration::from_millis(50) {
            last_watch = Instant::now();
            if let Some(e) = watchdog.check(collector.next) {
                loss = Some((e, Instant::now()));
                continue;
            }
        }
        if loss.is_none() && last_progress.elapsed() >= opts.tick_timeout {
            let missing = collector.missing(roster);
            let mut names: Vec<String> = Vec::new();
            for (p, _) in &missing {
                if !names.contains(p) {
                    names.push(p.clone());
                }
            }
            let status = query_status(&session, s, STATUS_QUERY_TIMEOUT.min(opts.tick_timeout));
            let everyone: Vec<String> =
                roster.participants.iter().map(|p| p.name.clone()).collect();
            // On a mesh the clock's view lags the members' by the batches they still hold (a
            // frozen member cannot send its last one): the run stalled at the first tick a
            // member says it is blocked on an input for, and the members blocked at that tick
            // wait on the culprit too, whether the clock misses them or not. The error still
            // names the clock's first incomplete tick, where the run's record ends.
            let blocked: Vec<(&String, u64, bool)> = everyone
                .iter()
                .filter_map(|n| {
                    let (k, on_input) = blocked_at(status.get(n)?)?;
                    Some((n, k, on_input))
                })
                .collect();
            if let Some(stalled) = blocked.iter().filter(|b| b.2).map(|b| b.1).min() {
                for (n, k, _) in &blocked {
                    if *k <= stalled && !names.contains(n) {
                        names.push((*n).clone());
                    }
                }
            }
            names.sort_by_key(|n| everyone.iter().position(|e| e == n));
            let ranked = rank_missing(&everyone, &names, &status);
            let mut ranked = ranked.into_iter();
            let (participant, detail) = ranked.next().unwrap_or_default();
            let e = BusError::TickTimeout {
                participant,
                tick: collector.next,
                timeout_s: opts.tick_timeout.as_secs_f64(),
                detail,
                waiting: ranked.map(|(n, what)| format!("{n} ({what})")).collect(),
            };
            return fail(&bus, &mut sink, e, collector.next);
        }
        let ev = match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(ev) => ev,
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => {
                return Err(BusError::Zenoh("channel closed".into()))
            }
        };
        match ev {
            Event::Token { key, present } => {
                if let Some(gone) = presence.apply(s, &key, present) {
                    if members.contains(&gone) && loss.is_none() {
                        let e = BusError::LostLiveliness {
                            participant: gone,
                            tick: collector.next,
                        };
                        loss = Some((e, Instant::now()));
                    }
                }
            }
            Event::Sample {
                key,
                encoding,
                bytes,
            } => {
                let Some((sender, topic)) = split_key(&key, s) else {
                    rej.unknown_sender += 1;
                    continue;
                };
                if sender == CLOCK {
                    continue; // our own grants
                }
                let Some(spec) = roster.get(sender) else {
                    rej.unknown_sender += 1;
                    continue;
                };
                let now = collector.next;
                let bad = |error| BusError::BadSample {
                    sender: sender.to_string(),
                    topic: topic.to_string(),
                    tick: now,
                    error,
                };
                let env = match Envelope::from_bytes(&bytes) {
                    Ok(env) => env,
                    Err(error) => return fail(&bus, &mut sink, bad(error), now),
                };
                if env.session != s {
                    rej.foreign_session += 1;
                    continue;
                }
                if env.sender != sender || env.topic != topic {
                    rej.mismatched_key += 1;
                    continue;
                }
                // One sample, or a member's batch of them (BATCH_TOPIC).
                let samples: Vec<(u64, TickSample)> = if topic == BATCH_TOPIC {
                    let batch: OutputBatch = match env.open() {
                        Ok(b) => b,
                        Err(error) => return fail(&bus, &mut sink, bad(error), now),
                    };
                    deliveries.batches += 1;
                    let mut v = Vec::new();
                    for t in batch.ticks {
                        for js in t.samples {
                            v.push((
                                t.tick,
                                TickSample {
                                    sender: js.sender,
                                    topic: js.topic,
                                    encoding: js.encoding,
                                    flags: js.flags,
                                    payload: js.payload,
                                },
                            ));
                        }
                    }
                    deliveries.batched += v.len() as u64;
                    v
                } else {
                    deliveries.single += 1;
                    vec![(
                        env.tick,
                        TickSample {
                            sender: sender.to_string(),
                            topic: topic.to_string(),
                            encoding,
                            flags: env.flags,
                            payload: env.payload,
                        },
                    )]
                };
                for (tick, sample) in samples {
                    if sample.sender != sender || !spec.outputs.contains(&sample.topic) {
                        rej.mismatched_key += 1;
                        continue;
                    }
                    if tick > through {
                        rej.ahead_of_grant += 1;
                        continue;
                    }
                    match collector.add(tick, sample) {
                        Ok(Offer::Kept) => {}
                        Ok(Offer::Duplicate) => rej.duplicates += 1,
                        Ok(Offer::Stale) => rej.stale += 1,
                        Err(e) => return fail(&bus, &mut sink, e, collector.next),
                    }
                }
                // During a loss's grace the ticks the others finished still complete (on a
                // mesh their batches come then: a member sends what it holds as soon as it sees
                // a member's `alive` token go), so the run keeps every tick that was computed;
                // no grant goes out.
                if collector.complete(roster, &mut sink) > 0 {
                    last_progress = Instant::now();
                    if sink.due() {
                        bus.send_journal(&mut sink, cfg.dt_ns, None)?;
                    }
                    if loss.is_some() {
                        continue;
                    }
                    let want = collector.final_tick.min(collector.next + window - 1);
                    if collector.finished() {
                        break;
                    }
                    if want > through
                        && (want - through >= window / 2 || want == collector.final_tick)
                    {
                        through = want;
                        bus.grant(through, cfg.dt_ns)?;
                    }
                }
            }
        }
    }
    let reason = if collector.ended_by_flag {
        "ended by a participant"
    } else {
        "last tick reached"
    };
    bus.end(
        &mut sink,
        collector.final_tick,
        ClockState::Finished,
        reason,
        cfg.dt_ns,
    )?;
    // Give the grant a moment to leave before the session closes.
    std::thread::sleep(Duration::from_millis(20));
    Ok(())
}

/// Helper for shells: the schema name of a sample type's Zenoh encoding.
pub fn schema_of<T: BusSample>() -> String {
    encoding_schema(T::NAME)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The clock's mesh id is what Zenoh's config takes as an id (32 lowercase hex digits, not
    /// zero), the same for a session every time and another for another session; a member's
    /// access control with it is a valid Zenoh config.
    #[test]
    fn the_mesh_clock_id_and_the_member_access_control_are_valid_zenoh_config() {
        let a = mesh_clock_zid("run-1");
        assert_eq!(a, mesh_clock_zid("run-1"));
        assert_ne!(a, mesh_clock_zid("run-2"));
        assert_eq!(a.len(), 32);
        assert!(a
            .chars()
            .all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase()));
        let mut c = zenoh::Config::default();
        c.insert_json5("id", &format!("{a:?}")).expect("an id");
        let keys = vec![
            floe_schemas::key("run-1", "plant", "truth"),
            floe_schemas::key("run-1", "plant", "extra"),
        ];
        let acl = member_acl("run-1", &keys);
        c.insert_json5("access_control", &acl)
            .unwrap_or_else(|e| panic!("{e}: {acl}"));
        assert!(acl.contains(&a) && acl.contains("floe/run-1/plant/truth"));
    }

    /// The clock's two key expressions match exactly the keys `floe/<s>/**` matches: the
    /// session key itself, a member's key, and deeper and foreign keys, and nothing of another
    /// session; and they share no resource with the member keys' subscribers or the liveliness
    /// subscriptions (`floe/<s>/**`), so they enter each routing table last.
    #[test]
    fn clock_sample_keys_match_what_the_session_wildcard_matches() {
        use zenoh::key_expr::KeyExpr;
        let s = "a1b2";
        let all = KeyExpr::try_from(format!("floe/{s}/**")).unwrap();
        let keys = clock_sample_keys(s).map(|k| KeyExpr::try_from(k).unwrap());
        for probe in [
            format!("floe/{s}"),
            format!("floe/{s}/plant"),
            format!("floe/{s}/plant/truth"),
            format!("floe/{s}/clock/step"),
            format!("floe/{s}/intruder/x/y/z"),
            format!("floe/{s}x/plant/truth"),
            "floe/other/plant/truth".to_string(),
            "floe".to_string(),
            "elsewhere/a1b2/plant/truth".to_string(),
        ] {
            let k = KeyExpr::try_from(probe.clone()).unwrap();
            assert_eq!(
                keys.iter().any(|c| c.intersects(&k)),
                all.intersects(&k),
                "{probe}"
            );
        }
        for k in &keys {
            assert_ne!(k.as_str(), all.as_str());
            assert!(!k.as_str().ends_with("/plant/truth"));
        }
    }

    #[test]
    fn activity_texts() {
        assert_eq!(Activity::Stepping(7).to_string(), "stepping tick 7");
        assert_eq!(Activity::Waiting(7).to_string(), "waiting for tick 7");
        let blocked = |granted, missing: &[&str]| Activity::Blocked {
            tick: 7,
            granted,
            missing: missing.iter().map(|s| s.to_string()).collect(),
        };
        assert_eq!(
            blocked(true, &["a/x@6", "b/y@7"]).to_string(),
            "waiting for tick 7: input a/x@6, b/y@7"
        );
        assert_eq!(
            blocked(false, &["a/x@6"]).to_string(),
            "waiting for tick 7: the clock's grant and input a/x@6"
        );
        assert_eq!(
            blocked(false, &[]).to_string(),
            "waiting for tick 7: the clock's grant"
        );
    }

    #[test]
    fn a_blocked_status_gives_its_tick_and_whether_on_an_input() {
        let text = |a: Activity| a.to_string();
        let on_input = Activity::Blocked {
            tick: 431,
            granted: true,
            missing: vec!["chain1/value".into()],
        };
        assert_eq!(blocked_at(&text(on_input)), Some((431, true)));
        let on_grant = Activity::Blocked {
            tick: 480,
            granted: false,
            missing: vec![],
        };
        assert_eq!(blocked_at(&text(on_grant)), Some((480, false)));
        assert_eq!(blocked_at(&text(Activity::Stepping(7))), None);
        assert_eq!(blocked_at(&text(Activity::Waiting(7))), None);
        assert_eq!(blocked_at("waiting for tick x: input a/b"), None);
    }

    #[test]
    fn the_silent_participant_is_the_culprit_then_the_stepping_one() {
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<String>>();
        let everyone = names(&["plant", "estimator", "controller", "supervisor"]);
        let mut status = BTreeMap::new();
        let mut answer = |n: &str, t: &str| status.insert(n.to_string(), t.to_string());
        answer("plant", "waiting for tick 168");
        answer("estimator", "waiting for tick 168");
        answer(
            "controller",
            "waiting for tick 167: input supervisor/mission@166",
        );
        // The frozen one is missing too: it is named first, the rest keep their causal order.
        let r = rank_missing(&everyone, &names(&["controller", "supervisor"]), &status);
        assert_eq!(
            r[0],
            ("supervisor".into(), "no answer to a status query".into())
        );
        assert_eq!(r[1].0, "controller");
        assert_eq!(r.len(), 2);
        // Its sample reached the clock but not the controller: still named, though not missing.
        let r = rank_missing(&everyone, &names(&["controller"]), &status);
        assert_eq!(r[0].0, "supervisor");
        assert_eq!(r[1].0, "controller");
        // Everyone answers: the one inside its step comes first, then the first missing.
        status.insert("supervisor".into(), "stepping tick 167".into());
        let r = rank_missing(&everyone, &names(&["controller", "supervisor"]), &status);
        let order: Vec<&str> = r.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(order, ["supervisor", "controller"]);
        status.insert("supervisor".into(), "waiting for tick 167".into());
        let r = rank_missing(&everyone, &names(&["controller", "supervisor"]), &status);
        assert_eq!(r[0].0, "controller");
        // Nobody missing and everyone answering: nothing to rank.
        assert!(rank_missing(&everyone, &[], &status).is_empty());
    }

    fn tick_of(sizes: &[usize]) -> crate::TickSamples {
        sizes
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let sender = format!("p{i}");
                let s = crate::TickSample {
                    sender: sender.clone(),
                    topic: "out".into(),
                    encoding: "floe.ChainValue.v1".into(),
                    flags: 0,
                    payload: vec![i as u8; *n],
                };
                (format!("{sender}/out"), s)
            })
            .collect()
    }

    /// Every journal the clock would send fits in one message of a mesh link, even when a
    /// tick's samples are large, and the journals together carry every sample once, in order.
    #[test]
    fn journals_split_at_the_mesh_message_size_and_lose_nothing() {
        let mut inner = crate::NullSink;
        let mut j = Journaling {
            inner: &mut inner,
            ticks: Some(Vec::new()),
            bytes: 0,
            oldest: None,
            full: Vec::new(),
        };
        let ticks = [
            vec![400, 900, 300, 1200, 500],
            vec![MESH_MAX_SAMPLE_BYTES, 20_000, 45_000, 100],
            vec![10; 5],
            vec![30_000, 30_000, 30_000],
        ];
        let mut sent: Vec<Vec<JournalTick>> = Vec::new();
        for (k, sizes) in ticks.iter().enumerate() {
            j.on_tick_owned(k as u64, 0, tick_of(sizes));
            if j.due() {
                sent.append(&mut j.full);
                sent.push(std::mem::take(j.ticks.as_mut().unwrap()));
                j.bytes = 0;
            }
        }
        sent.append(&mut j.full);
        sent.push(std::mem::take(j.ticks.as_mut().unwrap()));
        let mut seen: Vec<(u64, usize)> = Vec::new();
        for batch in sent.into_iter().filter(|b| !b.is_empty()) {
            let journal = TickJournal {
                ticks: batch,
                end: None,
            };
            let env = Envelope {
                schema_version: SCHEMA_VERSION,
                session: "s0123456789abcdef".into(),
                sender: CLOCK.into(),
                topic: TickJournal::TOPIC.into(),
                tick: 3,
                sim_time_ns: 0,
                flags: 0,
                payload: encode(&journal).unwrap(),
            };
            let n = env.to_bytes().unwrap().len();
            assert!(n <= MESH_MAX_MESSAGE_BYTES, "a journal of {n} bytes");
            for t in journal.ticks {
                seen.extend(t.samples.iter().map(|s| (t.tick, s.payload.len())));
            }
        }
        let want: Vec<(u64, usize)> = ticks
            .iter()
            .enumerate()
            .flat_map(|(k, sizes)| sizes.iter().map(move |n| (k as u64, *n)))
            .collect();
        assert_eq!(seen, want);
    }

    #[test]
    fn a_long_reason_is_clipped_at_a_character_boundary() {
        assert_eq!(clip("short", 10), "short");
        let long = "é".repeat(3000);
        let c = clip(&long, MAX_GRANT_REASON_BYTES);
        assert!(
            c.len() <= MAX_GRANT_REASON_BYTES && c.ends_with('…'),
            "{}",
            c.len()
        );
    }
}
