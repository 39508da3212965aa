// Compile-time half of the TypeScript contract: what a front end writes must type-check under
// `tsc --strict` against the generated types, with no cast anywhere.
import type { DesignPatch, JobView, paths, Schemas } from "./contract.ts";

/** The README's partial design: every field of the design schema is optional. */
export const readmePartialDesign: DesignPatch = {
  geometry: { clearance_mm: 0.25 },
  grooves: { count: 24 },
};

/** No field at all is the reference design. */
export const referenceDesign: DesignPatch = {};

/** One nested field, the rest of its section left to the defaults. */
export const coarseOnly: DesignPatch = { model: { radial_nodes: 61 } };

/** `true` only when A and B are the same type (not merely assignable). */
export type Equals<A, B> =
  (<T>() => T extends A ? 1 : 2) extends <T>() => T extends B ? 1 : 2 ? true : false;

// Closed sets are literal unions, so a typo is a compile error rather than an empty page. The
// kinds are the document's one `JobKind` enum (the server's list, not a copy here): the view and
// the filter use it, and it is a union of literals, not `string`.
type JobKind = Schemas["JobKind"];
export const jobKindIsClosed: Equals<string extends JobKind ? "open" : "closed", "closed"> = true;
export const jobKindIncludesEveryKindAClientStarts: Equals<
  Extract<JobKind, "sweep" | "optimization" | "calibration" | "tolerance_study" | "map">,
  "sweep" | "optimization" | "calibration" | "tolerance_study" | "map"
> = true;
export const jobViewKindIsJobKind: Equals<JobView["kind"], JobKind> = true;
export const jobStateIsClosed: Equals<
  JobView["state"],
  "queued" | "running" | "succeeded" | "failed" | "cancelled"
> = true;
export const presetIsClosed: Equals<Schemas["Preset"], "smooth" | "radial" | "spiral70"> = true;

type ListJobsQuery = NonNullable<paths["/v1/jobs"]["get"]["parameters"]["query"]>;
export const jobKindFilterIsJobKind: Equals<NonNullable<ListJobsQuery["kind"]>, JobKind> = true;
