//! `wetclutch-pgtest`: starts a throwaway PostgreSQL, prints its URL on the first line of
//! stdout and its directory on the second, and keeps it running until stdin closes; then it
//! stops the server and removes the directory. For trying things by hand, and for the
//! crate's own test of the clean-up at process exit.

use std::io::{Read, Write};
use std::process::ExitCode;

fn main() -> ExitCode {
    let server = match wetclutch_pgtest::shared() {
        Ok(server) => server,
        Err(e) => {
            eprintln!("wetclutch-pgtest: {e}");
            return ExitCode::from(2);
        }
    };
    let mut out = std::io::stdout().lock();
    let printed =
        writeln!(out, "{}\n{}", server.url(), server.dir().display()).and_then(|()| out.flush());
    drop(out);
    if printed.is_err() {
        return ExitCode::FAILURE;
    }
    let _ = std::io::stdin().read_to_end(&mut Vec::new());
    ExitCode::SUCCESS
}
