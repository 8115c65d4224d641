"""What the Python devices of tests/nmea.rs share: reaching the bridge."""
import socket
import time


def connect(addr, tries=600, wait_s=0.05):
    """A TCP connection to HOST:PORT, tried until the bridge listens."""
    host, port = addr.rsplit(":", 1)
    for _ in range(tries):
        try:
            return socket.create_connection((host, int(port)))
        except OSError:
            time.sleep(wait_s)
    raise SystemExit("no bridge at " + addr)
