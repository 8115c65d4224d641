"""Runs the UNREP from unrep's FMUs in libcosim (no unrep process) and
plots the lateral separation the sensor measures, against the station.

    unrep fmu export all --scenario config/scenarios/unrep-full.toml --out out/fmus
    pip install libcosimpy matplotlib
    python docs/examples/fmi_libcosim_lateral.py out/fmus lateral.png [SECONDS]
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

fmus, png = sys.argv[1], sys.argv[2]
seconds = float(sys.argv[3]) if len(sys.argv) > 3 else 900.0
log_output_level(CosimLogLevel.WARNING)

ex = CosimExecution.from_osp_config_file(osp_path=fmus)
sensor = ex.slave_index_from_instance_name("sensor")
ref = {v.name.decode(): v.reference for v in ex.slave_variables(slave_index=sensor)}
steps = round(seconds / 0.05)
obs = CosimObserver.create_time_series(buffer_size=steps + 10)
ex.add_observer(observer=obs)
obs.start_time_series(
    slave_index=sensor,
    value_reference=ref["sep_lat_ft"],
    variable_type=CosimVariableType.REAL,
)
ex.step(step_count=steps)
times, _, values = obs.time_series_real_samples(
    slave_index=sensor, value_reference=ref["sep_lat_ft"], from_step=0, sample_count=steps
)
t = [x * 1e-9 for x in times]

plt.figure(figsize=(9, 4.5))
plt.plot(t, values, lw=0.6, label="measured lateral separation (sensor FMU)")
plt.axhline(130.0, color="k", lw=0.8, label="station, 130 ft")
plt.xlabel("time [s]")
plt.ylabel("lateral separation [ft]")
plt.title("unrep FMUs in libcosim: lateral separation")
plt.legend()
plt.tight_layout()
plt.savefig(png, dpi=100)
print(f"{png}: {len(values)} samples, last {values[-1]:.1f} ft at t = {t[-1]:.1f} s")
