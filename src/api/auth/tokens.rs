//! Named tokens with scopes: the tokens file of `--api-tokens-file` and the new tokens of
//! `wetclutch token new`. The file holds each token's SHA-256, never the token, so reading the
//! file (or a backup of it, or a leaked configuration repository) gives nobody access.
//!
//! The file has one token a line, `NAME SCOPES SHA256` separated by whitespace: `SCOPES` a
//! comma-separated subset of `read`, `submit` and `admin`, `SHA256` the token's digest as 64
//! lower-case hex digits. `#` starts a comment; blank lines are ignored.

use std::collections::HashMap;
use std::path::Path;

use sha2::{Digest, Sha256};

/// What a token may do. `read`: every GET; `submit`: every POST (submissions, designs,
/// cancelling its own jobs) and deleting what it submitted; `admin`: everything, on anyone's
/// jobs and designs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    Read,
    Submit,
    Admin,
}

impl Scope {
    pub const ALL: [Scope; 3] = [Scope::Read, Scope::Submit, Scope::Admin];

    pub fn as_str(self) -> &'static str {
        match self {
            Scope::Read => "read",
            Scope::Submit => "submit",
            Scope::Admin => "admin",
        }
    }

    pub fn parse(s: &str) -> Option<Scope> {
        Scope::ALL.into_iter().find(|sc| sc.as_str() == s)
    }

    fn bit(self) -> u8 {
        match self {
            Scope::Read => 1,
            Scope::Submit => 2,
            Scope::Admin => 4,
        }
    }
}

/// The scopes of a token; `admin` includes the other two.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Scopes(u8);

impl Scopes {
    /// Every scope: the unnamed `--api-token` tokens, and every caller without access control.
    pub const ADMIN: Scopes = Scopes(4);

    /// A comma-separated list of scope names, e.g. `read,submit`.
    pub fn parse_list(list: &str) -> Result<Scopes, String> {
        let mut bits = 0;
        for name in list.split(',') {
            let scope = Scope::parse(name).ok_or_else(|| {
                format!("unknown scope {name:?} (the scopes are read, submit and admin, comma-separated)")
            })?;
            bits |= scope.bit();
        }
        Ok(Scopes(bits))
    }

    /// Whether a token with these scopes may do what `scope` allows.
    pub fn allows(self, scope: Scope) -> bool {
        self.0 & (scope.bit() | Scope::Admin.bit()) != 0
    }

    pub fn is_admin(self) -> bool {
        self.allows(Scope::Admin)
    }

    /// The scopes as the file writes them, in the order read, submit, admin.
    pub fn to_list(self) -> String {
        let names: Vec<&str> = Scope::ALL
            .into_iter()
            .filter(|s| self.0 & s.bit() != 0)
            .map(Scope::as_str)
            .collect();
        names.join(",")
    }
}

/// The SHA-256 of a token.
pub type TokenDigest = [u8; 32];

pub fn digest(token: &[u8]) -> TokenDigest {
    Sha256::digest(token).into()
}

fn to_hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn from_hex(text: &str) -> Option<TokenDigest> {
    let digits = text.as_bytes();
    if digits.len() != 64
        || !digits
            .iter()
            .all(|d| matches!(d, b'0'..=b'9' | b'a'..=b'f'))
    {
        return None;
    }
    let mut out = [0u8; 32];
    for (byte, pair) in out.iter_mut().zip(digits.chunks(2)) {
        *byte = u8::from_str_radix(std::str::from_utf8(pair).ok()?, 16).ok()?;
    }
    Some(out)
}

/// One token of the file.
#[derive(Clone, PartialEq, Eq)]
pub struct NamedToken {
    pub name: String,
    pub scopes: Scopes,
    pub digest: TokenDigest,
}

impl std::fmt::Debug for NamedToken {
    // The digest is no secret, but nothing needs it in a log either.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "NamedToken({} {})", self.name, self.scopes.to_list())
    }
}

/// A token name: what jobs and designs record as `submitted_by`, so it must be short and
/// plain (it appears in URLs as `?submitted_by=`).
pub fn check_name(name: &str) -> Result<(), String> {
    let plain = name
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'));
    if (1..=64).contains(&name.len()) && plain {
        Ok(())
    } else {
        Err(format!(
            "the name {name:?} must be 1 to 64 letters, digits, '.', '_' or '-'"
        ))
    }
}

/// A line of the tokens file that is refused: its number (from 1) and why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {reason}")]
pub struct LineError {
    pub line: usize,
    pub reason: String,
}

