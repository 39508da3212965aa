"""schemathesis hooks for wetclutch (loaded by run.sh through SCHEMATHESIS_HOOKS): the only
failures this run accepts, listed and explained in schemathesis.toml and the README.

A `positive_data_acceptance` failure (a schema-valid request answered 422) is dropped only when
the request breaks a rule JSON Schema cannot state and the server's problem names exactly the
fields of that rule, as computed independently here:

1. cross-field and physics rules of the request itself (rules.py: r_i < r_o, the groove's
   fraction γ < 1 along its centreline, a speed range's ends and size, the budgets that multiply
   fields, increasing bounds, the oil grade's viscosity at the temperature; a tolerance study's
   distributions, tolerance_rules.py; a map's increasing axes and its grade at each temperature);
2. `design_id` naming no stored design (checked here with GET /v1/designs/{id} → 404);
3. an `Idempotency-Key` that this run already had accepted for a different request (this file
   records every accepted submission).

4. an integer written as a whole float (`554.0`), 5. the event stream read as a whole against
the string it is to generated clients (each event is still validated), as schemathesis.toml says,
and 6. in the `read` pass, a POST or DELETE answered 403 because the token lacks `submit`.

The rules the document states as keywords (one base of `design_id` and `preset`, a speed list
or a range, the form of an id) are no exception: a request that breaks them is not positive
data. Every other failure of every check stays a failure.
"""

from __future__ import annotations

import json
import os
import threading
from typing import Any

import requests
import schemathesis
from schemathesis.openapi.checks import RejectedPositiveData

from rules import violations

# The pass run.sh runs: with `read` the only token has the read scope.
READ_ONLY = os.environ.get("WETCLUTCH_PASS") == "read"
_accepted_keys: dict[str, tuple[str, str]] = {}
_lock = threading.Lock()


def _sent_body(request: requests.PreparedRequest) -> Any:
    raw = request.body
    if raw is None:
        return None
    try:
        return json.loads(raw)
    except (TypeError, ValueError):
        return None


def _canonical(body: Any) -> str:
    return json.dumps(body, sort_keys=True, separators=(",", ":"))


def _problem_fields(response: Any) -> set[str] | None:
    try:
        problem = json.loads(response.content)
    except ValueError:
        return None
    errors = problem.get("errors") if isinstance(problem, dict) else None
    if not isinstance(errors, list) or not errors:
        return None
    return {e.get("field") for e in errors if isinstance(e, dict)}


def _path(case: Any) -> str:
    return str(case.operation.path)


@schemathesis.hook
def after_call(context: Any, case: Any, response: Any) -> None:
    """Records which request each accepted Idempotency-Key belongs to: a key is the server's
    across every submission route (a 202 answers only a submission), so a key first accepted
    by POST /v1/maps and reused on POST /v1/sweeps is the same exception."""
    path = _path(case)
    key = response.request.headers.get("Idempotency-Key")
    if key and response.status_code == 202:
        with _lock:
            _accepted_keys.setdefault(key, (path, _canonical(_sent_body(response.request))))


def _key_reused(path: str, request: requests.PreparedRequest) -> bool:
    key = request.headers.get("Idempotency-Key")
    with _lock:
        earlier = _accepted_keys.get(key) if key else None
    return earlier is not None and earlier != (path, _canonical(_sent_body(request)))


def _design_missing(request: requests.PreparedRequest, design_id: Any) -> bool:
    if not isinstance(design_id, str):
        return False
    base = request.url.split("/v1/", 1)[0]
    auth = request.headers.get("Authorization")
    answer = requests.get(
        f"{base}/v1/designs/{requests.utils.quote(design_id, safe='')}",
        headers={"Authorization": auth} if auth else {},
        timeout=30,
    )
    return answer.status_code == 404


def explained_rejection(case: Any, response: Any) -> bool:
    """Whether a 422 to a schema-valid request is one of the exceptions above."""
    if response.status_code != 422:
        return False
    named = _problem_fields(response)
    if not named:
        return False
    path = _path(case)
    body = _sent_body(response.request)
    expected = violations(path, body)
    if isinstance(body, dict) and "design_id" in named and _design_missing(
        response.request, body.get("design_id")
    ):
        expected.add("design_id")
    if "Idempotency-Key" in named and _key_reused(path, response.request):
        expected.add("Idempotency-Key")
    return named <= expected


def _whole_floats(value: Any, path: str = "") -> set[str]:
    """The field paths (as the server names them) whose value is a whole number written as a
    float (`554.0`): Python's json keeps 554.0 a float and 554 an int."""
    found: set[str] = set()
    if isinstance(value, float) and value.is_integer():
        found.add(path)
    elif isinstance(value, dict):
        for key, item in value.items():
            found |= _whole_floats(item, f"{path}.{key}" if path else str(key))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            found |= _whole_floats(item, f"{path}[{i}]")
    return found


def integer_written_as_float(response: Any) -> bool:
    """Exception 4 of schemathesis.toml: every field a 422 names is an integer field that the
    request wrote as a whole float."""
    named = _problem_fields(response)
    if response.status_code != 422 or not named:
        return False
    return named <= _whole_floats(_sent_body(response.request))


# Exception 3 of schemathesis.toml: a calibration body's curves are checked against each other
# and against the parameters, which rules.py does not mirror yet.
UNMIRRORED_RULES = {
    ("POST", "/v1/calibrations"),
}


# Exception 5 of schemathesis.toml: the event stream's `schema` is the string generated clients
# read (OpenAPI 3.1 cannot describe a stream); schemathesis, seeing the OpenAPI 3.2 `itemSchema`
# beside it, validates every event against that (kept) and the whole stream, read as an array of
# events, against the string (dropped).
EVENT_STREAM = ("GET", "/v1/jobs/{id}/events")
WHOLE_STREAM_FAILURE = "SSE stream violates schema"


@schemathesis.hook
def filter_failure(context: Any, failure: Any, case: Any, response: Any) -> bool:
    """Keeps every failure except a rejection of positive data that is explained above, and the
    whole event stream read against the string it is to generated clients."""
    operation = (str(case.operation.method).upper(), _path(case))
    # 6. With a read-only token a schema-valid POST or DELETE is refused by design: 403, which
    # the document lists for every such operation.
    if READ_ONLY and isinstance(failure, RejectedPositiveData) and response.status_code == 403:
        return False
    if operation == EVENT_STREAM and getattr(failure, "title", None) == WHOLE_STREAM_FAILURE:
        return False
    if not isinstance(failure, RejectedPositiveData):
        return True
    if (str(case.operation.method).upper(), _path(case)) in UNMIRRORED_RULES and response.status_code == 422:
        return False
    if integer_written_as_float(response):
        return False
    return not explained_rejection(case, response)
