//! Starting participant processes and watching them: the process side of a distributed run.
//!
//! The clock's [`Watchdog`] polls every child: a child that exits before the run is over ends
//! the run with an error naming it and the tick. The same watchdog carries the fault
//! manipulators used by the tests (`--kill NAME@TICK`, `--stop NAME@TICK`): they act when the
//! clock reaches that tick.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicI32, Ordering};
use std::time::{Duration, Instant};

use floe_bus::{BusError, Watchdog};

/// A fault to inject into a child process at a tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Fault {
    pub participant: String,
    pub tick: u64,
    /// SIGKILL (true) or SIGSTOP (false).
    pub kill: bool,
}

impl std::str::FromStr for Fault {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (p, t) = s
            .split_once('@')
            .ok_or_else(|| format!("`{s}`: expected PARTICIPANT@TICK"))?;
        let tick = t
            .parse()
            .map_err(|_| format!("`{s}`: tick `{t}` is not a whole number"))?;
        Ok(Fault {
            participant: p.to_string(),
            tick,
            kill: true,
        })
    }
}

/// The signal that asked a distributed run to stop (0: none yet), set by the handler
/// [`catch_interrupts`] installs.
static INTERRUPT: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_interrupt(sig: libc::c_int) {
    // Only async-signal-safe work here: a store, and `_exit` on a second signal.
    if INTERRUPT.swap(sig, Ordering::SeqCst) != 0 {
        // SAFETY: `_exit` is async-signal-safe; the user asked twice.
        unsafe { libc::_exit(128 + sig) };
    }
}

/// Makes SIGINT (Ctrl-C) and SIGTERM end a run like a failure instead of killing the
/// process. Distributed, the [`Children`] watchdog reports it at its next check (50 ms), the
/// clock sends the `Failed` grant, the services and the recorder exit and finish their files,
/// and the run directory gets its report, `bus.log` and time series of every completed tick;
/// the socket directory is removed. In-process (`floe run --in-process`, `floe sweep`), the
/// run's sink asks the runner to stop after the tick it completed ([`floe_bus::TickSink::stop`])
/// and the same files are written. A second signal exits at once. Call it once the run is set
/// up (for a distributed run, once the clock's session is open).
pub fn catch_interrupts() {
    let handler = on_interrupt as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only touches an atomic and calls `_exit`.
    unsafe {
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
    }
}

/// Gives SIGINT and SIGTERM back their default action (ending the process) once the part
/// that handles them is over, so that a later Ctrl-C (e.g. in `floe bench` after its sweep)
/// is not swallowed. A signal that already came stays recorded.
pub fn release_interrupts() {
    // SAFETY: restoring the default disposition has no preconditions.
    unsafe {
        libc::signal(libc::SIGINT, libc::SIG_DFL);
        libc::signal(libc::SIGTERM, libc::SIG_DFL);
    }
}

/// The signal that interrupted the run, if one did (see [`catch_interrupts`]).
pub fn interrupted() -> Option<i32> {
    match INTERRUPT.load(Ordering::SeqCst) {
        0 => None,
        sig => Some(sig),
    }
}

/// "interrupted by SIGINT" once a signal came (see [`catch_interrupts`]): what a run that
/// stops for it reports, followed by the tick.
pub fn interrupt_reason() -> Option<String> {
    interrupted().map(|sig| format!("interrupted by {}", signal_name(sig)))
}

fn signal_name(sig: i32) -> String {
    match sig {
        libc::SIGINT => "SIGINT".into(),
        libc::SIGTERM => "SIGTERM".into(),
        other => format!("signal {other}"),
    }
}

/// One started participant process.
pub struct ChildProc {
    pub name: String,
    pub child: Child,
}

/// Finds a free loopback TCP port for the clock to listen on.
pub fn free_port() -> std::io::Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0")?;
    Ok(l.local_addr()?.port())
}

/// How many free ports [`open_clock_session`] tries before it gives up.
pub const BIND_ATTEMPTS: usize = 8;

/// The longest Unix socket path floe makes (`sun_path` holds 108 bytes with its NUL; Zenoh's
/// listener adds nothing to the path itself, and its `.lock` file is not a socket).
const MAX_SOCKET_PATH: usize = 100;

