//! A real, small filesystem for fault tests: a tmpfs mounted on a fresh temporary directory,
//! which the test fills to make SQLite's writes fail with "database or disk is full", and then
//! empties or enlarges to let them succeed again.
//!
//! Mounting needs root (CI runs as root). Where it is not permitted, the test says so loudly on
//! stderr and is skipped, except under `CI=true`, where that is a failure: a fault test that
//! silently does not run proves nothing.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

pub const MIB: u64 = 1024 * 1024;

/// A mounted tmpfs; unmounted (lazily, so open files cannot block it) when dropped.
pub struct Tmpfs {
    dir: tempfile::TempDir,
}

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

impl Tmpfs {
    /// Mounts a tmpfs of `bytes` bytes, or explains why it cannot (and panics in CI).
    pub fn mount(bytes: u64, test: &str) -> Option<Tmpfs> {
        let dir = tempfile::tempdir().expect("tempdir");
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={bytes}"), "tmpfs"])
            .arg(dir.path())
            .output();
        let failure = match out {
            Ok(o) if o.status.success() => return Some(Tmpfs { dir }),
            Ok(o) => String::from_utf8_lossy(&o.stderr).trim().to_string(),
            Err(e) => format!("cannot run mount: {e}"),
        };
        let message = format!(
            "\n\n!!!!! {test}: NOT RUN: mounting a tmpfs failed ({failure}). This fault test needs \
             root (or CAP_SYS_ADMIN) to put the database on a small real filesystem. !!!!!\n"
        );
        if in_ci() {
            panic!("{message}");
        }
        eprintln!("{message}");
        None
    }

    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// `sqlite://` URL of a database file on this filesystem.
    pub fn db_url(&self, name: &str) -> String {
        format!("sqlite://{}", self.path().join(name).display())
    }

    /// Changes the size of the mounted filesystem (to free space, or to take it away).
    pub fn resize(&self, bytes: u64) {
        let out = Command::new("mount")
            .args(["-o", &format!("remount,size={bytes}")])
            .arg(self.path())
            .output()
            .expect("run mount");
        assert!(
            out.status.success(),
            "remounting the tmpfs at {bytes} bytes: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }

    /// Writes a file of zeros until the filesystem is full; returns its path and size.
    pub fn fill(&self, name: &str) -> (PathBuf, u64) {
        let path = self.path().join(name);
        let mut f = std::fs::File::create(&path).expect("create filler");
        let mut written = 0u64;
        let mut chunk = 64 * 1024;
        let zeros = vec![0u8; chunk];
        while chunk > 0 {
            match f.write(&zeros[..chunk]) {
                Ok(0) => chunk /= 2,
                Ok(n) => written += n as u64,
                Err(e) if e.raw_os_error() == Some(libc::ENOSPC) => chunk /= 2,
                Err(e) => panic!("filling {}: {e}", path.display()),
            }
        }
        (path, written)
    }

    /// Free bytes on the filesystem, as statvfs reports them.
    pub fn free_bytes(&self) -> u64 {
        let c = std::ffi::CString::new(self.path().as_os_str().as_encoded_bytes()).unwrap();
        let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
        // SAFETY: `c` is a valid NUL-terminated path and `s` a writable statvfs.
        let rc = unsafe { libc::statvfs(c.as_ptr(), &mut s) };
        assert_eq!(rc, 0, "statvfs {}", self.path().display());
        s.f_bavail as u64 * s.f_frsize as u64
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(self.path()).output();
    }
}
