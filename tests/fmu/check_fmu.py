"""check_fmu.py FMU MAP_JSON: holds a drag FMU to its map (MODEL.md §11) with FMPy.

MAP_JSON is the body of GET /v1/maps/{id}. The checks:
  - fmpy.validate_fmu reports no problem;
  - simulated by FMPy (co-simulation) with an input table, for each supply flow (the grid's,
    one between and one outside, when the map has a flow axis): a speed ramp over every grid
    speed and between them, beyond both ends and negated, at every grid temperature and
    between and outside them (temperature steps);
  - at grid points the outputs equal the map's values to 1e-9;
  - everywhere the outputs equal the bilinear (trilinear) interpolation computed here from
    the map, independently of the FMU's code: the four (eight) corner formula on inputs clamped
    to the grid, out_of_range exactly when an input was clamped;
  - a negated speed gives the negated torque, the same power loss and flags.
The expected values are computed from the inputs FMPy recorded, so the check does not depend
on how FMPy interpolates its input table. Exits non-zero with the failures listed.
"""

import json
import math
import sys

import numpy as np
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

TOL = 1e-9


def si_speed(rpm):
    return rpm * math.pi / 30


def si_temp(c):
    return c + 273.15


def si_flow(l_min):
    return l_min / 60000


class Map:
    """The map's grid in SI units and its values by (i_s, i_t, i_f)."""

    def __init__(self, body):
        self.speeds = [si_speed(v) for v in body["speeds_rpm"]]
        self.temps = [si_temp(v) for v in body["oil_temperatures_c"]]
        flows = body["supply_flows_l_min"]
        self.has_flow = flows is not None
        self.flows = [si_flow(v) for v in flows] if self.has_flow else [0.0]
        self.torque, self.power, self.contact = {}, {}, {}
        for s in body["slices"]:
            i_t = body["oil_temperatures_c"].index(s["oil_temperature_c"])
            i_f = flows.index(s["supply_flow_l_min"]) if self.has_flow else 0
            for p in s["points"]:
                key = (body["speeds_rpm"].index(p["speed_rpm"]), i_t, i_f)
                self.torque[key] = p["torque_total_nm"]
                self.power[key] = p["power_loss_w"]
                self.contact[key] = p["contact"] == 1
        expected = len(self.speeds) * len(self.temps) * len(self.flows)
        assert len(self.torque) == expected, f"the map has {len(self.torque)} of {expected} grid points"


def cell(axis, x):
    """(lower index, weight of the upper one, clamped) of x on an increasing axis."""
    if len(axis) == 1:
        return 0, 0.0, x != axis[0]
    if not x > axis[0]:
        return 0, 0.0, x != axis[0]
    if x >= axis[-1]:
        return len(axis) - 2, 1.0, x != axis[-1]
    i = next(i for i in range(len(axis) - 1) if axis[i] <= x < axis[i + 1])
    return i, (x - axis[i]) / (axis[i + 1] - axis[i]), False


def expected(m, speed, temp, flow):
    """The FMU's outputs by MODEL.md §11, computed from the map alone."""
    cs = cell(m.speeds, abs(speed))
    ct = cell(m.temps, temp)
    cf = cell(m.flows, flow) if m.has_flow else (0, 0.0, False)
    out = cs[2] or ct[2] or cf[2]
    if speed == 0:
        return 0.0, 0.0, False, out
    torque = power = 0.0
    for ds in (0, 1):
        for dt in (0, 1):
            for df in (0, 1):
                w = ((cs[1] if ds else 1 - cs[1]) * (ct[1] if dt else 1 - ct[1])
                     * (cf[1] if df else 1 - cf[1]))
                if w == 0:
                    continue
                key = (cs[0] + ds, ct[0] + dt, cf[0] + df)
                torque += w * m.torque[key]
                power += w * m.power[key]
    flag = tuple(c[0] + (1 if c[1] == 1.0 else 0) for c in (cs, ct, cf))
    return math.copysign(torque, speed), power, m.contact[flag], out


def close(a, b):
    return abs(a - b) <= TOL * max(1.0, abs(b))


