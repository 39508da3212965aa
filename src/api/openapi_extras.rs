//! Parts of the OpenAPI document the handler annotations cannot express: the shape of one
//! Server-Sent Event, and the links from a submission to the operations on its job (which
//! drive stateful testing, e.g. schemathesis, and generated clients).

use utoipa::openapi::link::LinkBuilder;
use utoipa::openapi::{ObjectBuilder, RefOr, Type};

use super::auth::operations_mut;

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

pub fn document_extras(doc: &mut utoipa::openapi::OpenApi) {
    for (path, method, op) in operations_mut(doc) {
        let specific: &[(&str, &str)] = match (method, path) {
            ("post", "/v1/sweeps") => &SWEEP_LINKS,
            ("post", "/v1/optimizations") => &OPTIMIZATION_LINKS,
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

/// The 200 of the event stream describes one event (`event`, `id`, `data`), which is how
/// OpenAPI tools validate `text/event-stream`.
fn describe_events(op: &mut utoipa::openapi::path::Operation) {
    let Some(RefOr::T(ok)) = op.responses.responses.get_mut("200") else {
        return;
    };
    let Some(content) = ok.content.get_mut("text/event-stream") else {
        return;
    };
    let text = |d: &str| {
        ObjectBuilder::new()
            .schema_type(Type::String)
            .description(Some(d))
            .build()
    };
    content.schema = Some(
        ObjectBuilder::new()
            .description(Some("One Server-Sent Event of the stream"))
            .property("event", text("`state` (the state changed) or `progress`"))
            .property("id", text("The job's updated_at when the event was sent"))
            .property("data", text("The job (a JobView) as JSON text"))
            .required("data")
            .into(),
    );
}

/// utoipa 5 serialises a Link's `operation_id` in snake case, which OpenAPI tools reject; this
/// renames it to the specification's `operationId`. On the text, so the document keeps its field
/// order: the key `operation_id` occurs nowhere else (operations use `operationId`).
pub fn fix_link_keys(doc: &str) -> String {
    doc.replace("\"operation_id\":", "\"operationId\":")
}
