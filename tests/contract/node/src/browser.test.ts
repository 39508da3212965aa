// The service seen from a real browser: Debian's Chromium driven by playwright-core (which never
// downloads a browser of its own). Every non-loopback request of the browser fails, so the
// checks hold on a machine without internet.
//
// - /docs renders every operation of /openapi.json;
// - an EventSource on a finished job's events sees its final state exactly once in 10 s;
// - a page on a second loopback origin (served here) fetches across origins with the documented
//   `x-request-id` and `Idempotency-Key` headers and reads `Location`, `Idempotent-Replayed`,
//   `x-request-id` and `Content-Disposition` of the answers.
import assert from "node:assert/strict";
import { createServer, type Server } from "node:http";
import { after, before, describe, it } from "node:test";

import { chromium, type Browser, type BrowserContext, type Page } from "playwright-core";

import { api, baseUrl, coarseModel, required, waitFinished, type Schemas } from "./contract.ts";

const CHROMIUM = process.env["CHROMIUM"] ?? "/usr/bin/chromium";
/** The port of the page origin; the server was started with it in --cors-origins. */
const PAGE_PORT = Number(required("CONTRACT_PAGE_PORT"));
const PAGE_ORIGIN = `http://127.0.0.1:${PAGE_PORT}`;
/** A loopback port nothing listens on: the browser's proxy for everything not on loopback. */
const DEAD_PORT = Number(required("CONTRACT_DEAD_PORT"));
const EVENT_WINDOW_MS = 10_000;

function isLoopback(url: string): boolean {
  const { protocol, hostname } = new URL(url);
  if (protocol === "data:" || protocol === "blob:" || protocol === "about:") {
    return true;
  }
  return hostname === "127.0.0.1" || hostname === "localhost" || hostname === "[::1]";
}

/** What a page script could read of one cross-origin submission. */
type Submission = {
  status: number;
  id: string | null;
  location: string | null;
  replayed: string | null;
  requestId: string | null;
};

type CrossOriginAnswers =
  | { ok: true; first: Submission; second: Submission }
  | { ok: false; failure: string };

/** A blank page on a second loopback origin, the place a front end's script would run. */
function servePageOrigin(): Promise<Server> {
  const server = createServer((_req, res) => {
    res.writeHead(200, { "content-type": "text/html; charset=utf-8" });
    res.end("<!doctype html><title>wetclutch contract page</title><p>page origin</p>");
  });
  return new Promise((resolve, reject) => {
    server.once("error", reject);
    server.listen(PAGE_PORT, "127.0.0.1", () => resolve(server));
  });
}

/** A small finished sweep to look at. */
async function finishedSweep(): Promise<string> {
  const body: Schemas["SweepRequest"] = {
    design: { grooves: null, model: coarseModel },
    speeds_rpm: [250],
  };
  const { data, error } = await api.POST("/v1/sweeps", { body });
  assert.ok(data, JSON.stringify(error));
  const job = await waitFinished(data.id);
  assert.equal(job.state, "succeeded", JSON.stringify(job.error));
  return job.id;
}

