"""The wetclutch API through the Python client that openapi-python-client generates from the
server's own /openapi.json, used the way a front-end or script developer would: typed models
in, typed models out. mypy --strict (with `disallow_any_expr`, see mypy.ini) checks this file
against the generated package, so an untyped dict, a cast or an `Any` from the client fails
the run before a request is sent.

The server (started by tests/contract/run.sh) requires a bearer token: WETCLUTCH_BASE_URL and
WETCLUTCH_TOKEN name it. Expected values come from closed forms (MODEL.md §4: Couette torque of
a smooth full film; P = T·ω), from the README's documented defaults and limits, from a second
representation of the same result that the server renders independently (CSV against JSON), or
from the stored design a partial one is laid over: the sweep's design is that design with
exactly the given fields changed, so a generated client that sent a default it was not given
(issue 22) fails here.
"""

from __future__ import annotations

import csv
import enum
import io
import math
import os
import time
from collections.abc import Iterator, Mapping
from datetime import datetime, timedelta, timezone

import attrs
import httpx
import pytest

from follow_events import JobEvent, events_text, follow, parse_events
from wetclutch_client import AuthenticatedClient
from wetclutch_client.api.designs import create_design, get_design, list_presets
from wetclutch_client.api.jobs import get_job
from wetclutch_client.api.optimizations import (
    create_optimization,
    get_optimization,
    get_pareto,
    get_pareto_csv,
    save_front_design,
)
from wetclutch_client.api.sweeps import create_sweep, evaluate, get_sweep, get_sweep_csv
from wetclutch_client.models import (
    CandidateOrigin,
    ConstraintsPatch,
    CreateDesignRequest,
    DesignPatch,
    DesignSpec,
    DesignView,
    DynamicsPatch,
    EvaluateRequest,
    EvaluateResponse,
    GeometryPatch,
    GroovesPatch,
    GroovesSpec,
    JobState,
    JobView,
    OptimizationJobRequest,
    ModelPatch,
    ModelSpec,
    OilPatch,
    OptimizationRequestBody,
    OptimizationView,
    ParetoView,
    Preset,
    PresetView,
    Problem,
    Strategy,
    SweepRequest,
    SweepView,
)
from wetclutch_client.types import Unset

BASE_URL = os.environ["WETCLUTCH_BASE_URL"]
TOKEN = os.environ["WETCLUTCH_TOKEN"]
# Generous: the machine is shared with other builds.
JOB_TIMEOUT_S = float(os.environ.get("CONTRACT_JOB_TIMEOUT_S", "900"))
FINAL_STATES = (JobState.SUCCEEDED, JobState.FAILED, JobState.CANCELLED)

COARSE = {"radial_nodes": 61, "strips": 12, "revolutions": 12}

# A smooth plate whose full-film torque has a closed form (MODEL.md §4): no grooves, no wobble,
# the oil's viscosity and density given directly so that μ is known.
MU_PA_S = 0.03
GAP_M = 0.2e-3
R_I_M, R_O_M = 0.070, 0.100
FRICTION_PLATES = 2
SWEEP_SPEEDS_RPM = [100.0, 200.0, 300.0, 400.0]

# The README's default optimisation bounds.
DEFAULT_BOUNDS = {
    "groove_count": (12, 36),
    "groove_depth_mm": (0.2, 0.8),
    "groove_width_mm": (1.5, 4.0),
    "dam_ratio": (0.0, 0.5),
    "offset_deg": (-45.0, 45.0),
}

# A pumping coefficient as a calibration fits it (issue 22: 0.0907 ± 0.0007 for a true 0.09),
# not the documented default 0.06 that a client must not send unasked.
CALIBRATED_PUMP_COEFFICIENT = 0.0907

# The README's columns of curve.csv, in order.
CURVE_COLUMNS = (
    "speed_rpm,torque_total_nm,torque_viscous_nm,torque_film_nm,torque_two_phase_nm,"
    "torque_collision_nm,torque_collision_peak_nm,power_loss_w,rupture_radius_mm,"
    "inlet_pressure_pa,air_fraction_outer,rim_approach_um,stability_margin_per_s,contact,"
    "k_zz_n_m,c_zz_n_s_m,k_aa_nm_rad,c_aa_nm_s_rad,rub_solver"
).split(",")


