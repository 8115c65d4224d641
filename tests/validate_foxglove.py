"""Validates every message of a run.mcap whose schema is one of Foxglove's
well-known types against Foxglove's published JSON schema for it.

usage: validate_foxglove.py SCHEMAS.json RUN.mcap
SCHEMAS.json: {"foxglove.SceneUpdate": {...}, ...}. Prints {topic: count}.
"""
import json
import sys

import jsonschema
from mcap.reader import make_reader


def main():
    schemas = json.load(open(sys.argv[1]))
    validators = {k: jsonschema.Draft7Validator(v) for k, v in schemas.items()}
    counts = {}
    with open(sys.argv[2], "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            v = validators.get(schema.name)
            if v is None:
                continue
            doc = json.loads(message.data)
            errors = sorted(v.iter_errors(doc), key=str)
            if errors:
                sys.exit(f"{channel.topic} at {message.log_time} ns: {errors[0].message} at {list(errors[0].path)}")
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    print(json.dumps(counts))


if __name__ == "__main__":
    main()
