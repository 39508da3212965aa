// The wetclutch API through openapi-fetch over the types openapi-typescript generated from the
// server's /openapi.json, the way a front end uses it: create a design, sweep it, read the
// curve, run a small optimisation and read a stage's front. `tsc --strict` has already checked
// this file against the generated types (no casts, no `any`); here it runs against the server.
//
// Expected values: the Couette torque of a smooth full film and P = T·ω (closed forms), the
// README's documented defaults and bounds, the CSV rendering of the same sweep, and the stored
// design a partial one is laid over (the sweep's design is that design with exactly the given
// fields changed). Every sweep here is followed through its event stream to its final state.
import assert from "node:assert/strict";
import { describe, it } from "node:test";

import {
  api,
  coarseModel,
  couetteTorqueNm,
  FRICTION_PLATES,
  GAP_MM,
  isFinal,
  MU_PA_S,
  R_I_MM,
  R_O_MM,
  relativelyClose,
  waitFinished,
  type DesignPatch,
  type JobView,
  type Schemas,
} from "./contract.ts";

/** A pumping coefficient as a calibration fits it (issue 22), not the default 0.06. */
const CALIBRATED_PUMP_COEFFICIENT = 0.0907;
import { followEvents, parseEvents, type JobEvent } from "./events.ts";
import { readmePartialDesign } from "./partial-design.ts";

const SPEEDS_RPM = [100, 200, 300, 400];

const smoothPlate: DesignPatch = {
  geometry: {
    inner_radius_mm: R_I_MM,
    outer_radius_mm: R_O_MM,
    clearance_mm: GAP_MM,
    friction_plates: FRICTION_PLATES,
  },
  grooves: null,
  oil: { viscosity_pa_s: MU_PA_S, density_kg_m3: 850 },
  dynamics: { wobble_mrad: 0 },
  model: coarseModel,
};

type Bounds = readonly [number, number];

/** The README's default optimisation bounds. */
const DEFAULT_BOUNDS: Record<"count" | "depth" | "width" | "dam" | "offset", Bounds> = {
  count: [12, 36],
  depth: [0.2, 0.8],
  width: [1.5, 4.0],
  dam: [0, 0.5],
  offset: [-45, 45],
};

function within(value: number, [low, high]: Bounds): boolean {
  return low <= value && value <= high;
}

async function submitSweep(body: {
  design_id: string;
  speeds_rpm: number[];
}): Promise<JobView> {
  const { data, error, response } = await api.POST("/v1/sweeps", { body });
  assert.equal(response.status, 202, JSON.stringify(error));
  assert.ok(data);
  return data;
}

/** Every event of a job's stream as it arrives; the last is its final state, and only it. */
async function followedToTheEnd(id: string): Promise<JobEvent[]> {
  const events: JobEvent[] = [];
  for await (const event of followEvents(id)) {
    events.push(event);
  }
  const final = events.at(-1);
  assert.ok(final, `no event for job ${id}`);
  assert.equal(final.name, "state");
  assert.ok(isFinal(final.job.state), final.job.state);
  assert.ok(events.every((e) => e.job.id === id));
  assert.ok(events.slice(0, -1).every((e) => !isFinal(e.job.state)), JSON.stringify(events));
  // An event's id is the job's updated_at when it was sent.
  assert.equal(final.id, final.job.updated_at);
  return events;
}

// The two helpers below leave their return type to the compiler: openapi-fetch's `data` types an
// initial profile's nodes as `number[][]`, where `components` has `[number, number][]`.

/** A stored design, read back. */
async function storedDesign(id: string) {
  const { data, error } = await api.GET("/v1/designs/{id}", { params: { path: { id } } });
  assert.ok(data, JSON.stringify(error));
  return data.design;
}

/** The design a one-point sweep of `design` laid over the stored `designId` ran with. */
async function sweptDesign(designId: string, design: DesignPatch) {
  const { data, error } = await api.POST("/v1/sweeps", {
    body: { design_id: designId, design, speeds_rpm: [300] },
  });
  assert.ok(data, JSON.stringify(error));
  const final = (await followedToTheEnd(data.id)).at(-1);
  assert.equal(final?.job.state, "succeeded", JSON.stringify(final?.job.error));
  const sweep = await api.GET("/v1/sweeps/{id}", { params: { path: { id: data.id } } });
  assert.ok(sweep.data, JSON.stringify(sweep.error));
  assert.equal(sweep.data.design_id, designId);
  return sweep.data.design;
}