def coarse_model() -> ModelPatch:
    return ModelPatch(
        radial_nodes=COARSE["radial_nodes"],
        strips=COARSE["strips"],
        revolutions=COARSE["revolutions"],
    )


def couette_torque_nm(speed_rpm: float) -> float:
    """T_v = π μ Δω (r_o⁴ − r_i⁴)/(2h) per gap (MODEL.md §4), two gaps per friction plate."""
    omega = speed_rpm * 2.0 * math.pi / 60.0
    per_gap = math.pi * MU_PA_S * omega * (R_O_M**4 - R_I_M**4) / (2.0 * GAP_M)
    return 2 * FRICTION_PLATES * per_gap


def smooth_design() -> DesignPatch:
    return DesignPatch(
        geometry=GeometryPatch(
            inner_radius_mm=R_I_M * 1e3,
            outer_radius_mm=R_O_M * 1e3,
            clearance_mm=GAP_M * 1e3,
            friction_plates=FRICTION_PLATES,
        ),
        grooves=None,
        oil=OilPatch(viscosity_pa_s=MU_PA_S, density_kg_m3=850.0),
        dynamics=DynamicsPatch(wobble_mrad=0.0),
        model=coarse_model(),
    )


def header(headers: Mapping[str, str], name: str) -> str:
    value = {k.lower(): v for k, v in headers.items()}.get(name.lower())
    assert value is not None, f"response has no {name} header: {dict(headers)}"
    return value


def recent(stamp: datetime) -> bool:
    """A server timestamp is timezone-aware and within a few minutes of now."""
    now = datetime.now(timezone.utc)
    return stamp.tzinfo is not None and abs(now - stamp) < timedelta(minutes=30)


def wait_finished(client: AuthenticatedClient, job_id: str) -> JobView:
    deadline = time.monotonic() + JOB_TIMEOUT_S
    while True:
        job = get_job.sync(id=job_id, client=client)
        assert isinstance(job, JobView), f"GET /v1/jobs/{job_id} answered {job!r}"
        if job.state in FINAL_STATES:
            return job
        if time.monotonic() > deadline:
            pytest.fail(f"job {job_id} still {job.state} after {JOB_TIMEOUT_S} s")
        time.sleep(0.25)


@pytest.fixture(scope="module")
def client() -> Iterator[AuthenticatedClient]:
    with AuthenticatedClient(
        base_url=BASE_URL,
        token=TOKEN,
        raise_on_unexpected_status=True,
        timeout=httpx.Timeout(120.0),
    ) as c:
        yield c


@pytest.fixture(scope="module")
def stored_design(client: AuthenticatedClient) -> DesignView:
    response = create_design.sync_detailed(
        client=client,
        body=CreateDesignRequest(name="contract: smooth full film", design=smooth_design()),
    )
    assert response.status_code == 201, response.content
    assert isinstance(response.parsed, DesignView), response.content
    assert header(response.headers, "location") == f"/v1/designs/{response.parsed.id}"
    return response.parsed


@pytest.fixture(scope="module")
def finished_sweep(client: AuthenticatedClient, stored_design: DesignView) -> JobView:
    response = create_sweep.sync_detailed(
        client=client,
        body=SweepRequest(design_id=stored_design.id, speeds_rpm=SWEEP_SPEEDS_RPM),
    )
    assert response.status_code == 202, response.content
    assert isinstance(response.parsed, JobView), response.content
    job = wait_finished(client, response.parsed.id)
    assert job.state == JobState.SUCCEEDED, job.error
    return job


@pytest.fixture(scope="module")
def finished_optimization(client: AuthenticatedClient) -> JobView:
    # Small budgets on the coarse model that still leave feasible designs on the front (the
    # smallest the API allows, 10/4/1, may find none whose grooves fit). The transient-contact
    # guard is off (null): with it, a run this small keeps only the base design itself on its
    # front, and these tests need optimised designs from the search.
    response = create_optimization.sync_detailed(
        client=client,
        body=OptimizationRequestBody(
            design=DesignPatch(model=coarse_model()),
            constraints=ConstraintsPatch(transient_contact_max_rpm=None),
            strategy=Strategy.JOINT,
            samples=16,
            population=24,
            generations=10,
            seed=1,
        ),
    )
    assert response.status_code == 202, response.content
    assert isinstance(response.parsed, JobView), response.content
    job = wait_finished(client, response.parsed.id)
    assert job.state == JobState.SUCCEEDED, job.error
    return job


