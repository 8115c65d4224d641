#!/usr/bin/env python3
"""An external controller for unrep, in Python, over Eclipse Zenoh.

It joins a run as the `controller` node and closes the loop in lockstep:
for every step k it waits for the sensor's Measurement current at step k-1,
computes the conning officer's orders (Poor 1996, Ch. IV A-B, as
docs/model.md points 10, 17 and 18 state them) and publishes a Command. The
contract (keys, JSON fields, lockstep rules) is docs/protocol.md.

    unrep run config/scenarios/unrep-calm.toml --out out/py --controller external \\
        --zenoh config/zenoh/launcher.json5 --run-id py
    python unrep_controller.py --run-id py --connect tcp/127.0.0.1:7447

Needs the `eclipse-zenoh` package (requirements.txt pins the version that
matches the Rust side).
"""
import argparse
import json
import math
import os
import queue
import socket
import sys
import threading
import time

import zenoh

FPS_PER_KN = 1.689

def log(msg):
    print(f"controller-py: {msg}", file=sys.stderr, flush=True)


def helm_defaults(profile):
    """docs/model.md point 18: the thesis helm, and the real-time helm of the corrected profile."""
    if profile == "thesis-1996":
        return {"heading_gain": 1.0, "yaw_damping_s": 0.0, "rudder_limit_fraction_psi0": 0.2}
    return {"heading_gain": 5.0, "yaw_damping_s": 60.0, "rudder_limit_fraction_psi0": 3.5}


def interp(xs, ys, x):
    for j in range(len(xs) - 1):
        if xs[j] <= x <= xs[j + 1]:
            return ys[j] + (ys[j + 1] - ys[j]) * (x - xs[j]) / (xs[j + 1] - xs[j])
    return float("nan")


