"""Runs unrep's FMUs with FMPy (a tool no one on this team wrote): validates
each model description, then steps the four FMUs with a Jacobi master
(every FMU steps from t to t + h on the inputs set at t; then every output
goes to the inputs the OSP system structure connects it to) and writes the
plant's outputs at every step as JSON lines.

Then checks FMU state: every FMU's state is taken at the middle step
(fmi2GetFMUstate, serialised and read back), the run goes on 20 steps, is
rolled back to that state and goes on again: the plant must repeat itself
exactly.

usage: fmi_master.py DIR STEPS OUT.jsonl
"""
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import fmpy
from fmpy.validation import validate_fmu
from fmpy.fmi2 import FMU2Slave

d, steps, out = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
ns = {"o": "http://opensimulationplatform.com/MSMI/OSPSystemStructure"}
osp = ET.parse(d / "OspSystemStructure.xml").getroot()
sims = {s.get("name"): d / s.get("source") for s in osp.find("o:Simulators", ns)}
conns = []
for c in osp.find("o:Connections", ns):
    a, b = c.findall("o:Variable", ns)
    conns.append((a.get("simulator"), a.get("name"), b.get("simulator"), b.get("name")))

fmus, vrs = {}, {}
for name, path in sims.items():
    problems = validate_fmu(str(path))
    if problems:
        sys.exit(f"{path}: {problems}")
    md = fmpy.read_model_description(str(path))
    vrs[name] = {v.name: v.valueReference for v in md.modelVariables}
    # Unzip beside the FMUs (the test's own temporary directory), so that
    # nothing is left in /tmp (an FMU of the test profile is about 14 MB).
    unzipped = fmpy.extract(str(path), unzipdir=str(d / f"{name}.unzipped"))
    f = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipped,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    fmus[name] = (f, float(md.defaultExperiment.stepSize))


def transfer():
    for src, sv, dst, dv in conns:
        x = fmus[src][0].getReal([vrs[src][sv]])
        fmus[dst][0].setReal([vrs[dst][dv]], x)


plant = fmus["plant"][0]
names = [n for n in vrs["plant"] if "." not in n]
h = fmus["plant"][1]
with open(out, "w") as o:
    def record(k):
        vals = plant.getReal([vrs["plant"][n] for n in names])
        o.write(json.dumps({"step": k, **dict(zip(names, vals))}) + "\n")

    def step(k):
        t = (k - 1) * h
        for f, _ in fmus.values():
            f.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        transfer()

    record(0)
    transfer()
    for k in range(1, steps + 1):
        step(k)
        record(k)
        if k == steps // 2:
            saved = {
                n: f.deSerializeFMUstate(f.serializeFMUstate(f.getFMUstate()))
                for n, (f, _) in fmus.items()
            }
            ahead = []
            for j in range(k + 1, k + 21):
                step(j)
                ahead.append(plant.getReal(list(vrs["plant"].values())[:8]))
            for n, (f, _) in fmus.items():
                f.setFMUstate(saved[n])
            again = []
            for j in range(k + 1, k + 21):
                step(j)
                again.append(plant.getReal(list(vrs["plant"].values())[:8]))
            if ahead != again:
                sys.exit("the rolled-back run did not repeat itself")
            for n, (f, _) in fmus.items():
                f.setFMUstate(saved[n])
for f, _ in fmus.values():
    f.terminate()
    f.freeInstance()