/// The private directory of a local run's Unix sockets: one socket per process
/// (`<dir>/<name>.sock`), mode 0700 so that no other user can connect, removed with
/// everything in it when dropped (after the run's processes are reaped). It lives under the
/// system's temporary directory, or `/tmp` when that path is too long for a socket.
#[derive(Debug)]
pub struct SocketDir {
    path: std::path::PathBuf,
}

impl SocketDir {
    /// Creates a fresh directory `floe-<pid>-<n>` (never one that exists).
    pub fn create() -> std::io::Result<SocketDir> {
        use std::os::unix::fs::DirBuilderExt;
        use std::sync::atomic::AtomicU32;
        static NEXT: AtomicU32 = AtomicU32::new(0);
        let mut base = std::env::temp_dir();
        // `<base>/floe-<pid>-<n>/<longest name>.sock` must fit in a socket address.
        if base.as_os_str().len() + 48 > MAX_SOCKET_PATH {
            base = std::path::PathBuf::from("/tmp");
        }
        remove_stale_socket_dirs(&base);
        loop {
            let n = NEXT.fetch_add(1, Ordering::Relaxed);
            let path = base.join(format!("floe-{}-{n}", std::process::id()));
            match std::fs::DirBuilder::new().mode(0o700).create(&path) {
                Ok(()) => return Ok(SocketDir { path }),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => {
                    return Err(std::io::Error::new(
                        e.kind(),
                        format!(
                            "creating the run's socket directory {}: {e}",
                            path.display()
                        ),
                    ))
                }
            }
        }
    }

    /// The directory.
    #[cfg(test)]
    pub fn path(&self) -> &std::path::Path {
        &self.path
    }

    /// The Zenoh endpoint process `name` listens on.
    pub fn endpoint(&self, name: &str) -> String {
        format!("unixsock-stream/{}/{name}.sock", self.path.display())
    }

    /// `--listen <endpoint>` for process `name`, or nothing without a socket directory (the
    /// process then listens where its defaults or its Zenoh config say).
    pub fn listen_args(dir: Option<&SocketDir>, name: &str) -> Vec<String> {
        match dir {
            Some(d) => vec!["--listen".into(), d.endpoint(name)],
            None => vec![],
        }
    }

    /// What process `name` is told about its links: [`SocketDir::listen_args`] and, in a mesh
    /// (`floe_bus::BusOptions::mesh`), `--mesh` and a `--connect` to the socket of every
    /// process started before it (`earlier`, in order; the clock's is the caller's). So each
    /// pair of processes has one link, opened by the later one.
    pub fn link_args(
        dir: Option<&SocketDir>,
        mesh: bool,
        name: &str,
        earlier: &[String],
    ) -> Vec<String> {
        let mut a = Self::listen_args(dir, name);
        if let (Some(d), true) = (dir, mesh) {
            a.push("--mesh".into());
            for e in earlier {
                a.extend(["--connect".into(), d.endpoint(e)]);
            }
        }
        a
    }
}

/// Removes the socket directories that runs killed outright (SIGKILL, a crash) left in
/// `base`: `floe-<pid>-<n>` directories of this user whose process is gone and which hold
/// nothing but sockets and Zenoh's `.lock` files. Anything else is left alone.
fn remove_stale_socket_dirs(base: &std::path::Path) {
    use std::os::unix::fs::{FileTypeExt, MetadataExt};
    let Ok(entries) = std::fs::read_dir(base) else {
        return;
    };
    // SAFETY: getuid has no preconditions.
    let uid = unsafe { libc::getuid() };
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix("floe-"))
            .and_then(|rest| rest.split_once('-'))
            .filter(|(pid, n)| {
                !pid.is_empty()
                    && !n.is_empty()
                    && pid.bytes().chain(n.bytes()).all(|b| b.is_ascii_digit())
            })
            .and_then(|(pid, _)| pid.parse::<u32>().ok())
        else {
            continue;
        };
        let path = e.path();
        let Ok(meta) = std::fs::symlink_metadata(&path) else {
            continue;
        };
        if !meta.is_dir()
            || meta.uid() != uid
            || pid == std::process::id()
            || std::path::Path::new(&format!("/proc/{pid}")).exists()
        {
            continue;
        }
        let only_sockets = std::fs::read_dir(&path).is_ok_and(|files| {
            files.flatten().all(|f| {
                f.file_type().is_ok_and(|t| t.is_socket())
                    || f.file_name().to_string_lossy().ends_with(".lock")
            })
        });
        if only_sockets {
            let _ = std::fs::remove_dir_all(&path);
        }
    }
}

