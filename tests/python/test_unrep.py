"""Issue 33: the unrep Python package as a library (run by tests/python.rs).

argv: the repository root, the CLI binary, a scratch folder. Every figure
is checked against a second method: the CLI's summary.json and run.mcap
for the same scenario, the Python mcap reader (not ours) for the log, and
the station geometry worked out here from the series.
"""

import json
import math
import pathlib
import shutil
import subprocess
import sys
import threading
import time

import numpy as np
from mcap.reader import make_reader

import unrep

root, cli, scratch, external = (pathlib.Path(a) for a in sys.argv[1:5])
full = root / "config/scenarios/unrep-full.toml"

# -- A run, against the CLI's run of the same scenario.
s = unrep.Scenario.load(str(full))
assert (s.name, s.profile, s.seed, s.steps) == ("unrep-full", "thesis-1996", 1, 18001), s
out = scratch / "full"
subprocess.run([str(cli), "run", str(full), "--inproc", "--out", str(out)], check=True, cwd=root,
               stdout=subprocess.DEVNULL)
want = json.loads((out / "summary.json").read_text())

# The GIL is released while Rust runs: a Python thread keeps counting.
ticks = []
stop = threading.Event()


def count():
    while not stop.is_set():
        ticks.append(time.perf_counter())


t = threading.Thread(target=count)
t.start()
time.sleep(0.05)
t0 = time.perf_counter()
r = unrep.run(s)
t1 = time.perf_counter()
stop.set()
t.join()
inside = [x for x in ticks if t0 + 0.25 * (t1 - t0) < x < t1 - 0.25 * (t1 - t0)]
run_s = t1 - t0
assert len(inside) > 100, f"{len(inside)} ticks of another thread in the middle half of a {run_s:.3f} s run"

assert r.state_hash == want["state_hash"], (r.state_hash, want["state_hash"])
for k, v in r.summary.items():
    assert want[k] == v, f"summary {k}: {v!r} here, {want[k]!r} in summary.json"
left_out = sorted(set(want) - set(r.summary))
assert left_out == ["wall_s", "warnings"] or left_out == ["wall_s"], left_out

# The CLI's in-process hash for calm, noise and full in both profiles, and the group.
for name in ["unrep-calm", "unrep-noise", "unrep-full", "unrep-group"]:
    for profile in ["thesis-1996", "corrected"] if name != "unrep-group" else [None]:
        args = ["run", str(root / f"config/scenarios/{name}.toml"), "--inproc", "--json", "--out", str(scratch / f"h-{name}-{profile}")]
        args += ["--profile", profile] if profile else []
        cli_hash = json.loads(subprocess.run([str(cli), *args], check=True, cwd=root, capture_output=True, text=True).stdout)["state_hash"]
        py_hash = unrep.run(unrep.Scenario.load(str(root / f"config/scenarios/{name}.toml"), profile=profile)).state_hash
        assert py_hash == cli_hash, (name, profile, py_hash, cli_hash)

# The series: one value a step, the receiver and the supply ship's track.
x = r.series()
assert r.ships == ["supply", "receiver"], r.ships
n = 18001
assert all(len(v) == n for v in x.values()), {k: len(v) for k, v in x.items() if len(v) != n}
assert np.allclose(x["t_s"], np.arange(n) * 0.05, rtol=0, atol=1e-9)
sup = r.series("supply")
# Lateral separation in the supply ship's course frame, from the two
# ships' positions (the sensor's own is noisy; the truth is the plants').
h = sup["plant.heading_rad"]
dn = x["plant.x_north_ft"] - sup["plant.x_north_ft"]
de = x["plant.y_east_ft"] - sup["plant.y_east_ft"]
lat = -dn * np.sin(h) + de * np.cos(h)
last = x["t_s"] > x["t_s"][-1] - 200.0
rms = math.sqrt(np.mean((lat[last] - 130.0) ** 2))
assert abs(rms - r.summary["rms_lat_err_ft"]) < 0.02 * r.summary["rms_lat_err_ft"] + 0.01, (rms, r.summary["rms_lat_err_ft"])