class ConningOfficer:
    """The thesis's command generation with its engine loop."""

    def __init__(self, resolved):
        sc, hull = resolved["scenario"], resolved["hull"]
        co = sc.get("conning_officer", {})
        self.p = co
        helm = helm_defaults(sc["profile"])
        for k in helm:
            if co.get(k) is not None:
                helm[k] = co[k]
        self.helm = helm
        self.base_course = math.radians(sc["supply"]["course_deg"])
        self.base_kn = sc["supply"]["speed_kn"]
        self.station = (sc["station"]["sep_long_ft"], sc["station"]["sep_lat_ft"])
        rc = sc["receiver"]
        self.psi0 = math.atan2(self.station[1] - rc["start_sep_lat_ft"], self.station[0] - rc["start_sep_long_ft"])
        self.stop_deg = hull["rudder"]["stop_deg"]
        e, r, pr = hull["engine"], hull["resistance"], hull["principal"]
        self.engine = e
        # Steady running (Eqs. 10-15 at rest): shaft speed for a surge speed, torque for a shaft speed.
        thrust = e["shafts"] * e["thrust_coefficient"] * e["water_density_slug_ft3"] * e["propeller_diameter_ft"] ** 4
        self.n_per_fps = math.sqrt(r["resistance_lbf_s2_per_ft2"] / thrust)
        self.kq = e["torque_coefficient"] * e["water_density_slug_ft3"] * e["propeller_diameter_ft"] ** 5 / e["torque_efficiency"]
        # Run-out while coasting from approach speed to base + margin (point 18), u' = -K2 u^2.
        if sc["profile"] == "thesis-1996":
            gm = 32.2 ** 2 / (e["mass_displacement_lt"] * 2240.0)
        else:
            gm = 32.2 / (pr["displacement_lt"] * 2240.0)
        k2 = gm * r["resistance_lbf_s2_per_ft2"]
        va = co["approach_speed_kn"] * FPS_PER_KN
        vb = (self.base_kn + co["slow_margin_kn"]) * FPS_PER_KN
        us = self.base_kn * FPS_PER_KN
        self.run_out = (math.log(va / vb) - us * (1 / vb - 1 / va)) / k2 if va > vb > 0 else 0.0
        self.station_keeping = False

    def torque(self, speed_kn):
        v, q = self.engine["torque_table_speed_kn"], self.engine["torque_table_lbf_ft"]
        if speed_kn < v[0]:
            n = max(speed_kn, 0.0) * FPS_PER_KN * self.n_per_fps
            return self.kq * n * n + self.engine["friction_lbf_ft_s"] * n
        if speed_kn >= v[-1]:
            return q[-1]
        return interp(v, q, speed_kn)

    def speed_order(self, ahead):
        p = self.p
        if ahead > p["slow_within_ft"] + self.run_out:
            return p["approach_speed_kn"]
        if ahead > p["fine_long_band_ft"]:
            return self.base_kn + p["slow_margin_kn"]
        return self.base_kn + p["slow_margin_kn"] * max(-1.0, min(1.0, ahead / p["fine_long_band_ft"]))

    def step(self, time_stamp, m):
        p = self.p
        dx = self.station[0] - m["sep_long_ft"]
        dy = self.station[1] - m["sep_lat_ft"]
        if not self.station_keeping and abs(dy) <= p["station_lat_tol_ft"]:
            self.station_keeping = True
        if not self.station_keeping:
            heading_cmd, ahead, limit = self.base_course + math.atan2(dy, dx), math.hypot(dx, dy), self.stop_deg
        else:
            frac = max(-1.0, min(1.0, dy / p["fine_lat_band_ft"]))
            heading_cmd, ahead = self.base_course + self.psi0 * frac, dx
            limit = abs(math.degrees(self.psi0) * self.helm["rudder_limit_fraction_psi0"])
        err = (heading_cmd - m["heading_rad"] + math.pi) % (2 * math.pi) - math.pi
        rudder = -self.helm["heading_gain"] * math.degrees(err) + self.helm["yaw_damping_s"] * math.degrees(m["yaw_rate_rad_s"])
        rudder = max(-limit, min(limit, rudder))
        speed = self.speed_order(ahead)
        torque = self.torque(speed) - p["engine_gain_lbf_ft_per_fps"] * (m["surge_fps"] - speed * FPS_PER_KN)
        return {
            "time": time_stamp,
            "rudder_cmd_deg": rudder,
            "torque_cmd_lbf_ft": max(torque, 0.0),
            "speed_cmd_kn": speed,
            "heading_cmd_rad": heading_cmd,
            "phase": "station-keeping" if self.station_keeping else "approach",
        }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run-id", required=True)
    ap.add_argument("--connect", default="tcp/127.0.0.1:7447", help="zenoh endpoint of the launcher or a router")
    ap.add_argument("--mode", default="peer", choices=["peer", "client"])
    ap.add_argument("--timeout-s", type=float, default=60.0, help="give up waiting for a message after this long")
    a = ap.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(a.mode))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps([a.connect]))
    if a.mode == "peer":
        conf.insert_json5("listen/endpoints", json.dumps(["tcp/127.0.0.1:0"]))
    base = f"unrep/{a.run_id}"
    events = queue.Queue()

    with zenoh.open(conf) as session:
        # Subscribe first, declare the token last (docs/protocol.md: start without races).
        subs = [
            session.declare_subscriber(f"{base}/out/sensor", lambda s: events.put(("sensor", s.payload.to_bytes()))),
            session.declare_subscriber(f"{base}/ctl/start", lambda s: events.put(("start", s.payload.to_bytes()))),
            session.declare_subscriber(f"{base}/ctl/stop", lambda s: events.put(("stop", s.payload.to_bytes()))),
            session.declare_subscriber(f"{base}/ctl/grant", lambda s: events.put(("grant", s.payload.to_bytes()))),
        ]
        alive = {}

        def on_alive(s):
            parts = str(s.key_expr).split("/")
            events.put(("alive", (parts[3], s.kind == zenoh.SampleKind.PUT)))

        subs.append(session.liveliness().declare_subscriber(f"{base}/alive/**", on_alive, history=True))
        host = "".join(c if c.isalnum() or c in "-." else "_" for c in socket.gethostname()) or "localhost"
        token = session.liveliness().declare_token(f"{base}/alive/controller/{os.getpid()}/{host}")
        pub = session.declare_publisher(
            f"{base}/out/controller",
            congestion_control=zenoh.CongestionControl.BLOCK,
            priority=zenoh.Priority.REAL_TIME,
            express=True,
        )

        sensors, granted, start = {}, -1, None

        # Heartbeat every 250 ms and the history of published commands
        # (docs/protocol.md, "Partitions"): the launcher hears this process
        # while it waits, and a command lost on the way can be asked for again.
        beat = {"step": 0}
        history = {}
        stopped = threading.Event()
        hb = session.declare_publisher(f"{base}/hb/controller")

        def heartbeat():
            while not stopped.wait(0.25):
                hb.put(json.dumps({"pid": os.getpid(), "step": beat["step"]}).encode())

        def on_query(q):
            try:
                step = int(q.parameters.get("step"))
            except (TypeError, ValueError):
                return
            if step in history:
                q.reply(q.key_expr, history[step])

        queryable = session.declare_queryable(f"{base}/hist/controller", on_query)
        threading.Thread(target=heartbeat, daemon=True).start()

        def handle(kind, payload):
            nonlocal granted, start
            if kind == "sensor":
                try:
                    m = json.loads(payload)
                    sensors[m["time"]["step"]] = m
                except (ValueError, KeyError, TypeError):
                    log("ignored a malformed sensor sample")
            elif kind == "alive":
                node, up = payload
                alive[node] = up
            elif kind == "grant":
                try:
                    granted = max(granted, json.loads(payload)["until_step"])
                except (ValueError, KeyError, TypeError):
                    pass
            elif kind == "start" and start is None:
                try:
                    start = json.loads(payload)
                except ValueError:
                    log("ignored a malformed start")
            elif kind == "stop":
                try:
                    json.loads(payload)["ok"]
                    return True
                except (ValueError, KeyError, TypeError):
                    pass
            return False

        def pump(until):
            deadline = time.monotonic() + a.timeout_s
            while not until():
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError("timed out")
                try:
                    kind, payload = events.get(timeout=min(left, 1.0))
                except queue.Empty:
                    continue
                if handle(kind, payload):
                    return False
                if alive.get("launcher") is False:
                    raise RuntimeError("the launcher left the run")
            return True

        if not pump(lambda: start is not None):
            return 0
        members = start["members"] + ["launcher"]
        if not pump(lambda: all(alive.get(n) for n in members)):
            return 0
        resolved = start["scenario"]
        sc = resolved["scenario"]
        ctrl = ConningOfficer(resolved)
        dt_ns = 1_000_000_000 // sc["base_rate_hz"]
        last = round(sc["duration_s"] * 1e9 / dt_ns)
        p_ctrl, p_sens = sc["periods"]["controller"], sc["periods"]["sensor"]
        realtime = start.get("realtime") is not None
        initial = {
            "sep_long_ft": sc["receiver"]["start_sep_long_ft"],
            "sep_lat_ft": sc["receiver"]["start_sep_lat_ft"],
            "heading_rad": math.radians(sc["supply"]["course_deg"]),
            "surge_fps": sc["receiver"]["start_speed_kn"] * FPS_PER_KN,
            "yaw_rate_rad_s": 0.0,
        }
        log(f"run {a.run_id}: {sc['name']} ({sc['profile']}), {last + 1} steps")
        for k in range(0, last + 1, p_ctrl):
            if realtime and not pump(lambda: granted >= k):
                return 0
            if k == 0:
                m = initial
            else:
                src = (k - 1) // p_sens * p_sens
                if not pump(lambda: src in sensors):
                    return 0
                m = sensors[src]
                for old in [s for s in sensors if s < src]:
                    del sensors[old]
            beat["step"] = k
            out = ctrl.step({"step": k, "t_ns": k * dt_ns}, m)
            payload = json.dumps(out).encode()
            history[k] = payload
            history.pop(k - 16384 * p_ctrl, None)
            pub.put(payload)
        # Wait for the launcher's stop.
        try:
            pump(lambda: False)
        except (TimeoutError, RuntimeError):
            pass
        stopped.set()
        del token, subs, queryable
    return 0


if __name__ == "__main__":
    sys.exit(main())
