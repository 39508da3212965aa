//! Where the server binaries are: the first directory on `PATH` that holds both `initdb` and
//! `postgres`, else the highest version under `/usr/lib/postgresql/<version>/bin` (where
//! Debian and Ubuntu install them, off `PATH`). Both must come from one directory: `initdb`
//! runs the `postgres` next to itself.

use std::ffi::OsStr;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

/// Where Debian's packages put each major version.
pub const VERSIONS_ROOT: &str = "/usr/lib/postgresql";

/// The directory of the server binaries on this machine, if any.
pub fn find() -> Option<PathBuf> {
    find_in(
        std::env::var_os("PATH").as_deref(),
        Path::new(VERSIONS_ROOT),
    )
}

/// [`find`] with the search path and the versions root given.
pub fn find_in(path: Option<&OsStr>, versions_root: &Path) -> Option<PathBuf> {
    let on_path = path
        .into_iter()
        .flat_map(std::env::split_paths)
        .find(|dir| has_server(dir));
    on_path.or_else(|| highest_version(versions_root))
}

fn highest_version(root: &Path) -> Option<PathBuf> {
    let mut versions: Vec<(Vec<u64>, PathBuf)> = std::fs::read_dir(root)
        .ok()?
        .filter_map(|entry| {
            let entry = entry.ok()?;
            let version = parse_version(entry.file_name().to_str()?)?;
            let bin = entry.path().join("bin");
            has_server(&bin).then_some((version, bin))
        })
        .collect();
    versions.sort();
    versions.pop().map(|(_, bin)| bin)
}

/// `15` → [15], `9.6` → [9, 6]; anything else is not a version directory.
fn parse_version(name: &str) -> Option<Vec<u64>> {
    name.split('.').map(|part| part.parse().ok()).collect()
}

fn has_server(dir: &Path) -> bool {
    ["initdb", "postgres"]
        .iter()
        .all(|b| is_executable(&dir.join(b)))
}

fn is_executable(file: &Path) -> bool {
    std::fs::metadata(file).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn versions_compare_as_numbers() {
        assert_eq!(parse_version("15"), Some(vec![15]));
        assert_eq!(parse_version("9.6"), Some(vec![9, 6]));
        assert_eq!(parse_version("15beta"), None);
        assert!(parse_version("10").unwrap() > parse_version("9.6").unwrap());
    }
}
