"""Truths written independently of fmu_src, for the model tests (test_model_truth.py on fmu_src,
test_fmu_model_truth.py on the FMUs).

- The plant: the two-link arm's equations of motion derived here with sympy from its kinetic and
  potential energy (Lagrange), the disturbance, the payload as m2 + 2 kg from 2 s and the torque
  limit written out from the paper (as docs/model.md reads it), integrated by scipy's DOP853.
- The laws: the paper's equations of APIDSM, ITSM and ANFTSM written out with numpy (the nominal
  model included).
"""
import math

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

TRUE_ARM = dict(m1=0.5, m2=1.5, l1=1.0, l2=0.8, J1=5.0, J2=5.0, g=9.81)
NOMINAL_ARM = dict(TRUE_ARM, m1=0.4, m2=1.2)
PAYLOAD, PAYLOAD_TIME, TAU_MAX = 2.0, 2.0, 150.0
H = 1e-3


# -- the plant ----------------------------------------------------------------------------------
def lagrangian_dynamics(arm=TRUE_ARM):
    """qddot(q, qdot, tau, m2) from L = T - V of the arm: point masses m1, m2 at the ends of the
    links, rotor inertias J1 about joint 1 (turning with q1) and J2 about joint 2 (turning with q2)."""
    q1, q2, qd1, qd2, t1, t2, m2 = sp.symbols("q1 q2 qd1 qd2 tau1 tau2 m2")
    m1, l1, l2, J1, J2, g = (arm[k] for k in ("m1", "l1", "l2", "J1", "J2", "g"))
    x1, y1 = l1 * sp.cos(q1), l1 * sp.sin(q1)
    x2, y2 = x1 + l2 * sp.cos(q1 + q2), y1 + l2 * sp.sin(q1 + q2)
    q, qd = [q1, q2], [qd1, qd2]
    velocity = lambda expr: sum(sp.diff(expr, qi) * qdi for qi, qdi in zip(q, qd))  # noqa: E731
    T = (m1 * (velocity(x1) ** 2 + velocity(y1) ** 2) + m2 * (velocity(x2) ** 2 + velocity(y2) ** 2)
         + J1 * qd1 ** 2 + J2 * qd2 ** 2) / 2
    V = m1 * g * y1 + m2 * g * y2
    L = T - V
    # d/dt dL/dqd - dL/dq = tau:  M(q) qdd + rest(q, qd) = tau
    M = sp.Matrix(2, 2, lambda i, j: sp.diff(L, qd[i], qd[j]))
    rest = sp.Matrix([sum(sp.diff(L, qd[i], q[j]) * qd[j] for j in range(2)) - sp.diff(L, q[i]) for i in range(2)])
    qdd = M.LUsolve(sp.Matrix([t1, t2]) - rest)
    return sp.lambdify((q1, q2, qd1, qd2, t1, t2, m2), list(qdd), "math", cse=True)


def disturbance(t):
    return (2 * math.sin(t) + 0.5 * math.sin(200 * math.pi * t), math.cos(2 * t) + 0.5 * math.sin(200 * math.pi * t))


def commanded(k):
    """A torque held over step k: near gravity compensation, with a stretch far beyond the limit."""
    t = k * H
    if 1.0 <= t < 1.2:
        return (400.0, -300.0)
    return (20.0 + 3.0 * math.sin(2 * t), 6.0 + 2.0 * math.cos(3 * t))


def truth(qdd, steps):
    x = [0.5, 1.5, 0.0, 0.0]
    rows = [list(x)]
    for k in range(steps):
        tau = [max(-TAU_MAX, min(TAU_MAX, u)) for u in commanded(k)]
        m2 = TRUE_ARM["m2"] + (PAYLOAD if k * H >= PAYLOAD_TIME else 0.0)

        def f(t, x, tau=tau, m2=m2):
            d = disturbance(t)
            a = qdd(x[0], x[1], x[2], x[3], tau[0] + d[0], tau[1] + d[1], m2)
            return [x[2], x[3], a[0], a[1]]

        x = list(solve_ivp(f, (k * H, (k + 1) * H), x, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1])
        rows.append(x)
    return np.array(rows)


# -- the laws: the paper's equations, written out ------------------------------------------------
def paper_matrices(arm, q, qd):
    m1, m2, l1, l2, J1, J2, g = (arm[k] for k in ("m1", "m2", "l1", "l2", "J1", "J2", "g"))
    f1, f2, f3 = (m1 + m2) * l1 ** 2 + m2 * l2 ** 2 + J1, m2 * l1 * l2, m2 * l2 ** 2
    f4, f5, f6 = f3 + J2, (m1 + m2) * l1 * g, m2 * l2 * g
    c2, h = math.cos(q[1]), f2 * math.sin(q[1])
    M = np.array([[f1 + 2 * f2 * c2, f3 + f2 * c2], [f3 + f2 * c2, f4]])
    C = np.array([[-h * qd[1], -h * (qd[0] + qd[1])], [h * qd[0], 0.0]])
    G = np.array([f5 * math.cos(q[0]) + f6 * math.cos(q[0] + q[1]), f6 * math.cos(q[0] + q[1])])
    return M, C, G