describe("a design, its sweep and its curve", () => {
  let designId = "";
  let sweep: JobView | undefined;

  it("lists the presets with their designs", async () => {
    const { data, error } = await api.GET("/v1/presets");
    assert.ok(data, JSON.stringify(error));
    const names = data.map((p) => p.name).sort();
    assert.deepEqual(names, ["radial", "smooth", "spiral70"]);
    const radial = data.find((p) => p.name === "radial");
    assert.ok(radial);
    // MODEL.md §2: 18 grooves.
    assert.equal(radial.design.grooves?.count, 18);
  });

  it("stores the README's partial design with the reference values filled in", async () => {
    const { data, error, response } = await api.POST("/v1/designs", {
      body: { name: "contract: partial", design: { ...readmePartialDesign, model: coarseModel } },
    });
    assert.equal(response.status, 201, JSON.stringify(error));
    assert.ok(data);
    assert.equal(response.headers.get("location"), `/v1/designs/${data.id}`);
    assert.equal(data.design.geometry?.clearance_mm, 0.25);
    assert.equal(data.design.grooves?.count, 24);
    // MODEL.md §8: the reference design's radii and groove depth.
    assert.equal(data.design.geometry?.inner_radius_mm, 70);
    assert.equal(data.design.geometry?.outer_radius_mm, 100);
    assert.equal(data.design.grooves?.depth_mm, 0.5);
    assert.ok(!Number.isNaN(Date.parse(data.created_at)), data.created_at);
  });

  it("stores a smooth plate and sweeps it", async () => {
    const { data, error } = await api.POST("/v1/designs", { body: { design: smoothPlate } });
    assert.ok(data, JSON.stringify(error));
    designId = data.id;
    const job = await submitSweep({ design_id: designId, speeds_rpm: SPEEDS_RPM });
    assert.equal(job.kind, "sweep");
    sweep = await waitFinished(job.id);
    assert.equal(sweep.state, "succeeded", JSON.stringify(sweep.error));
  });

  it("reads a curve equal to the Couette torque of a full film", async () => {
    assert.ok(sweep, "the sweep did not run");
    const { data, error } = await api.GET("/v1/sweeps/{id}", {
      params: { path: { id: sweep.id } },
    });
    assert.ok(data, JSON.stringify(error));
    assert.equal(data.design_id, designId);
    assert.deepEqual(
      data.points.map((p) => p.speed_rpm),
      SPEEDS_RPM,
    );
    for (const p of data.points) {
      const expected = couetteTorqueNm(p.speed_rpm);
      assert.ok(
        relativelyClose(p.torque_viscous_nm, expected, 0.01),
        `${p.speed_rpm} rpm: ${p.torque_viscous_nm} N·m, Couette ${expected}`,
      );
      const omega = (p.speed_rpm * 2 * Math.PI) / 60;
      assert.ok(relativelyClose(p.power_loss_w, p.torque_total_nm * omega, 1e-9));
    }
  });

  it("reads the same curve as CSV", async () => {
    assert.ok(sweep, "the sweep did not run");
    const path = { params: { path: { id: sweep.id } } };
    const json = await api.GET("/v1/sweeps/{id}", path);
    const csv = await api.GET("/v1/sweeps/{id}/curve.csv", { ...path, parseAs: "text" });
    assert.ok(json.data && csv.data, JSON.stringify([json.error, csv.error]));
    const [head, ...rows] = csv.data.trim().split("\n");
    assert.ok(head);
    assert.deepEqual(head.split(",").slice(0, 2), ["speed_rpm", "torque_total_nm"]);
    assert.equal(rows.length, json.data.points.length);
    rows.forEach((row, i) => {
      const point = json.data?.points[i];
      assert.ok(point);
      const cells = row.split(",");
      assert.equal(Number(cells[0]), point.speed_rpm);
      assert.equal(Number(cells[1]), point.torque_total_nm);
    });
  });

  it("replays a submission with the same Idempotency-Key", async () => {
    const body: Schemas["SweepRequest"] = {
      design: { grooves: null, model: coarseModel },
      speeds_rpm: [300],
    };
    const params = { header: { "Idempotency-Key": "ts-contract-1" } };
    const first = await api.POST("/v1/sweeps", { body, params });
    const second = await api.POST("/v1/sweeps", { body, params });
    assert.ok(first.data && second.data, JSON.stringify([first.error, second.error]));
    assert.equal(second.data.id, first.data.id);
    assert.equal(second.response.headers.get("idempotent-replayed"), "true");
    assert.equal(second.response.headers.get("location"), `/v1/jobs/${first.data.id}`);
  });
});

