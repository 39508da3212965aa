//! Servers left behind by test processes that died without unwinding (SIGKILL, abort): their
//! directories name the process that made them, and a later start stops the orphaned server
//! (an immediate shutdown) and removes the directory, once that process is gone. Linux only
//! (it reads `/proc`); elsewhere nothing is reaped.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::server::DIR_PREFIX;

/// Reaps every stale directory under `tmp` (best effort: what cannot be read is left alone).
pub fn reap(tmp: &Path) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(tmp) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(creator) = name
            .to_str()
            .and_then(|n| n.strip_prefix(DIR_PREFIX))
            .and_then(|rest| rest.split('-').next())
            .and_then(|pid| pid.parse::<u32>().ok())
        else {
            continue;
        };
        if alive(creator) {
            continue;
        }
        let dir = entry.path();
        if let Some(postmaster) = postmaster_of(&dir) {
            // SAFETY: kill has no memory-safety preconditions; the pid was checked to be a
            // postgres serving this very directory.
            unsafe { libc::kill(postmaster as libc::pid_t, libc::SIGQUIT) };
            let asked = Instant::now();
            while alive(postmaster) && asked.elapsed() < Duration::from_secs(10) {
                std::thread::sleep(Duration::from_millis(20));
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// Whether process `pid` exists and is not a zombie.
fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|stat| {
        // The state follows the parenthesised command name, which may itself hold ") ".
        stat.rsplit_once(") ")
            .is_some_and(|(_, rest)| !rest.starts_with('Z') && !rest.starts_with('X'))
    })
}

/// The live postmaster of the cluster in `dir`: the pid on the first line of
/// `data/postmaster.pid`, if that process is a postgres started on `dir`'s data directory.
fn postmaster_of(dir: &Path) -> Option<u32> {
    let data = dir.join("data");
    let pid: u32 = std::fs::read_to_string(data.join("postmaster.pid"))
        .ok()?
        .lines()
        .next()?
        .trim()
        .parse()
        .ok()?;
    let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
    let args: Vec<&[u8]> = cmdline.split(|&b| b == 0).collect();
    let serves_dir = args
        .iter()
        .any(|a| *a == data.as_os_str().as_encoded_bytes());
    (serves_dir && alive(pid)).then_some(pid)
}