def targets(m):
    """(speed, temperature) held at successive whole seconds."""
    ws, ts = m.speeds, m.temps
    speeds = []
    for i, w in enumerate(ws):
        speeds.append(w)
        if i + 1 < len(ws):
            speeds.append(w + 0.37 * (ws[i + 1] - w))
    speeds = [0.5 * ws[0]] + speeds + [1.25 * ws[-1]]
    temps = list(ts)
    temps += [ts[i] + 0.61 * (ts[i + 1] - ts[i]) for i in range(len(ts) - 1)]
    temps += [ts[0] - 12.0, ts[-1] + 9.0]
    return [(s * sign, t) for t in temps for sign in (1, -1) for s in speeds] + [(0.0, ts[0])]


def simulate(fmu, m, flow):
    rows = targets(m)
    signals = np.array([(float(k), s, t) for k, (s, t) in enumerate(rows)],
                       dtype=[("time", np.double), ("speed", np.double), ("oil_temperature", np.double)])
    start = {"supply_flow": flow} if m.has_flow else {}
    result = simulate_fmu(fmu, input=signals, start_values=start, stop_time=float(len(rows) - 1),
                          output_interval=0.25,
                          output=["speed", "oil_temperature", "drag_torque", "power_loss",
                                  "in_contact", "out_of_range"])
    return result


def check(fmu, map_json):
    failures = []
    problems = validate_fmu(fmu)
    if problems:
        failures += [f"validate_fmu: {p}" for p in problems]
    with open(map_json) as f:
        m = Map(json.load(f))
    flows = [0.0]
    if m.has_flow:
        fs = m.flows
        flows = list(fs) + [0.5 * (fs[0] + fs[1]) if len(fs) > 1 else fs[0], 2 * fs[-1]]
    grid_hits = set()
    counts = {"samples": 0, "between": 0, "outside": 0, "negated": 0}
    for flow in flows:
        result = simulate(fmu, m, flow)
        by_input = {}
        for row in result:
            w, t = float(row["speed"]), float(row["oil_temperature"])
            got = (float(row["drag_torque"]), float(row["power_loss"]), bool(row["in_contact"]),
                   bool(row["out_of_range"]))
            exp = expected(m, w, t, flow)
            counts["samples"] += 1
            if not (close(got[0], exp[0]) and close(got[1], exp[1]) and got[2:] == exp[2:]):
                failures.append(f"speed {w} rad/s, {t} K, flow {flow} m3/s: got {got}, expected {exp}")
            if exp[3]:
                counts["outside"] += 1
            by_input[(w, t)] = got
            # At grid points, the map's own values.
            if abs(w) in m.speeds and t in m.temps and (not m.has_flow or flow in m.flows):
                key = (m.speeds.index(abs(w)), m.temps.index(t), m.flows.index(flow) if m.has_flow else 0)
                grid_hits.add(key)
                if not (close(abs(got[0]), m.torque[key]) and close(got[1], m.power[key])
                        and got[2] == m.contact[key] and not got[3]):
                    failures.append(f"grid point {key}: got {got}, the map has "
                                    f"{(m.torque[key], m.power[key], m.contact[key])}")
            elif not exp[3]:
                counts["between"] += 1
        for (w, t), got in by_input.items():
            if w > 0 and (-w, t) in by_input:
                neg = by_input[(-w, t)]
                counts["negated"] += 1
                if neg != (-got[0], got[1], got[2], got[3]):
                    failures.append(f"speed ±{w} rad/s at {t} K: {got} and {neg} are not mirror images")
    n_grid = len(m.speeds) * len(m.temps) * len(m.flows)
    if len(grid_hits) != n_grid:
        failures.append(f"only {len(grid_hits)} of {n_grid} grid points were reached")
    for what in ("between", "outside", "negated"):
        if counts[what] < 10:
            failures.append(f"only {counts[what]} samples {what}")
    print(f"{fmu}: {counts['samples']} samples, {len(grid_hits)} grid points exact, "
          f"{counts['between']} between grid points, {counts['outside']} outside, "
          f"{counts['negated']} negated pairs; {len(failures)} failures")
    return failures


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    failures = check(sys.argv[1], sys.argv[2])
    for f in failures[:40]:
        print("FAIL", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
