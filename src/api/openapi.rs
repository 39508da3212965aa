//! The OpenAPI 3.1 document: generated from the handlers' annotations (utoipa), plus what they
//! cannot state: the bearer scheme with each operation's scope, its 401s and 403s (only when
//! the server requires tokens), the
//! 429/503/504 answers of the budgets, the links from a submission to the operations on its
//! job (which drive stateful testing and generated clients), the event stream as text, the
//! validator's ranges and rules ([`exact`], [`rules`]), and request schemas without defaults
//! ([`requests`]).

mod exact;
mod ranges;
mod requests;
mod rules;
mod tolerances;

use serde_json::Value;
use utoipa::openapi::link::LinkBuilder;
use utoipa::openapi::{ObjectBuilder, RefOr, Type};
use utoipa::OpenApi;

use super::auth::{is_protected, needed_scope};
use super::error::PROBLEM_JSON;
use super::limits::ENQUEUE_ROUTES;

#[derive(OpenApi)]
#[openapi(
    info(
        title = "wetclutch",
        description = "Wet-clutch drag-torque prediction service: designs, speed sweeps as durable jobs, results as JSON, CSV and SVG. Errors are RFC 9457 problem documents.",
        license(name = "MIT", identifier = "MIT"),
    ),
    tags(
        (name = "health", description = "Liveness and readiness"),
        (name = "designs", description = "Presets and stored designs"),
        (name = "sweeps", description = "Speed sweeps and single-speed evaluation"),
        (name = "jobs", description = "Durable jobs of every kind"),
        (name = "optimizations", description = "Groove optimisation jobs (docs/model.md §7) and their stored artefacts"),
        (name = "calibrations", description = "Calibration jobs: the model's coefficients fitted to measured drag curves, with uncertainty"),
        (name = "tolerance-studies", description = "Tolerance studies (docs/model.md §10): a design's tolerances and uncertain coefficients sampled, one sweep per sample; statistics, bands, Sobol' indices"),
        (name = "maps", description = "Drag maps (docs/model.md §11): one sweep per (oil temperature, supply flow) slice; the map as JSON, long-form CSV and Modelica tables"),
    ),
    components(schemas(super::error::Problem, crate::schema::FieldError))
)]
pub(super) struct ApiDoc;

/// How a server admits requests to `/v1`, which the document states.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// No token configured: nothing to authenticate.
    Open,
    /// Bearer tokens configured: every `/v1` operation requires one (and may answer 401).
    Token,
}

/// The document of a server with tokens (the committed `openapi/openapi.json`).
pub fn openapi() -> Value {
    openapi_for(Access::Token)
}

/// The document a server with this access answers at `/openapi.json`.
pub fn openapi_for(access: Access) -> Value {
    let mut doc = super::api_router().split_for_parts().1;
    if access == Access::Token {
        document_security(&mut doc);
    }
    document_limits(&mut doc);
    document_links_and_events(&mut doc);
    let mut doc = serde_json::to_value(doc).unwrap_or_default();
    describe_each_event(&mut doc);
    exact::make_exact(&mut doc);
    doc
}

/// The document as generated from the handlers alone, before any completion.
#[cfg(test)]
fn raw_document() -> Value {
    serde_json::to_value(super::api_router().split_for_parts().1).unwrap_or_default()
}

/// [`openapi`] as committed in `openapi/openapi.json` (pretty JSON, trailing newline).
pub fn openapi_json() -> String {
    openapi_json_for(Access::Token)
}

/// [`openapi_for`] as pretty JSON with a trailing newline.
pub fn openapi_json_for(access: Access) -> String {
    let mut s = serde_json::to_string_pretty(&openapi_for(access)).unwrap_or_default();
    s.push('\n');
    s
}

/// A problem+json response of the OpenAPI document, with optional response headers.
fn problem_doc(description: &str, headers: &[(&str, &str)]) -> utoipa::openapi::Response {
    use utoipa::openapi::{header::HeaderBuilder, ContentBuilder, Ref, ResponseBuilder, Type};
    let mut b = ResponseBuilder::new().description(description).content(
        PROBLEM_JSON,
        ContentBuilder::new()
            .schema(Some(Ref::from_schema_name("Problem")))
            .build(),
    );
    for (name, what) in headers {
        b = b.header(
            *name,
            HeaderBuilder::new()
                .schema(utoipa::openapi::ObjectBuilder::new().schema_type(Type::String))
                .description(Some(*what))
                .build(),
        );
    }
    b.build()
}

