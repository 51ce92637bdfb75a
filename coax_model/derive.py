"""Symbolic derivation of the four-body Lagrangian model; writes ``_generated.py``.

Run ``python -m coax_model.derive`` after changing the model; ``--check`` exits 1 if the
committed module differs from what the derivation produces (the test suite runs it).

Frames: inertial W is z-up (x east, y north, z up); body B is x forward, y left, z up;
R_WB = Rz(psi) Ry(theta) Rx(phi). Inputs u = [tau_p, tau_r, w1, w2] (N m, N m, rad/s).
One Lagrangian of the same four bodies (``chain``), in two sets of coordinates:
- ``euler_form``: q = [x, y, z, phi, theta, psi, theta_p, theta_r] (x, y, z: body CoM in W, m;
  angles rad), M(q) qdd + h = Q; singular at theta = +-pi/2; the linearization's;
- ``quasi_velocity_form``: hinge angles s, nu = [v_B, omega_B, theta_p_d, theta_r_d] (body
  CoM velocity and body rates in B), Mt(s) nu_dot + ht = Qt; the plant's (with a quaternion).

Bodies (paper eqs. 6-9): body b at r_b; arm s2 rigid on b at a3 = (0,0,d3); arm s1 hinged about
b's y axis at a3, frame R_b Ry(theta_p), CoM at Ry(theta_p) (0,0,d2) from the hinge; motor
assembly m hinged about s1's x axis at s1's CoM, frame R_b Ry(theta_p) Rx(theta_r), CoM at
Ry(theta_p) Rx(theta_r) (0,0,d1) from that hinge. Each inertia is diagonal in its own frame.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import NamedTuple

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


class Body(NamedTuple):
    """One body of the chain: mass, CoM position, frame, angular velocity (own frame), inertia."""
    m: sp.Expr
    r: sp.Matrix
    R: sp.Matrix
    w: sp.Matrix
    I: sp.Matrix


def chain(p, R_b, r_b, w_b, s, sd) -> list[Body]:
    """Body, s2, s1 and motor assembly (paper eqs. 6-9) for the body frame R_b at r_b turning at
    w_b (in its own frame), hinge angles s = (theta_p, theta_r) and their rates sd. Positions and
    frames are in the frame R_b is given in (W for the Euler form; B itself with R_b = I)."""
    thp, thr = s
    thpd, thrd = sd
    R_1 = R_b * rot_y(thp)
    R_m = R_1 * rot_x(thr)
    a1, a2, a3 = (sp.Matrix([0, 0, p[k]]) for k in ("d1", "d2", "d3"))
    r_s2 = r_b + R_b * a3
    r_s1 = r_s2 + R_1 * a2
    r_m = r_s1 + R_m * a1
    w_1 = rot_y(thp).T * w_b + sp.Matrix([0, thpd, 0])
    w_m = rot_x(thr).T * w_1 + sp.Matrix([thrd, 0, 0])

    def inertia(prefix):
        return sp.diag(p[prefix + "_xx"], p[prefix + "_yy"], p[prefix + "_zz"])

    return [Body(p["m_b"], r_b, R_b, w_b, inertia("Ib")), Body(p["m_s2"], r_s2, R_b, w_b, inertia("Is2")),
            Body(p["m_s1"], r_s1, R_1, w_1, inertia("Is1")), Body(p["m_m"], r_m, R_m, w_m, inertia("Im"))]


def rotor_inputs(p, u):
    """Thrust kf (w1^2 + w2^2) along motor +z and reaction torque kt (w1^2 - w2^2) about it."""
    return p["kf"] * (u[2] ** 2 + u[3] ** 2), p["kt"] * (u[2] ** 2 - u[3] ** 2)


def euler_form(p, q, qd, u):
    """The Lagrangian in q = [x, y, z, phi, theta, psi, theta_p, theta_r] (ZYX Euler angles)."""
    x, y, z, phi, th, psi, thp, thr = q
    phd, thd, psd, thpd, thrd = qd[3:]
    # Angular velocity in the body frame (ZYX Euler kinematics, not [phi_d, theta_d, psi_d]).
    w_b = sp.Matrix([phd - sp.sin(th) * psd,
                     sp.cos(phi) * thd + sp.sin(phi) * sp.cos(th) * psd,
                     -sp.sin(phi) * thd + sp.cos(phi) * sp.cos(th) * psd])
    bodies = chain(p, rot_z(psi) * rot_y(th) * rot_x(phi), sp.Matrix([x, y, z]), w_b, (thp, thr), (thpd, thrd))
    M = sp.zeros(8, 8)
    V = 0
    for b in bodies:
        Jv = b.r.jacobian(q)
        Jw = b.w.jacobian(qd)
        M += b.m * (Jv.T * Jv) + Jw.T * b.I * Jw
        V += b.m * p["g"] * b.r[2]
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
    thrust, yaw_torque = rotor_inputs(p, u)
    motor = bodies[3]
    F_w = motor.R * sp.Matrix([0, 0, thrust])
    Q = motor.r.jacobian(q).T * F_w + motor.w.jacobian(qd).T * sp.Matrix([0, 0, yaw_torque])
    Q[6] += u[0]
    Q[7] += u[1]

    # Jacobians for linearization about any rest equilibrium (qd = 0, Q = G): there
    # d(qdd)/dq = M^-1 d(Q - G)/dq and d(qdd)/du = M^-1 dQ/du; the velocity terms of h are
    # quadratic in qd, so neither they nor their derivatives survive at rest.
    return {
        "mass_matrix": (M, (8, 8), ("q",)),
        "bias_forces": (h, (8,), ("q", "qd")),
        "input_forces": (Q, (8,), ("q", "u")),
        "energy": (sp.Matrix([T, V]), (2,), ("q", "qd")),
        "rest_jacobian_q": ((Q - G).jacobian(q), (8, 8), ("q", "u")),
        "input_jacobian_u": (Q.jacobian(u), (8, 4), ("q", "u")),
    }


def quasi_velocity_form(p, s, nu, zup, u):
    """The same Lagrangian in quasi-velocities (Kirchhoff / Boltzmann-Hamel): nu = [v_B, omega_B,
    theta_p_d, theta_r_d], the body CoM's velocity and the body rates in B, and the hinge rates.

    Every body's velocity in B is v_i = v_B + omega_B x p_i + dp_i/ds sd (p_i its CoM from the
    body CoM, in B), so T = 1/2 nu' Mt(s) nu depends on the hinge angles s only. With the
    momenta (P, L, p_s) = Mt nu the equations are Mt nu_dot = Qt - ht, ht = Mt_dot nu +
    [omega x P; omega x L + v x P; -dT/ds]; Qt by virtual power, gravity included as the force
    -m_i g up at each CoM, up = R_WB' e_z (W's up axis in B); zup = [z, up_x, up_y, up_z].
    """
    v, w, sd = nu[:3, 0], nu[3:6, 0], nu[6:, 0]
    bodies = chain(p, sp.eye(3), sp.zeros(3, 1), w, list(s), list(sd))
    up = zup[1:, 0]
    Mt = sp.zeros(8, 8)
    Qt = sp.zeros(8, 1)
    V = 0
    jac = []
    for b in bodies:
        A = (v + w.cross(b.r) + b.r.jacobian(s) * sd).jacobian(nu)
        B = b.w.jacobian(nu)
        jac.append((A, B))
        Mt += b.m * (A.T * A) + B.T * b.I * B
        Qt += A.T * (-b.m * p["g"] * up)
        V += b.m * p["g"] * (zup[0] + up.dot(b.r))
    T = (nu.T * Mt * nu)[0] / 2

    momenta = Mt * nu
    P, L = momenta[:3, 0], momenta[3:6, 0]
    ht = sp.Matrix.vstack(w.cross(P), w.cross(L) + v.cross(P), sp.zeros(2, 1))
    for k in range(2):
        dM = Mt.diff(s[k])
        ht += dM * nu * sd[k]
        ht[6 + k] -= (nu.T * dM * nu)[0] / 2

    thrust, yaw_torque = rotor_inputs(p, u)
    motor = bodies[3]
    A_m, B_m = jac[3]
    Qt += A_m.T * (motor.R * sp.Matrix([0, 0, thrust])) + B_m.T * sp.Matrix([0, 0, yaw_torque])
    Qt[6] += u[0]
    Qt[7] += u[1]
    return {
        "qv_mass_matrix": (Mt, (8, 8), ("s",)),
        "qv_bias_forces": (ht, (8,), ("s", "nu")),
        "qv_applied_forces": (Qt, (8,), ("zup", "s", "u")),
        "qv_energy": (sp.Matrix([T, V]), (2,), ("zup", "s", "nu")),
    }


def derive():
    """Return a dict name -> (sympy expressions, output shape, argument names), the symbol
    vectors by argument name, and the parameter symbols."""
    syms = {
        "q": sp.Matrix(sp.symbols("x y z phi theta psi theta_p theta_r")),
        "qd": sp.Matrix(sp.symbols("x_d y_d z_d phi_d theta_d psi_d theta_p_d theta_r_d")),
        "u": sp.Matrix(sp.symbols("tau_p tau_r w1 w2")),
        "s": sp.Matrix(sp.symbols("theta_p theta_r")),
        "nu": sp.Matrix(sp.symbols("v_x v_y v_z w_x w_y w_z theta_p_d theta_r_d")),
        "zup": sp.Matrix(sp.symbols("z up_x up_y up_z")),
    }
    p = dict(zip(PARAM_NAMES, sp.symbols(PARAM_NAMES, real=True), strict=True))
    outputs = euler_form(p, syms["q"], syms["qd"], syms["u"])
    outputs.update(quasi_velocity_form(p, syms["s"], syms["nu"], syms["zup"], syms["u"]))
    return outputs, syms, p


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
