"""Symbolic derivation of the four-body Lagrangian model; writes ``_generated.py``.

Run ``python -m coax_model.derive`` after changing the model; ``--check`` exits 1 if the
committed module differs from what the derivation produces (the test suite runs it).

Frames: inertial W is z-up (x east, y north, z up); body B is x forward, y left, z up;
R_WB = Rz(psi) Ry(theta) Rx(phi). Coordinates q = [x, y, z, phi, theta, psi, theta_p, theta_r]
(x, y, z: body CoM in W, m; angles rad). Inputs u = [tau_p, tau_r, w1, w2] (N m, N m, rad/s).

Bodies (paper eqs. 6-9): body b at r_b; arm s2 rigid on b at a3 = (0,0,d3); arm s1 hinged about
b's y axis at a3, frame R_b Ry(theta_p), CoM at Ry(theta_p) (0,0,d2) from the hinge; motor
assembly m hinged about s1's x axis at s1's CoM, frame R_b Ry(theta_p) Rx(theta_r), CoM at
Ry(theta_p) Rx(theta_r) (0,0,d1) from that hinge. Each inertia is diagonal in its own frame.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

PARAM_NAMES = (
    "g", "m_b", "m_s2", "m_s1", "m_m",
    "Ib_xx", "Ib_yy", "Ib_zz", "Is2_xx", "Is2_yy", "Is2_zz",
    "Is1_xx", "Is1_yy", "Is1_zz", "Im_xx", "Im_yy", "Im_zz",
    "d1", "d2", "d3", "kf", "kt",
)
OUT_PATH = Path(__file__).with_name("_generated.py")


def rot_x(a):
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])


def rot_y(a):
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def rot_z(a):
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def derive():
    """Return a dict name -> (sympy expressions, output shape) and the symbol vectors."""
    q = sp.Matrix(sp.symbols("x y z phi theta psi theta_p theta_r"))
    qd = sp.Matrix(sp.symbols("x_d y_d z_d phi_d theta_d psi_d theta_p_d theta_r_d"))
    u = sp.Matrix(sp.symbols("tau_p tau_r w1 w2"))
    p = dict(zip(PARAM_NAMES, sp.symbols(PARAM_NAMES, real=True), strict=True))
    x, y, z, phi, th, psi, thp, thr = q
    phd, thd, psd, thpd, thrd = qd[3:]

    R_b = rot_z(psi) * rot_y(th) * rot_x(phi)
    R_1 = R_b * rot_y(thp)
    R_m = R_1 * rot_x(thr)
    r_b = sp.Matrix([x, y, z])
    a1, a2, a3 = (sp.Matrix([0, 0, p[k]]) for k in ("d1", "d2", "d3"))
    r_s2 = r_b + R_b * a3
    r_s1 = r_s2 + R_1 * a2
    r_m = r_s1 + R_m * a1

    # Angular velocities, each in its own body frame (ZYX Euler kinematics, not [phi_d, theta_d, psi_d]).
    w_b = sp.Matrix([phd - sp.sin(th) * psd,
                     sp.cos(phi) * thd + sp.sin(phi) * sp.cos(th) * psd,
                     -sp.sin(phi) * thd + sp.cos(phi) * sp.cos(th) * psd])
    w_1 = rot_y(thp).T * w_b + sp.Matrix([0, thpd, 0])
    w_m = rot_x(thr).T * w_1 + sp.Matrix([thrd, 0, 0])

    def inertia(prefix):
        return sp.diag(p[prefix + "_xx"], p[prefix + "_yy"], p[prefix + "_zz"])

    bodies = [  # (mass, CoM position in W, angular velocity in own frame, inertia in own frame)
        (p["m_b"], r_b, w_b, inertia("Ib")),
        (p["m_s2"], r_s2, w_b, inertia("Is2")),
        (p["m_s1"], r_s1, w_1, inertia("Is1")),
        (p["m_m"], r_m, w_m, inertia("Im")),
    ]
    M = sp.zeros(8, 8)
    V = 0
    for m, r, w, I in bodies:
        Jv = r.jacobian(q)
        Jw = w.jacobian(qd)
        M += m * (Jv.T * Jv) + Jw.T * I * Jw
        V += m * p["g"] * r[2]
    T = (qd.T * M * qd)[0] / 2

    # Coriolis/centrifugal h = Mdot qd - dT/dq (only phi, theta, theta_p, theta_r enter M),
    # gravity G = dV/dq.
    G = sp.Matrix([V.diff(qi) for qi in q])
    h = G.copy()
    for k in range(8):
        dM = M.diff(q[k])
        if dM != sp.zeros(8, 8):
            h += dM * qd * qd[k]
            h[k] -= (qd.T * dM * qd)[0] / 2

    # Generalized inputs by virtual work, each counted once: thrust along motor z at the motor
    # CoM, rotor reaction torque about motor z on the motor assembly, servo torques on their hinges
    # (the reaction on the parent body cancels all but the hinge coordinate).
    thrust = p["kf"] * (u[2] ** 2 + u[3] ** 2)
    yaw_torque = p["kt"] * (u[2] ** 2 - u[3] ** 2)
    F_w = R_m * sp.Matrix([0, 0, thrust])
    Q = r_m.jacobian(q).T * F_w + w_m.jacobian(qd).T * sp.Matrix([0, 0, yaw_torque])
    Q[6] += u[0]
    Q[7] += u[1]

    # Jacobians for linearization about any rest equilibrium (qd = 0, Q = G): there
    # d(qdd)/dq = M^-1 d(Q - G)/dq and d(qdd)/du = M^-1 dQ/du; the velocity terms of h are
    # quadratic in qd, so neither they nor their derivatives survive at rest.
    dF_dq = (Q - G).jacobian(q)
    dQ_du = Q.jacobian(u)

    outputs = {
        "mass_matrix": (M, (8, 8), ("q",)),
        "bias_forces": (h, (8,), ("q", "qd")),
        "input_forces": (Q, (8,), ("q", "u")),
        "energy": (sp.Matrix([T, V]), (2,), ("q", "qd")),
        "rest_jacobian_q": (dF_dq, (8, 8), ("q", "u")),
        "input_jacobian_u": (dQ_du, (8, 4), ("q", "u")),
    }
    return outputs, {"q": q, "qd": qd, "u": u}, p


def _emit_function(name, expr, shape, args, syms, params):
    used = expr.free_symbols
    lines = [f"def {name}({', '.join(args)}, p, out):"]
    lines.append(f'    """Generated: {name}; writes an array of shape {shape} into out."""')
    for a in args:
        for i, s in enumerate(syms[a]):
            if s in used:
                lines.append(f"    {s} = {a}[{i}]")
    for i, nm in enumerate(PARAM_NAMES):
        if params[nm] in used:
            lines.append(f"    {nm} = p[{i}]")
    flat = list(expr) if len(shape) == 1 else [expr[i, j] for i in range(shape[0]) for j in range(shape[1])]
    subexprs, reduced = sp.cse(flat, symbols=sp.numbered_symbols("c"), optimizations="basic")
    printer = PythonCodePrinter({"standard": "python3"})
    for s, e in subexprs:
        lines.append(f"    {s} = {printer.doprint(e)}")
    for k, e in enumerate(reduced):
        idx = f"{k}" if len(shape) == 1 else f"{k // shape[1]}, {k % shape[1]}"
        lines.append(f"    out[{idx}] = {printer.doprint(e)}")
    return "\n".join(lines).replace("math.", "")


def generate() -> str:
    outputs, syms, params = derive()
    parts = [
        '"""Generated by coax_model/derive.py from the symbolic Lagrangian. Do not edit."""',
        "from math import cos, sin  # noqa: F401",
        "",
        f"PARAM_NAMES = {PARAM_NAMES!r}",
    ]
    for name, (expr, shape, args) in outputs.items():
        parts += ["", "", _emit_function(name, expr, shape, args, syms, params)]
    return "\n".join(parts) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare with the committed file instead of writing")
    args = ap.parse_args(argv)
    text = generate()
    if args.check:
        same = OUT_PATH.exists() and OUT_PATH.read_text() == text
        print("generated module is up to date" if same else f"{OUT_PATH} differs from the derivation")
        return 0 if same else 1
    OUT_PATH.write_text(text)
    print(f"wrote {OUT_PATH}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