# -- Overrides by sweep key, and the profile and seed.
assert "scenario.station.sep_lat_ft" in s.keys() and "hull.principal.length_ft" in s.keys(), s.keys()
wide = unrep.run(s.with_(station__sep_lat_ft=150.0))
xw = wide.series()
latw = -(xw["plant.x_north_ft"] - sup["plant.x_north_ft"]) * np.sin(h) + (xw["plant.y_east_ft"] - sup["plant.y_east_ft"]) * np.cos(h)
assert abs(np.mean(latw[last]) - 150.0) < 3.0, np.mean(latw[last])
assert wide.state_hash != r.state_hash
same = unrep.run(s.with_({"station.sep_lat_ft": 150.0}))
assert same.state_hash == wide.state_hash
corrected = unrep.run(s, profile="corrected", seed=2)
assert (corrected.summary["profile"], corrected.summary["seed"]) == ("corrected", 2)

# -- Bad input: ScenarioError (a ValueError) naming field and value.
bad = scratch / "bad.toml"
bad.write_text(full.read_text().replace("duration_s = 900.0", "duration_s = -5.0"))
assert "duration_s = -5.0" in bad.read_text()
try:
    unrep.Scenario.load(str(bad))
    raise AssertionError("a negative duration was taken")
except unrep.ScenarioError as e:
    assert isinstance(e, ValueError) and "duration_s" in str(e) and "-5" in str(e), str(e)
try:
    s.with_(station__sep_lat_fx=150.0)
    raise AssertionError("a misspelt key was taken")
except unrep.ScenarioError as e:
    assert "station.sep_lat_ft" in str(e), str(e)
try:
    unrep.run(s, profile="thesis-1997")
    raise AssertionError("an unknown profile was taken")
except unrep.ScenarioError as e:
    assert "thesis-1997" in str(e), str(e)

# -- The CLI's log, read into arrays, against Python's mcap reader.
mcap_path = out / "run.mcap"
log = unrep.read_log(str(mcap_path))
assert not log.truncated
counts, plant_x = {}, []
with open(mcap_path, "rb") as f:
    for schema, channel, message in make_reader(f).iter_messages():
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        if channel.topic == "/plant/state":
            plant_x.append(json.loads(message.data)["x_north_ft"])
assert {t: len(log[t]["sequence"]) for t in log.topics()} == counts, (log.topics(), counts)
assert np.array_equal(log["/plant/state"]["x_north_ft"], np.array(plant_x))
assert np.array_equal(log["/plant/state"]["x_north_ft"], x["plant.x_north_ft"]), "the log is the run"
assert np.array_equal(log["/plant/state"]["sequence"], np.arange(n))
phases = set(log.texts["/controller/command"]["phase"])
assert phases == {"approach", "station-keeping"}, phases