@pytest.fixture(scope="module")
def calibrated_design(client: AuthenticatedClient) -> DesignView:
    patch = DesignPatch(
        model=ModelPatch(
            pump_coefficient=CALIBRATED_PUMP_COEFFICIENT,
            radial_nodes=COARSE["radial_nodes"],
            strips=COARSE["strips"],
            revolutions=COARSE["revolutions"],
        )
    )
    body = CreateDesignRequest(name="contract: calibrated", design=patch)
    created = create_design.sync(client=client, body=body)
    assert isinstance(created, DesignView), created
    assert isinstance(created.design.model, ModelSpec)
    assert created.design.model.pump_coefficient == CALIBRATED_PUMP_COEFFICIENT
    return created


@pytest.fixture(scope="module")
def front_design(client: AuthenticatedClient, finished_optimization: JobView) -> DesignView:
    # The first front design whose grooves are not the reference design's 18 × 3 mm (the base
    # design, a candidate of the search, may be on the front too).
    pareto = get_pareto.sync(id=finished_optimization.id, client=client)
    assert isinstance(pareto, ParetoView), pareto
    reference = GroovesSpec()
    k = next(
        (
            k
            for k, d in enumerate(pareto.stages[-1].pareto)
            if (d.variables.groove_count, d.variables.groove_width_mm)
            != (reference.count, reference.width_mm)
        ),
        None,
    )
    assert k is not None, "every front design has the reference grooves"
    saved = save_front_design.sync(id=finished_optimization.id, k=k, client=client)
    assert isinstance(saved, DesignView), saved
    return saved


def stored(client: AuthenticatedClient, design_id: str) -> DesignSpec:
    design = get_design.sync(id=design_id, client=client)
    assert isinstance(design, DesignView), design
    return design.design


def followed_to_the_end(client: AuthenticatedClient, job_id: str) -> list[JobEvent]:
    """Every event of a job's stream, read as it arrives; the last is its final state."""
    events = list(follow(client, job_id))
    assert events, f"no event for job {job_id}"
    assert all(e.job.id == job_id for e in events)
    final = events[-1]
    assert final.name == "state" and final.job.state in FINAL_STATES, final
    # Every event but the last is of a job still running: the stream ends with the final state.
    assert all(e.job.state not in FINAL_STATES for e in events[:-1]), events
    # An event's id is the job's updated_at when it was sent.
    assert datetime.fromisoformat(final.id) == final.job.updated_at, (final.id, final.job)
    return events


def swept_design(client: AuthenticatedClient, design_id: str, patch: DesignPatch) -> DesignSpec:
    """The design a one-point sweep of `patch` over the stored design ran with, its job
    followed through its events to the final state."""
    body = SweepRequest(design_id=design_id, design=patch, speeds_rpm=[300.0])
    response = create_sweep.sync_detailed(client=client, body=body)
    assert response.status_code == 202, response.content
    assert isinstance(response.parsed, JobView), response.content
    final = followed_to_the_end(client, response.parsed.id)[-1].job
    assert final.state == JobState.SUCCEEDED, final.error
    job = get_job.sync(id=final.id, client=client)
    assert isinstance(job, JobView) and job.state == final.state
    sweep = get_sweep.sync(id=final.id, client=client)
    assert isinstance(sweep, SweepView), sweep
    assert sweep.design_id == design_id
    return sweep.design


def test_a_partial_over_a_calibrated_design_keeps_its_coefficient(
    client: AuthenticatedClient, calibrated_design: DesignView
) -> None:
    base = stored(client, calibrated_design.id)
    assert isinstance(base.model, ModelSpec)
    ran = swept_design(client, calibrated_design.id, DesignPatch(model=ModelPatch(radial_nodes=41)))
    # The stored design with exactly the given field changed: the fitted 0.0907 survives.
    assert ran == attrs.evolve(base, model=attrs.evolve(base.model, radial_nodes=41))
    assert isinstance(ran.model, ModelSpec)
    assert ran.model.pump_coefficient == CALIBRATED_PUMP_COEFFICIENT