describe("a partial design over a stored calibrated design", () => {
  it("keeps the stored coefficient and changes only the given field", async () => {
    const { data, error } = await api.POST("/v1/designs", {
      body: {
        name: "contract: calibrated",
        design: { model: { ...coarseModel, pump_coefficient: CALIBRATED_PUMP_COEFFICIENT } },
      },
    });
    assert.ok(data, JSON.stringify(error));
    const base = await storedDesign(data.id);
    assert.equal(base.model?.pump_coefficient, CALIBRATED_PUMP_COEFFICIENT);
    const ran = await sweptDesign(data.id, { model: { radial_nodes: 41 } });
    const expected = structuredClone(base);
    assert.ok(expected.model);
    expected.model.radial_nodes = 41;
    assert.deepEqual(ran, expected);
  });

  it("returns the event stream of a finished job as text", async () => {
    const { data, error } = await api.POST("/v1/sweeps", {
      body: { design: { grooves: null, model: coarseModel }, speeds_rpm: [350] },
    });
    assert.ok(data, JSON.stringify(error));
    const job = await waitFinished(data.id);
    const text = await api.GET("/v1/jobs/{id}/events", {
      params: { path: { id: job.id } },
      parseAs: "text",
    });
    assert.ok(typeof text.data === "string", JSON.stringify(text.error));
    const events = [...parseEvents(text.data.split("\n"))];
    // A finished job's stream is its final state, once.
    assert.deepEqual(
      events.map((e) => [e.name, e.job.id, e.job.state]),
      [["state", job.id, job.state]],
    );
  });
});

describe("a preset with a partial design", () => {
  it("is the preset with the given fields laid over it", async () => {
    const overlay = await api.POST("/v1/evaluate", {
      body: { preset: "radial", design: { model: coarseModel }, speed_rpm: 1000 },
    });
    // The reference design is `radial` (MODEL.md §8): the same design, the same numbers.
    const reference = await api.POST("/v1/evaluate", {
      body: { design: { model: coarseModel }, speed_rpm: 1000 },
    });
    assert.ok(overlay.data && reference.data, JSON.stringify([overlay.error, reference.error]));
    assert.equal(overlay.data.point.torque_total_nm, reference.data.point.torque_total_nm);
  });
});

