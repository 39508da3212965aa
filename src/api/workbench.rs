//! The browser workbench: the static files of `web/` (HTML, ES modules, CSS, the vendored chart
//! library), embedded in the binary at compile time so that `wetclutch serve` alone brings the
//! page up, with nothing fetched at build or run time.
//!
//! `/` is the page; every other file is under `/assets/` at its path inside `web/`. The routes
//! are outside `/v1`, so they stay public when tokens are configured: the page itself asks for
//! the token and sends it on its API calls.
//!
//! Caching: the vendored libraries carry their version in their path and never change under it
//! (`immutable`); the workbench's own files are revalidated on every load (`no-cache`) against a
//! weak ETag, weak because the compression layer may send the same file gzip-encoded.

use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;

/// One embedded file and how it is served.
struct Asset {
    /// Path inside `web/`; also the URL below `/assets/` (`index.html` is served at `/`).
    path: &'static str,
    body: &'static [u8],
}

/// Embeds `web/<path>`.
macro_rules! asset {
    ($path:literal) => {
        Asset {
            path: $path,
            body: include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/web/", $path)),
        }
    };
}

/// Every file the page loads. A test checks that this list and `web/` agree.
const ASSETS: &[Asset] = &[
    asset!("index.html"),
    asset!("app.css"),
    asset!("calibrate.css"),
    asset!("icon.svg"),
    asset!("js/api.js"),
    asset!("js/charts.js"),
    asset!("js/dom.js"),
    asset!("js/downloads.js"),
    asset!("js/fit-charts.js"),
    asset!("js/form.js"),
    asset!("js/main.js"),
    asset!("js/map-charts.js"),
    asset!("js/progress.js"),
    asset!("js/sketch.js"),
    asset!("js/state.js"),
    asset!("js/tolerance-charts.js"),
    asset!("js/views/calibrate.js"),
    asset!("js/views/design.js"),
    asset!("js/views/jobs.js"),
    asset!("js/views/map.js"),
    asset!("js/views/optimise.js"),
    asset!("js/views/problems.js"),
    asset!("js/views/sweep.js"),
    asset!("js/views/tolerance.js"),
    asset!("vendor/d3-7.9.2/LICENSE"),
    asset!("vendor/d3-7.9.2/d3.min.js"),
    asset!("vendor/plot-0.6.17/LICENSE"),
    asset!("vendor/plot-0.6.17/plot.umd.min.js"),
];

/// What the page may load and talk to: only this origin (the charts set inline styles).
const CONTENT_SECURITY_POLICY: &str = "default-src 'self'; script-src 'self'; \
     style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; connect-src 'self'; \
     object-src 'none'; base-uri 'none'; frame-ancestors 'none'; form-action 'self'";

/// The routes of the workbench: `/` and `/assets/…`.
pub(crate) fn routes<S: Clone + Send + Sync + 'static>() -> Router<S> {
    ASSETS.iter().fold(Router::new(), |router, asset| {
        let url = url_of(asset.path);
        let etag = etag_of(asset.body);
        router.route(
            &url,
            get(move |headers: HeaderMap| async move { serve(asset, &etag, &headers) }),
        )
    })
}

fn url_of(path: &str) -> String {
    if path == "index.html" {
        "/".to_string()
    } else {
        format!("/assets/{path}")
    }
}

fn content_type_of(path: &str) -> &'static str {
    match path.rsplit_once('.').map(|(_, ext)| ext) {
        Some("html") => "text/html; charset=utf-8",
        Some("js") => "text/javascript; charset=utf-8",
        Some("css") => "text/css; charset=utf-8",
        Some("svg") => "image/svg+xml",
        _ => "text/plain; charset=utf-8",
    }
}

fn cache_control_of(path: &str) -> &'static str {
    if path.starts_with("vendor/") {
        "public, max-age=31536000, immutable"
    } else {
        "no-cache"
    }
}

/// A weak ETag from the FNV-1a hash of the content: stable across builds of the same file.
fn etag_of(body: &[u8]) -> HeaderValue {
    let hash = body.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    HeaderValue::from_str(&format!("W/\"{hash:016x}\"")).expect("hex is a valid header value")
}

/// Whether `If-None-Match` names this ETag (weak comparison, RFC 9110 §13.1.2).
fn matches_etag(headers: &HeaderMap, etag: &HeaderValue) -> bool {
    let Ok(ours) = etag.to_str() else {
        return false;
    };
    let ours = ours.trim_start_matches("W/");
    headers
        .get_all(header::IF_NONE_MATCH)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .map(|tag| tag.trim())
        .any(|tag| tag == "*" || tag.trim_start_matches("W/") == ours)
}