def test_a_partial_over_a_front_design_keeps_its_grooves(
    client: AuthenticatedClient, front_design: DesignView
) -> None:
    base = stored(client, front_design.id)
    grooves = base.grooves
    assert isinstance(grooves, GroovesSpec), grooves
    reference = GroovesSpec()
    # An optimised design: its grooves are not the reference design's 18 × 3 mm.
    assert (grooves.count, grooves.width_mm) != (reference.count, reference.width_mm), grooves
    depth = 0.4 if grooves.depth_mm != 0.4 else 0.45
    ran = swept_design(client, front_design.id, DesignPatch(grooves=GroovesPatch(depth_mm=depth)))
    assert ran == attrs.evolve(base, grooves=attrs.evolve(grooves, depth_mm=depth))


def test_the_generated_client_returns_the_event_stream_as_text(
    client: AuthenticatedClient, finished_sweep: JobView
) -> None:
    events = list(parse_events(events_text(client, finished_sweep.id).splitlines()))
    # A finished job's stream is its final state, once.
    assert [(e.name, e.job.id, e.job.state) for e in events] == [
        ("state", finished_sweep.id, JobState.SUCCEEDED)
    ]


def test_a_request_with_a_wrong_token_is_a_typed_401_problem() -> None:
    with AuthenticatedClient(
        base_url=BASE_URL, token="not-the-token", raise_on_unexpected_status=True
    ) as stranger:
        response = list_presets.sync_detailed(client=stranger)
    assert response.status_code == 401
    assert isinstance(response.parsed, Problem), response.content
    assert response.parsed.status == 401
    assert header(response.headers, "www-authenticate").startswith("Bearer")


def test_presets_are_typed(client: AuthenticatedClient) -> None:
    presets = list_presets.sync(client=client)
    assert isinstance(presets, list), presets
    by_name: dict[Preset, PresetView] = {}
    for preset in presets:
        assert isinstance(preset, PresetView)
        by_name[preset.name] = preset
    assert set(by_name) == {Preset.SMOOTH, Preset.RADIAL, Preset.SPIRAL70}
    assert by_name[Preset.SMOOTH].design.grooves is None
    radial = by_name[Preset.RADIAL].design
    # MODEL.md §2 and §8: 18 grooves on r_i = 70 mm, r_o = 100 mm.
    assert not isinstance(radial.grooves, Unset) and radial.grooves is not None
    assert radial.grooves.count == 18
    assert not isinstance(radial.geometry, Unset)
    assert (radial.geometry.inner_radius_mm, radial.geometry.outer_radius_mm) == (70.0, 100.0)


def test_a_stored_design_reads_back_typed(
    client: AuthenticatedClient, stored_design: DesignView
) -> None:
    assert isinstance(stored_design.created_at, datetime), "created_at is not a date-time"
    assert recent(stored_design.created_at)
    again = get_design.sync(id=stored_design.id, client=client)
    assert isinstance(again, DesignView)
    assert again.id == stored_design.id
    assert again == stored_design
    geometry = again.design.geometry
    assert not isinstance(geometry, Unset)
    assert geometry.clearance_mm == GAP_M * 1e3
    # Fields left out take the reference design's values (README, MODEL.md §8).
    assert not isinstance(again.design.operation, Unset)
    assert again.design.operation.supply_flow_l_min == 1.5


def test_a_partial_design_takes_the_reference_values(client: AuthenticatedClient) -> None:
    partial = DesignPatch(geometry=GeometryPatch(clearance_mm=0.25), model=coarse_model())
    created = create_design.sync(client=client, body=CreateDesignRequest(design=partial))
    assert isinstance(created, DesignView), created
    geometry = created.design.geometry
    assert not isinstance(geometry, Unset)
    assert (geometry.inner_radius_mm, geometry.outer_radius_mm, geometry.clearance_mm) == (
        70.0,
        100.0,
        0.25,
    )
    assert not isinstance(created.design.grooves, Unset) and created.design.grooves is not None
    assert created.design.grooves.count == 18


def test_a_sweep_is_a_typed_job(client: AuthenticatedClient, finished_sweep: JobView) -> None:
    assert isinstance(finished_sweep.kind, enum.Enum), "kind is not an enum"
    assert finished_sweep.kind.value == "sweep"
    assert isinstance(finished_sweep.created_at, datetime), "created_at is not a date-time"
    assert isinstance(finished_sweep.finished_at, datetime), "finished_at is not a date-time"
    assert finished_sweep.progress.fraction == 1.0


