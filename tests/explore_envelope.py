#!/usr/bin/env python3
"""Tries the corrected ship where nobody listed: N random variants of
unrep-full (docs/controllers.md, "Tried outside the listed conditions").

Not a test (CI does not run it): a design team's, or a reviewer's, way to
look for trouble beyond the acceptance matrix. Each variant draws, from
its index as the seed: the supply ship's speed (10-18 kn) and course
(0-360 deg), the station (100-220 ft), the start (1500-4500 ft astern,
+-500 ft across), wind with its sea (0-15 kn, any direction), a current
(0-2 kn, any direction), suction on or off, the controller and the noise
seed; runs it for 1200 s in process and tallies what limited it.

    cargo build -p unrep
    python3 tests/explore_envelope.py target/debug/unrep 300 out/explore
"""
import collections
import concurrent.futures as cf
import json
import os
import random
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def variant(i):
    r = random.Random(i)
    return dict(
        speed=r.choice([10, 11, 12, 13, 14, 15, 16, 17, 18]),
        course=r.uniform(0, 360),
        station=r.choice([100, 115, 130, 150, 180, 220]),
        start_lat=r.uniform(-500, 500),
        start_long=-r.uniform(1500, 4500),
        wind=r.uniform(0, 15),
        wdir=r.uniform(0, 360),
        cur=r.uniform(0, 2),
        cdir=r.uniform(0, 360),
        ctrl=r.choice(["conning-officer", "station-keeper", "lqg"]),
        seed=r.randint(1, 1000),
        venturi=r.choice([True, False]),
    )


def scenario_text(v):
    s = (ROOT / "config/scenarios/unrep-full.toml").read_text()
    s = s.replace('hull = "../hulls/', f'hull = "{ROOT}/config/hulls/')
    s = s.replace('profile = "thesis-1996"', 'profile = "corrected"')
    s = s.replace("seed = 1\n", f"seed = {v['seed']}\n")
    s = s.replace("duration_s = 900.0", "duration_s = 1200.0")
    s = s.replace(
        "[wind]\nspeed_kn = 5.0\nfrom_deg = 0.0",
        f"[wind]\nspeed_kn = {v['wind']:.2f}\nfrom_deg = {v['wdir']:.1f}",
    )
    s = s.replace("[venturi]\nenabled = true", f"[venturi]\nenabled = {str(v['venturi']).lower()}")
    extra = (
        f'controller = "{v["ctrl"]}"\n\n'
        f"[supply]\ncourse_deg = {v['course']:.1f}\nspeed_kn = {v['speed']}\n\n"
        f"[receiver]\nstart_sep_long_ft = {v['start_long']:.0f}\n"
        f"start_sep_lat_ft = {v['start_lat']:.0f}\n\n"
        f"[station]\nsep_lat_ft = {v['station']}\n\n"
        f"[current]\nspeed_kn = {v['cur']:.2f}\ntoward_deg = {v['cdir']:.1f}\n\n"
    )
    return s.replace("[noise]", extra + "[noise]", 1)


def run(unrep, out, i):
    v = variant(i)
    d = out / f"v{i}"
    d.mkdir(parents=True, exist_ok=True)
    (d / "scenario.toml").write_text(scenario_text(v))
    o = subprocess.run(
        [unrep, "run", str(d / "scenario.toml"), "--inproc", "--json", "--out", str(d / "out")],
        capture_output=True,
        text=True,
    )
    try:
        summary = json.loads(o.stdout)
    except json.JSONDecodeError:
        summary = None
    return dict(i=i, variant=v, exit=o.returncode, summary=summary, stderr=o.stderr[-400:])


def main():
    unrep, n, out = sys.argv[1], int(sys.argv[2]), Path(sys.argv[3])
    with cf.ThreadPoolExecutor(os.cpu_count() or 2) as ex:
        rows = list(ex.map(lambda i: run(unrep, out, i), range(n)))
    (out / "explore.json").write_text(json.dumps(rows, indent=1))
    tally = collections.Counter()
    for r in rows:
        s = r["summary"]
        if s is None:
            tally["error: " + r["stderr"].strip().splitlines()[-1][:80]] += 1
            continue
        limit = s["criteria"].get("limiting") or "passed"
        tally[(r["variant"]["ctrl"], limit.split(" ")[0])] += 1
    for k, c in sorted(tally.items(), key=str):
        print(f"{c:4d}  {k}")
    print(f"per variant: {out / 'explore.json'}")


if __name__ == "__main__":
    main()
