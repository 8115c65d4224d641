"""A controller written in Python, in process, under the external node's contract."""

import json

import pytest
import unrep_controller  # nodes/controller-py: the external node's own module (conftest puts it on the path)

import unrep


def test_it_gives_the_hash_of_the_same_controller_over_zenoh_and_takes_station(full, external):
    by_zenoh = json.loads(external.read_text())
    r = unrep.run(full, controller=unrep_controller.ConningOfficer)
    assert r.state_hash == by_zenoh["state_hash"]
    assert r.summary["time_to_station_s"] == by_zenoh["time_to_station_s"]
    assert r.summary["ships"][1]["controller"] == "external"
    assert r.summary["time_to_station_s"] is not None and r.summary["criteria"]["passed"], r.summary
    assert r.summary["rms_lat_err_ft"] < 5.0


def test_a_campaign_takes_it_beside_a_built_in_one(full):
    c = unrep.campaign(full, controllers=["conning-officer", unrep_controller.ConningOfficer], seeds=[1, 2, 3], progress=False)
    assert list(c.rows["controller"]) == ["conning-officer"] * 3 + ["ConningOfficer"] * 3
    for row in c.rows[3:]:
        one = unrep.run(full, seed=int(row["seed"]), controller=unrep_controller.ConningOfficer).summary
        assert (row["rms_lat_err_ft"], row["max_rudder_deg"]) == (one["rms_lat_err_ft"], one["max_rudder_deg"])


class Raises(unrep_controller.ConningOfficer):
    def step(self, time_stamp, m):
        return 1 / 0 if time_stamp["step"] == 50 else super().step(time_stamp, m)


class Nan(unrep_controller.ConningOfficer):
    def step(self, time_stamp, m):
        c = super().step(time_stamp, m)
        if time_stamp["step"] == 20:
            c["rudder_cmd_deg"] = float("nan")
        return c


class Wrong(unrep_controller.ConningOfficer):
    def step(self, time_stamp, m):
        return "hard a-port" if time_stamp["step"] == 30 else super().step(time_stamp, m)


def test_an_exception_in_it_names_ship_step_and_time(calm):
    with pytest.raises(unrep.ControllerError) as e:
        unrep.run(calm, controller=Raises)
    assert all(w in str(e.value) for w in ["receiver", "step 50", "2.50 s"]), str(e.value)
    assert isinstance(e.value.__cause__, ZeroDivisionError)


@pytest.mark.parametrize("bad,at,why", [(Nan, "step 20", "NaN"), (Wrong, "step 30", "hard a-port")])
def test_an_answer_that_is_no_command_is_refused(calm, bad, at, why):
    with pytest.raises(unrep.ControllerError) as e:
        unrep.run(calm, controller=bad)
    assert at in str(e.value) and why in str(e.value) and "is no command" in str(e.value), str(e.value)


def test_one_object_for_two_ships_is_refused(root):
    group = unrep.Scenario.load(str(root / "config/scenarios/unrep-group.toml"))
    with pytest.raises(unrep.ScenarioError, match="factory"):
        unrep.run(group, controller=type("One", (), {"step": lambda self, t, m: {}})())


def test_a_sweep_takes_it_and_its_outcome_is_the_mean_of_its_runs(calm):
    sw = unrep.sweep(calm, "station.sep_lat_ft=120..140:2", controllers=["conning-officer", unrep_controller.ConningOfficer], seeds=[1, 2], progress=False)
    assert sw.data["controllers"] == ["conning-officer", "ConningOfficer"]
    for v in sw.data["variants"]:
        built_in, mine = v["outcomes"]
        assert (built_in["controller"], mine["controller"], mine["runs"]) == ("conning-officer", "ConningOfficer", 2)
        x = v["values"]["station.sep_lat_ft"]
        runs = [unrep.run(calm.with_(station__sep_lat_ft=x), seed=k, controller=unrep_controller.ConningOfficer).summary for k in (1, 2)]
        assert mine["rms_lat_err_ft_mean"] == pytest.approx(sum(r["rms_lat_err_ft"] for r in runs) / 2, rel=1e-12)
        assert mine["reached"] == sum(r["time_to_station_s"] is not None for r in runs)
        assert mine["passed"] == sum(r["criteria"]["passed"] for r in runs)
    # nodes/controller-py's conning officer is the built-in one's law in Python
    # (its arithmetic in another order: the figures agree to rounding).
    for v in sw.data["variants"]:
        built_in, mine = v["outcomes"]
        for k, w in built_in.items():
            if k != "controller":
                assert mine[k] == (pytest.approx(w, rel=1e-9) if isinstance(w, float) else w), k


class Interrupted(unrep_controller.ConningOfficer):
    def step(self, time_stamp, m):
        if time_stamp["step"] == 40:
            raise KeyboardInterrupt
        return super().step(time_stamp, m)


def test_ctrl_c_inside_its_call_is_keyboard_interrupt_not_a_controller_error(calm):
    with pytest.raises(KeyboardInterrupt):
        unrep.run(calm, controller=Interrupted)
