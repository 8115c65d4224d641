"""Runs unrep's FMUs in libcosim (the Open Simulation Platform's master,
through libcosimpy), from the OspSystemStructure.xml `unrep fmu export all`
writes, with no unrep process: N steps of its fixed-step algorithm, with a
time-series observer on every output of the plant; prints one JSON line
per step (step 1 to N) with the plant's outputs.

usage: fmi_libcosim.py DIR STEPS
"""
import json
import sys

from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

log_output_level(CosimLogLevel.WARNING)
d, steps = sys.argv[1], int(sys.argv[2])
ex = CosimExecution.from_osp_config_file(osp_path=d)
obs = CosimObserver.create_time_series(buffer_size=steps + 10)
ex.add_observer(observer=obs)
plant = ex.slave_index_from_instance_name("plant")
variables = [v for v in ex.slave_variables(slave_index=plant) if b"." not in v.name]
for v in variables:
    obs.start_time_series(
        slave_index=plant, value_reference=v.reference, variable_type=CosimVariableType.REAL
    )
ex.step(step_count=steps)
series = {}
for v in variables:
    _, step_numbers, values = obs.time_series_real_samples(
        slave_index=plant, value_reference=v.reference, from_step=1, sample_count=steps
    )
    series[v.name.decode()] = dict(zip(step_numbers, values))
for k in range(1, steps + 1):
    print(json.dumps({"step": k, **{n: s[k] for n, s in series.items()}}))