describe("a small optimisation and its front", () => {
  let optimisation: JobView | undefined;

  it("runs with small budgets on the coarse model", async () => {
    const { data, error, response } = await api.POST("/v1/optimizations", {
      body: {
        design: { model: coarseModel },
        // The transient-contact guard off: with it, a run this small keeps only the base design
        // itself on its front, and these tests need optimised designs from the search.
        constraints: { transient_contact_max_rpm: null },
        strategy: "joint",
        samples: 16,
        population: 24,
        generations: 10,
        seed: 1,
      },
    });
    assert.equal(response.status, 202, JSON.stringify(error));
    assert.ok(data);
    assert.equal(data.kind, "optimization");
    optimisation = await waitFinished(data.id);
    assert.equal(optimisation.state, "succeeded", JSON.stringify(optimisation.error));
  });

  it("reads a stage's front through the typed artefact", async () => {
    assert.ok(optimisation, "the optimisation did not run");
    const path = { params: { path: { id: optimisation.id } } };
    const summary = await api.GET("/v1/optimizations/{id}", path);
    const pareto = await api.GET("/v1/optimizations/{id}/pareto", path);
    assert.ok(summary.data && pareto.data, JSON.stringify([summary.error, pareto.error]));
    const stage = pareto.data.stages.at(-1);
    const stageSummary = summary.data.stages.at(-1);
    assert.ok(stage && stageSummary);
    assert.equal(stage.stage, stageSummary.name);
    assert.equal(stage.pareto.length, stageSummary.front_size);
    assert.ok(stage.pareto.length > 0, "the final stage's front is empty");
    let infinite = 0;
    for (const design of stage.pareto) {
      const v = design.variables;
      assert.ok(Number.isInteger(v.groove_count), `groove_count ${v.groove_count}`);
      assert.ok(within(v.groove_count, DEFAULT_BOUNDS.count));
      assert.ok(within(v.groove_depth_mm, DEFAULT_BOUNDS.depth));
      assert.ok(within(v.groove_width_mm, DEFAULT_BOUNDS.width));
      assert.ok(within(v.dam_ratio, DEFAULT_BOUNDS.dam));
      for (const offset of [v.offset1_deg, v.offset2_deg, v.offset3_deg, v.offset4_deg]) {
        assert.ok(within(offset, DEFAULT_BOUNDS.offset));
      }
      assert.ok(design.metrics, "a front design without true-model metrics");
      const angle = design.metrics.constraints.find((c) => c.name.startsWith("groove_angle"));
      assert.ok(angle, "no groove angle constraint");
      // The request's limit (README default groove_angle_max_deg = 80) in its own unit.
      assert.equal(angle.limit, 80);
      assert.ok(angle.value != null && angle.value < 90, `groove angle ${angle.value}`);
      if (design.crowding == null) {
        infinite += 1;
      } else {
        assert.ok(Number.isFinite(design.crowding) && design.crowding < 1e12, `${design.crowding}`);
      }
    }
    // NSGA-II gives the ends of its front an infinite crowding distance: null in JSON (samples
    // verified beside the search's front have 0).
    const searched = stage.pareto.filter((d) => d.origin === "search").length;
    assert.ok(infinite >= Math.min(2, searched), `${infinite} infinite of ${searched} searched`);
  });

  it("keeps a saved front design's grooves under a partial design", async () => {
    assert.ok(optimisation, "the optimisation did not run");
    // The first front design whose grooves are not the reference design's 18 × 3 mm (the base
    // design, a candidate of the search, may be on the front too).
    const pareto = await api.GET("/v1/optimizations/{id}/pareto", {
      params: { path: { id: optimisation.id } },
    });
    assert.ok(pareto.data, JSON.stringify(pareto.error));
    const k = (pareto.data.stages.at(-1)?.pareto ?? []).findIndex(
      (d) => d.variables.groove_count !== 18 || d.variables.groove_width_mm !== 3,
    );
    assert.ok(k >= 0, "every front design has the reference grooves");
    const saved = await api.POST("/v1/optimizations/{id}/pareto/{k}/design", {
      params: { path: { id: optimisation.id, k } },
    });
    assert.ok(saved.data, JSON.stringify(saved.error));
    const base = await storedDesign(saved.data.id);
    const grooves = base.grooves;
    assert.ok(grooves);
    // An optimised design: its grooves are not the reference design's 18 × 3 mm.
    assert.notDeepEqual([grooves.count, grooves.width_mm], [18, 3], JSON.stringify(grooves));
    const depth = grooves.depth_mm === 0.4 ? 0.45 : 0.4;
    const ran = await sweptDesign(saved.data.id, { grooves: { depth_mm: depth } });
    const expected = structuredClone(base);
    assert.ok(expected.grooves);
    expected.grooves.depth_mm = depth;
    assert.deepEqual(ran, expected);
  });

  it("saves the same front design once, however often it is asked", async () => {
    assert.ok(optimisation, "the optimisation did not run");
    const path = { params: { path: { id: optimisation.id, k: 0 } } };
    const first = await api.POST("/v1/optimizations/{id}/pareto/{k}/design", path);
    const second = await api.POST("/v1/optimizations/{id}/pareto/{k}/design", path);
    assert.ok(first.data && second.data, JSON.stringify([first.error, second.error]));
    assert.equal(second.data.id, first.data.id);
  });
});