impl Drop for SocketDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

/// Opens the clock's Zenoh session, before any participant is started, so that the endpoint
/// the participants are told to connect to is already bound.
///
/// With neither a listen endpoint nor a Zenoh config given, the clock listens on a Unix
/// socket in a fresh [`SocketDir`] (returned: the participants listen there too, and it must
/// outlive them; with `--loopback unix` the session is the first of the run's mesh and
/// `bus.mesh` is set), or with `--loopback tcp` on a free loopback port. A free port can only be
/// found by binding and releasing it, so another process (a concurrent run, a test) may take
/// it before the session binds it; the session then fails to open and a fresh port is tried,
/// up to [`BIND_ATTEMPTS`] times. On return `bus.listen` names the endpoint the session
/// listens on.
pub fn open_clock_session(
    bus: &mut crate::cli::BusArgs,
    session: &str,
) -> Result<(zenoh::Session, Option<SocketDir>), BusError> {
    if bus.zenoh_config.is_none() && bus.listen.is_empty() && bus.loopback.sockets() {
        let dir = SocketDir::create().map_err(|e| BusError::Zenoh(e.to_string()))?;
        bus.listen = vec![dir.endpoint(floe_bus::CLOCK)];
        bus.mesh = bus.loopback.mesh();
        return match floe_bus::open_clock_session(&bus.options(session)) {
            Ok(z) => Ok((z, Some(dir))),
            Err(e) => {
                let e = format!("the clock could not listen on {}: {e}", bus.listen[0]);
                bus.listen.clear();
                Err(BusError::Zenoh(e))
            }
        };
    }
    open_clock_session_with(bus, session, free_port).map(|z| (z, None))
}

/// [`open_clock_session`] over TCP, with the port picker given (the tests hand it a taken
/// port).
fn open_clock_session_with(
    bus: &mut crate::cli::BusArgs,
    session: &str,
    mut pick: impl FnMut() -> std::io::Result<u16>,
) -> Result<zenoh::Session, BusError> {
    if bus.zenoh_config.is_some() || !bus.listen.is_empty() {
        return floe_bus::open_session(&bus.options(session));
    }
    let mut last = String::new();
    for _ in 0..BIND_ATTEMPTS {
        let port =
            pick().map_err(|e| BusError::Zenoh(format!("finding a free loopback port: {e}")))?;
        let endpoint = format!("tcp/127.0.0.1:{port}");
        bus.listen = vec![endpoint.clone()];
        match floe_bus::open_session(&bus.options(session)) {
            Ok(z) => return Ok(z),
            Err(e) => last = format!("{endpoint}: {e}"),
        }
    }
    bus.listen.clear();
    Err(BusError::Zenoh(format!(
        "the clock could not listen on a free loopback port in {BIND_ATTEMPTS} attempts \
         (each port was taken before it could be bound); the last: {last}"
    )))
}

/// A child decides its own Zenoh runtime layout by its first session (a mesh one gets
/// `floe_bus::ZENOH_RUNTIME_LAYOUT`): it does not inherit the layout this process set for
/// itself, only a `ZENOH_RUNTIME` the user set.
pub fn own_zenoh_runtime(cmd: &mut Command) {
    if floe_bus::zenoh_runtime_set_here() {
        cmd.env_remove(floe_bus::ZENOH_RUNTIME_ENV);
    }
}

