#!/usr/bin/env python3
"""tests/identity/compare.py OLD_BIN NEW_BIN: a restructure changed no answer.

Runs the same sweep, optimisation and calibration through two wetclutch binaries (typically
release builds of the commit before and after a restructure), by the CLI and over HTTP (each
binary serving its own temporary SQLite database), and compares every artefact byte for byte:
the CLI's CSV and JSON, and each result route's JSON, CSV and SVG. In the HTTP answers the job
ids (which are new on every run; the charts' titles show their first 13 characters) are
replaced by a placeholder first; nothing else is normalised. Prints one line per artefact and exits non-zero if any differs.

Standard library only; the budgets are small (coarse model), so both binaries take a minute or
two on two cores.
"""

import json
import os
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "calibration"
COARSE = {"radial_nodes": 61, "strips": 12, "revolutions": 12}

SWEEP = {"preset": "spiral70", "design": {"model": COARSE}}
OPTIMIZATION = {
    "design": {"model": COARSE},
    "strategy": "joint",
    "samples": 16,
    "population": 16,
    "generations": 4,
    "seed": 7,
}


def calibration() -> dict:
    return {
        "experiments": [
            {
                "preset": "radial",
                "design": {"model": COARSE},
                "measurements_csv": (EXAMPLES / "radial.csv").read_text(),
            }
        ],
        "parameters": {"pump_coefficient": {}},
        "seed": 1,
    }


def cli_artefacts(binary: str, work: Path) -> dict[str, bytes]:
    """The CLI's outputs for the same inputs."""
    design = work / "coarse.json"
    design.write_text(json.dumps({"model": COARSE}))
    runs = {
        "cli sweep.csv": ["sweep", "--preset", "radial", "--format", "csv"],
        "cli sweep.json": ["sweep", "--design", str(design), "--format", "json"],
        "cli optimize.json": [
            "optimize", "--design", str(design), "--strategy", "joint", "--samples", "16",
            "--population", "16", "--generations", "4", "--seed", "3", "--format", "json",
        ],
        "cli calibrate.json": [
            "calibrate", "--experiment", f"radial:{EXAMPLES / 'radial.csv'}",
            "--fit", "pump_coefficient", "--format", "json",
        ],
    }
    out = {}
    for name, args in runs.items():
        done = subprocess.run([binary, *args], capture_output=True, check=False, cwd=work)
        if done.returncode != 0:
            raise SystemExit(f"{binary} {' '.join(args)} failed: {done.stderr.decode()[-2000:]}")
        out[name] = done.stdout
    return out


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def request(base: str, method: str, path: str, body: dict | None = None) -> tuple[int, bytes]:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, method=method)
    if data is not None:
        req.add_header("content-type", "application/json")
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def submit_and_wait(base: str, path: str, body: dict) -> str:
    status, answer = request(base, "POST", path, body)
    if status != 202:
        raise SystemExit(f"POST {path} answered {status}: {answer[:500]!r}")
    job = json.loads(answer)["id"]
    for _ in range(3000):
        _, answer = request(base, "GET", f"/v1/jobs/{job}")
        state = json.loads(answer)["state"]
        if state == "succeeded":
            return job
        if state in ("failed", "cancelled"):
            raise SystemExit(f"job {job} ({path}) ended {state}: {answer[:500]!r}")
        time.sleep(0.1)
    raise SystemExit(f"job {job} ({path}) did not finish")


def http_artefacts(binary: str, work: Path) -> dict[str, bytes]:
    """Every result route's answer for one sweep, optimisation and calibration."""
    port = free_port()
    log = open(work / "serve.log", "wb")
    server = subprocess.Popen(
        [binary, "serve", "--listen", f"127.0.0.1:{port}", "--database",
         f"sqlite://{work / 'identity.db'}", "--workers", "1"],
        stdout=log, stderr=subprocess.STDOUT, cwd=work,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        for _ in range(300):
            try:
                if request(base, "GET", "/healthz")[0] == 200:
                    break
            except OSError:
                pass
            time.sleep(0.1)
        else:
            raise SystemExit(f"{binary} serve did not come up: {(work / 'serve.log').read_text()}")
        jobs = {
            "sweep": submit_and_wait(base, "/v1/sweeps", SWEEP),
            "optimization": submit_and_wait(base, "/v1/optimizations", OPTIMIZATION),
            "calibration": submit_and_wait(base, "/v1/calibrations", calibration()),
        }
        routes = {
            "sweep": ["", "/curve.csv", "/curve.svg"],
            "optimization": ["", "/samples", "/sensitivity", "/pareto", "/pareto.csv",
                             "/pareto.svg", "/history", "/comparison", "/comparison.svg"],
            "calibration": ["", "/fit.csv", "/fit.svg"],
        }
        out = {}
        for kind, suffixes in routes.items():
            job = jobs[kind]
            for suffix in suffixes:
                path = f"/v1/{kind}s/{job}{suffix}"
                status, answer = request(base, "GET", path)
                if status != 200:
                    raise SystemExit(f"GET {path} answered {status}: {answer[:500]!r}")
                # The charts' titles name the job by its first 13 characters.
                answer = answer.replace(job.encode(), b"{id}").replace(job[:13].encode(), b"{id}")
                out[f"http {kind}{suffix or ' (JSON)'}"] = answer
        return out
    finally:
        server.terminate()
        server.wait(timeout=30)
        log.close()


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    old, new = (os.path.abspath(b) for b in sys.argv[1:])
    results = {}
    for binary in (old, new):
        with tempfile.TemporaryDirectory() as tmp:
            work = Path(tmp)
            results[binary] = cli_artefacts(binary, work) | http_artefacts(binary, work)
    differing = 0
    for name in results[old]:
        a, b = results[old][name], results[new].get(name)
        same = a == b
        differing += not same
        print(f"{'identical' if same else 'DIFFERENT':9}  {len(a):8} bytes  {name}")
    print(f"{len(results[old]) - differing} of {len(results[old])} artefacts identical")
    return 1 if differing else 0


if __name__ == "__main__":
    sys.exit(main())
