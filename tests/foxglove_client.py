"""A Foxglove WebSocket client (subprotocol foxglove.sdk.v1) written from
the protocol's documentation, with the `websockets` package: connects
(retrying until the server is up), subscribes to every advertised channel and
records what arrives until the server closes the connection.

usage: foxglove_client.py URL OUT.json [--stall SECONDS] [--timeout SECONDS]

--stall: subscribe, then read nothing for that long (a viewer that hangs).
Writes {"server_info", "channels", "messages": [[topic, log_time_ns, payload]],
"times": [ns, ...]} to OUT.json.
"""
import json
import struct
import sys
import time

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect


def main():
    url, out = sys.argv[1], sys.argv[2]
    stall = float(sys.argv[sys.argv.index("--stall") + 1]) if "--stall" in sys.argv else 0.0
    timeout = float(sys.argv[sys.argv.index("--timeout") + 1]) if "--timeout" in sys.argv else 120.0
    t0 = time.time()
    while True:
        try:
            ws = connect(url, subprotocols=["foxglove.sdk.v1"], open_timeout=2, max_size=None).__enter__()
            break
        except (OSError, TimeoutError):
            if time.time() - t0 > 30:
                raise
            time.sleep(0.05)
    assert ws.subprotocol == "foxglove.sdk.v1", ws.subprotocol
    server_info, channels, subs = None, {}, {}
    messages, times = [], []
    next_sub = 1
    try:
        while time.time() - t0 < timeout:
            frame = ws.recv(timeout=timeout)
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg["op"] == "serverInfo":
                    server_info = msg
                elif msg["op"] == "advertise":
                    new = []
                    for ch in msg["channels"]:
                        channels[ch["id"]] = ch
                        subs[next_sub] = ch["id"]
                        new.append({"id": next_sub, "channelId": ch["id"]})
                        next_sub += 1
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                    if stall:
                        time.sleep(stall)
                        stall = 0.0
                continue
            op = frame[0]
            if op == 1:
                sub, log_time = struct.unpack_from("<IQ", frame, 1)
                topic = channels[subs[sub]]["topic"]
                messages.append([topic, log_time, frame[13:].decode()])
            elif op == 2:
                times.append(struct.unpack_from("<Q", frame, 1)[0])
    except (ConnectionClosed, TimeoutError):
        pass
    with open(out, "w") as f:
        json.dump({"server_info": server_info, "channels": list(channels.values()),
                   "messages": messages, "times": times}, f)


if __name__ == "__main__":
    main()
