//! Access control: with API tokens configured, every `/v1` route needs
//! `Authorization: Bearer <token>`. Health, readiness, metrics and the API documents stay open,
//! so load balancers, scrapers and people reading the docs need no secret.
//!
//! A token is either named, with scopes, from the tokens file ([`tokens`]), or one of the
//! unnamed `--api-token` tokens, which have every scope. The method decides the scope a
//! request needs (GET `read`, anything else `submit`); who may cancel or delete a job or design
//! is decided by its handler, from the [`Caller`] this middleware leaves in the request.

pub mod tokens;

use std::sync::Arc;

use axum::extract::{FromRequestParts, Request, State};
use axum::http::request::Parts;
use axum::http::{header, HeaderValue, Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use subtle::{ConditionallySelectable, ConstantTimeEq};

use self::tokens::{digest, NamedToken, Scope, Scopes, TokenDigest};
use super::error::{problem_response, ApiError};

/// The `WWW-Authenticate` challenge of every 401 (RFC 6750).
pub const CHALLENGE: &str = r#"Bearer realm="wetclutch""#;

/// One accepted token, by its digest.
#[derive(Clone)]
struct Accepted {
    /// `None` for an unnamed `--api-token` token.
    name: Option<String>,
    scopes: Scopes,
    digest: TokenDigest,
}

/// The accepted bearer tokens; empty means access control is off.
#[derive(Clone, Default)]
pub struct ApiTokens(Arc<Vec<Accepted>>);

impl std::fmt::Debug for ApiTokens {
    // Never print the secrets (nor their digests), not even in a debug dump of the configuration.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ApiTokens({} configured)", self.0.len())
    }
}

impl ApiTokens {
    /// The unnamed tokens of the command line and the environment (blank entries dropped),
    /// which have every scope, and the named tokens of the tokens file.
    pub fn new<S: AsRef<str>>(
        unnamed: impl IntoIterator<Item = S>,
        named: impl IntoIterator<Item = NamedToken>,
    ) -> Self {
        let named = named.into_iter().map(|t| Accepted {
            name: Some(t.name),
            scopes: t.scopes,
            digest: t.digest,
        });
        let unnamed = unnamed
            .into_iter()
            .map(|t| t.as_ref().trim().as_bytes().to_vec())
            .filter(|t| !t.is_empty())
            .map(|t| Accepted {
                name: None,
                scopes: Scopes::ADMIN,
                digest: digest(&t),
            });
        ApiTokens(Arc::new(named.chain(unnamed).collect()))
    }

    pub fn is_enabled(&self) -> bool {
        !self.0.is_empty()
    }

    /// The caller `presented` authenticates, if any. The presented token is hashed and its
    /// digest compared with every configured digest in constant time, so the answer's timing
    /// reveals neither how much of a token matched nor its length; only the digests are kept.
    fn caller(&self, presented: &[u8]) -> Option<Caller> {
        let presented = digest(presented);
        let mut found = subtle::Choice::from(0u8);
        let mut index = 0u32;
        for (i, t) in self.0.iter().enumerate() {
            let hit = t.digest[..].ct_eq(&presented[..]) & !found;
            index.conditional_assign(&(i as u32), hit);
            found |= hit;
        }
        bool::from(found).then(|| {
            let t = &self.0[index as usize];
            Caller {
                name: t.name.clone(),
                scopes: t.scopes,
            }
        })
    }
}

/// Who sent a request: a token's name (`None` for an unnamed token, or without access
/// control) and its scopes (every scope without access control).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Caller {
    pub name: Option<String>,
    pub scopes: Scopes,
}

impl Caller {
    /// Every request when no token is configured.
    fn unrestricted() -> Caller {
        Caller {
            name: None,
            scopes: Scopes::ADMIN,
        }
    }

    /// The name jobs and designs this caller creates record as `submitted_by`.
    pub fn submitter(&self) -> Option<&str> {
        self.name.as_deref()
    }

    /// 403 unless this caller may change (cancel, delete) `what`, which `owner` submitted:
    /// an admin may change anything, a named token what it submitted itself.
    pub fn may_change(&self, what: &str, owner: Option<&str>) -> Result<(), ApiError> {
        if self.scopes.is_admin() || (self.name.is_some() && self.name.as_deref() == owner) {
            return Ok(());
        }
        let me = self.name.as_deref().unwrap_or_default();
        Err(ApiError::Forbidden(match owner {
            Some(owner) => format!(
                "{what} was submitted by the token `{owner}`; only it or a token with the `admin` scope may change it, not `{me}`"
            ),
            None => format!(
                "{what} was submitted without a named token; only a token with the `admin` scope may change it, not `{me}`"
            ),
        }))
    }
}

/// Handlers take the caller the middleware found.
impl<S: Send + Sync> FromRequestParts<S> for Caller {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Self::Rejection> {
        parts.extensions.get::<Caller>().cloned().ok_or_else(|| {
            ApiError::Internal("no caller: the access middleware did not run".into())
        })
    }
}

