"""The rules between request fields that the OpenAPI document states as JSON Schema keywords,
held to what the server does (src/schema: `DesignSource::from_fields`, `SpeedSpec::from_parts`;
ids are what `uuid::Uuid` writes): a body that breaks one is not schema-valid, so schemathesis
never sends it as positive data and rules.py need not list it as an exception. A field given as
`null` is, for the server, a field left out, and stays valid here.

The document is the binary's own (`wetclutch openapi`, written by run.sh to $WETCLUTCH_OPENAPI),
else the committed openapi/openapi.json.
"""

from __future__ import annotations

import json
import os
import uuid
from pathlib import Path
from typing import Any

import jsonschema_rs
import pytest

COMMITTED = Path(__file__).resolve().parents[2] / "openapi" / "openapi.json"
DOCUMENT: dict[str, Any] = json.loads(
    Path(os.environ.get("WETCLUTCH_OPENAPI", COMMITTED)).read_text(encoding="utf-8")
)
STORED_ID = str(uuid.uuid4())


def valid(schema: str, body: object) -> bool:
    root = {"$ref": f"#/components/schemas/{schema}", "components": DOCUMENT["components"]}
    return bool(jsonschema_rs.Draft202012Validator(root).is_valid(body))


@pytest.mark.parametrize(
    "schema", ["EvaluateRequest", "SweepRequest", "OptimizationRequestBody", "ExperimentBody"]
)
def test_a_stored_design_and_a_preset_are_not_both_a_base(schema: str) -> None:
    extra = {"speed_rpm": 1000.0} if schema == "EvaluateRequest" else {}
    assert valid(schema, {"design_id": STORED_ID, **extra})
    assert valid(schema, {"preset": "radial", **extra})
    assert valid(schema, {"design_id": STORED_ID, "preset": None, **extra})
    assert not valid(schema, {"design_id": STORED_ID, "preset": "radial", **extra})


@pytest.mark.parametrize("design_id", ["", "x", STORED_ID.upper(), STORED_ID + "0"])
def test_an_id_the_store_cannot_have_made_is_not_admitted(design_id: str) -> None:
    assert not valid("EvaluateRequest", {"design_id": design_id, "speed_rpm": 1000.0})
    assert not valid("SweepRequest", {"design_id": design_id})


def test_a_speed_list_excludes_the_range_fields() -> None:
    assert valid("SweepRequest", {"speeds_rpm": [100.0, 200.0]})
    assert valid("SweepRequest", {"from_rpm": 100.0, "to_rpm": 900.0, "step_rpm": 100.0})
    assert valid("SweepRequest", {"speeds_rpm": [100.0], "to_rpm": None})
    assert valid("SweepRequest", {"speeds_rpm": None, "to_rpm": 500.0})
    for field in ("from_rpm", "to_rpm", "step_rpm"):
        assert not valid("SweepRequest", {"speeds_rpm": [100.0], field: 50.0}), field


def test_every_problem_has_a_detail() -> None:
    problem = DOCUMENT["components"]["schemas"]["Problem"]
    assert "detail" in problem["required"]
    assert problem["properties"]["detail"]["type"] == "string"
    assert not valid("Problem", {"type": "urn:x", "title": "Not found", "status": 404})


def test_the_event_stream_is_text_of_events_carrying_jobs() -> None:
    ok = DOCUMENT["paths"]["/v1/jobs/{id}/events"]["get"]["responses"]["200"]
    stream = ok["content"]["text/event-stream"]
    assert stream["schema"]["type"] == "string"
    event = stream["itemSchema"]
    assert event["properties"]["event"]["enum"] == ["state", "progress"]
    data = event["properties"]["data"]
    assert (data["contentMediaType"], data["contentSchema"]) == (
        "application/json",
        {"$ref": "#/components/schemas/JobView"},
    )
