//! Which CPU each process of a local run runs on: the roster's longest feedback loop
//! ([`floe_bus::Roster::longest_loop`]) on one CPU, everyone else (the participants off the
//! loop, the observers, the clock) on a second one.
//!
//! **Why.** A loop's members compute strictly one after another, tick after tick, so one CPU
//! is all they can use. What one CPU saves is the wake-ups. Every delivery wakes two threads
//! in the receiving process: Zenoh's receive thread, then the service thread it hands the
//! sample to. Left to the scheduler, each woken thread goes to the other CPU, the idle one,
//! since the waker is still running. On this machine's VM (a Firecracker KVM guest, cpuidle
//! `none`) an idle CPU is halted, and a thread woken there starts about 19 µs later
//! (`perf sched timehist` of the test chain: a scheduling delay of 0.018–0.020 ms at every
//! hand-off, two per hop). The sender also pays for the inter-processor interrupt in its
//! `sendto`. On the loop's CPU the woken thread instead runs as soon as its waker blocks,
//! which it does right after the hand-off. The participants off the loop (the thesis mission's
//! supervisor, which reads every sample of a tick and answers only at the next one) compute
//! beside the loop on the second CPU, with the clock and the recorder.
//!
//! Measured on that VM (docs/performance.md, 2026-12-24):
//! - the test chain (`floe bench bus`): 1.6–2.2× faster than with `--placement off` in the
//!   same bench run;
//! - the thesis mission, distributed: 1.00–1.33× in 17 interleaved pairs (median 1.18×), with
//!   10–13 % less CPU;
//! - the same digests everywhere.
//!
//! `--placement off` leaves every process to the scheduler. With `--spawn-viewer` the recorder
//! stays unplaced, so that the Rerun viewer it starts may use every CPU. Nothing is placed
//! when this process may use fewer than two CPUs, or the roster has no loop of two or more.
//! The CPUs are the one this process runs on when the run starts and the next one it may use,
//! so two runs started at once on a larger machine need not share them. What was placed, and
//! the affinity the kernel reports for each child, is in `report.json` (`placement`).

use std::collections::BTreeSet;
use std::process::Command;

use clap::ValueEnum;
use floe_bus::Roster;

/// `--placement` of `floe run` and `floe testkit chain`.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PlacementMode {
    /// The longest loop on one CPU, the rest on a second (when there are two).
    #[default]
    Auto,
    /// Every process where the scheduler puts it.
    Off,
}

/// The CPUs of a local run's processes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Placement {
    /// The CPU of the loop's members.
    pub loop_cpu: usize,
    /// The CPU of everyone else (participants off the loop, observers, the clock).
    pub rest_cpu: usize,
    /// The members of the loop, in causal order.
    pub loop_members: Vec<String>,
}

impl Placement {
    /// The placement of `roster` on the CPUs `allowed` (ascending), starting from `current`
    /// (the CPU this process runs on, if known and allowed; else the first allowed one). The
    /// rest go to the next allowed CPU after it, wrapping around. None for `Off`, fewer than
    /// two CPUs, or no loop.
    pub fn plan(
        roster: &Roster,
        mode: PlacementMode,
        allowed: &[usize],
        current: Option<usize>,
    ) -> Option<Placement> {
        if mode == PlacementMode::Off || allowed.len() < 2 {
            return None;
        }
        let loop_members = roster.longest_loop();
        if loop_members.is_empty() {
            return None;
        }
        let at = current
            .and_then(|c| allowed.iter().position(|&a| a == c))
            .unwrap_or(0);
        Some(Placement {
            loop_cpu: allowed[at],
            rest_cpu: allowed[(at + 1) % allowed.len()],
            loop_members,
        })
    }

    /// [`Placement::plan`] on the CPUs this process may use, from the one it runs on.
    pub fn for_this_machine(roster: &Roster, mode: PlacementMode) -> Option<Placement> {
        if mode == PlacementMode::Off {
            return None;
        }
        Self::plan(roster, mode, &allowed_cpus(), current_cpu())
    }

