//! Child processes that gfi owns (the protocol's plants), and their ending.
//!
//! Each plant is started as the leader of a process group of its own (so a plant that is a shell
//! script, a Python program with workers or a driver with helpers is one group), and on Linux
//! with the parent-death signal set to SIGKILL (so the kernel ends the plant if gfi itself is
//! killed, even by SIGKILL). gfi ends a plant's whole group when it is done with it, for any
//! reason that leaves it in control: the end of a run, an error, a timeout, and SIGINT, SIGTERM
//! or SIGHUP (see [`install_signal_handlers`]). Ending is polite first: the plant's input is
//! closed and it is given a grace period to exit by itself; then the group gets SIGTERM, a
//! second grace period, then SIGKILL.
//!
//! What the kernel alone cannot do: when gfi is killed with SIGKILL, only the plant process
//! itself gets the parent-death signal; helpers it started in its group are left to notice the
//! end of their input.

use std::process::{Child, Command};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use rustix::process::{Pid, Signal, kill_process_group};

/// How long a plant has to exit by itself after its input is closed, and again after SIGTERM.
pub const GRACE: Duration = Duration::from_secs(2);

/// The process groups of the plants alive now, for the signal handler.
static GROUPS: Mutex<Vec<i32>> = Mutex::new(Vec::new());

fn groups() -> std::sync::MutexGuard<'static, Vec<i32>> {
    GROUPS.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Makes `command` start its process as the leader of a new process group and, on Linux, with
/// the parent-death signal SIGKILL.
pub(crate) fn own(command: &mut Command) {
    use std::os::unix::process::CommandExt;
    command.process_group(0);
    #[cfg(target_os = "linux")]
    {
        let parent = rustix::process::getpid();
        #[allow(unsafe_code)]
        // SAFETY: the closure runs in the child between fork and exec, where only
        // async-signal-safe calls are allowed: prctl(PR_SET_PDEATHSIG) and getppid are raw
        // system calls (rustix issues them directly, without allocating or locking).
        unsafe {
            command.pre_exec(move || {
                rustix::process::set_parent_process_death_signal(Some(Signal::KILL))?;
                // The parent may have died before the signal was armed: then do not start.
                if rustix::process::getppid() != Some(parent) {
                    return Err(std::io::Error::other("gfi exited while starting the plant"));
                }
                Ok(())
            });
        }
    }
}

/// Records `child` (started through [`own`]) as a live group.
pub(crate) fn register(child: &Child) {
    if let Ok(id) = i32::try_from(child.id()) {
        groups().push(id);
    }
}

fn unregister(id: i32) {
    groups().retain(|&g| g != id);
}

fn signal_group(id: i32, signal: Signal) {
    if let Some(pid) = Pid::from_raw(id) {
        // ESRCH (the group is already gone) is the outcome wanted.
        let _ = kill_process_group(pid, signal);
    }
}

/// Polls `child` until it exits or `grace` passes; true if it exited.
fn wait_for(child: &mut Child, grace: Duration) -> bool {
    let start = Instant::now();
    loop {
        if matches!(child.try_wait(), Ok(Some(_))) {
            return true;
        }
        if start.elapsed() >= grace {
            return false;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Ends `child`'s whole process group: a grace period of `grace` for the plant to exit by
/// itself (its input should be closed before), then SIGTERM to the group, a second grace
/// period, then SIGKILL to the group; the child is reaped. Members of the group that outlive
/// the plant itself (helpers it left behind) get SIGTERM and SIGKILL too.
pub(crate) fn end(child: &mut Child, grace: Duration) {
    let Ok(id) = i32::try_from(child.id()) else {
        let _ = child.kill();
        let _ = child.wait();
        return;
    };
    if !wait_for(child, grace) {
        signal_group(id, Signal::TERM);
        if !wait_for(child, grace) {
            signal_group(id, Signal::KILL);
        }
    }
    // Helpers left in the group: the plant has exited, so they get no grace beyond its own.
    signal_group(id, Signal::TERM);
    signal_group(id, Signal::KILL);
    let _ = child.wait();
    unregister(id);
}

/// Kills `child`'s whole group at once (a plant that broke the protocol) and reaps it.
pub(crate) fn kill(child: &mut Child) {
    if let Ok(id) = i32::try_from(child.id()) {
        signal_group(id, Signal::KILL);
        unregister(id);
    }
    let _ = child.kill();
    let _ = child.wait();
}

/// Ends every live plant group (SIGTERM, a grace period, SIGKILL): for a process that is about to
/// exit on a signal.
pub fn end_all_plants() {
    let live: Vec<i32> = groups().clone();
    for &g in &live {
        signal_group(g, Signal::TERM);
    }
    let start = Instant::now();
    while start.elapsed() < GRACE {
        if live.iter().all(|&g| {
            Pid::from_raw(g).is_none_or(|p| rustix::process::test_kill_process_group(p).is_err())
        }) {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    for &g in &live {
        signal_group(g, Signal::KILL);
    }
}

/// Installs handlers for SIGINT, SIGTERM and SIGHUP that end every live plant group and then
/// exit with status 128 + the signal's number (what a shell reports for a process the signal
/// killed). The states on disk are consistent at any moment (every save is atomic), so nothing
/// is lost; a lock held by the process is released by the kernel at its exit.
pub fn install_signal_handlers() -> Result<(), std::io::Error> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])?;
    std::thread::Builder::new().name("gfi-signals".into()).spawn(move || {
        if let Some(sig) = signals.forever().next() {
            end_all_plants();
            std::process::exit(128 + sig);
        }
    })?;
    Ok(())
}