/// Every operation of the document with its path and method.
fn operations_mut(
    doc: &mut utoipa::openapi::OpenApi,
) -> impl Iterator<Item = (&str, &'static str, &mut utoipa::openapi::path::Operation)> {
    doc.paths.paths.iter_mut().flat_map(|(path, item)| {
        [
            ("get", item.get.as_mut()),
            ("put", item.put.as_mut()),
            ("post", item.post.as_mut()),
            ("delete", item.delete.as_mut()),
            ("patch", item.patch.as_mut()),
        ]
        .into_iter()
        .filter_map(move |(m, op)| op.map(|op| (path.as_str(), m, op)))
    })
}

/// The operations whose handler lets only the job's or design's own token, or an admin, act.
fn checks_owner(path: &str, method: &str) -> bool {
    method == "delete" || (method == "post" && path == "/v1/jobs/{id}/cancel")
}

/// Declares the bearer scheme, requires it on every `/v1` operation with the scope the
/// operation needs (the requirement's scope list, which OpenAPI 3.1 allows for any scheme, and
/// a sentence of the description), and documents its 401 and 403. The requirement is stated
/// per operation, not globally, because health and docs are open.
fn document_security(doc: &mut utoipa::openapi::OpenApi) {
    use utoipa::openapi::security::{
        HttpAuthScheme, HttpBuilder, SecurityRequirement, SecurityScheme,
    };
    doc.components
        .get_or_insert_with(Default::default)
        .add_security_scheme(
            "bearer",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some(
                        "A token of --api-tokens-file (named, with scopes) or of --api-token / WETCLUTCH_API_TOKENS (unnamed, every scope). Required on every /v1 route when tokens are configured. Scopes: `read` for every GET, `submit` for every POST and DELETE (cancelling and deleting only the token's own jobs and designs), `admin` for everything on anyone's. Each operation's security requirement lists its scope; a token without it is answered 403.",
                    ))
                    .build(),
            ),
        );
    for (path, method, op) in operations_mut(doc) {
        if !is_protected(path) {
            continue;
        }
        let scope = match method {
            "get" => needed_scope(&axum::http::Method::GET),
            _ => needed_scope(&axum::http::Method::POST),
        }
        .as_str();
        op.security = Some(vec![SecurityRequirement::new("bearer", [scope])]);
        let owner = checks_owner(path, method);
        let needs = if owner {
            format!("Needs a token with the `{scope}` scope: the one that submitted it, or any `admin` token.")
        } else {
            format!("Needs a token with the `{scope}` scope (or `admin`).")
        };
        op.description = Some(match op.description.take() {
            Some(d) if !d.is_empty() => format!("{d}\n\n{needs}"),
            _ => needs,
        });
        let forbidden = if owner {
            format!("The token lacks the `{scope}` scope, or another token submitted this and it is not `admin`")
        } else {
            format!("The token lacks the `{scope}` scope")
        };
        op.responses
            .responses
            .insert("403".into(), problem_doc(&forbidden, &[]).into());
        op.responses.responses.insert(
            "401".into(),
            problem_doc(
                "Missing or wrong bearer token",
                &[("WWW-Authenticate", "The Bearer challenge")],
            )
            .into(),
        );
    }
}

/// Documents 429 on the operations that queue jobs, and 503/504 on `/v1/evaluate`.
fn document_limits(doc: &mut utoipa::openapi::OpenApi) {
    for (path, method, op) in operations_mut(doc) {
        if method == "post" && ENQUEUE_ROUTES.contains(&path) {
            op.responses.responses.insert(
                "429".into(),
                problem_doc(
                    "The job queue is full (--max-queued), or the token's share of it is used (--max-queued-per-token)",
                    &[("Retry-After", "Seconds to wait before retrying")],
                )
                .into(),
            );
        }
        if method == "post" && path == "/v1/evaluate" {
            op.responses.responses.insert(
                "503".into(),
                problem_doc(
                    "Every evaluation slot is in use",
                    &[("Retry-After", "Seconds to wait before retrying")],
                )
                .into(),
            );
            op.responses.responses.insert(
                "504".into(),
                problem_doc("The evaluation exceeded --evaluate-timeout-s", &[]).into(),
            );
        }
    }
}

