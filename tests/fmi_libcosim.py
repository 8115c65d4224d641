"""Runs unrep's FMUs in libcosim (the Open Simulation Platform's master,
through libcosimpy), from the OspSystemStructure.xml `unrep fmu export all`
writes, with no unrep process: N steps of its fixed-step algorithm, then
prints the plant's outputs as JSON.

usage: fmi_libcosim.py DIR STEPS
"""
import json
import sys

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

log_output_level(CosimLogLevel.WARNING)

d, steps = sys.argv[1], int(sys.argv[2])
ex = CosimExecution.from_osp_config_file(osp_path=d)
obs = CosimObserver.create_last_value()
ex.add_observer(observer=obs)
plant = ex.slave_index_from_instance_name("plant")
variables = [v for v in ex.slave_variables(slave_index=plant) if b"." not in v.name]
ex.step(step_count=steps)
vals = obs.last_real_values(
    slave_index=plant, variable_references=[v.reference for v in variables]
)
print(json.dumps({v.name.decode(): x for v, x in zip(variables, vals)}))