def nominal_torque(q, qd, v):
    M, C, G = paper_matrices(NOMINAL_ARM, q, qd)
    return np.clip(M @ v + C @ qd + G, -TAU_MAX, TAU_MAX)


def sig(x, p):
    return np.sign(x) * np.abs(x) ** p


APIDSM = dict(k1=np.array([12.0, 12.0]), k2=np.array([25.0, 15.0]), alpha=4.0, k3=np.array([15.0, 10.0]), eps=0.1,
              delta=12.0, zeta=0.2, a_hat0=np.array([10.0, 5.0, 0.0]))


def apidsm(p, integral, a_hat, q, qd, ref):
    """(tau, s, e, integral rate, a_hat rate) by Section 3 / EQUATIONS.md."""
    q, qd = np.array(q), np.array(qd)
    e, ed = q - ref[0], qd - ref[1]
    phi = np.abs(e) ** p["alpha"] * np.arctan(e)
    s = ed + p["k1"] * e + p["k2"] * integral
    N = p["eps"] + (1 + 1 / np.abs(q) - p["eps"]) * np.exp(-p["delta"] * np.abs(s))
    R = p["k3"] * np.abs(s) * np.arcsinh(p["k2"] / p["k1"] * s) / N
    d_hat = a_hat[0] + a_hat[1] * np.linalg.norm(q) + a_hat[2] * (qd @ qd)
    sat = np.where(np.abs(s) < p["zeta"], s / p["zeta"], np.sign(s))
    v = ref[2] - p["k1"] * ed - p["k2"] * phi - R - d_hat * sat
    s_norm = np.linalg.norm(s)
    a_rate = s_norm * np.array([1.0, np.linalg.norm(q), qd @ qd]) if s_norm >= p["eps"] else np.zeros(3)
    return nominal_torque(q, qd, v), s, e, phi, a_rate


ITSM = dict(a=0.5, K1=np.array([9.0, 10.0]), K2=np.array([6.0, 7.0]), k0=1.0, a0=12.0, a2=2.8, d=0.3793, smoothing=0.01)


def itsm(p, integral, q, qd, ref):
    q, qd = np.array(q), np.array(qd)
    e, ed = q - ref[0], qd - ref[1]
    beta = 2 * p["a"] / (p["a"] + 1)
    w = p["K1"] * sig(e, p["a"]) + p["K2"] * sig(ed, beta)
    s = ed + integral
    M, C, G = paper_matrices(NOMINAL_ARM, q, qd)
    tau_eq = M @ (ref[2] - w) + C @ qd + G
    gain = (p["k0"] + p["a0"] + p["a2"] * (qd @ qd) + p["d"] * np.linalg.norm(tau_eq)) / (1 - p["d"])
    tau = np.clip(tau_eq - s / (np.linalg.norm(s) + p["smoothing"]) * gain, -TAU_MAX, TAU_MAX)
    return tau, s, e, w


ANFTSM = dict(a=2.0, beta=5 / 3, k1=1.0, k2=1.0, k=50.0, xi=0.5, lam=np.array([1.0, 1.0, 1.0]))


def anftsm(p, a_hat, q, qd, ref):
    q, qd = np.array(q), np.array(qd)
    e, ed = q - ref[0], qd - ref[1]
    s = e + p["k1"] * sig(e, p["a"]) + p["k2"] * sig(ed, p["beta"])
    d_hat = a_hat[0] + a_hat[1] * np.linalg.norm(q) + a_hat[2] * (qd @ qd)
    v_eq = ref[2] - np.abs(ed) ** (2 - p["beta"]) * (1 + p["a"] * p["k1"] * np.abs(e) ** (p["a"] - 1)) * np.sign(ed) / (p["beta"] * p["k2"])
    v = v_eq - p["k"] * s - (d_hat + p["xi"]) * np.sign(s)
    drive = np.linalg.norm(s) * np.linalg.norm(ed) ** (p["beta"] - 1)
    return nominal_torque(q, qd, v), s, e, p["lam"] * drive * np.array([1.0, np.linalg.norm(q), qd @ qd])


STATES = [  # (q, qdot, q_ref, qdot_ref, qddot_ref): near the reference, far from it, across q = 0
    ((0.52, 1.46), (0.10, -0.05), (0.50, 1.50), (0.0, 0.0), (1.0, -0.5)),
    ((0.21, 1.999), (0.0, 0.0), (0.20, 2.00), (0.01, -0.02), (4.2, -3.0)),
    ((1.30, 1.10), (-0.40, 0.60), (1.25, 1.25), (0.05, 0.02), (-0.1, 0.3)),
    ((-0.30, 2.40), (1.20, -0.80), (0.10, 2.10), (0.30, -0.10), (0.5, 0.2)),
    ((0.90, 0.70), (0.0, 0.30), (1.00, 0.80), (0.0, 0.0), (0.0, 0.0)),
]