/// Links from the 202 of a submission to the operations that take the new job's id.
const JOB_LINKS: [(&str, &str); 4] = [
    ("GetJob", "get_job"),
    ("CancelJob", "cancel_job"),
    ("JobEvents", "job_events"),
    ("ListJobs", "list_jobs"),
];
const SWEEP_LINKS: [(&str, &str); 3] = [
    ("GetSweep", "get_sweep"),
    ("GetSweepCsv", "get_sweep_csv"),
    ("GetSweepSvg", "get_sweep_svg"),
];
const OPTIMIZATION_LINKS: [(&str, &str); 2] = [
    ("GetOptimization", "get_optimization"),
    ("GetParetoCsv", "get_pareto_csv"),
];

const CALIBRATION_LINKS: [(&str, &str); 3] = [
    ("GetCalibration", "get_calibration"),
    ("GetFitCsv", "get_fit_csv"),
    ("GetFitSvg", "get_fit_svg"),
];

const TOLERANCE_STUDY_LINKS: [(&str, &str); 3] = [
    ("GetToleranceStudy", "get_tolerance_study"),
    ("GetSamplesCsv", "get_samples_csv"),
    ("GetFanSvg", "get_fan_svg"),
];

const MAP_LINKS: [(&str, &str); 3] = [
    ("GetMap", "get_map"),
    ("GetMapCsv", "get_map_csv"),
    ("GetModelicaTables", "get_modelica_tables"),
];

fn document_links_and_events(doc: &mut utoipa::openapi::OpenApi) {
    for (path, method, op) in operations_mut(doc) {
        let specific: &[(&str, &str)] = match (method, path) {
            ("post", "/v1/sweeps") => &SWEEP_LINKS,
            ("post", "/v1/optimizations") => &OPTIMIZATION_LINKS,
            ("post", "/v1/calibrations") => &CALIBRATION_LINKS,
            ("post", "/v1/tolerance-studies") => &TOLERANCE_STUDY_LINKS,
            ("post", "/v1/maps") => &MAP_LINKS,
            ("get", "/v1/jobs/{id}/events") => {
                describe_events(op);
                continue;
            }
            _ => continue,
        };
        let Some(RefOr::T(accepted)) = op.responses.responses.get_mut("202") else {
            continue;
        };
        for (name, operation) in JOB_LINKS.iter().chain(specific) {
            let mut link = LinkBuilder::new().operation_id(*operation);
            if *operation != "list_jobs" {
                link = link.parameter("id", "$response.body#/id");
            }
            accepted
                .links
                .insert((*name).to_string(), RefOr::T(link.build()));
        }
    }
}

/// Each event of the stream, as OpenAPI 3.2's `itemSchema` states it (tools that read it, such as
/// schemathesis, validate every event, its `data` as a JobView; generators of OpenAPI 3.1 ignore
/// it and read the stream as the string `schema` says). utoipa has no `itemSchema`, so it is
/// written into the JSON.
fn describe_each_event(doc: &mut Value) {
    let Some(content) = doc.pointer_mut(
        "/paths/~1v1~1jobs~1{id}~1events/get/responses/200/content/text~1event-stream",
    ) else {
        return;
    };
    content["itemSchema"] = serde_json::json!({
        "type": "object",
        "description": "One Server-Sent Event of the stream",
        "properties": {
            "event": {"type": "string", "enum": ["state", "progress"], "description": "`state` (the state changed) or `progress`"},
            "id": {"type": "string", "description": "The job's updated_at when the event was sent"},
            "data": {
                "type": "string",
                "description": "The job as JSON",
                "contentMediaType": "application/json",
                "contentSchema": {"$ref": "#/components/schemas/JobView"},
            },
        },
        "required": ["event", "id", "data"],
    });
}

/// The 200 of the event stream is `text/event-stream` text, a string: OpenAPI cannot describe
/// a stream of events, and a generated client that is told of an object tries to parse the
/// stream as one (openapi-python-client called `from_dict` on the text, issue 22). The
/// description says what the text holds, and how to follow it as it comes.
fn describe_events(op: &mut utoipa::openapi::path::Operation) {
    let Some(RefOr::T(ok)) = op.responses.responses.get_mut("200") else {
        return;
    };
    let Some(content) = ok.content.get_mut("text/event-stream") else {
        return;
    };
    content.schema = Some(
        ObjectBuilder::new()
            .schema_type(Type::String)
            .description(Some(
                "Server-Sent Events as text, one event per blank-line-separated block: \
                 `event: state` (the state changed) or `event: progress`, `id:` the job's \
                 updated_at, `data:` the job (a JobView) as JSON. The stream ends after the event \
                 of a terminal state; read it line by line as it arrives to follow a running job.",
            ))
            .into(),
    );
}
