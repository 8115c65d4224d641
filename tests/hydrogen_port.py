#!/usr/bin/env python3
"""An independent hand port of HYDROGEN.M and CSGEN.M (Poor 1996, App. A-B).

Written from the appendix text line by line, in plain Python (no numpy), to
check `unrep derive --json` (issue 2: equal to 1e-9 relative). Usage:

    hydrogen_port.py HULL.toml PROFILE    # prints a JSON object

PROFILE is `thesis-1996` (the code as printed) or `corrected` (the changes
listed in docs/model.md, each marked CORRECTED below).
"""
import json
import math
import sys
import tomllib

pi = math.pi


def interp1(xs, ys, xq):
    """MATLAB interp1, linear, NaN outside."""
    if xq < xs[0] or xq > xs[-1]:
        return float("nan")
    for j in range(len(xs) - 1):
        if xs[j] <= xq <= xs[j + 1]:
            return ys[j] + (ys[j + 1] - ys[j]) * (xq - xs[j]) / (xs[j + 1] - xs[j])
    return float("nan")


def trapz(y):
    """MATLAB trapz(y): unit spacing."""
    return sum((y[i] + y[i + 1]) / 2 for i in range(len(y) - 1))


def trapz_xy(x, y):
    return sum((y[i] + y[i + 1]) / 2 * (x[i + 1] - x[i]) for i in range(len(y) - 1))