def test_the_curve_is_the_couette_torque_of_a_full_film(
    client: AuthenticatedClient, stored_design: DesignView, finished_sweep: JobView
) -> None:
    sweep = get_sweep.sync(id=finished_sweep.id, client=client)
    assert isinstance(sweep, SweepView), sweep
    assert sweep.design_id == stored_design.id
    assert [p.speed_rpm for p in sweep.points] == SWEEP_SPEEDS_RPM
    for point in sweep.points:
        expected = couette_torque_nm(point.speed_rpm)
        assert math.isclose(point.torque_viscous_nm, expected, rel_tol=0.01), (
            point.speed_rpm,
            point.torque_viscous_nm,
            expected,
        )
        omega = point.speed_rpm * 2.0 * math.pi / 60.0
        assert math.isclose(point.power_loss_w, point.torque_total_nm * omega, rel_tol=1e-9)
        assert isinstance(point.rub_solver, enum.Enum)


def test_the_csv_curve_has_the_json_points(
    client: AuthenticatedClient, finished_sweep: JobView
) -> None:
    sweep = get_sweep.sync(id=finished_sweep.id, client=client)
    text = get_sweep_csv.sync(id=finished_sweep.id, client=client)
    assert isinstance(sweep, SweepView) and isinstance(text, str)
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == CURVE_COLUMNS
    assert len(rows) == 1 + len(sweep.points)
    for row, point in zip(rows[1:], sweep.points):
        assert float(row[0]) == point.speed_rpm
        assert float(row[1]) == point.torque_total_nm
        assert float(row[7]) == point.power_loss_w


def test_a_repeated_idempotency_key_replays_the_job(client: AuthenticatedClient) -> None:
    body = SweepRequest(design=DesignPatch(grooves=None, model=coarse_model()), speeds_rpm=[300.0])
    first = create_sweep.sync_detailed(client=client, body=body, idempotency_key="py-contract-1")
    second = create_sweep.sync_detailed(client=client, body=body, idempotency_key="py-contract-1")
    assert first.status_code == second.status_code == 202, (first.content, second.content)
    assert isinstance(first.parsed, JobView) and isinstance(second.parsed, JobView)
    assert first.parsed.id == second.parsed.id
    assert header(second.headers, "idempotent-replayed") == "true"
    assert header(second.headers, "location") == f"/v1/jobs/{first.parsed.id}"


def test_a_preset_with_a_partial_design_is_the_preset_with_those_fields(
    client: AuthenticatedClient,
) -> None:
    body = EvaluateRequest(preset=Preset.RADIAL, design=DesignPatch(model=coarse_model()),
                           speed_rpm=1000.0)
    result = evaluate.sync(client=client, body=body)
    assert isinstance(result, EvaluateResponse), result
    radial_coarse = DesignPatch(model=coarse_model())
    reference = evaluate.sync(
        client=client, body=EvaluateRequest(design=radial_coarse, speed_rpm=1000.0)
    )
    assert isinstance(reference, EvaluateResponse), reference
    # The reference design is `radial` (MODEL.md §8): the same design, the same numbers.
    assert result.point.torque_total_nm == reference.point.torque_total_nm


def test_an_invalid_design_is_a_problem_with_a_human_detail(client: AuthenticatedClient) -> None:
    bad = DesignPatch(geometry=GeometryPatch(outer_radius_mm=60.0, clearance_mm=0.0))
    response = create_design.sync_detailed(client=client, body=CreateDesignRequest(design=bad))
    assert response.status_code == 422
    problem = response.parsed
    assert isinstance(problem, Problem), response.content
    assert not isinstance(problem.errors, Unset)
    fields = sorted(e.field for e in problem.errors)
    assert fields == ["design.geometry.clearance_mm", "design.geometry.outer_radius_mm"]
    assert isinstance(problem.detail, str)
    first = problem.errors[0]
    # The first message, and how many more.
    assert first.field in problem.detail and first.message in problem.detail, problem.detail
    assert "1 more" in problem.detail, problem.detail


