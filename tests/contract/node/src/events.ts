// Following a job's Server-Sent Events through openapi-fetch, as the README shows. The document
// describes `GET /v1/jobs/{id}/events` as `text/event-stream` text, so `parseAs: "stream"` hands
// over the response body, read here line by line as it arrives: each event is `event:`, `id:`
// and `data:` lines ended by a blank line, `data` the job as JSON.
import { api, isFinal, type JobView } from "./contract.ts";

export type JobEvent = { name: string; id: string; job: JobView };

const STATES: ReadonlyArray<string> = ["queued", "running", "succeeded", "failed", "cancelled"];

/** Whether a parsed event's data is a job, as far as these checks read one. */
function isJobView(value: unknown): value is JobView {
  return (
    typeof value === "object" &&
    value !== null &&
    "id" in value &&
    typeof value.id === "string" &&
    "state" in value &&
    typeof value.state === "string" &&
    STATES.includes(value.state) &&
    "updated_at" in value &&
    typeof value.updated_at === "string"
  );
}

/** The events of an event stream's lines; a block without data (a keep-alive) is skipped. */
export function* parseEvents(lines: Iterable<string>): Generator<JobEvent> {
  let name = "message";
  let id = "";
  let data: string[] = [];
  for (const line of lines) {
    if (line === "") {
      if (data.length > 0) {
        const job: unknown = JSON.parse(data.join("\n"));
        if (!isJobView(job)) {
          throw new Error(`event data is not a job: ${data.join("\n")}`);
        }
        yield { name, id, job };
      }
      name = "message";
      id = "";
      data = [];
      continue;
    }
    const colon = line.indexOf(":");
    const field = colon < 0 ? line : line.slice(0, colon);
    const raw = colon < 0 ? "" : line.slice(colon + 1);
    const value = raw.startsWith(" ") ? raw.slice(1) : raw;
    if (field === "event") {
      name = value;
    } else if (field === "id") {
      id = value;
    } else if (field === "data") {
      data.push(value);
    }
  }
}

/** A job's events as they arrive, until the stream ends after its final state. */
export async function* followEvents(jobId: string): AsyncGenerator<JobEvent> {
  const { data, response } = await api.GET("/v1/jobs/{id}/events", {
    params: { path: { id: jobId } },
    parseAs: "stream",
  });
  if (!data) {
    throw new Error(`GET /v1/jobs/${jobId}/events answered ${response.status}`);
  }
  const reader = data.pipeThrough(new TextDecoderStream()).getReader();
  // Complete events only: a chunk may end inside one.
  let pending = "";
  for (;;) {
    const { done, value } = await reader.read();
    if (done) {
      return;
    }
    pending += value.replace(/\r\n/g, "\n");
    const blocks = pending.split("\n\n");
    pending = blocks.pop() ?? "";
    for (const block of blocks) {
      for (const event of parseEvents([...block.split("\n"), ""])) {
        yield event;
        if (event.name === "state" && isFinal(event.job.state)) {
          await reader.cancel();
          return;
        }
      }
    }
  }
}
