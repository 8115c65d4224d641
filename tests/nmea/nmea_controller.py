"""A third-party UNREP controller that speaks only NMEA 0183, as a bench
autopilot or a conning aid would: it reads the own ship's RMC, HDT and ROT
(pynmea2) and the supply ship's AIS position reports (pyais), and steers
with ROR rudder orders and PRC engine orders (pynmeagps). It knows nothing
of unrep but the station it is told to keep.

usage: nmea_controller.py HOST:PORT --station-lat-ft 130 --full-ahead-kn 25
                          [--supply-mmsi N] [--also HOST:PORT --also-after-s S]
The supply (control) ship is the AIS target whose MMSI is --supply-mmsi
(every other target is ignored). --also sends every order to a second
bridge too, from S s of wall time on (one conning station trying the
other's helm). Runs until the bridge closes the connection; prints what it
did as JSON.
"""
import argparse
import json
import math
import time

import pyais
import pynmea2
from pynmeagps import GET, NMEAMessage

from nmea_io import connect

FT_PER_M = 1 / 0.3048
KN = 1852 / 3600  # m/s per knot


def metres_per_degree(lat_deg):
    """WGS-84 metres per degree of latitude and of longitude at lat_deg."""
    a, e2 = 6378137.0, 6.69437999014e-3
    s = math.sin(math.radians(lat_deg)) ** 2
    m = a * (1 - e2) / (1 - e2 * s) ** 1.5
    n = a / math.sqrt(1 - e2 * s)
    return math.radians(1) * m, math.radians(1) * n * math.cos(math.radians(lat_deg))


def clamp(x, lo, hi):
    return max(lo, min(hi, x))


class Conning:
    def __init__(self, station_lat_ft, station_long_ft, full_ahead_kn):
        self.station = (station_long_ft, station_lat_ft)
        self.full = full_ahead_kn
        self.own = None  # (lat, lon, sog_kn, t)
        self.heading = None
        self.rot_deg_s = 0.0
        self.supply = None  # (lat, lon, sog_kn, cog_deg, t of report)
        self.prev = None
        self.sent = 0
        # Integral of the lateral error once alongside [ft s]: what holds
        # the ship against a steady set (the suction toward the supply ship).
        self.int_lat = 0.0
        self.prev_t = None

    def separation_ft(self, t):
        """Own position relative to the supply ship along its course (ahead)
        and across it (to starboard) [ft], the supply dead-reckoned to t."""
        slat, slon, ssog, scog, st = self.supply
        mlat, mlon = metres_per_degree(slat)
        dt = t - st
        c = math.radians(scog)
        sn, se = ssog * KN * dt * math.cos(c), ssog * KN * dt * math.sin(c)
        dn = (self.own[0] - slat) * mlat - sn
        de = (self.own[1] - slon) * mlon - se
        return (dn * math.cos(c) + de * math.sin(c)) * FT_PER_M, (-dn * math.sin(c) + de * math.cos(c)) * FT_PER_M

    def orders(self, t):
        """Rudder (negative to port, IEC) and engine lever [%] at time t."""
        lon_ft, lat_ft = self.separation_ft(t)
        v_lon = v_lat = 0.0
        if self.prev is not None and t > self.prev[0]:
            v_lon = (lon_ft - self.prev[1]) / (t - self.prev[0])
            v_lat = (lat_ft - self.prev[2]) / (t - self.prev[0])
        self.prev = (t, lon_ft, lat_ft)
        course = self.supply[3]
        e_lat = self.station[1] - lat_ft
        e_lon = self.station[0] - lon_ft
        # Keep clear abeam until the bow is past the supply ship's stern:
        # aim wide (station + 100 ft) while far astern.
        aim = e_lat + (math.copysign(100.0, self.station[1]) if lon_ft < -1200 else 0.0)
        if abs(e_lon) < 200.0 and self.prev_t is not None:
            self.int_lat = clamp(self.int_lat + e_lat * (t - self.prev_t), -2000.0, 2000.0)
        self.prev_t = t
        offset = clamp(0.04 * aim + 0.0008 * self.int_lat - 1.5 * v_lat, -12.0, 12.0)
        want = course + offset
        err = (want - self.heading + 540) % 360 - 180
        rudder = clamp(2.0 * err - 25.0 * self.rot_deg_s, -20.0, 20.0)
        # Closing speed wanted from the distance to go, held by feedback on the measured one.
        v_des = clamp(e_lon / 150.0, -3.0, 6.0) * 1.0
        v_rel_kn = v_lon / FT_PER_M / KN
        speed = clamp(self.supply[2] + v_des + 1.5 * (v_des - v_rel_kn), 1.0, self.full)
        return rudder, 100.0 * speed / self.full, lon_ft, lat_ft


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("addr")
    ap.add_argument("--station-lat-ft", type=float, default=130.0)
    ap.add_argument("--station-long-ft", type=float, default=0.0)
    ap.add_argument("--full-ahead-kn", type=float, default=25.0)
    ap.add_argument("--supply-mmsi", type=int, default=369970187)
    ap.add_argument("--also")
    ap.add_argument("--also-after-s", type=float, default=5.0)
    a = ap.parse_args()
    s = connect(a.addr)
    started = time.monotonic()
    also, also_sent = None, 0
    c = Conning(a.station_lat_ft, a.station_long_ft, a.full_ahead_kn)
    f = s.makefile("rb")
    last = None
    for raw in f:
        line = raw.decode("ascii", "replace").strip()
        if line.startswith("!AIVDM,1,1"):
            m = pyais.decode(line)
            if m.msg_type == 1 and m.mmsi == a.supply_mmsi:
                t = c.own[3] if c.own else 0.0
                c.supply = (m.lat, m.lon, m.speed, m.course, t)
            continue
        if not line.startswith("$"):
            continue
        try:
            msg = pynmea2.parse(line)
        except pynmea2.ParseError:
            continue
        kind = msg.sentence_type
        if kind == "HDT":
            c.heading = float(msg.heading)
        elif kind == "ROT":
            c.rot_deg_s = float(msg.rate_of_turn) / 60.0
        elif kind == "RMC":
            t = msg.timestamp.hour * 3600 + msg.timestamp.minute * 60 + msg.timestamp.second + msg.timestamp.microsecond * 1e-6
            c.own = (msg.latitude, msg.longitude, float(msg.spd_over_grnd), t)
            if c.supply is None or c.heading is None:
                continue
            rudder, lever, lon_ft, lat_ft = c.orders(t)
            ror = NMEAMessage("II", "ROR", GET, stbdrudderorder=round(rudder, 1), stbdrudderstatus="A",
                              portrudderorder="", portrudderstatus="V", operatinglocind="B")
            prc = NMEAMessage("II", "PRC", GET, leverdmdpos=round(lever, 1), leverdmdstatus="A",
                              rpmdemand="", rpmdemandstatus="V", pitchdmd="", pitchmode="V",
                              operatinglocind="B", engineshaftnum=0)
            s.sendall(ror.serialize() + prc.serialize())
            c.sent += 2
            if a.also and also is None and time.monotonic() - started >= a.also_after_s:
                also = connect(a.also)
            if also is not None:
                try:
                    also.sendall(ror.serialize() + prc.serialize())
                    also_sent += 2
                except OSError:
                    pass
            last = {"t": t, "sep_long_ft": lon_ft, "sep_lat_ft": lat_ft, "rudder": rudder, "lever": lever}
    print(json.dumps({"sent": c.sent, "also_sent": also_sent, "int_lat": c.int_lat, "last": last}))


if __name__ == "__main__":
    main()
