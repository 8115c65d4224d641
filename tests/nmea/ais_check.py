"""Decodes unrep's AIS sentences with pyais and compares every field with
what unrep meant to encode. Reads JSON [{"lines": [...], "want": {...}}] on
stdin; prints the mismatches (an empty list when every field agrees)."""
import json
import sys

import pyais

bad = []
cases = json.load(sys.stdin)
for c in cases:
    m = pyais.decode(*c["lines"]).asdict(enum_as_int=True)
    for k, want in c["want"].items():
        got = m.get(k)
        if isinstance(want, float):
            # pyais rounds latitude and longitude to 6 decimals.
            tol = 1e-6 if k in ("lat", "lon") else 1e-9
            ok = got is not None and abs(float(got) - want) <= tol
        elif isinstance(want, str):
            ok = str(got).rstrip("@ ") == want
        else:
            ok = got == want or (hasattr(got, "value") and got.value == want)
        if not ok:
            bad.append({"lines": c["lines"], "field": k, "want": want, "got": str(got)})
print(json.dumps({"cases": len(cases), "mismatches": bad[:20]}))