    /// The CPU of the process called `name` (a participant, an observer or the clock).
    pub fn cpu_of(&self, name: &str) -> usize {
        if self.loop_members.iter().any(|m| m == name) {
            self.loop_cpu
        } else {
            self.rest_cpu
        }
    }

    /// What `report.json` says: the plan, and the affinity the kernel reported for each
    /// process (`Cpus_allowed_list` of `/proc/<pid>/status`) right after it was started.
    pub fn report(&self, processes: &[(String, Option<String>)]) -> serde_json::Value {
        let procs: serde_json::Map<String, serde_json::Value> = processes
            .iter()
            .map(|(n, c)| (n.clone(), serde_json::json!(c)))
            .collect();
        serde_json::json!({
            "loop_cpu": self.loop_cpu,
            "rest_cpu": self.rest_cpu,
            "loop": self.loop_members,
            "cpus_allowed": procs,
        })
    }
}

/// The CPUs this process may run on, ascending (empty if the kernel does not say).
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: a zeroed cpu_set_t is a valid empty set; sched_getaffinity writes at most its size.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    let size = std::mem::size_of::<libc::cpu_set_t>();
    if unsafe { libc::sched_getaffinity(0, size, &mut set) } != 0 {
        return Vec::new();
    }
    (0..libc::CPU_SETSIZE as usize)
        .filter(|&c| unsafe { libc::CPU_ISSET(c, &set) })
        .collect()
}

/// The CPU the calling thread runs on now.
fn current_cpu() -> Option<usize> {
    let c = unsafe { libc::sched_getcpu() };
    usize::try_from(c).ok()
}

fn one_cpu(cpu: usize) -> libc::cpu_set_t {
    // SAFETY: as in `allowed_cpus`; CPU_SET stays inside the set for cpu < CPU_SETSIZE.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    unsafe { libc::CPU_SET(cpu % libc::CPU_SETSIZE as usize, &mut set) };
    set
}