/// The tokens of a tokens file's text (see the module's notes for the format). Names and
/// tokens must each be unique, so that `submitted_by` names one token and a token has one
/// set of scopes.
pub fn parse_tokens_file(text: &str) -> Result<Vec<NamedToken>, LineError> {
    let mut tokens = Vec::new();
    let mut names: HashMap<String, usize> = HashMap::new();
    let mut digests: HashMap<TokenDigest, usize> = HashMap::new();
    for (index, raw) in text.lines().enumerate() {
        let line = index + 1;
        let content = raw.split_once('#').map_or(raw, |(before, _)| before);
        let fields: Vec<&str> = content.split_whitespace().collect();
        if fields.is_empty() {
            continue;
        }
        let refuse = |reason: String| LineError { line, reason };
        let [name, scopes, sha] = fields[..] else {
            return Err(refuse(format!(
                "expected 3 fields `NAME SCOPES SHA256`, found {}",
                fields.len()
            )));
        };
        check_name(name).map_err(refuse)?;
        let scopes = Scopes::parse_list(scopes).map_err(refuse)?;
        let digest = from_hex(sha).ok_or_else(|| {
            refuse(format!(
                "the third field must be the token's SHA-256 as 64 lower-case hex digits (`wetclutch token new` prints it), not {} characters",
                sha.len()
            ))
        })?;
        if let Some(first) = names.insert(name.to_string(), line) {
            return Err(refuse(format!(
                "the name {name:?} is already on line {first}"
            )));
        }
        if let Some(first) = digests.insert(digest, line) {
            return Err(refuse(format!("the same token is already on line {first}")));
        }
        tokens.push(NamedToken {
            name: name.to_string(),
            scopes,
            digest,
        });
    }
    Ok(tokens)
}

/// The tokens of the file at `path`; a file without any is refused, since it would turn
/// access control off without saying so.
pub fn read_tokens_file(path: &Path) -> anyhow::Result<Vec<NamedToken>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("cannot read the tokens file {}: {e}", path.display()))?;
    let tokens = parse_tokens_file(&text)
        .map_err(|e| anyhow::anyhow!("the tokens file {}: {e}", path.display()))?;
    if tokens.is_empty() {
        anyhow::bail!("the tokens file {} holds no token", path.display());
    }
    Ok(tokens)
}

/// A fresh token: 32 bytes of the operating system's random number generator as 64 hex digits.
pub fn fresh_token() -> Result<String, getrandom::Error> {
    let mut bytes = [0u8; 32];
    getrandom::getrandom(&mut bytes)?;
    Ok(to_hex(&bytes))
}

/// The tokens-file line of `token` under `name` with `scopes`.
pub fn file_line(name: &str, scopes: Scopes, token: &str) -> String {
    format!(
        "{name} {} {}",
        scopes.to_list(),
        to_hex(&digest(token.as_bytes()))
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_digest_is_sha256() {
        // FIPS 180-2, appendix B.1: SHA-256("abc").
        assert_eq!(
            to_hex(&digest(b"abc")),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn admin_includes_every_scope_and_the_others_only_themselves() {
        let read = Scopes::parse_list("read").unwrap();
        assert!(read.allows(Scope::Read) && !read.allows(Scope::Submit) && !read.is_admin());
        let both = Scopes::parse_list("submit,read").unwrap();
        assert!(both.allows(Scope::Read) && both.allows(Scope::Submit) && !both.is_admin());
        assert_eq!(both.to_list(), "read,submit");
        for s in Scope::ALL {
            assert!(Scopes::ADMIN.allows(s));
        }
        for bad in ["", "read,", "write", "Read", "read submit"] {
            assert!(Scopes::parse_list(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn a_file_with_comments_and_blank_lines_parses() {
        let sha = to_hex(&digest(b"t1"));
        let other = to_hex(&digest(b"t2"));
        let text =
            format!("# tokens\n\n  ci  read,submit\t{sha}  # the pipeline\ndash read {other}\n");
        let tokens = parse_tokens_file(&text).unwrap();
        assert_eq!(tokens.len(), 2);
        assert_eq!(tokens[0].name, "ci");
        assert_eq!(tokens[0].digest, digest(b"t1"));
        assert_eq!(tokens[1].scopes, Scopes::parse_list("read").unwrap());
    }

    #[test]
    fn a_malformed_line_is_named_with_its_reason() {
        let sha = to_hex(&digest(b"t"));
        let cases = [
            (format!("ok read {sha}\nbad read\n"), 2, "3 fields"),
            (format!("a read,write {sha}"), 1, "write"),
            (
                format!("a read {}", sha.to_uppercase()),
                1,
                "lower-case hex",
            ),
            ("a read t".to_string(), 1, "SHA-256"),
            (format!("a/b read {sha}"), 1, "name"),
            (format!("a read {sha} extra"), 1, "found 4"),
            (
                format!(
                    "a read {sha}\nb read {}\na admin {}",
                    to_hex(&digest(b"u")),
                    to_hex(&digest(b"v"))
                ),
                3,
                "already on line 1",
            ),
            (format!("a read {sha}\n\nb admin {sha}"), 3, "same token"),
        ];
        for (text, line, why) in cases {
            let err = parse_tokens_file(&text).expect_err(&text);
            assert_eq!(err.line, line, "{text}: {err}");
            assert!(err.reason.contains(why), "{text}: {err}");
        }
    }

    #[test]
    fn a_fresh_token_is_random_and_its_line_parses_back() {
        let a = fresh_token().unwrap();
        let b = fresh_token().unwrap();
        assert_eq!(a.len(), 64);
        assert_ne!(a, b);
        let scopes = Scopes::parse_list("read,submit").unwrap();
        let parsed = parse_tokens_file(&file_line("ci", scopes, &a)).unwrap();
        assert_eq!(parsed[0].digest, digest(a.as_bytes()));
        assert_eq!(parsed[0].scopes, scopes);
    }
}
