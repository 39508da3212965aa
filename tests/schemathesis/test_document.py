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

from tolerance_rules import INPUT_RANGES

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


def study(inputs: object) -> bool:
    return valid("ToleranceStudyRequestBody", {"inputs": inputs})


def test_tolerance_inputs_are_the_nine_paths_each_a_tagged_distribution() -> None:
    # src/schema/tolerances.rs: unknown keys, an empty set and both clearance inputs are refused
    # (422 naming `inputs…`), and DistributionSpec denies unknown fields.
    normal = {"distribution": "normal", "sd": 1.0}
    assert study({"oil.temperature_c": normal})
    assert study({"oil.temperature_c": {"distribution": "normal", "mean": None, "sd": 1.0}})
    assert not study({})
    assert not valid("ToleranceStudyRequestBody", {"to_rpm": None})
    assert not study({"oil.colour": normal})
    assert not study({"geometry.clearance_mm": normal, "geometry.clearances_mm": normal})
    assert study({"geometry.clearances_mm": normal})
    assert not study({"oil.temperature_c": {"distribution": "normal", "sd": 1.0, "low": 0}})
    assert not study({"oil.temperature_c": {"distribution": "beta", "a": 1.0}})
    assert not study({"oil.temperature_c": {"distribution": "uniform", "low": 30.0}})
    assert study({"oil.temperature_c": {"distribution": "triangular", "low": 30, "mode": 40, "high": 50}})
    # The robust optimisation's `tolerances` are the same object, or null.
    assert valid("OptimizationRequestBody", {"tolerances": {"oil.temperature_c": normal}})
    assert valid("OptimizationRequestBody", {"tolerances": None})
    assert not valid("OptimizationRequestBody", {"tolerances": {}})


def test_each_parameter_lies_in_its_fields_range_as_tolerance_rules_says() -> None:
    for path, (low, high) in INPUT_RANGES.items():
        assert study({path: {"distribution": "uniform", "low": low, "high": high}}), path
        assert not study({path: {"distribution": "uniform", "low": low - 1.0, "high": high}}), path
        assert not study({path: {"distribution": "triangular", "low": low, "mode": high,
                                 "high": high * 2.0}}), path
        assert not study({path: {"distribution": "normal", "mean": high * 2.0, "sd": 1.0}}), path
        assert not study({path: {"distribution": "normal", "sd": -1.0}}), path
        # A lognormal's median is positive, whatever the range's low end.
        assert not study({path: {"distribution": "lognormal", "median": 0.0, "sigma_log": 0.1}})
        assert study({path: {"distribution": "lognormal", "median": high, "sigma_log": 0.0}})
        assert not study({path: {"distribution": "lognormal", "sigma_log": -0.1}}), path


def test_sample_counts_are_bounded() -> None:
    inputs = {"oil.temperature_c": {"distribution": "normal", "sd": 1.0}}
    body = "ToleranceStudyRequestBody"
    assert valid(body, {"inputs": inputs, "samples": 4096})
    assert not valid(body, {"inputs": inputs, "samples": 8192})
    assert not valid(body, {"inputs": inputs, "samples": 1})


def test_tolerance_rules_ranges_are_the_documents() -> None:
    inputs = DOCUMENT["components"]["schemas"]["ToleranceInputs"]["properties"]
    stated = {}
    for path, schema in inputs.items():
        uniform = next(b for b in schema["oneOf"] if b["properties"]["distribution"]["enum"] == ["uniform"])
        low = uniform["properties"]["low"]
        stated[path] = (float(low["minimum"]), float(low["maximum"]))
    assert stated == INPUT_RANGES