/// Starts `floe <args…>` as a child process (stdout to null, stderr inherited so participant
/// errors reach the user), in a process group of its own: a SIGSTOP fault then freezes only
/// that child, and the kernel's SIGHUP + SIGCONT to a stopped member of an orphaned process
/// group (the caller's group once its shell is gone, as under `nohup … &`) cannot resume it
/// behind the tick timeout's back. A child that loses the clock exits by itself (its
/// liveliness watch), so it needs no terminal signal.
///
/// With `cpu`, the child runs on that CPU alone ([`crate::placement::pin_child`]).
pub fn spawn_floe(name: &str, args: &[String], cpu: Option<usize>) -> std::io::Result<ChildProc> {
    let exe = std::env::current_exe()?;
    let mut cmd = Command::new(exe);
    own_zenoh_runtime(&mut cmd);
    if let Some(cpu) = cpu {
        crate::placement::pin_child(&mut cmd, cpu);
    }
    let child = cmd
        .args(args)
        .process_group(0)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()?;
    Ok(ChildProc {
        name: name.to_string(),
        child,
    })
}

/// Starts an arbitrary command (a Python participant, say), on `cpu` alone if given.
pub fn spawn_command(
    name: &str,
    argv: &[String],
    extra_args: &[String],
    cpu: Option<usize>,
) -> std::io::Result<ChildProc> {
    let (prog, rest) = argv
        .split_first()
        .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::InvalidInput, "empty command"))?;
    let mut cmd = Command::new(prog);
    own_zenoh_runtime(&mut cmd);
    if let Some(cpu) = cpu {
        crate::placement::pin_child(&mut cmd, cpu);
    }
    let child = cmd
        .args(rest)
        .args(extra_args)
        .process_group(0)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()?;
    Ok(ChildProc {
        name: name.to_string(),
        child,
    })
}

/// Each thread of process `pid` as `name state wait-channel` (from `/proc/PID/task/*`: `comm`,
/// the state letter of `stat`, `wchan`), e.g. `floe S futex_wait_queue, app-0 S ep_poll`; the
/// threads in the order of their ids. `None` without `/proc` or once the process is gone.
pub fn describe_threads(pid: u32) -> Option<String> {
    let tids = crate::placement::thread_ids(&pid.to_string());
    let read = |tid: libc::pid_t, f: &str| {
        std::fs::read_to_string(format!("/proc/{pid}/task/{tid}/{f}"))
            .map(|s| s.trim().to_string())
            .unwrap_or_default()
    };
    let threads: Vec<String> = tids
        .iter()
        .map(|&tid| {
            // `stat` is `tid (comm) S …`: the state follows the last `)`.
            let stat = read(tid, "stat");
            let state = stat
                .rsplit_once(')')
                .and_then(|(_, r)| r.split_whitespace().next())
                .unwrap_or("?")
                .to_string();
            let wchan = match read(tid, "wchan") {
                w if w.is_empty() || w == "0" => "-".to_string(),
                w => w,
            };
            format!("{} {state} {wchan}", read(tid, "comm"))
        })
        .collect();
    (!threads.is_empty()).then(|| threads.join(", "))
}

/// The environment variable naming a command that `floe run` runs (through `sh -c`) for each
/// participant still running but never joined at the join timeout, before it is killed, with
/// `FLOE_HANG_PID` and `FLOE_HANG_NAME` in its environment; what it prints goes to
/// `hang-NAME.txt` in the run directory. For the stacks of a hung floe service:
/// `FLOE_ON_HANG='gdb -batch -p $FLOE_HANG_PID -ex "thread apply all bt"'`.
pub const ON_HANG_ENV: &str = "FLOE_ON_HANG";

/// How long the [`ON_HANG_ENV`] command may take before it is killed.
const ON_HANG_LIMIT: Duration = Duration::from_secs(60);