fn serve(asset: &Asset, etag: &HeaderValue, headers: &HeaderMap) -> Response {
    let cache = [
        (header::ETAG, etag.clone()),
        (
            header::CACHE_CONTROL,
            HeaderValue::from_static(cache_control_of(asset.path)),
        ),
    ];
    if matches_etag(headers, etag) {
        return (StatusCode::NOT_MODIFIED, cache).into_response();
    }
    let mut resp = (
        cache,
        [(
            header::CONTENT_TYPE,
            HeaderValue::from_static(content_type_of(asset.path)),
        )],
        asset.body,
    )
        .into_response();
    let h = resp.headers_mut();
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    if asset.path.ends_with(".html") {
        h.insert(
            header::CONTENT_SECURITY_POLICY,
            HeaderValue::from_static(CONTENT_SECURITY_POLICY),
        );
        h.insert(
            header::REFERRER_POLICY,
            HeaderValue::from_static("no-referrer"),
        );
    }
    resp
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;
    use std::path::{Path, PathBuf};

    use axum::body::Body;
    use axum::http::Request;
    use tower::ServiceExt;

    use super::*;

    fn web_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("web")
    }

    /// Every file under `web/` but its README (which documents the directory, not the page).
    fn files_on_disk() -> BTreeSet<String> {
        fn walk(dir: &Path, root: &Path, out: &mut BTreeSet<String>) {
            for entry in std::fs::read_dir(dir).expect("web/ is readable") {
                let path = entry.expect("a directory entry").path();
                if path.is_dir() {
                    walk(&path, root, out);
                } else {
                    let rel = path.strip_prefix(root).expect("below web/");
                    out.insert(rel.to_string_lossy().replace('\\', "/"));
                }
            }
        }
        let mut out = BTreeSet::new();
        walk(&web_dir(), &web_dir(), &mut out);
        out.remove("README.md");
        out
    }

    async fn get_path(path: &str, headers: &[(&str, &str)]) -> Response {
        let mut req = Request::get(path);
        for (k, v) in headers {
            req = req.header(*k, *v);
        }
        routes::<()>()
            .oneshot(req.body(Body::empty()).expect("a request"))
            .await
            .expect("infallible")
    }

    async fn body_of(resp: Response) -> Vec<u8> {
        axum::body::to_bytes(resp.into_body(), usize::MAX)
            .await
            .expect("a body")
            .to_vec()
    }

    #[test]
    fn every_file_of_web_is_embedded_and_nothing_else() {
        let embedded: BTreeSet<String> = ASSETS.iter().map(|a| a.path.to_string()).collect();
        assert_eq!(embedded, files_on_disk());
    }

    #[tokio::test]
    async fn every_asset_is_served_with_its_bytes_and_type() {
        for asset in ASSETS {
            let resp = get_path(&url_of(asset.path), &[]).await;
            assert_eq!(resp.status(), StatusCode::OK, "{}", asset.path);
            let ct = resp.headers()[header::CONTENT_TYPE]
                .to_str()
                .unwrap()
                .to_string();
            let expected_prefix = match asset.path.rsplit_once('.').map(|(_, e)| e) {
                Some("html") => "text/html",
                Some("js") => "text/javascript",
                Some("css") => "text/css",
                Some("svg") => "image/svg+xml",
                _ => "text/plain",
            };
            assert!(ct.starts_with(expected_prefix), "{}: {ct}", asset.path);
            assert_eq!(resp.headers()[header::X_CONTENT_TYPE_OPTIONS], "nosniff");
            let on_disk = std::fs::read(web_dir().join(asset.path)).unwrap();
            assert_eq!(body_of(resp).await, on_disk, "{}", asset.path);
        }
    }

    #[tokio::test]
    async fn the_page_is_at_the_root_with_a_same_origin_policy() {
        let resp = get_path("/", &[]).await;
        assert_eq!(resp.status(), StatusCode::OK);
        let csp = resp.headers()[header::CONTENT_SECURITY_POLICY]
            .to_str()
            .unwrap();
        assert!(csp.contains("default-src 'self'") && csp.contains("connect-src 'self'"));
        let html = String::from_utf8(body_of(resp).await).unwrap();
        assert!(html.starts_with("<!doctype html>"), "{}", &html[..40]);
    }

    #[tokio::test]
    async fn a_matching_etag_answers_304_and_a_stale_one_the_file() {
        let first = get_path("/assets/js/api.js", &[]).await;
        let etag = first.headers()[header::ETAG].to_str().unwrap().to_string();
        assert!(etag.starts_with("W/\""), "{etag}");
        assert_eq!(first.headers()[header::CACHE_CONTROL], "no-cache");
        let again = get_path("/assets/js/api.js", &[("if-none-match", &etag)]).await;
        assert_eq!(again.status(), StatusCode::NOT_MODIFIED);
        assert!(body_of(again).await.is_empty());
        let strong = etag.trim_start_matches("W/").to_string();
        let list = format!("\"0000000000000000\", {strong}");
        let strong_match = get_path("/assets/js/api.js", &[("if-none-match", &list)]).await;
        assert_eq!(strong_match.status(), StatusCode::NOT_MODIFIED);
        let stale = get_path("/assets/js/api.js", &[("if-none-match", "W/\"0\"")]).await;
        assert_eq!(stale.status(), StatusCode::OK);
    }

    #[tokio::test]
    async fn vendored_files_are_immutable_under_their_versioned_path() {
        let resp = get_path("/assets/vendor/plot-0.6.17/plot.umd.min.js", &[]).await;
        assert_eq!(
            resp.headers()[header::CACHE_CONTROL],
            "public, max-age=31536000, immutable"
        );
    }

    /// Every `src`, `href` and `import … from` of the page's own files names an embedded asset,
    /// and none names another origin: nothing is fetched from a CDN.
    #[test]
    fn every_reference_of_the_page_resolves_to_an_embedded_asset() {
        let urls: BTreeSet<String> = ASSETS.iter().map(|a| url_of(a.path)).collect();
        let own = ASSETS
            .iter()
            .filter(|a| !a.path.starts_with("vendor/") && !a.path.ends_with("LICENSE"));
        let mut checked = 0;
        for asset in own {
            let text = std::str::from_utf8(asset.body).expect("UTF-8 text");
            assert!(
                !text.contains("//cdn") && !text.contains("https://"),
                "{} names another origin",
                asset.path
            );
            let base = url_of(asset.path);
            let dir = &base[..=base.rfind('/').expect("an absolute URL")];
            for reference in references(text) {
                let resolved = resolve(dir, &reference);
                assert!(
                    urls.contains(&resolved),
                    "{} refers to {reference} ({resolved}), which is not served",
                    asset.path
                );
                checked += 1;
            }
        }
        assert!(checked > 10, "only {checked} references found");
    }

    /// Pages the footer links to that the API router serves (tests/api checks them there).
    const SERVED_BY_THE_API: [&str; 2] = ["/docs", "/openapi.json"];

    /// The quoted targets of `src="…"`, `href="…"` and `from "…"` / `import("…")`, skipping
    /// fragments, `data:` URLs and API paths (which the API router answers, not this module).
    fn references(text: &str) -> Vec<String> {
        let mut out = vec![];
        for marker in ["src=\"", "href=\"", "from \"", "import(\""] {
            let mut rest = text;
            while let Some(i) = rest.find(marker) {
                rest = &rest[i + marker.len()..];
                let end = rest.find('"').expect("a closing quote");
                let target = &rest[..end];
                if !(target.starts_with('#')
                    || target.starts_with("data:")
                    || target.starts_with("/v1/")
                    || SERVED_BY_THE_API.contains(&target)
                    || target.is_empty())
                {
                    out.push(target.to_string());
                }
                rest = &rest[end..];
            }
        }
        out
    }

    /// `reference` resolved against the directory URL `dir` (`/assets/js/`).
    fn resolve(dir: &str, reference: &str) -> String {
        if reference.starts_with('/') {
            return reference.to_string();
        }
        let mut parts: Vec<&str> = dir.trim_end_matches('/').split('/').collect();
        for seg in reference.split('/') {
            match seg {
                "." => {}
                ".." => {
                    parts.pop();
                }
                s => parts.push(s),
            }
        }
        parts.join("/")
    }

    #[test]
    fn references_resolve_like_a_browser() {
        assert_eq!(resolve("/assets/js/", "./api.js"), "/assets/js/api.js");
        assert_eq!(
            resolve("/assets/js/views/", "../api.js"),
            "/assets/js/api.js"
        );
        assert_eq!(resolve("/", "/assets/app.css"), "/assets/app.css");
        assert_eq!(resolve("/", "assets/app.css"), "/assets/app.css");
    }
}
