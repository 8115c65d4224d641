"""Bad scenarios: every case of tests/fixtures/bad-scenarios.toml, which the
CLI's tests reject with exit 2 (tests/bad_input.rs), raises ScenarioError
naming the same words. The file says how a case is written."""

import pathlib

import pytest
from conftest import ROOT, scenario_path

import unrep

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

TABLE = tomllib.loads((ROOT / "tests/fixtures/bad-scenarios.toml").read_text())
CASES, VARIES = TABLE["case"], TABLE["vary"]
HULLS = ROOT / "config/hulls"


def edited(what: str, text: str, edits: list) -> str:
    for old, new in edits:
        assert old in text, f"{what}: `{old}` is in the file"
        text = text.replace(old, new, 1)
    return text


def write_case(case: dict, folder: pathlib.Path) -> pathlib.Path:
    """The case written as the CLI's tests write it: s.toml, and hull.toml with hull edits."""
    what = case["what"]
    text = edited(what, scenario_path(case["scenario"]).read_text(), case.get("edits", [])) + case.get("append", "")
    if "hull" in case:
        copy = folder / "hull.toml"
        copy.write_text(edited(what, (HULLS / case["hull"]).read_text(), case.get("hull_edits", [])))
        old = f'"../hulls/{case["hull"]}"'
        assert old in text, f"{what}: the scenario uses {case['hull']}"
        text = text.replace(old, f'"{copy}"', 1)
    path = folder / "s.toml"
    path.write_text(text.replace('"../hulls/', f'"{HULLS}/'))
    return path


def test_the_table_is_the_one_the_cli_runs():
    assert len(CASES) >= 25
    assert len({c["what"] for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c["what"] for c in CASES])
def test_a_bad_scenario_raises_scenario_error_naming_its_field(case, tmp_path):
    path = write_case(case, tmp_path)
    with pytest.raises(unrep.ScenarioError) as e:
        unrep.run(unrep.Scenario.load(str(path)))
    for word in case["want"]:
        assert word in str(e.value), f"{case['what']}: `{word}` not in: {e.value}"


def test_a_missing_hull_and_malformed_toml_name_their_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nduration_s = = 3\n')
    with pytest.raises(unrep.ScenarioError, match="line 2") as e:
        unrep.Scenario.load(str(bad))
    assert "bad.toml" in str(e.value)
    s = tmp_path / "s.toml"
    s.write_text(scenario_path("unrep-calm").read_text().replace("../hulls/rds2010.toml", str(tmp_path / "no-hull.toml")))
    with pytest.raises(unrep.ScenarioError, match="no-hull.toml"):
        unrep.Scenario.load(str(s))


@pytest.mark.parametrize("vary", VARIES, ids=[v["spec"] for v in VARIES])
def test_a_bad_sweep_key_or_value_raises_scenario_error_naming_it(vary, full):
    with pytest.raises(unrep.ScenarioError) as e:
        unrep.sweep(full, vary["spec"], seeds=[1], progress=False)
    for word in vary["want"]:
        assert word in str(e.value), f"{vary['spec']}: `{word}` not in: {e.value}"
