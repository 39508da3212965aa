"""Following a job's Server-Sent Events with the generated client, as the README shows.

The document describes `GET /v1/jobs/{id}/events` as `text/event-stream` text, so the generated
`job_events` returns the stream unparsed (a `str`, once the stream has ended). To see events as
they come, stream the same request through the client's own httpx client, which carries the base
URL and the token, and read it line by line: each event is `event:`, `id:` and `data:` lines,
ended by a blank line; `data` is the job as JSON, read into the generated `JobView`.

This module is the one place of the contract driver that meets an `Any`: it turns JSON text into
a model (`JobView.from_dict` of `json.loads`), and the generator types the body of the stream's
204 (which has none) as `Any`; mypy.ini allows them here, and each is narrowed before it leaves.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

from wetclutch_client import AuthenticatedClient, Client
from wetclutch_client.api.jobs import job_events
from wetclutch_client.models import JobView


@dataclass(frozen=True)
class JobEvent:
    """One event of the stream: its name (`state` or `progress`), its id (the job's
    updated_at) and the job it carries."""

    name: str
    id: str
    job: JobView


def parse_events(lines: Iterable[str]) -> Iterator[JobEvent]:
    """The events of an event stream's lines (comments and keep-alives skipped)."""
    name, event_id = "message", ""
    data: list[str] = []
    for line in lines:
        if line == "":
            if data:
                payload = json.loads("\n".join(data))
                if not isinstance(payload, dict):
                    raise ValueError(f"event data is not a JSON object: {payload!r}")
                yield JobEvent(name, event_id, JobView.from_dict(payload))
            name, event_id, data = "message", "", []
            continue
        field, _, value = line.partition(":")
        value = value[1:] if value.startswith(" ") else value
        if field == "event":
            name = value
        elif field == "id":
            event_id = value
        elif field == "data":
            data.append(value)


def follow(client: AuthenticatedClient | Client, job_id: str) -> Iterator[JobEvent]:
    """The events of a job as they arrive, until the stream ends (after the final state)."""
    with client.get_httpx_client().stream("GET", f"/v1/jobs/{job_id}/events") as response:
        response.raise_for_status()
        yield from parse_events(response.iter_lines())


def events_text(client: AuthenticatedClient, job_id: str) -> str:
    """The generated `job_events`: the whole stream as text, once it has ended."""
    text = job_events.sync(id=job_id, client=client)
    if not isinstance(text, str):
        raise AssertionError(f"GET /v1/jobs/{job_id}/events answered {text!r}")
    return text