/// Runs the [`ON_HANG_ENV`] command, if set, for participant `name` (process `pid`), its
/// output to `dir/hang-NAME.txt`; returns that file, or why there is none.
pub fn on_hang(dir: &Path, name: &str, pid: u32) -> Option<Result<PathBuf, String>> {
    let cmd = std::env::var(ON_HANG_ENV)
        .ok()
        .filter(|c| !c.trim().is_empty())?;
    let path = dir.join(format!("hang-{name}.txt"));
    let run = || -> Result<PathBuf, String> {
        let out = std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let err = out.try_clone().map_err(|e| e.to_string())?;
        let mut child = Command::new("sh")
            .arg("-c")
            .arg(&cmd)
            .env("FLOE_HANG_PID", pid.to_string())
            .env("FLOE_HANG_NAME", name)
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .spawn()
            .map_err(|e| format!("{ON_HANG_ENV} `{cmd}`: {e}"))?;
        let t0 = Instant::now();
        loop {
            match child.try_wait() {
                Ok(Some(_)) => return Ok(path.clone()),
                Ok(None) if t0.elapsed() < ON_HANG_LIMIT => {
                    std::thread::sleep(Duration::from_millis(20))
                }
                _ => {
                    let _ = child.kill();
                    let _ = child.wait();
                    return Err(format!(
                        "{ON_HANG_ENV} `{cmd}` did not end within {} s: killed",
                        ON_HANG_LIMIT.as_secs()
                    ));
                }
            }
        }
    };
    Some(run())
}

fn signal(pid: u32, sig: &str) {
    let _ = Command::new("kill")
        .arg(format!("-{sig}"))
        .arg(pid.to_string())
        .status();
}

/// The watchdog over the children of a run.
pub struct Children {
    pub procs: Vec<ChildProc>,
    /// Hostile-input manipulator, if any.
    pub injector: Option<crate::inject::Injector>,
    pub faults: Vec<Fault>,
    /// (participant, tick, wall time) of each injected fault.
    pub injected: Vec<(String, u64, Instant)>,
}

impl Children {
    /// The run's child processes, watched with the faults of `--kill` and `--stop` (a stop is
    /// a fault with `kill: false`) and, when `--inject` names any, the injector of those on the
    /// bus options `inject_on` gives (called only then).
    pub fn with_faults(
        procs: Vec<ChildProc>,
        kill: &[Fault],
        stop: &[Fault],
        inject: &[crate::inject::Injection],
        inject_on: impl FnOnce() -> floe_bus::BusOptions,
    ) -> Result<Self, BusError> {
        let faults = kill
            .iter()
            .cloned()
            .chain(stop.iter().cloned().map(|f| Fault { kill: false, ..f }))
            .collect();
        let mut children = Children::new(procs, faults);
        if !inject.is_empty() {
            children.injector = Some(crate::inject::Injector::new(&inject_on(), inject.to_vec())?);
        }
        Ok(children)
    }

    pub fn new(procs: Vec<ChildProc>, faults: Vec<Fault>) -> Self {
        Children {
            procs,
            injector: None,
            faults,
            injected: Vec::new(),
        }
    }

    /// Waits up to `grace` for the child `name` to exit (then kills it) and removes it from
    /// the watched children; returns its exit status text, `None` when there is no such child.
    pub fn reap_one(&mut self, name: &str, grace: Duration) -> Option<String> {
        let i = self.procs.iter().position(|p| p.name == name)?;
        let mut one = Children::new(vec![self.procs.remove(i)], vec![]);
        one.reap(grace).pop().map(|(_, st)| st)
    }

    /// After a run with an injected fault: prints to stderr when it was injected and how long
    /// the run took to end after it, and to stdout the machine-readable line
    /// `fault NAME tick TICK detected_after_s SECONDS` the fault tests read.
    pub fn report_fault(&self) {
        if let Some((p, tick, at)) = self.injected.first() {
            let d = at.elapsed().as_secs_f64();
            eprintln!("floe: injected fault into {p} at tick {tick}; run ended {d:.3} s later");
            println!("fault {p} tick {tick} detected_after_s {d:.3}");
        }
    }

    /// What the kernel says about each of `names` that is still running: its process id and
    /// one line ([`describe_threads`]). After a join timeout it tells a process that hangs
    /// (every thread asleep, and in what) from one that is slow, and whether it got as far as
    /// its Zenoh session (whose runtime threads are named `app-0`, `rx-0`, …).
    pub fn describe(&mut self, names: &[String]) -> Vec<(String, u32, String)> {
        self.procs
            .iter_mut()
            .filter(|p| names.contains(&p.name))
            .filter_map(|p| matches!(p.child.try_wait(), Ok(None)).then_some(p))
            .map(|p| {
                let pid = p.child.id();
                let line = format!(
                    "{} is running (pid {pid}) but never joined; its threads: {}",
                    p.name,
                    describe_threads(pid).unwrap_or_else(|| "unknown (no /proc)".into())
                );
                (p.name.clone(), pid, line)
            })
            .collect()
    }