def test_an_optimisation_front_reads_through_typed_models(
    client: AuthenticatedClient, finished_optimization: JobView
) -> None:
    summary = get_optimization.sync(id=finished_optimization.id, client=client)
    assert isinstance(summary, OptimizationView), summary
    # The summary serves back the request it ran, typed: the settings as sent, the guard off
    # (null, not unset), and the coarse model of the base design.
    ran = summary.request
    assert isinstance(ran, OptimizationJobRequest), ran
    assert (ran.settings.samples, ran.settings.population, ran.settings.generations) == (16, 24, 10)
    assert ran.settings.seed == 1 and ran.settings.strategy == Strategy.JOINT
    assert ran.settings.constraints.transient_contact_max_rpm is None
    model = ran.design.model
    assert isinstance(model, ModelSpec), model
    assert (model.radial_nodes, model.strips, model.revolutions) == (
        COARSE["radial_nodes"],
        COARSE["strips"],
        COARSE["revolutions"],
    )
    pareto = get_pareto.sync(id=finished_optimization.id, client=client)
    assert isinstance(pareto, ParetoView), pareto
    stage = pareto.stages[-1]
    front = stage.pareto
    summary_stage = summary.stages[-1]
    assert stage.stage == summary_stage.name
    assert len(front) == summary_stage.front_size
    assert front, "the final stage's front is empty"
    infinite = 0
    for design in front:
        v = design.variables
        assert isinstance(v.groove_count, int), "groove_count is not an integer"
        lo, hi = DEFAULT_BOUNDS["groove_count"]
        assert lo <= v.groove_count <= hi
        for name, value in (
            ("groove_depth_mm", v.groove_depth_mm),
            ("groove_width_mm", v.groove_width_mm),
            ("dam_ratio", v.dam_ratio),
            ("offset_deg", v.offset1_deg),
            ("offset_deg", v.offset2_deg),
            ("offset_deg", v.offset3_deg),
            ("offset_deg", v.offset4_deg),
        ):
            low, high = DEFAULT_BOUNDS[name]
            assert low <= value <= high, (name, value)
        if design.crowding is None:
            infinite += 1
        else:
            assert math.isfinite(design.crowding) and design.crowding < 1e12
    # NSGA-II gives the ends of its front an infinite crowding distance: null in JSON (samples
    # verified beside the search's front have 0).
    searched = [d for d in front if d.origin == CandidateOrigin.SEARCH]
    assert infinite >= min(2, len(searched)), [(d.origin, d.crowding) for d in front]


def test_the_front_constraints_are_in_the_units_of_their_limits(
    client: AuthenticatedClient, finished_optimization: JobView
) -> None:
    pareto = get_pareto.sync(id=finished_optimization.id, client=client)
    text = get_pareto_csv.sync(id=finished_optimization.id, client=client)
    assert isinstance(pareto, ParetoView) and isinstance(text, str)
    stage = pareto.stages[-1]
    header_row, *rows = list(csv.reader(io.StringIO(text)))
    column = {name: i for i, name in enumerate(header_row)}
    front_rows = [
        r for r in rows if r[column["stage"]] == stage.stage and r[column["status"]] == "front"
    ]
    assert len(front_rows) == len(stage.pareto)
    for row, design in zip(front_rows, stage.pareto):
        assert design.metrics is not None, "a front design without true-model metrics"
        angle = next(c for c in design.metrics.constraints if c.name.startswith("groove_angle"))
        # The request's limit (README default groove_angle_max_deg = 80) in its own unit, and
        # the value in the same unit as the CSV's groove_angle_deg column.
        assert angle.limit == 80.0, angle.limit
        assert angle.value is not None, "a geometric constraint without a value"
        assert math.isclose(angle.value, float(row[column["groove_angle_deg"]]), rel_tol=1e-12)
        assert angle.value < 90.0


def test_saving_a_front_design_twice_returns_the_same_design(
    client: AuthenticatedClient, finished_optimization: JobView
) -> None:
    first = save_front_design.sync_detailed(id=finished_optimization.id, k=0, client=client)
    second = save_front_design.sync_detailed(id=finished_optimization.id, k=0, client=client)
    assert isinstance(first.parsed, DesignView), first.content
    assert isinstance(second.parsed, DesignView), second.content
    assert first.parsed.id == second.parsed.id
    assert header(second.headers, "location") == f"/v1/designs/{first.parsed.id}"
