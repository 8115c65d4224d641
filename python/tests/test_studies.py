"""Campaign, sweep, envelope, derive and maneuver against the CLI's JSON; Ctrl-C and progress."""

import json
import signal
import threading
import time

import numpy as np
from conftest import scenario_path

import unrep


def test_a_campaign_gives_the_clis_campaign_json_and_calls_progress(calm, cli, tmp_path):
    ticks = []
    c = unrep.campaign(calm, seeds=range(1, 5), progress=lambda done, total: ticks.append((done, total)))
    cli("campaign", str(scenario_path("unrep-calm")), "--seeds", "1-4", "--out", str(tmp_path / "c"))
    assert c.data == json.loads((tmp_path / "c/campaign.json").read_text())
    assert list(c.rows["seed"]) == [1, 2, 3, 4] * 2
    assert list(c.rows["controller"]) == ["conning-officer"] * 4 + ["station-keeper"] * 4
    assert np.array_equal(c.rows["rms_lat_err_ft"], [x["rms_lat_err_ft"] for x in c.data["runs"]])
    assert ticks[-1] == (8, 8) and all(a[0] < b[0] for a, b in zip(ticks, ticks[1:])), ticks
    assert len(c.to_pandas()) == 8


def test_a_sweep_gives_the_clis_sweep_json(calm, cli, tmp_path):
    w = unrep.sweep(calm, "station.sep_lat_ft=120..140:2", seeds=[1, 2], progress=False)
    cli("sweep", str(scenario_path("unrep-calm")), "--vary", "station.sep_lat_ft=120..140:2", "--seeds", "1,2",
        "--controllers", "conning-officer", "--out", str(tmp_path / "w"))
    assert w.data == json.loads((tmp_path / "w/sweep.json").read_text())
    assert list(w.rows["values.station.sep_lat_ft"]) == [120.0, 140.0]


def test_an_envelope_gives_the_clis_envelope_json(calm, cli, tmp_path):
    e = unrep.envelope(calm, seeds=[1], step_deg=90.0, max_kn=20.0, tol_kn=5.0, progress=False)
    cli("envelope", str(scenario_path("unrep-calm")), "--seeds", "1", "--step-deg", "90", "--max-kn", "20",
        "--tol-kn", "5", "--out", str(tmp_path / "e"))
    assert e.data == json.loads((tmp_path / "e/envelope.json").read_text())
    assert list(e.rows["relative_deg"]) == [0.0, 90.0, 180.0, 270.0]


def test_derive_and_maneuver_give_the_clis_figures(root, cli):
    hull = str(root / "config/hulls/rds2010.toml")
    assert unrep.derive(hull) == json.loads(cli("derive", hull, "--json"))
    fig, hist = unrep.maneuver(hull, "turning", 35.0, speed_kn=14.0)
    assert fig == json.loads(cli("maneuver", "turning", hull, "--json"))
    # The tactical diameter again, from the time history: the transfer
    # where the heading has changed by 180 degrees, interpolated.
    hc, across = np.abs(hist["heading_change_deg"]), np.abs(hist["across_ft"])
    j = int(np.argmax(hc >= 180.0))
    td = across[j - 1] + (across[j] - across[j - 1]) * (180.0 - hc[j - 1]) / (hc[j] - hc[j - 1])
    assert abs(td - fig["tactical_diameter_ft"]) < 0.005 * fig["tactical_diameter_ft"]
    z, zh = unrep.maneuver(hull, "zigzag", 10.0, speed_kn=14.0)
    assert z == json.loads(cli("maneuver", "zigzag", hull, "--angle-deg", "10", "--json")) and len(zh["t_s"]) > 100
    imo, none = unrep.maneuver(hull, "imo", speed_kn=14.0)
    assert none is None and imo == json.loads(cli("maneuver", "imo", hull, "--json"))


def test_maneuver_runs_an_mmg_hull_at_its_approach_speed_to_either_side(root, cli):
    hull = str(root / "config/hulls/kvlcc2.toml")
    port, hist = unrep.maneuver(hull, "turning", -35.0)
    assert port == json.loads(cli("maneuver", "turning", hull, "--rudder-deg=-35", "--json"))
    assert port["profile"] == "mmg" and abs(port["speed_kn"] - 15.48) < 0.01
    # To port: the heading falls, the track goes to port.
    assert hist["heading_change_deg"][-1] < -700.0 and hist["across_ft"].min() < -3000.0
    # The yaw rate integrates to the heading change (trapezoids, from the
    # first sample); in a turn to port the ship drifts to starboard (beta < 0).
    t, r = hist["t_s"], hist["yaw_rate_deg_s"]
    turned = float(np.sum(0.5 * (r[1:] + r[:-1]) * np.diff(t)))
    assert abs(turned - (hist["heading_change_deg"][-1] - hist["heading_change_deg"][0])) < 0.5
    assert -25.0 < hist["drift_deg"][-1] < -10.0
    z, _ = unrep.maneuver(hull, "zigzag", 20.0)
    assert z == json.loads(cli("maneuver", "zigzag", hull, "--angle-deg", "20", "--json"))


def test_ctrl_c_stops_a_1000_run_campaign_at_once(full):
    fired = []

    def interrupt():
        fired.append(time.perf_counter())
        signal.raise_signal(signal.SIGINT)

    threading.Timer(1.0, interrupt).start()
    try:
        unrep.campaign(full, controllers=["conning-officer"], seeds=range(1, 1001), progress=False)
        raise AssertionError("a 1000-run campaign ended before the interrupt")
    except KeyboardInterrupt:
        late = time.perf_counter() - fired[0]
    print(f"KeyboardInterrupt {late:.2f} s after SIGINT")
    assert late < 3.0, late