    /// Waits up to `grace` for every child to exit, then kills the rest (and resumes stopped
    /// ones so they can die). Returns (name, exit status text) of each.
    pub fn reap(&mut self, grace: Duration) -> Vec<(String, String)> {
        let deadline = Instant::now() + grace;
        let mut out = Vec::new();
        for p in &mut self.procs {
            loop {
                match p.child.try_wait() {
                    Ok(Some(st)) => {
                        out.push((p.name.clone(), st.to_string()));
                        break;
                    }
                    Ok(None) if Instant::now() < deadline => {
                        std::thread::sleep(Duration::from_millis(10))
                    }
                    _ => {
                        let _ = p.child.kill();
                        signal(p.child.id(), "CONT");
                        let st = p.child.wait().map(|s| s.to_string()).unwrap_or_default();
                        out.push((p.name.clone(), format!("killed after the run ({st})")));
                        break;
                    }
                }
            }
        }
        out
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        for p in &mut self.procs {
            if let Ok(None) = p.child.try_wait() {
                let _ = p.child.kill();
                signal(p.child.id(), "CONT");
                let _ = p.child.wait();
            }
        }
    }
}

impl Watchdog for Children {
    fn check(&mut self, tick: u64) -> Option<BusError> {
        if let Some(reason) = interrupt_reason() {
            return Some(BusError::Interrupted { reason, tick });
        }
        if let Some(inj) = &mut self.injector {
            inj.at(tick);
        }
        for f in &self.faults {
            if tick >= f.tick && !self.injected.iter().any(|(p, _, _)| p == &f.participant) {
                if let Some(p) = self.procs.iter_mut().find(|p| p.name == f.participant) {
                    if f.kill {
                        let _ = p.child.kill();
                    } else {
                        signal(p.child.id(), "STOP");
                    }
                    self.injected
                        .push((f.participant.clone(), tick, Instant::now()));
                }
            }
        }
        for p in &mut self.procs {
            if let Ok(Some(st)) = p.child.try_wait() {
                return Some(BusError::Exited {
                    participant: p.name.clone(),
                    tick,
                    status: st.to_string(),
                });
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::BusArgs;

    fn bus() -> BusArgs {
        BusArgs {
            session: None,
            zenoh_config: None,
            connect: vec![],
            listen: vec![],
            loopback: crate::cli::Loopback::Tcp,
            mesh: false,
            join_timeout: 1.0,
            tick_timeout: 1.0,
        }
    }

    /// The race CI met: the picked port is taken before the clock binds it. The clock moves
    /// on to a fresh port and says which one it listens on.
    #[test]
    fn a_port_taken_between_pick_and_bind_is_replaced_by_a_fresh_one() {
        let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let taken_port = taken.local_addr().unwrap().port();
        let mut picks = 0;
        let mut b = bus();
        let z = open_clock_session_with(&mut b, "launchtest", || {
            picks += 1;
            if picks == 1 {
                Ok(taken_port)
            } else {
                free_port()
            }
        })
        .expect("a fresh port is tried");
        assert_eq!(picks, 2, "one retry after the taken port");
        assert_eq!(b.listen.len(), 1);
        assert_ne!(b.listen[0], format!("tcp/127.0.0.1:{taken_port}"));
        drop(z);
    }

    #[test]
    fn a_clock_that_never_finds_a_port_names_the_attempts_and_the_endpoint() {
        let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let taken_port = taken.local_addr().unwrap().port();
        let mut b = bus();
        let e = open_clock_session_with(&mut b, "launchtest", || Ok(taken_port))
            .expect_err("every attempt fails")
            .to_string();
        assert!(e.contains(&format!("{BIND_ATTEMPTS} attempts")), "{e}");
        assert!(e.contains(&format!("tcp/127.0.0.1:{taken_port}")), "{e}");
        assert!(b.listen.is_empty());
    }

    /// The default local run: the clock listens on a Unix socket in a private directory,
    /// which goes when the run drops it.
    #[test]
    fn a_local_clock_listens_on_a_unix_socket_in_a_private_directory() {
        use std::os::unix::fs::{FileTypeExt, PermissionsExt};
        let mut b = bus();
        b.loopback = crate::cli::Loopback::Unix;
        let (z, dir) = open_clock_session(&mut b, "launchtest").expect("opens");
        let dir = dir.expect("a socket directory");
        let sock = dir.path().join("clock.sock");
        assert_eq!(
            b.listen,
            vec![format!("unixsock-stream/{}", sock.display())]
        );
        assert!(sock.as_os_str().len() < MAX_SOCKET_PATH);
        let mode = std::fs::metadata(dir.path()).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o700, "only the user's processes may connect");
        assert!(std::fs::metadata(&sock).unwrap().file_type().is_socket());
        assert!(b.mesh, "the default local run is a mesh");
        let ep = |n: &str| format!("unixsock-stream/{}/{n}.sock", dir.path().display());
        assert_eq!(
            SocketDir::listen_args(Some(&dir), "plant"),
            vec!["--listen".to_string(), ep("plant")]
        );
        // In the mesh, the estimator links to the two processes started before it.
        let earlier = ["plant".to_string(), "sensors".to_string()];
        assert_eq!(
            SocketDir::link_args(Some(&dir), true, "estimator", &earlier),
            [
                "--listen",
                &ep("estimator"),
                "--mesh",
                "--connect",
                &ep("plant")
            ]
            .into_iter()
            .map(String::from)
            .chain(["--connect".to_string(), ep("sensors")])
            .collect::<Vec<_>>()
        );
        assert_eq!(
            SocketDir::link_args(Some(&dir), false, "estimator", &earlier),
            vec!["--listen".to_string(), ep("estimator")],
            "unix-batched: gossip finds the links"
        );
        let path = dir.path().to_path_buf();
        drop(z);
        drop(dir);
        assert!(!path.exists(), "{} is removed with the run", path.display());
    }

    /// Two directories of one process are never the same one.
    #[test]
    fn a_dead_runs_socket_directory_is_removed_and_nothing_else() {
        use std::os::unix::net::UnixListener;
        let base = std::env::temp_dir().join(format!("floe-stale-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        std::fs::create_dir_all(&base).unwrap();
        let mut gone = std::process::Command::new("true").spawn().unwrap();
        let dead = gone.id();
        gone.wait().unwrap();
        let dir = |name: String| {
            let d = base.join(name);
            std::fs::create_dir(&d).unwrap();
            d
        };
        // A SIGKILLed run's directory: its sockets and a lock file.
        let stale = dir(format!("floe-{dead}-0"));
        let _l = UnixListener::bind(stale.join("clock.sock")).unwrap();
        std::fs::write(stale.join("clock.sock.lock"), "").unwrap();
        // A live run's (this process), one holding a user's file, one not floe's.
        let live = dir(format!("floe-{}-99", std::process::id()));
        let kept = dir(format!("floe-{dead}-1"));
        std::fs::write(kept.join("notes.txt"), "mine").unwrap();
        let other = dir(format!("floe-{dead}-x"));
        remove_stale_socket_dirs(&base);
        assert!(!stale.exists(), "the dead run's sockets are removed");
        for d in [&live, &kept, &other] {
            assert!(d.exists(), "{} must stay", d.display());
        }
        std::fs::remove_dir_all(&base).unwrap();
    }

    #[test]
    fn socket_directories_are_fresh() {
        let a = SocketDir::create().unwrap();
        let b = SocketDir::create().unwrap();
        assert_ne!(a.path(), b.path());
    }

    /// An endpoint the user names is bound as given, without retries.
    #[test]
    fn a_given_listen_endpoint_is_used_as_is() {
        let port = free_port().unwrap();
        let mut b = bus();
        b.listen = vec![format!("tcp/127.0.0.1:{port}")];
        let z = open_clock_session_with(&mut b, "launchtest", || panic!("no pick"))
            .expect("binds the given endpoint");
        assert_eq!(b.listen, vec![format!("tcp/127.0.0.1:{port}")]);
        drop(z);
    }
}