/// Starts the child `cmd` on `cpu` alone: its affinity is set between fork and exec, so every
/// thread it creates inherits it.
pub fn pin_child(cmd: &mut Command, cpu: usize) {
    use std::os::unix::process::CommandExt;
    let set = one_cpu(cpu);
    // SAFETY: the closure only makes one system call (async-signal-safe), on a set built
    // before the fork.
    unsafe {
        cmd.pre_exec(move || {
            if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

/// The thread ids of process `pid` (a number, or `self`), ascending, from
/// `/proc/PID/task` (empty without it, or once the process is gone).
pub fn thread_ids(pid: &str) -> Vec<libc::pid_t> {
    let Ok(dir) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return Vec::new();
    };
    let mut tids: Vec<libc::pid_t> = dir
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.parse().ok())
        .collect();
    tids.sort_unstable();
    tids
}

/// The affinity the kernel reports for process `pid` (`Cpus_allowed_list`, e.g. `0` or `0-1`).
pub fn cpus_allowed(pid: u32) -> Option<String> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
        .map(|v| v.trim().to_string())
}

/// Every thread of this process on one CPU while it lives (threads created meanwhile inherit
/// it from their creator); the threads' former affinities come back when it is dropped.
pub struct PinnedProcess {
    saved: Vec<(libc::pid_t, libc::cpu_set_t)>,
}

/// Pins every thread of this process (the clock's, and its Zenoh session's) to `cpu`.
pub fn pin_this_process(cpu: usize) -> PinnedProcess {
    let size = std::mem::size_of::<libc::cpu_set_t>();
    let set = one_cpu(cpu);
    let mut saved = Vec::new();
    let mut done = BTreeSet::new();
    // Twice: a thread started while the first pass ran is caught by the second.
    for _ in 0..2 {
        for tid in thread_ids("self") {
            if !done.insert(tid) {
                continue;
            }
            // SAFETY: as in `allowed_cpus`, for thread `tid` of this process.
            let mut old: libc::cpu_set_t = unsafe { std::mem::zeroed() };
            if unsafe { libc::sched_getaffinity(tid, size, &mut old) } == 0
                && unsafe { libc::sched_setaffinity(tid, size, &set) } == 0
            {
                saved.push((tid, old));
            }
        }
    }
    PinnedProcess { saved }
}

impl Drop for PinnedProcess {
    fn drop(&mut self) {
        let size = std::mem::size_of::<libc::cpu_set_t>();
        for (tid, old) in &self.saved {
            // A thread that ended meanwhile fails with ESRCH: nothing to restore.
            unsafe { libc::sched_setaffinity(*tid, size, old) };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use floe_bus::testkit::chain_roster;

    #[test]
    fn the_chain_goes_on_one_cpu_and_the_clock_on_the_next() {
        let p = Placement::plan(&chain_roster(false), PlacementMode::Auto, &[0, 1], Some(1))
            .expect("placed");
        assert_eq!((p.loop_cpu, p.rest_cpu), (1, 0));
        for i in 0..5 {
            assert_eq!(p.cpu_of(&floe_bus::testkit::chain_name(i)), 1);
        }
        assert_eq!(p.cpu_of(floe_bus::CLOCK), 0);
        // From a CPU it may not use (or an unknown one), the first allowed one.
        let p = Placement::plan(
            &chain_roster(false),
            PlacementMode::Auto,
            &[2, 5, 7],
            Some(3),
        )
        .expect("placed");
        assert_eq!((p.loop_cpu, p.rest_cpu), (2, 5));
        let p = Placement::plan(
            &chain_roster(false),
            PlacementMode::Auto,
            &[2, 5, 7],
            Some(7),
        )
        .expect("placed");
        assert_eq!((p.loop_cpu, p.rest_cpu), (7, 2));
    }

    #[test]
    fn nothing_is_placed_when_off_on_one_cpu_or_without_a_loop() {
        let chain = chain_roster(false);
        assert_eq!(
            Placement::plan(&chain, PlacementMode::Off, &[0, 1], Some(0)),
            None
        );
        assert_eq!(
            Placement::plan(&chain, PlacementMode::Auto, &[3], Some(3)),
            None
        );
        assert_eq!(
            Placement::plan(&chain, PlacementMode::Auto, &[], None),
            None
        );
        // chain0's only input is the delayed edge that closes the loop.
        let mut open = chain.clone();
        open.participants[0].inputs.clear();
        assert_eq!(
            Placement::plan(&open, PlacementMode::Auto, &[0, 1], Some(0)),
            None
        );
    }

    /// A child started with [`pin_child`] runs on that CPU alone, as the kernel reports it.
    #[test]
    fn a_pinned_child_reports_its_cpu() {
        let cpus = allowed_cpus();
        assert!(!cpus.is_empty(), "the kernel reports this process's CPUs");
        let cpu = *cpus.last().unwrap();
        let mut cmd = Command::new("sleep");
        cmd.arg("5");
        pin_child(&mut cmd, cpu);
        let mut child = cmd.spawn().expect("sleep starts");
        let seen = cpus_allowed(child.id());
        let _ = child.kill();
        let _ = child.wait();
        assert_eq!(seen, Some(cpu.to_string()));
    }

    /// Pinning this process moves every thread, and dropping the guard gives each its own back.
    #[test]
    fn pinning_this_process_is_undone_on_drop() {
        let cpus = allowed_cpus();
        if cpus.len() < 2 {
            return; // nothing to tell apart on one CPU
        }
        let before = cpus_allowed(std::process::id());
        {
            let _pin = pin_this_process(cpus[0]);
            let own = std::fs::read_to_string("/proc/thread-self/status").unwrap();
            assert!(
                own.lines()
                    .any(|l| l == format!("Cpus_allowed_list:\t{}", cpus[0])),
                "{own}"
            );
        }
        assert_eq!(cpus_allowed(std::process::id()), before);
    }
}