/// The scope a request with this method needs: reading needs `read`, anything that creates,
/// changes or deletes needs `submit`.
pub fn needed_scope(method: &Method) -> Scope {
    if method == Method::GET || method == Method::HEAD {
        Scope::Read
    } else {
        Scope::Submit
    }
}

/// Whether a path is under the protected `/v1` prefix.
pub fn is_protected(path: &str) -> bool {
    path == "/v1" || path.starts_with("/v1/")
}

/// The bearer token of a request, if it has a well-formed `Authorization: Bearer …` header.
fn bearer(req: &Request) -> Option<&[u8]> {
    let v = req.headers().get(header::AUTHORIZATION)?.as_bytes();
    let (scheme, rest) = v.split_at_checked(7)?;
    scheme
        .eq_ignore_ascii_case(b"bearer ")
        .then(|| rest.trim_ascii())
}

/// Middleware: answers 401 problem+json with a `WWW-Authenticate` challenge for a `/v1`
/// request without an accepted token, and 403 naming the missing scope for a token without
/// the one its method needs; otherwise leaves the [`Caller`] in the request. CORS preflights
/// pass, since browsers never send credentials with them.
pub async fn require_token(
    State(tokens): State<ApiTokens>,
    mut req: Request,
    next: Next,
) -> Response {
    if !tokens.is_enabled() || !is_protected(req.uri().path()) || req.method() == Method::OPTIONS {
        req.extensions_mut().insert(Caller::unrestricted());
        return next.run(req).await;
    }
    let detail = match bearer(&req) {
        Some(t) => match tokens.caller(t) {
            Some(caller) => {
                let needed = needed_scope(req.method());
                if !caller.scopes.allows(needed) {
                    return missing_scope(&caller, needed, req.method()).into_response();
                }
                req.extensions_mut().insert(caller);
                return next.run(req).await;
            }
            None => "the bearer token is not valid",
        },
        None => "this route needs an `Authorization: Bearer <token>` header",
    };
    let mut resp = problem_response(
        StatusCode::UNAUTHORIZED,
        "unauthorized",
        "Unauthorized",
        Some(detail.to_string()),
        vec![],
    );
    resp.headers_mut().insert(
        header::WWW_AUTHENTICATE,
        HeaderValue::from_static(CHALLENGE),
    );
    resp
}

/// The 403 of a token without the scope `needed`.
fn missing_scope(caller: &Caller, needed: Scope, method: &Method) -> ApiError {
    ApiError::Forbidden(format!(
        "the token `{}` lacks the `{}` scope, which {method} needs (its scopes: {})",
        caller.name.as_deref().unwrap_or_default(),
        needed.as_str(),
        caller.scopes.to_list()
    ))
}

/// Whether binding `listen` exposes the service beyond this machine. Host names other than
/// `localhost` count as public, since they may resolve anywhere.
pub fn is_public_listen(listen: &str) -> bool {
    if let Ok(addr) = listen.parse::<std::net::SocketAddr>() {
        return !addr.ip().is_loopback();
    }
    let host = listen.rsplit_once(':').map_or(listen, |(h, _)| h);
    let host = host.trim_start_matches('[').trim_end_matches(']');
    match host.parse::<std::net::IpAddr>() {
        Ok(ip) => !ip.is_loopback(),
        Err(_) => !host.eq_ignore_ascii_case("localhost"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_compared_exactly_and_name_their_caller() {
        let ci = NamedToken {
            name: "ci".into(),
            scopes: Scopes::parse_list("read,submit").unwrap(),
            digest: digest(b"ci-token"),
        };
        let t = ApiTokens::new(["alpha", " beta ", ""], [ci.clone()]);
        assert!(t.is_enabled());
        assert_eq!(t.caller(b"alpha"), Some(Caller::unrestricted()));
        assert_eq!(t.caller(b"beta"), Some(Caller::unrestricted()));
        let caller = t.caller(b"ci-token").expect("named token");
        assert_eq!(caller.name.as_deref(), Some("ci"));
        assert_eq!(caller.scopes, ci.scopes);
        for wrong in [
            &b"alph"[..],
            &b"alphaa"[..],
            &b""[..],
            &b"ci-token "[..],
            &ci.digest[..],
        ] {
            assert_eq!(t.caller(wrong), None, "{wrong:?}");
        }
        assert!(!ApiTokens::new(Vec::<String>::new(), []).is_enabled());
        assert_eq!(format!("{t:?}"), "ApiTokens(3 configured)");
    }

    #[test]
    fn public_addresses_are_recognised() {
        for a in [
            "127.0.0.1:8080",
            "[::1]:80",
            "localhost:8080",
            "127.0.0.5:1",
        ] {
            assert!(!is_public_listen(a), "{a}");
        }
        for a in ["0.0.0.0:8080", "[::]:80", "10.0.0.1:80", "example.org:80"] {
            assert!(is_public_listen(a), "{a}");
        }
    }

    #[test]
    fn only_v1_is_protected() {
        assert!(is_protected("/v1/jobs"));
        assert!(is_protected("/v1"));
        for p in [
            "/healthz",
            "/readyz",
            "/metrics",
            "/openapi.json",
            "/docs",
            "/v10",
        ] {
            assert!(!is_protected(p), "{p}");
        }
    }
}
