"""The MMG plant against shipmmg (github.com/ShipMMG/shipmmg, PyPI 0.0.11),
an implementation of the same MMG standard method by others.

    python tests/mmg_shipmmg.py UNREP_CLI HULL.toml

HULL is an MMG hull file whose set both codes model alike: shipmmg takes
the wake in manoeuvring as w_P0 exp(-4 beta_P^2) and the drift at G, the
MMG standard method (and unrep) as (1 - w_P0)[1 + (1 - exp(-C_1|beta_P|))
(C_2 - 1)] and at midship; with w_P0 = 0, C_2 = 1 and x_G = 0 the two are
the same equations. It runs the turning circles at +-35 deg and the zigzags
10/10 and 20/20 to both sides in both codes and prints one JSON line per
trial with both figures; tests/maneuvers.rs asserts on them.
"""

import json
import subprocess
import sys
import tomllib

import numpy as np
from shipmmg.mmg_3dof import Mmg3DofBasicParams, Mmg3DofManeuveringParams, simulate_mmg_3dof

cli, hull = sys.argv[1], sys.argv[2]
m = tomllib.load(open(hull, "rb"))["mmg"]
rho, L, d = m["water_density_kg_m3"], m["length_m"], m["draft_m"]
mass = rho * m["displacement_m3"]
q = 0.5 * rho * L * L * d
p, r, h, a = m["propeller"], m["rudder"], m["hull"], m["added_mass"]
basic = Mmg3DofBasicParams(
    L_pp=L, B=m["beam_m"], d=d, x_G=m["lcg_m"], D_p=p["diameter_m"], m=mass,
    I_zG=mass * (m["yaw_gyradius_fraction_l"] * L) ** 2, A_R=r["area_m2"],
    η=p["diameter_m"] / r["span_m"], m_x=a["m_x"] * q, m_y=a["m_y"] * q, J_z=a["j_z"] * q * L * L,
    f_α=r["lift_gradient"], ϵ=r["wake_ratio"], t_R=r["resistance_deduction"], x_R=r["x_r"] * L,
    a_H=r["force_increase"], x_H=r["x_h"] * L, γ_R_minus=r["gamma_negative"], γ_R_plus=r["gamma_positive"],
    l_R=r["l_r"], κ=r["kappa"], t_P=p["thrust_deduction"], w_P0=p["wake_straight"], x_P=p["x_p"],
)
man = Mmg3DofManeuveringParams(
    k_0=p["kt"][0], k_1=p["kt"][1], k_2=p["kt"][2], R_0_dash=h["r_0"],
    X_vv_dash=h["x_vv"], X_vr_dash=h["x_vr"], X_rr_dash=h["x_rr"], X_vvvv_dash=h["x_vvvv"],
    Y_v_dash=h["y_v"], Y_r_dash=h["y_r"], Y_vvv_dash=h["y_vvv"], Y_vvr_dash=h["y_vvr"],
    Y_vrr_dash=h["y_vrr"], Y_rrr_dash=h["y_rrr"], N_v_dash=h["n_v"], N_r_dash=h["n_r"],
    N_vvv_dash=h["n_vvv"], N_vvr_dash=h["n_vvr"], N_vrr_dash=h["n_vrr"], N_rrr_dash=h["n_rrr"],
)
u0, n, rate = m["approach_speed_m_s"], m["propeller_rps"], np.radians(m["rudder_rate_deg_s"])
dt = 0.05


def ours(*args):
    o = subprocess.run([cli, "maneuver", *args, "--json", hull], capture_output=True, text=True, check=True)
    return json.loads(o.stdout)


def at_heading(psi_deg, values, deg):
    """`values` where |heading change| first reaches `deg`, interpolated."""
    k = int(np.argmax(np.abs(psi_deg) >= deg))
    a0, a1 = abs(psi_deg[k - 1]), abs(psi_deg[k])
    return values[k - 1] + (deg - a0) / (a1 - a0) * (values[k] - values[k - 1])


def turning(rudder_deg):
    t = np.arange(0.0, 600.0, dt)
    delta = np.sign(rudder_deg) * np.minimum(rate * t, np.radians(abs(rudder_deg)))
    sol = simulate_mmg_3dof(basic, man, t, delta, np.full(len(t), n), u0=u0, ρ=rho, rtol=1e-8, atol=1e-10)
    _, _, _, x, y, psi, _, _ = sol.sol(t)
    psi_deg = np.degrees(psi)
    last = (np.abs(psi_deg) >= 360.0) & (np.abs(psi_deg) <= 720.0)
    return {
        "advance_l": at_heading(psi_deg, x, 90.0) / L,
        "transfer_l": abs(at_heading(psi_deg, y, 90.0)) / L,
        "tactical_diameter_l": abs(at_heading(psi_deg, y, 180.0)) / L,
        "steady_turning_diameter_l": (y[last].max() - y[last].min()) / L,
    }


def zigzag(angle_deg):
    """shipmmg's equations (simulate_mmg_3dof) stage by stage: each execute
    starts the next solve from the state where the heading reached it.
    (shipmmg's own zigzag_test_mmg_3dof passes no tolerances to solve_ivp,
    whose default rtol = 1e-3 moves the overshoots by up to 1 deg.)"""
    a, side = np.radians(abs(angle_deg)), np.sign(angle_deg)
    state, t0, target, psi_all = [u0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], 0.0, side * a, []
    for stage in range(3):
        t = np.arange(0.0, 200.0, dt)
        d0 = state[6]
        delta = d0 + np.clip(target - d0, -rate * t, rate * t)
        sol = simulate_mmg_3dof(basic, man, t, delta, np.full(len(t), n), u0=state[0], v0=state[1], r0=state[2],
                                x0=state[3], y0=state[4], ψ0=state[5], ρ=rho, rtol=1e-8, atol=1e-10)
        y = sol.sol(t)
        psi = side * np.degrees(y[5])
        # The execute: the heading through the next one (+a, then -a), then (last stage) its turning back.
        if stage < 2:
            want = np.degrees(a) if stage == 0 else -np.degrees(a)
            k = int(np.argmax(psi >= want)) if stage == 0 else int(np.argmax(psi <= want))
        else:
            k = int(np.argmax(np.diff(psi) > 0)) + 1
        psi_all.append(psi[: k + 1])
        state = [y[0][k], y[1][k], y[2][k], y[3][k], y[4][k], y[5][k], delta[k]]
        target = -target
    a_deg = np.degrees(a)
    return {
        "first_overshoot_deg": psi_all[1].max() - a_deg,
        "second_overshoot_deg": -psi_all[2].min() - a_deg,
    }


for rudder in (35.0, -35.0):
    print(json.dumps({"trial": f"turning {rudder:+.0f}", "shipmmg": turning(rudder), "unrep": ours("turning", f"--rudder-deg={rudder}")}))
for angle in (10.0, -10.0, 20.0, -20.0):
    print(json.dumps({"trial": f"zigzag {angle:+.0f}", "shipmmg": zigzag(angle), "unrep": ours("zigzag", f"--angle-deg={angle}")}))
