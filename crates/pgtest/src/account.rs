//! Who runs the server. PostgreSQL refuses to run as root ("root execution of the PostgreSQL
//! server is not permitted"), and CI containers and this machine run as root. As root, the
//! server therefore runs as an existing unprivileged account: `postgres` (which the Debian
//! and Ubuntu server packages create), else `nobody`; the temporary directory is handed to
//! that account, and `initdb` and `postgres` are started with its uid and gid (and no
//! supplementary groups). Nothing is created on the system. As any other user, the server
//! runs as that user.

use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::Command;

use crate::error::{failed, PgError};

/// The accounts tried, in order, when the tests run as root.
pub const UNPRIVILEGED_ACCOUNTS: [&str; 2] = ["postgres", "nobody"];

/// The account the server runs as.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Account {
    pub name: String,
    pub uid: u32,
    pub gid: u32,
    /// Whether it differs from the process's own (the process is root).
    pub switched: bool,
}

impl Account {
    /// The current user, or an unprivileged account when that is root.
    pub fn for_server() -> Result<Account, PgError> {
        let passwd = std::fs::read_to_string("/etc/passwd").unwrap_or_default();
        // SAFETY: geteuid and getegid have no preconditions and cannot fail.
        let (uid, gid) = unsafe { (libc::geteuid(), libc::getegid()) };
        if uid != 0 {
            let name = lookup_uid(&passwd, uid).unwrap_or_else(|| uid.to_string());
            return Ok(Account {
                name,
                uid,
                gid,
                switched: false,
            });
        }
        UNPRIVILEGED_ACCOUNTS
            .iter()
            .find_map(|name| lookup_name(&passwd, name))
            .ok_or_else(|| {
                PgError::Failed(format!(
                    "running as root, and none of the accounts {UNPRIVILEGED_ACCOUNTS:?} exists to run PostgreSQL as (it refuses root); create one, e.g. `useradd --system postgres`"
                ))
            })
    }

    /// Makes `command` run as this account, in `dir`.
    pub fn command(&self, program: &Path, dir: &Path) -> Command {
        let mut command = Command::new(program);
        command.current_dir(dir);
        if self.switched {
            command.uid(self.uid).gid(self.gid);
        }
        command
    }

    /// Gives `path` to this account.
    pub fn own(&self, path: &Path) -> Result<(), PgError> {
        if self.switched {
            std::os::unix::fs::chown(path, Some(self.uid), Some(self.gid))
                .map_err(|e| failed(&format!("giving {} to {}", path.display(), self.name), e))?;
        }
        Ok(())
    }
}

/// The passwd entry `name`, as a switched account.
fn lookup_name(passwd: &str, name: &str) -> Option<Account> {
    passwd.lines().find_map(|line| {
        let f: Vec<&str> = line.split(':').collect();
        if f.len() < 4 || f[0] != name {
            return None;
        }
        Some(Account {
            name: name.to_string(),
            uid: f[2].parse().ok()?,
            gid: f[3].parse().ok()?,
            switched: true,
        })
    })
}

fn lookup_uid(passwd: &str, uid: u32) -> Option<String> {
    passwd.lines().find_map(|line| {
        let f: Vec<&str> = line.split(':').collect();
        (f.len() >= 4 && f[2].parse() == Ok(uid)).then(|| f[0].to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const PASSWD: &str = "root:x:0:0:root:/root:/bin/bash\n\
        postgres:x:101:104:PostgreSQL administrator:/var/lib/postgresql:/bin/bash\n\
        broken:x:notanumber:1::/:/bin/sh\n";

    #[test]
    fn passwd_entries_give_uid_and_gid() {
        let a = lookup_name(PASSWD, "postgres").unwrap();
        assert_eq!((a.uid, a.gid, a.switched), (101, 104, true));
        assert_eq!(lookup_name(PASSWD, "broken"), None);
        assert_eq!(lookup_name(PASSWD, "nobody"), None);
        assert_eq!(lookup_uid(PASSWD, 0).as_deref(), Some("root"));
    }
}
