#!/usr/bin/env python3
"""Makes the README's calibration example: `radial.csv` and `spiral.csv`, the drag curves a rig
whose plates really have a pumping coefficient of 0.09 and a wobble of 6 mrad would measure.

They are not measurements: the service itself sweeps the `radial` and `spiral70` presets with
those two coefficients laid over them (every other field the preset's, default numerics) at
30 speeds, 200 to 6000 rpm, and each torque is multiplied by (1 + 0.02·z), z a standard normal
deviate from Python's seeded generator: 2 % transducer noise, the same files on every run.

    python3 examples/calibration/make_measurements.py http://127.0.0.1:8080

needs a running `wetclutch serve` at that address (a bearer token, if the service wants one, in
WETCLUTCH_TOKEN) and writes the two files next to this script.
"""

import json
import os
import random
import sys
import time
import urllib.request
from pathlib import Path

TRUE_PUMP = 0.09
TRUE_WOBBLE_MRAD = 6.0
NOISE = 0.02
SEED = 22
SPEEDS = {"from_rpm": 200, "to_rpm": 6000, "step_rpm": 200}
PLATES = [("radial", "radial.csv"), ("spiral70", "spiral.csv")]


def call(base, method, path, body=None, accept="application/json"):
    headers = {"Accept": accept, "Content-Type": "application/json"}
    token = os.environ.get("WETCLUTCH_TOKEN")
    if token:
        headers["Authorization"] = f"Bearer {token}"
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, headers=headers, method=method)
    with urllib.request.urlopen(req) as resp:
        text = resp.read().decode()
    return json.loads(text) if accept == "application/json" else text


def sweep(base, preset):
    """The stored points of a sweep of `preset` with the true coefficients."""
    job = call(base, "POST", "/v1/sweeps", {
        "preset": preset,
        "design": {"model": {"pump_coefficient": TRUE_PUMP}, "dynamics": {"wobble_mrad": TRUE_WOBBLE_MRAD}},
        **SPEEDS,
    })
    while job["state"] in ("queued", "running"):
        time.sleep(0.5)
        job = call(base, "GET", f"/v1/jobs/{job['id']}")
    if job["state"] != "succeeded":
        sys.exit(f"the sweep of {preset} is {job['state']}: {job.get('error')}")
    return call(base, "GET", f"/v1/sweeps/{job['id']}")["points"]


def main():
    base = (sys.argv[1] if len(sys.argv) > 1 else "http://127.0.0.1:8080").rstrip("/")
    rng = random.Random(SEED)
    here = Path(__file__).resolve().parent
    for preset, name in PLATES:
        lines = ["speed_rpm,torque_nm"]
        for p in sweep(base, preset):
            measured = p["torque_total_nm"] * (1.0 + NOISE * rng.gauss(0.0, 1.0))
            lines.append(f"{p['speed_rpm']:g},{measured:.5g}")
        (here / name).write_text("\n".join(lines) + "\n")
        print(f"wrote {here / name} ({len(lines) - 1} points)")


if __name__ == "__main__":
    main()
