"""Bad input for the NMEA bridge, as a broken or hostile device would send
it: from each of --clients connections, --per-client lines of every kind of
malformation (bad checksums, garbage, binary noise, overlong lines, unknown
sentences, out-of-range and inapplicable commands, and valid commands that
must be refused), paced under the bridge's flood budget; then one client
floods --flood-lines at --flood-rate lines a second. --intruder-deg: a
client that only sends valid ROR orders of that angle (to starboard) every
--intruder-every seconds until the bridge closes. Prints what was sent, by
kind, as JSON."""
import argparse
import json
import random
import threading
import time
from functools import reduce

from nmea_io import connect


def frame(body):
    return "$%s*%02X\r\n" % (body, reduce(lambda a, c: a ^ ord(c), body, 0))


def bad_line(rng, kind):
    if kind == "checksum":
        good = frame("IIROR,%.1f,A,,V,B" % rng.uniform(-30, 30))
        return good[:-4] + ("%02X" % ((int(good[-4:-2], 16) + 1) % 256)) + "\r\n"
    if kind == "garbage":
        return "".join(rng.choice("abcdefXYZ,.*$!0123456789 ") for _ in range(rng.randint(1, 60))).replace("$", "#").replace("!", "#") + "\r\n"
    if kind == "binary":
        return bytes(rng.randint(0x80, 0xFF) for _ in range(rng.randint(5, 60))) + b"\r\n"
    if kind == "overlong":
        return "$IIROR," + "9" * rng.randint(80, 3000) + "*00\r\n"
    if kind == "unknown":
        return frame("XX%s,%d" % (rng.choice(["FOO", "BAR", "QQQ", "ZZZ"]), rng.randint(0, 99)))
    if kind == "out_of_range":
        return frame(rng.choice(["IIROR,%d,A,,V,B" % rng.randint(91, 999), "IIROR,abc,A,,V,B", "IIPRC,%d,A,,V,,V,B,0" % rng.randint(101, 999)]))
    if kind == "unapplicable":
        return frame(rng.choice(["IIROR,5.0,V,,V,B", "IIPRC,-50,A,,V,,V,B,0", "IIETL,120000.00,O,12,,B,0"]))
    if kind == "command":
        return frame("IIROR,%.1f,A,,V,B" % rng.uniform(-10, 10))
    raise ValueError(kind)


KINDS = ["checksum", "garbage", "binary", "overlong", "unknown", "out_of_range", "unapplicable", "command"]


def malformed(addr, n, seed, sent, lock):
    rng = random.Random(seed)
    s = connect(addr)
    counts = dict.fromkeys(KINDS, 0)
    for i in range(n):
        k = KINDS[i % len(KINDS)]
        line = bad_line(rng, k)
        s.sendall(line if isinstance(line, bytes) else line.encode("latin-1"))
        counts[k] += 1
        if i % 40 == 39:
            time.sleep(0.1)  # 400 lines a second: under the bridge's flood budget
    time.sleep(0.5)
    s.close()
    with lock:
        for k, v in counts.items():
            sent[k] = sent.get(k, 0) + v


def flood(addr, n, rate, sent, lock):
    s = connect(addr)
    line = frame("IIROR,1.0,A,,V,B").encode()
    t0 = time.monotonic()
    for i in range(n):
        s.sendall(line)
        ahead = (i + 1) / rate - (time.monotonic() - t0)
        if ahead > 0:
            time.sleep(ahead)
    with lock:
        sent["flood"] = sent.get("flood", 0) + n
        sent["flood_s"] = time.monotonic() - t0
    time.sleep(0.5)
    s.close()


def wait_helm(addr):
    """Waits until the bridge's HTD echo says a device steers by rudder
    orders (mode R); returns the connection it read that on."""
    s = connect(addr)
    f = s.makefile("rb")
    for raw in f:
        p = raw.decode("ascii", "replace").split(",")
        if p[0].endswith("HTD") and len(p) > 4 and p[4] == "R":
            return s
    raise SystemExit("the bridge closed before a device took the helm")


def intruder(addr, deg, every, sent, lock):
    """Tries to take the helm from the device with its own rudder orders."""
    s = connect(addr)
    line = frame("IIROR,%.1f,A,,V,B" % deg).encode()
    n = 0
    try:
        while True:
            s.sendall(line)
            n += 1
            time.sleep(every)
    except OSError:
        pass
    with lock:
        sent["intruder"] = n


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("addr")
    ap.add_argument("--clients", type=int, default=0)
    ap.add_argument("--per-client", type=int, default=1000)
    ap.add_argument("--flood-lines", type=int, default=0)
    ap.add_argument("--flood-rate", type=float, default=5000)
    ap.add_argument("--intruder-deg", type=float)
    ap.add_argument("--intruder-every", type=float, default=0.05)
    ap.add_argument("--after-helm", action="store_true", help="start once a device steers (HTD mode R)")
    a = ap.parse_args()
    if a.after_helm:
        wait_helm(a.addr)
    sent, lock = {}, threading.Lock()
    ts = [threading.Thread(target=malformed, args=(a.addr, a.per_client, i, sent, lock)) for i in range(a.clients)]
    if a.flood_lines:
        ts.append(threading.Thread(target=flood, args=(a.addr, a.flood_lines, a.flood_rate, sent, lock)))
    if a.intruder_deg is not None:
        ts.append(threading.Thread(target=intruder, args=(a.addr, a.intruder_deg, a.intruder_every, sent, lock)))
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    print(json.dumps(sent))


if __name__ == "__main__":
    main()