def port(h, profile):
    C = profile == "corrected"
    pr, rs, eng, wd, st = h["principal"], h["resistance"], h["engine"], h["wind"], h["stations"]
    # HYDROGEN.M
    rhos = rs["water_density_slug_ft3"]
    rho = rhos if C else rhos * rs["printed_rho_factor"]          # rho=1.9914*0.0311
    U = pr["nominal_speed_kn"] * 1.689                               # U = 14*1.689
    vs = rs["drag_speed_kn"] * 1.689 if C else rs["printed_vs"]      # CORRECTED: drag speed
    q = .5 * rhos * vs ** 2
    Cdo = rs["drag_force_lbf"] / (q * rs["wetted_surface_ft2"])
    D, T, L = pr["displacement_lt"], pr["draft_ft"], pr["length_ft"]
    mship = (2240 * D) / 32.2
    Kg = h["rudder"]["max_rate_deg_s"] / h["rudder"]["max_error_deg"]
    Xg, xp, Priz = pr["lcg_ft"], pr["lcf_ft"], pr["prismatic_coefficient"]
    # CSGEN.M
    k1 = 0.3 * (2 * T / L)
    k2 = 1 - (.5 * (2 * T / L))
    kprime = 1 - (1.33 * (2 * T / L))
    secar, d, b, x, huldist = st["section_area_ft2"], st["draft_ft"], st["beam_ft"], st["x_ft"], st["from_bow_ft"]
    Csdsq, Csdsqx, Csdsqxsq = [], [], []
    for i in range(len(d)):
        mult = 0 if d[i] == 0 else secar[i] / (b[i] * d[i])
        mult2 = 0 if b[i] == 0 else (4 * d[i] / b[i])
        co = -0.8572 + 0.5339 * mult2
        c1 = 3.734 - 1.3661 * mult2
        c2 = -1.7323 + 0.8679 * mult2
        Cs = co + (c1 * mult) + (c2 * mult ** 2)
        if Cs > 0.918:
            Cs = 0.918
        Csdsq.append(Cs * d[i] ** 2)
        Csdsqx.append(Cs * d[i] ** 2 * x[i])
        Csdsqxsq.append(Cs * d[i] ** 2 * x[i] ** 2)
    if C:  # CORRECTED: integrate in feet over the whole hull
        int1, int2, int3 = (trapz_xy(huldist, f) for f in (Csdsq, Csdsqx, Csdsqxsq))
    else:
        end = math.floor(huldist[-1])
        xi = [end * i / (end - 1) for i in range(end)]               # linspace(0,409,409)
        int1, int2, int3 = (trapz([interp1(huldist, f, v) for v in xi]) for f in (Csdsq, Csdsqx, Csdsqxsq))
    m2 = k2 * pi * int1 / L ** 3 if C else (k2 * pi) / (L * T ** 2) * int1
    xbar = int2 / int1
    mz = (kprime / k2) * m2
    # hull
    mpri = mship / (0.5 * L ** 3 * rho)
    Yvh = -(T / L) * (pi * T / L + Cdo) if C else -pi * (T / L) * Cdo
    Yrh = -(k1 * mpri) + ((xp / L) * Yvh)
    Nvh = -(m2 - (k1 * mpri)) + ((xp / L) * Yvh)
    Nrh = -(mz * (xbar / L)) + ((.5 * Priz) ** 2 * Yvh)
    Yvdoth, Yrdoth, Nvdoth = -m2, 0, 0
    Nrdoth = -(kprime * pi / L ** 5) * int3 if C else -((kprime * pi) / (L ** 3 * T ** 2)) * int3
    Izh = mpri * pr["yaw_gyradius_fraction_l"] ** 2 if C else mship / (0.5 * L ** 5 * rho)
    Kgpri = Kg * (L / U)
    Xgpri = Xg / L
    # appendages
    Yvap = Yrap = Nvap = Nrap = Yvdotap = Yrdotap = Nvdotap = Nrdotap = 0.0
    Ydel = None
    for a in h["appendage"]:
        A, hh = a["profile_area_ft2"], a["height_ft"]
        ar = a.get("aspect_ratio", hh ** 2 / A)
        PAnond = A / (L * L) if C else A / (L * T)
        hnd = hh / L
        arm = a["x_ft"] / L if C else -.5
        Yv = -PAnond * ((2 * pi) / (1 + (2 / ar)))
        Yvdot = -4 * pi * PAnond * hnd / math.sqrt(ar + 1)
        Yvap += Yv
        Yrap += arm * Yv
        Nvap += arm * Yv
        Nrap += arm ** 2 * Yv
        Yvdotap += Yvdot
        Yrdotap += arm * Yvdot
        Nvdotap += arm * Yvdot
        Nrdotap += arm ** 2 * Yvdot
        if a["kind"] == "rudder" and Ydel is None:
            Ydel = h["rudder"]["ydel_factor"] * PAnond * ((2 * pi) / (1 + (2 / ar)))
            rarm = arm
    Ndel = rarm * Ydel if C else -.5 * Ydel
    Yvtot, Yrtot, Nvtot, Nrtot = Yvh + Yvap, Yrh + Yrap, Nvh + Nvap, Nrh + Nrap
    Yvdot, Yrdot, Nvdot, Nrdot = Yvdoth + Yvdotap, Yrdoth + Yrdotap, Nvdoth + Nvdotap, Nrdoth + Nrdotap
    a11, a12, a21, a22 = mpri - Yvdot, (mpri * Xgpri) - Yrdot, (mpri * Xgpri) - Nvdot, Izh - Nrdot
    b11, b12, b21, b22 = Yvtot, Yrtot - mpri, Nvtot, Nrtot - (mpri * Xgpri)
    det = a11 * a22 - a12 * a21
    inv = [[a22 / det, -a12 / det], [-a21 / det, a11 / det]]
    B = [[b11, b12], [b21, b22]]
    Apri = [[sum(inv[i][k] * B[k][j] for k in range(2)) for j in range(2)] for i in range(2)]
    Bpri = [inv[i][0] * Ydel + inv[i][1] * Ndel for i in range(2)]
    # wind
    qw = wd["air_density_lbm_ft3"] / wd["water_density_lbm_ft3"]
    LBP, LOA, Af, As = pr["length_bp_ft"], wd["length_oa_ft"], wd["frontal_area_ft2"], wd["side_area_ft2"]
    if C:
        f = [1, 1, 1]
    else:  # docs/model.md point 11: Eq. 22 of the text
        f = [1 / v for v in wd["text_divisors"]]
    Cwx = qw * Af / LBP ** 2 * f[0]
    Cwy = qw * As / LBP ** 2 * f[1]
    Cwn = qw * As * LOA / LBP ** 3 * f[2]
    # engine
    I = eng["shaft_inertia_slug_ft2"]
    gm = 32.2 / (D * 2240) if C else (32.2 ** 2 / (eng["mass_displacement_lt"] * 2240))
    Dp, rw = eng["propeller_diameter_ft"], eng["water_density_slug_ft3"]
    K1 = eng["shafts"] * gm * eng["thrust_coefficient"] * rw * Dp ** 4
    K2 = gm * rs["resistance_lbf_s2_per_ft2"]
    K3 = (eng["friction_lbf_ft_s"] / (2 * pi * I))
    K4 = (eng["torque_coefficient"] * rw * Dp ** 5 / eng["torque_efficiency"]) * (1 / (2 * pi * I))
    K5 = 1 / (2 * pi * I)
    u0, N0 = eng["linearisation_speed_fps"], eng["linearisation_shaft_rps"]
    Aeng = [[-2 * K2 * u0, 2 * K1 * N0], [0, (-2 * K4 * N0) - K3]]
    out = dict(k1=k1, k2=k2, kprime=kprime, m2=m2, mz=mz, xbar=xbar, int1=int1, int2=int2, int3=int3,
               Cdo=Cdo, mpri=mpri, Izh=Izh, Xgpri=Xgpri, Kgpri=Kgpri, Yvtot=Yvtot, Yrtot=Yrtot,
               Nvtot=Nvtot, Nrtot=Nrtot, Yvdot=Yvdot, Yrdot=Yrdot, Nvdot=Nvdot, Nrdot=Nrdot,
               Ydel=Ydel, Ndel=Ndel, Cwx=Cwx, Cwy=Cwy, Cwn=Cwn, K1=K1, K2=K2, K3=K3, K4=K4, K5=K5,
               M=[[a11, a12], [a21, a22]], H=B, Apri=Apri, R=[Ydel, Ndel], Bpri=Bpri, Aeng=Aeng)
    return out


if __name__ == "__main__":
    with open(sys.argv[1], "rb") as fh:
        hull = tomllib.load(fh)
    print(json.dumps(port(hull, sys.argv[2])))
