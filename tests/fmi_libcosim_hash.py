"""Runs every FMU of `unrep fmu export all` in libcosim (libcosimpy) from
its OspSystemStructure.xml, with no unrep process, and prints the run's
state hash as unrep defines it (docs/protocol.md, "State hash"): SHA-256
over every step k = 0..N and every node in the run's order (the
simulators in the structure's order): k as u64 little endian, then each
output of the node as the IEEE-754 bits of its f64, little endian, in
value-reference order (the contract's field order).

usage: fmi_libcosim_hash.py DIR STEPS
"""
import hashlib
import json
import struct
import sys
import xml.etree.ElementTree as ET

from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

log_output_level(CosimLogLevel.WARNING)
d, steps = sys.argv[1], int(sys.argv[2])
ns = {"o": "http://opensimulationplatform.com/MSMI/OSPSystemStructure"}
names = [s.get("name") for s in ET.parse(f"{d}/OspSystemStructure.xml").getroot().iterfind(".//o:Simulator", ns)]
ex = CosimExecution.from_osp_config_file(osp_path=d)
obs = CosimObserver.create_time_series(buffer_size=steps + 10)
ex.add_observer(observer=obs)
outputs = {}
for n in names:
    i = ex.slave_index_from_instance_name(n)
    outs = sorted((v for v in ex.slave_variables(slave_index=i) if b"." not in v.name), key=lambda v: v.reference)
    outputs[n] = (i, outs)
    for v in outs:
        obs.start_time_series(slave_index=i, value_reference=v.reference, variable_type=CosimVariableType.REAL)
ex.step(step_count=steps)
series = {}
for n, (i, outs) in outputs.items():
    series[n] = []
    for v in outs:
        # Asked from step 0, libcosim (libcosimpy 0.0.x) gives one sample
        # fewer than it holds (0..N-1 of 0..N; nothing for a count of 1);
        # from step 1 it gives 1..N: the union is every step.
        s = {}
        for first, count in ((0, steps + 1), (1, steps)):
            _, step_numbers, values = obs.time_series_real_samples(
                slave_index=i, value_reference=v.reference, from_step=first, sample_count=count
            )
            s.update(zip(step_numbers, values))
        series[n].append(s)
h = hashlib.sha256()
for k in range(0, steps + 1):
    for n in names:
        h.update(struct.pack("<Q", k))
        for s in series[n]:
            h.update(struct.pack("<d", s[k]))
print(json.dumps({"simulators": names, "state_hash": h.hexdigest()}))
