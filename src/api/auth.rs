//! Access control: with API tokens configured, every `/v1` route needs
//! `Authorization: Bearer <token>`. Health, readiness, metrics and the API documents stay open,
//! so load balancers, scrapers and people reading the docs need no secret.

use std::sync::Arc;

use axum::extract::{Request, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::Response;
use subtle::ConstantTimeEq;

use super::error::problem_response;

/// The `WWW-Authenticate` challenge of every 401 (RFC 6750).
pub const CHALLENGE: &str = r#"Bearer realm="wetclutch""#;

/// The accepted bearer tokens; empty means access control is off.
#[derive(Clone, Default)]
pub struct ApiTokens(Arc<Vec<Vec<u8>>>);

impl std::fmt::Debug for ApiTokens {
    // Never print the secrets, not even in a debug dump of the configuration.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ApiTokens({} configured)", self.0.len())
    }
}

impl ApiTokens {
    /// Tokens from the command line and the environment; blank entries are dropped.
    pub fn new<S: AsRef<str>>(tokens: impl IntoIterator<Item = S>) -> Self {
        let v: Vec<Vec<u8>> = tokens
            .into_iter()
            .map(|t| t.as_ref().trim().as_bytes().to_vec())
            .filter(|t| !t.is_empty())
            .collect();
        ApiTokens(Arc::new(v))
    }

    pub fn is_enabled(&self) -> bool {
        !self.0.is_empty()
    }

    /// Whether `presented` is one of the tokens. Every configured token is compared, each in
    /// constant time, so the answer's timing does not reveal how much of a token matched (only,
    /// as with any byte comparison, whether the lengths differ).
    pub fn accepts(&self, presented: &[u8]) -> bool {
        let mut ok = subtle::Choice::from(0u8);
        for t in self.0.iter() {
            ok |= t.as_slice().ct_eq(presented);
        }
        ok.into()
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
/// request without an accepted token. CORS preflights pass, since browsers never send
/// credentials with them.
pub async fn require_token(State(tokens): State<ApiTokens>, req: Request, next: Next) -> Response {
    if !tokens.is_enabled()
        || !is_protected(req.uri().path())
        || req.method() == axum::http::Method::OPTIONS
    {
        return next.run(req).await;
    }
    let detail = match bearer(&req) {
        Some(t) if tokens.accepts(t) => return next.run(req).await,
        Some(_) => "the bearer token is not valid",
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
    fn tokens_are_compared_exactly() {
        let t = ApiTokens::new(["alpha", " beta ", ""]);
        assert!(t.is_enabled());
        assert!(t.accepts(b"alpha"));
        assert!(t.accepts(b"beta"));
        assert!(!t.accepts(b"alph"));
        assert!(!t.accepts(b"alphaa"));
        assert!(!t.accepts(b""));
        assert!(!ApiTokens::new(Vec::<String>::new()).is_enabled());
        assert_eq!(format!("{t:?}"), "ApiTokens(2 configured)");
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
