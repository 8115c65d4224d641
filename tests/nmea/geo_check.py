"""Checks unrep's WGS-84 placement against geographiclib (Karney's own Python
package): for each case, the point Geodesic.WGS84.Direct gives from the
origin along azimuth atan2(east, north) over hypot(north, east), and the
distance between it and unrep's latitude and longitude (Geodesic.Inverse).
Reads JSON cases on stdin, prints {"cases", "max_error_m", "worst"}."""
import json
import math
import sys

from geographiclib.geodesic import Geodesic

g = Geodesic.WGS84
worst, max_err = None, 0.0
cases = json.load(sys.stdin)
for c in cases:
    n, e = c["north_m"], c["east_m"]
    d = g.Direct(c["lat0"], c["lon0"], math.degrees(math.atan2(e, n)), math.hypot(n, e))
    err = g.Inverse(d["lat2"], d["lon2"], c["lat"], c["lon"])["s12"]
    if err >= max_err:
        max_err, worst = err, dict(c, want_lat=d["lat2"], want_lon=d["lon2"])
print(json.dumps({"cases": len(cases), "max_error_m": max_err, "worst": worst}))
