#!/usr/bin/env python3
"""The peer of `unrep bench`: unrep's lockstep shape in HELICS 3 (pip install helics).

A broker and four value federates, plant, disturbance, sensor and controller, read what
unrep's nodes read (plant <- disturbance, controller; disturbance <- plant; sensor <- plant;
controller <- sensor), publish a 255-byte value each step and request the next time in steps
of 0.05 s: HELICS's conservative time coordination (what is published at t is read at t + dt,
the Jacobi coupling of unrep). It is the co-simulation a user would pick instead.

    helics_lock.py STEPS [CORE]        CORE: zmq (the default), tcp or ipc

Prints one JSON object on its last line: wall time per step from entering executing mode to the plant's last
step, and the CPU time of the broker and the federates per step.
"""
import json
import resource
import subprocess
import sys
import time

READS = {
    "plant": ["disturbance", "controller"],
    "disturbance": ["plant"],
    "sensor": ["plant"],
    "controller": ["sensor"],
}
DT_S = 0.05
PAYLOAD = b"u" * 255


def federate(name, steps, core):
    import helics as h

    info = h.helicsCreateFederateInfo()
    h.helicsFederateInfoSetCoreTypeFromString(info, core)
    h.helicsFederateInfoSetCoreInitString(info, "--federates=1")
    h.helicsFederateInfoSetTimeProperty(info, h.helics_property_time_delta, DT_S)
    fed = h.helicsCreateValueFederate(name, info)
    pub = h.helicsFederateRegisterGlobalPublication(fed, "out/" + name, h.helics_data_type_raw, "")
    inputs = [h.helicsFederateRegisterSubscription(fed, "out/" + r, "") for r in READS[name]]
    h.helicsFederateEnterExecutingMode(fed)
    start = time.perf_counter()
    for k in range(steps):
        for i in inputs:
            h.helicsInputGetBytes(i)
        h.helicsPublicationPublishBytes(pub, PAYLOAD)
        h.helicsFederateRequestTime(fed, (k + 1) * DT_S)
    wall_s = time.perf_counter() - start
    h.helicsFederateDisconnect(fed)
    h.helicsFederateFree(fed)
    return wall_s


def main():
    if sys.argv[1] == "federate":
        wall_s = federate(sys.argv[2], int(sys.argv[3]), sys.argv[4])
        if sys.argv[2] == "plant":
            print(wall_s)
        return
    steps = int(sys.argv[1])
    core = sys.argv[2] if len(sys.argv) > 2 else "zmq"
    broker_code = (
        "import helics as h, time\n"
        f"b = h.helicsCreateBroker({core!r}, '', '--federates={len(READS)}')\n"
        "while h.helicsBrokerIsConnected(b):\n"
        "    time.sleep(0.02)\n"
    )
    # HELICS logs to stdout: the broker's go nowhere, the federates' are read
    # for their one figure, this script's report is its last line.
    broker = subprocess.Popen([sys.executable, "-c", broker_code], stdout=subprocess.DEVNULL)
    time.sleep(0.5)
    feds = {
        n: subprocess.Popen(
            [sys.executable, __file__, "federate", n, str(steps), core],
            stdout=subprocess.PIPE,
            text=True,
        )
        for n in READS
    }
    out = {n: p.communicate(timeout=600)[0] for n, p in feds.items()}
    broker.wait(timeout=30)
    if any(p.returncode != 0 for p in feds.values()) or broker.returncode != 0:
        sys.exit("a HELICS process failed")
    wall_s = float(out["plant"].split()[-1])
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu_s = children.ru_utime + children.ru_stime
    print(json.dumps({
        "core": core,
        "steps": steps,
        "step_us": wall_s * 1e6 / steps,
        "cpu_us_per_step": cpu_s * 1e6 / steps,
        "helics_version": __import__("helics").helicsGetVersion(),
    }))


if __name__ == "__main__":
    main()
