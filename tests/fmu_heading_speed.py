"""A controller FMU written for the tests with pythonfmu, not a port of
unrep's: steer for the station's lateral line with a 600 ft look-ahead, a
PD helm, and a speed order from the distance to go, turned into torque with
a propeller-law feed-forward and a proportional speed loop. Inputs and
outputs are named as unrep's message fields, so `unrep run --controller
fmu:HeadingSpeed.fmu` maps them by name.

Built in the test with `pythonfmu build -f fmu_heading_speed.py`; with
RAISE_AT_S set (a class attribute the test edits) it raises in do_step
from that simulated time on.
"""
import math

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Real

FPS_PER_KN = 1.6878098571


class HeadingSpeed(Fmi2Slave):
    author = "unrep tests"
    description = "Heading-and-speed law for the UNREP approach (test FMU)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=900.0, step_size=0.05)
    RAISE_AT_S = None

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.sep_long_ft = -3000.0
        self.sep_lat_ft = 0.0
        self.heading_rad = 0.0
        self.surge_fps = 14.0 * FPS_PER_KN
        self.yaw_rate_rad_s = 0.0
        self.rudder_cmd_deg = 0.0
        self.torque_cmd_lbf_ft = 0.0
        self.speed_cmd_kn = 14.0
        self.heading_cmd_rad = 0.0
        for n in ["sep_long_ft", "sep_lat_ft", "heading_rad", "surge_fps", "yaw_rate_rad_s"]:
            self.register_variable(Real(n, causality=Fmi2Causality.input))
        for n in ["rudder_cmd_deg", "torque_cmd_lbf_ft", "speed_cmd_kn", "heading_cmd_rad"]:
            self.register_variable(Real(n, causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if self.RAISE_AT_S is not None and current_time >= self.RAISE_AT_S:
            raise RuntimeError(f"deliberate failure of the test FMU at t = {current_time:.2f} s")
        dx = 0.0 - self.sep_long_ft
        dy = 130.0 - self.sep_lat_ft
        psi_cmd = max(-0.26, min(0.26, math.atan2(dy, 600.0)))
        err_deg = math.degrees(psi_cmd - self.heading_rad)
        rate_deg = math.degrees(self.yaw_rate_rad_s)
        self.rudder_cmd_deg = max(-20.0, min(20.0, -2.0 * err_deg + 4.0 * rate_deg))
        self.speed_cmd_kn = 14.0 + max(-1.0, min(6.0, dx / 150.0))
        u_cmd = self.speed_cmd_kn * FPS_PER_KN
        q = 179000.0 * (self.speed_cmd_kn / 14.0) ** 2 + 100000.0 * (u_cmd - self.surge_fps)
        self.torque_cmd_lbf_ft = max(0.0, q)
        self.heading_cmd_rad = psi_cmd
        return True
