// What the TypeScript checks share: the server under test, a typed openapi-fetch client over the
// types openapi-typescript generated from that server's /openapi.json, and the closed forms the
// results are held to.
import assert from "node:assert/strict";

import createClient from "openapi-fetch";

import type { components, paths } from "./generated/wetclutch.ts";

export type { paths };
export type Schemas = components["schemas"];
/** A design as a request sends it: only the fields given, laid over a base (no defaults). */
export type DesignPatch = Schemas["DesignPatch"];
export type JobView = Schemas["JobView"];

/** An environment variable that tests/contract/run.sh must set. */
export function required(name: string): string {
  const value = process.env[name];
  assert.ok(value, `${name} is not set (tests/contract/run.sh sets it)`);
  return value;
}

export const baseUrl = required("WETCLUTCH_BASE_URL");

/** Generous: the machine is shared with builds. */
export const jobTimeoutMs = 1000 * Number(process.env["CONTRACT_JOB_TIMEOUT_S"] ?? "900");

export const api = createClient<paths>({ baseUrl });

/** The coarse engine grid of every job these checks queue. */
export const coarseModel = { radial_nodes: 61, strips: 12, revolutions: 12 } satisfies NonNullable<
  DesignPatch["model"]
>;

const FINAL_STATES: ReadonlyArray<JobView["state"]> = ["succeeded", "failed", "cancelled"];

export function isFinal(state: JobView["state"]): boolean {
  return FINAL_STATES.includes(state);
}

/** Polls a job until it has finished. */
export async function waitFinished(id: string): Promise<JobView> {
  const deadline = Date.now() + jobTimeoutMs;
  for (;;) {
    const { data, error } = await api.GET("/v1/jobs/{id}", { params: { path: { id } } });
    assert.ok(data, `GET /v1/jobs/${id}: ${JSON.stringify(error)}`);
    if (isFinal(data.state)) {
      return data;
    }
    assert.ok(Date.now() < deadline, `job ${id} still ${data.state} after ${jobTimeoutMs} ms`);
    await new Promise((resolve) => setTimeout(resolve, 250));
  }
}

// A smooth plate whose full-film torque has a closed form (MODEL.md §4).
export const MU_PA_S = 0.03;
export const GAP_MM = 0.2;
export const R_I_MM = 70;
export const R_O_MM = 100;
export const FRICTION_PLATES = 2;

/** T_v = π μ Δω (r_o⁴ − r_i⁴)/(2h) per gap (MODEL.md §4), two gaps per friction plate. */
export function couetteTorqueNm(speedRpm: number): number {
  const omega = (speedRpm * 2 * Math.PI) / 60;
  const ro = R_O_MM / 1000;
  const ri = R_I_MM / 1000;
  const perGap = (Math.PI * MU_PA_S * omega * (ro ** 4 - ri ** 4)) / (2 * (GAP_MM / 1000));
  return 2 * FRICTION_PLATES * perGap;
}

export function relativelyClose(actual: number, expected: number, tolerance: number): boolean {
  return Math.abs(actual - expected) <= tolerance * Math.abs(expected);
}