def by_mcap(path):
    """Every channel of the log at ``path`` by Python's mcap reader and
    json, flattened as read_log states it (numbers and booleans as floats,
    nested names joined by ".", lists and nulls left out, a missing field
    NaN or None), and each channel's JSON schema."""
    cols, texts, schemas = {}, {}, {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            t = channel.topic
            c, x = cols.setdefault(t, {"log_time_s": [], "sequence": []}), texts.setdefault(t, {})
            n = len(c["log_time_s"])
            c["log_time_s"].append(message.log_time * 1e-9)
            c["sequence"].append(float(message.sequence))
            schemas[t] = json.loads(schema.data) if schema and schema.encoding == "jsonschema" else None

            def walk(prefix, v):
                if isinstance(v, dict):
                    for k, w in v.items():
                        walk(f"{prefix}.{k}" if prefix else k, w)
                elif isinstance(v, bool) or isinstance(v, (int, float)):
                    col = c.setdefault(prefix, [])
                    col.extend([math.nan] * (n - len(col)))
                    col.append(float(v))
                elif isinstance(v, str):
                    col = x.setdefault(prefix, [])
                    col.extend([None] * (n - len(col)))
                    col.append(v)

            try:
                walk("", json.loads(message.data))
            except ValueError:
                pass
            for col in c.values():
                col.extend([math.nan] * (n + 1 - len(col)))
            for col in x.values():
                col.extend([None] * (n + 1 - len(col)))
    return cols, texts, schemas


def same_as_mcap(path):
    """read_log(path) equals by_mcap(path), channel by channel, field by
    field; every top-level field is one its channel's schema declares."""
    log = unrep.read_log(str(path))
    cols, texts, schemas = by_mcap(path)
    assert log.topics() == sorted(cols), (log.topics(), sorted(cols))
    for t in cols:
        assert sorted(log[t]) == sorted(cols[t]), (t, sorted(log[t]), sorted(cols[t]))
        for k, v in cols[t].items():
            assert np.array_equal(log[t][k], np.array(v), equal_nan=True), (t, k)
        assert {k: list(v) for k, v in log.texts[t].items()} == texts[t], t
        props = (schemas[t] or {}).get("properties")
        if props:
            fields = {k.split(".")[0] for k in list(cols[t]) + list(texts[t])} - {"log_time_s", "sequence"}
            assert fields <= set(props), (t, fields - set(props))
    return log


zlog = same_as_mcap(external.parent / "run.mcap")
assert len(zlog["/plant/state"]["sequence"]) == n
for fixture in ["two-ship-30s.mcap", "group-10s.mcap"]:
    old = same_as_mcap(root / "tests/fixtures/schema-v1" / fixture)
    assert len(old.topics()) > 5, old.topics()

# A log cut short (a killed recorder) is read up to where it ends.
cut = scratch / "cut.mcap"
data = mcap_path.read_bytes()
cut.write_bytes(data[: len(data) // 2])
short = unrep.read_log(str(cut))
assert short.truncated and 0 < len(short["/plant/state"]["sequence"]) < n

# pandas, where installed (the test installs it).
df = r.to_pandas()
assert df.index.name == "t_s" and len(df) == n and df["plant.x_north_ft"].iloc[-1] == x["plant.x_north_ft"][-1]


def cli_json(*args):
    """The CLI's JSON answer (``--out DIR``: the named file in it)."""
    o = subprocess.run([str(cli), *args], check=True, cwd=root, capture_output=True, text=True)
    return o.stdout


calm_path = root / "config/scenarios/unrep-calm.toml"

calm = unrep.Scenario.load(str(calm_path))

# -- A Python controller in process: the same hash as the same controller
# as an external process over zenoh (tests/python.rs ran it: argv[4]).
sys.path.insert(0, str(root / "nodes/controller-py"))
import unrep_controller  # noqa: E402  (the external node's own module)

by_zenoh = json.loads(external.read_text())
py_run = unrep.run(s, controller=unrep_controller.ConningOfficer)
assert py_run.state_hash == by_zenoh["state_hash"], (py_run.state_hash, by_zenoh["state_hash"])
assert py_run.summary["time_to_station_s"] == by_zenoh["time_to_station_s"]
assert [x["controller"] for x in py_run.summary["ships"]][1] == "external"
# It takes station in unrep-full and holds it, within the scenario's criteria.
assert py_run.summary["time_to_station_s"] is not None and py_run.summary["criteria"]["passed"], py_run.summary
assert py_run.summary["rms_lat_err_ft"] < 5.0, py_run.summary["rms_lat_err_ft"]

# In a campaign beside the built-in one: one row a seed, each the run's.
t0 = time.perf_counter()
mixed = unrep.campaign(s, controllers=["conning-officer", unrep_controller.ConningOfficer], seeds=[1, 2, 3], progress=False)
mixed_s = time.perf_counter() - t0
assert list(mixed.rows["controller"]) == ["conning-officer"] * 3 + ["ConningOfficer"] * 3, mixed.rows["controller"]
for row in mixed.rows[3:]:
    one = unrep.run(s, seed=int(row["seed"]), controller=unrep_controller.ConningOfficer).summary
    assert row["rms_lat_err_ft"] == one["rms_lat_err_ft"] and row["max_rudder_deg"] == one["max_rudder_deg"]


class Faulty(unrep_controller.ConningOfficer):
    def step(self, time_stamp, m):
        if time_stamp["step"] == 50:
            return 1 / 0
        return super().step(time_stamp, m)


try:
    unrep.run(calm, controller=Faulty)
    raise AssertionError("the controller's exception was swallowed")
except unrep.ControllerError as e:
    text = str(e)
    assert "receiver" in text and "step 50" in text and "2.50 s" in text, text
    assert isinstance(e.__cause__, ZeroDivisionError), repr(e.__cause__)

class Nan(unrep_controller.ConningOfficer):
    def step(self, time_stamp, m):
        c = super().step(time_stamp, m)
        if time_stamp["step"] == 20:
            c["rudder_cmd_deg"] = float("nan")
        return c


class Wrong(unrep_controller.ConningOfficer):
    def step(self, time_stamp, m):
        return "hard a-port" if time_stamp["step"] == 30 else super().step(time_stamp, m)


for bad, at, why in [(Nan, "step 20", "NaN"), (Wrong, "step 30", "hard a-port")]:
    try:
        unrep.run(calm, controller=bad)
        raise AssertionError(f"{bad.__name__}'s answer was taken")
    except unrep.ControllerError as e:
        assert at in str(e) and why in str(e) and "is no command" in str(e), str(e)

# -- Campaign, sweep and envelope: the CLI's JSON, figure for figure.
ticks = []
c = unrep.campaign(calm, seeds=range(1, 5), progress=lambda done, total: ticks.append((done, total)))
cli_json("campaign", str(calm_path), "--seeds", "1-4", "--out", str(scratch / "camp"))
assert c.data == json.loads((scratch / "camp/campaign.json").read_text())
assert len(c.rows) == 8 and list(c.rows["seed"]) == [1, 2, 3, 4] * 2
assert list(c.rows["controller"]) == ["conning-officer"] * 4 + ["station-keeper"] * 4
assert np.array_equal(c.rows["rms_lat_err_ft"], [x["rms_lat_err_ft"] for x in c.data["runs"]])
assert ticks[-1] == (8, 8) and all(a[0] < b[0] for a, b in zip(ticks, ticks[1:])), ticks
assert len(c.to_pandas()) == 8

w = unrep.sweep(calm, "station.sep_lat_ft=120..140:2", seeds=[1, 2], progress=False)
cli_json("sweep", str(calm_path), "--vary", "station.sep_lat_ft=120..140:2", "--seeds", "1,2",
         "--controllers", "conning-officer", "--out", str(scratch / "sweep"))
assert w.data == json.loads((scratch / "sweep/sweep.json").read_text())
assert list(w.rows["values.station.sep_lat_ft"]) == [120.0, 140.0], w.rows.dtype.names

e = unrep.envelope(calm, seeds=[1], step_deg=90.0, max_kn=20.0, tol_kn=5.0, progress=False)
cli_json("envelope", str(calm_path), "--seeds", "1", "--step-deg", "90", "--max-kn", "20", "--tol-kn", "5",
         "--out", str(scratch / "env"))
assert e.data == json.loads((scratch / "env/envelope.json").read_text())
assert list(e.rows["relative_deg"]) == [0.0, 90.0, 180.0, 270.0]

# -- The hull: derivatives and trials, as the CLI gives them.
hull = str(root / "config/hulls/rds2010.toml")
assert unrep.derive(hull) == json.loads(cli_json("derive", hull, "--json"))
fig, hist = unrep.maneuver(hull, "turning", 35.0, speed_kn=14.0)
assert fig == json.loads(cli_json("maneuver", "turning", hull, "--json"))
# The tactical diameter again, from the time history: the transfer where
# the heading has changed by 180 degrees (interpolated), over the length.
hc, across = np.abs(hist["heading_change_deg"]), np.abs(hist["across_ft"])
j = int(np.argmax(hc >= 180.0))
td = across[j - 1] + (across[j] - across[j - 1]) * (180.0 - hc[j - 1]) / (hc[j] - hc[j - 1])
assert abs(td - fig["tactical_diameter_ft"]) < 0.005 * fig["tactical_diameter_ft"], (td, fig["tactical_diameter_ft"])
imo, none = unrep.maneuver(hull, "imo", speed_kn=14.0)
assert none is None and imo == json.loads(cli_json("maneuver", "imo", hull, "--json"))

# -- Ctrl-C in a long campaign: KeyboardInterrupt soon after.
import signal  # noqa: E402

long = unrep.Scenario.load(str(full))
fired = []
threading.Timer(1.0, lambda: (fired.append(time.perf_counter()), signal.raise_signal(signal.SIGINT))).start()
try:
    unrep.campaign(long, controllers=["conning-officer"], seeds=range(1, 1001), progress=False)
    raise AssertionError("a 1000-run campaign ended before the interrupt")
except KeyboardInterrupt:
    late = time.perf_counter() - fired[0]
assert late < 3.0, f"KeyboardInterrupt {late:.2f} s after the signal"
print("ok", f"run {run_s:.3f} s, {len(inside)} ticks of another thread meanwhile; KeyboardInterrupt {late:.2f} s after SIGINT")
