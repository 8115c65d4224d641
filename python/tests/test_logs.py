"""read_log against Python's mcap reader (not ours) and the logs' own JSON schemas."""

import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader

import unrep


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
                elif isinstance(v, (bool, int, float)):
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
    assert log.topics() == sorted(cols)
    for t in cols:
        assert sorted(log[t]) == sorted(cols[t]), t
        for k, v in cols[t].items():
            assert np.array_equal(log[t][k], np.array(v), equal_nan=True), (t, k)
        assert {k: list(v) for k, v in log.texts[t].items()} == texts[t], t
        props = (schemas[t] or {}).get("properties")
        if props:
            fields = {k.split(".")[0] for k in list(cols[t]) + list(texts[t])} - {"log_time_s", "sequence"}
            assert fields <= set(props), (t, fields - set(props))
    return log


def test_a_zenoh_runs_log_reads_as_the_mcap_package_reads_it(external):
    log = same_as_mcap(external.parent / "run.mcap")
    assert not log.truncated
    assert np.array_equal(log["/plant/state"]["sequence"], np.arange(18001))


@pytest.mark.parametrize("fixture", ["two-ship-30s.mcap", "group-10s.mcap"])
def test_logs_of_the_first_schema_read_too(root, fixture):
    log = same_as_mcap(root / "tests/fixtures/schema-v1" / fixture)
    assert len(log.topics()) > 5


def test_the_clis_log_is_the_run(full_by_cli, full_run):
    log = unrep.read_log(str(full_by_cli / "run.mcap"))
    assert np.array_equal(log["/plant/state"]["x_north_ft"], full_run.series()["plant.x_north_ft"])
    assert set(log.texts["/controller/command"]["phase"]) == {"approach", "station-keeping"}


def test_a_log_cut_short_reads_to_where_it_ends(full_by_cli, tmp_path):
    data = (full_by_cli / "run.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    log = unrep.read_log(str(cut))
    assert log.truncated and 0 < len(log["/plant/state"]["sequence"]) < 18001