describe("Chromium", () => {
  let browser: Browser;
  let context: BrowserContext;
  let pageOrigin: Server;
  const blocked: string[] = [];

  before(async () => {
    pageOrigin = await servePageOrigin();
    // The network is off for the browser: every name but the loopback ones resolves to
    // nothing, and every request that is not to a loopback address goes through a proxy port
    // where nothing listens (Chromium never proxies loopback). Requests are not intercepted:
    // Playwright answers CORS preflights of intercepted requests itself, which would hide the
    // server's own CORS answers.
    browser = await chromium.launch({
      executablePath: CHROMIUM,
      args: [
        "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1, EXCLUDE localhost",
        `--proxy-server=http://127.0.0.1:${DEAD_PORT}`,
      ],
    });
    context = await browser.newContext();
    context.on("requestfailed", (request) => {
      if (!isLoopback(request.url())) {
        blocked.push(request.url());
      }
    });
  });

  after(async () => {
    await context?.close();
    await browser?.close();
    await new Promise((resolve) => pageOrigin?.close(resolve));
  });

  async function openPageOrigin(): Promise<Page> {
    const page = await context.newPage();
    await page.goto(`${PAGE_ORIGIN}/`);
    return page;
  }

  it("renders every operation on /docs with the network off", async () => {
    const document: { paths?: Record<string, unknown> } = await (
      await fetch(`${baseUrl}/openapi.json`)
    ).json();
    const paths = Object.keys(document.paths ?? {});
    assert.ok(paths.length > 0);
    const page = await context.newPage();
    blocked.length = 0;
    await page.goto(`${baseUrl}/docs`);
    const rendered = async (): Promise<string[]> => {
      const text = (await page.locator("body").innerText()).replace(/[\u200b\s]+/g, "");
      return paths.filter((p) => !text.includes(p.replace(/\s+/g, "")));
    };
    let missing = await rendered();
    const deadline = Date.now() + 20_000;
    while (missing.length > 0 && Date.now() < deadline) {
      await page.waitForTimeout(250);
      missing = await rendered();
    }
    await page.close();
    assert.deepEqual(
      missing,
      [],
      `/docs does not show ${missing.length} of ${paths.length} paths; requests refused: ${JSON.stringify(blocked)}`,
    );
  });

  it("sees a finished job's final state exactly once on an EventSource", async () => {
    const id = await finishedSweep();
    const page = await openPageOrigin();
    const seen = await page.evaluate(
      async ({ url, windowMs }) => {
        const finals: string[] = [];
        let errors = 0;
        const source = new EventSource(url);
        const onJob = (event: MessageEvent<string>): void => {
          const job: { state?: string } = JSON.parse(event.data);
          if (job.state === "succeeded" || job.state === "failed" || job.state === "cancelled") {
            finals.push(`${event.type}:${job.state}:${event.lastEventId}`);
          }
        };
        source.addEventListener("state", onJob);
        source.addEventListener("progress", onJob);
        source.addEventListener("error", () => {
          errors += 1;
        });
        await new Promise((resolve) => setTimeout(resolve, windowMs));
        const readyState = source.readyState;
        source.close();
        return { finals, errors, readyState };
      },
      { url: `${baseUrl}/v1/jobs/${id}/events`, windowMs: EVENT_WINDOW_MS },
    );
    await page.close();
    assert.equal(
      seen.finals.length,
      1,
      `final state seen ${seen.finals.length} times in ${EVENT_WINDOW_MS} ms: ${JSON.stringify(seen)}`,
    );
    // The reconnect after the final state is answered 204, which closes the EventSource.
    assert.equal(seen.readyState, 2, `EventSource readyState ${seen.readyState} (2 = closed)`);
  });

  it("submits across origins with x-request-id and Idempotency-Key and reads the answers' headers", async () => {
    const page = await openPageOrigin();
    const body = JSON.stringify({ design: { grooves: null, model: coarseModel }, speeds_rpm: [350] });
    const answers = await page.evaluate(
      async ({ url, body }): Promise<CrossOriginAnswers> => {
        const submit = async (requestId: string): Promise<Submission> => {
          const response = await fetch(url, {
            method: "POST",
            headers: {
              "content-type": "application/json",
              "x-request-id": requestId,
              "Idempotency-Key": "browser-contract-1",
            },
            body,
          });
          const job: { id?: string } = await response.json();
          return {
            status: response.status,
            id: job.id ?? null,
            location: response.headers.get("location"),
            replayed: response.headers.get("idempotent-replayed"),
            requestId: response.headers.get("x-request-id"),
          };
        };
        try {
          return { ok: true, first: await submit("browser-1"), second: await submit("browser-2") };
        } catch (e) {
          return { ok: false, failure: String(e) };
        }
      },
      { url: `${baseUrl}/v1/sweeps`, body },
    );
    await page.close();
    if (!answers.ok) {
      assert.fail(`cross-origin fetch failed: ${answers.failure}`);
    }
    const { first, second } = answers;
    assert.equal(first.status, 202, JSON.stringify(first));
    assert.equal(second.status, 202, JSON.stringify(second));
    assert.ok(first.id);
    assert.equal(second.id, first.id);
    assert.equal(first.location, `/v1/jobs/${first.id}`, "Location is not readable");
    assert.equal(second.location, `/v1/jobs/${first.id}`, "Location is not readable");
    assert.equal(second.replayed, "true", "Idempotent-Replayed is not readable");
    assert.equal(first.requestId, "browser-1", "x-request-id is not readable");
  });

  it("reads Content-Disposition of a download across origins", async () => {
    const id = await finishedSweep();
    const page = await openPageOrigin();
    const disposition = await page.evaluate(async (url) => {
      const response = await fetch(url);
      return { status: response.status, value: response.headers.get("content-disposition") };
    }, `${baseUrl}/v1/sweeps/${id}/curve.csv`);
    await page.close();
    assert.equal(disposition.status, 200);
    assert.ok(disposition.value?.startsWith("attachment"), JSON.stringify(disposition));
  });

  it("lets browsers cache the preflight", async () => {
    const response = await fetch(`${baseUrl}/v1/sweeps`, {
      method: "OPTIONS",
      headers: {
        origin: PAGE_ORIGIN,
        "access-control-request-method": "POST",
        "access-control-request-headers": "content-type,x-request-id,idempotency-key,last-event-id",
      },
    });
    assert.ok(response.ok, `preflight answered ${response.status}`);
    const allowed = (response.headers.get("access-control-allow-headers") ?? "").toLowerCase();
    for (const name of ["content-type", "x-request-id", "idempotency-key", "last-event-id"]) {
      assert.ok(allowed.includes(name), `preflight does not allow ${name}: ${allowed}`);
    }
    const maxAge = Number(response.headers.get("access-control-max-age"));
    assert.ok(maxAge > 0, `no Access-Control-Max-Age: ${response.headers.get("access-control-max-age")}`);
  });

  it("exposes the documented response headers to cross-origin scripts", async () => {
    const response = await fetch(`${baseUrl}/v1/presets`, { headers: { origin: PAGE_ORIGIN } });
    assert.equal(response.headers.get("access-control-allow-origin"), PAGE_ORIGIN);
    const exposed = (response.headers.get("access-control-expose-headers") ?? "").toLowerCase();
    for (const name of [
      "location",
      "retry-after",
      "content-disposition",
      "idempotent-replayed",
      "x-request-id",
    ]) {
      assert.ok(exposed.includes(name), `${name} is not exposed: ${exposed}`);
    }
  });
});
