#!/usr/bin/env python3
"""Reads an unrep run.mcap with the Python `mcap` package and prints a JSON
report: messages per topic, schema encodings, metadata keys, first and last
plant states. Used by tests/zenoh_runs.rs to check the log outside Rust."""
import json
import sys

from mcap.reader import make_reader

with open(sys.argv[1], "rb") as f:
    reader = make_reader(f)
    summary = reader.get_summary()
    counts, schemas, plant = {}, {}, []
    for schema, channel, message in reader.iter_messages(log_time_order=True):
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        schemas[channel.topic] = [schema.name, schema.encoding, channel.message_encoding,
                                  json.loads(schema.data)["type"]]
        obj = json.loads(message.data)  # every message is JSON
        if channel.topic == "/plant/state":
            plant.append((message.log_time, obj["time"]["t_ns"], obj["x_north_ft"], obj["y_east_ft"]))
    meta = {}
    for m in reader.iter_metadata():
        meta[m.name] = sorted(m.metadata.keys())
    print(json.dumps({
        "counts": counts,
        "schemas": schemas,
        "metadata": meta,
        "statistics_messages": summary.statistics.message_count if summary and summary.statistics else None,
        "plant_first": plant[0] if plant else None,
        "plant_last": plant[-1] if plant else None,
        "log_time_is_sim_time": all(p[0] == p[1] for p in plant),
    }))
