#!/usr/bin/env python3
"""ABA's backward error, ours against Pinocchio's, measured the same way for both.

For every state of the fixtures multibody/tests/fixtures/pinocchio_*.json (Pinocchio's q̈ is
the sample's "aba") and our q̈ on the same states (a JSON written by the Rust test
`aba_backward_error_is_at_rounding_level` in multibody/tests/pinocchio.rs when
TOMPC_DUMP_ABA=path is set), the residual

    r = RNEA(q, v, q̈) − τ = M q̈ + nle − τ

is evaluated by an RNEA of our own in 60-digit decimal arithmetic over the fixture's model
(joint placements, axes, inertias, armature). The joint rotations exp(axis q) are formed in
float64 and then taken as exact, a perturbation of the robot of one rounding that is the same
for both q̈; everything after it carries no float64 rounding, so the residual is that of q̈
itself, not of the tool that measures it (a float64 RNEA has a floor of the order of
eps · (|M| |q̈| + |nle|), which hides most of the difference).

The scale of each residual is |τ|∞ + |nle|∞ + |M|∞ |q̈|∞ (the size of the terms summed, so
that a q̈ computed by a backward-stable method gives r / scale of a few eps).

    /tmp/tompc-compare-venv/bin/python bench/pinocchio/aba_backward_error.py /tmp/ours-aba.json
"""
import json
import os
import sys
from decimal import Decimal, getcontext

import numpy as np
import pinocchio as pin  # noqa: F401  (imported first, as the venv requires)

getcontext().prec = 60
HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURES = os.path.join(HERE, "..", "..", "multibody", "tests", "fixtures")
D0 = Decimal(0)


def dec(x):
    return Decimal(float(x))


def dvec(xs):
    return [dec(x) for x in xs]


def dmat(rows):
    return [[dec(x) for x in r] for r in rows]


def mv(m, x):
    return [sum((m[i][k] * x[k] for k in range(3)), D0) for i in range(3)]


def mtv(m, x):
    return [sum((m[k][i] * x[k] for k in range(3)), D0) for i in range(3)]


def mm(a, b):
    return [[sum((a[i][k] * b[k][j] for k in range(3)), D0) for j in range(3)] for i in range(3)]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def add(*xs):
    return [sum((x[i] for x in xs), D0) for i in range(3)]


def scale(s, x):
    return [s * xi for xi in x]


def dot(a, b):
    return sum((a[i] * b[i] for i in range(3)), D0)


def rot_f64(axis, angle):
    """exp([axis]× angle) in float64 (Rodrigues), returned as exact decimals."""
    k = np.asarray(axis, dtype=float)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    r = np.eye(3) + np.sin(angle) * kx + (1.0 - np.cos(angle)) * (kx @ kx)
    return dmat(r)


class Exact:
    """RNEA in local joint frames, decimal arithmetic. Motions (ω, v), forces (n, f)."""

    def __init__(self, fx):
        self.joints = fx["model"]["joints"]
        n = len(self.joints)
        self.arm = dvec(fx.get("armature", [0.0] * n))
        self.g = dvec(fx["gravity"])
        self.pl = [(dmat(j["placement"]["rotation"]), dvec(j["placement"]["translation"]))
                   for j in self.joints]
        self.inl = [(dec(j["inertia"]["mass"]), dvec(j["inertia"]["com"]),
                     dmat(j["inertia"]["inertia"])) for j in self.joints]
        self.axis = [dvec(j["axis"]) for j in self.joints]

    def rnea(self, q, v, a):
        n = len(self.joints)
        xs, vel, acc, frc = [], [], [], []
        for i, j in enumerate(self.joints):
            r0, p0 = self.pl[i]
            ax = self.axis[i]
            if j["type"] == "prismatic":
                r, p = r0, add(p0, mv(r0, scale(dec(q[i]), ax)))
                s = ([D0] * 3, ax)
            else:
                r, p = mm(r0, rot_f64(j["axis"], q[i])), p0
                s = (ax, [D0] * 3)
            xs.append((r, p))
            par = j["parent"]
            if par < 0:
                wp, vp = [D0] * 3, [D0] * 3
                dwp, dvp = [D0] * 3, scale(Decimal(-1), self.g)
            else:
                (wp, vp), (dwp, dvp) = vel[par], acc[par]
            # parent motion in this frame: ω' = Rᵀω, v' = Rᵀ(v + ω × p)
            w = mtv(r, wp)
            lv = mtv(r, add(vp, cross(wp, p)))
            dw = mtv(r, dwp)
            dv = mtv(r, add(dvp, cross(dwp, p)))
            qd, qdd = dec(v[i]), dec(a[i])
            sw, sv = scale(qd, s[0]), scale(qd, s[1])
            w, lv = add(w, sw), add(lv, sv)
            # a = X a_λ + S q̈ + v × S q̇ (spatial motion cross product)
            dw = add(dw, scale(qdd, s[0]), cross(w, sw))
            dv = add(dv, scale(qdd, s[1]), cross(w, sv), cross(lv, sw))
            vel.append((w, lv))
            acc.append((dw, dv))
            m, c, ic = self.inl[i]

            def inert(om, li):
                lin = scale(m, add(li, cross(om, c)))
                return add(mv(ic, om), cross(c, lin)), lin

            hn, hf = inert(w, lv)
            an, af = inert(dw, dv)
            # f = I a + v ×* I v
            frc.append([add(an, cross(w, hn), cross(lv, hf)), add(af, cross(w, hf))])
        tau = [D0] * n
        for i in reversed(range(n)):
            j = self.joints[i]
            fn, ff = frc[i]
            ax = self.axis[i]
            tau[i] = (dot(ax, ff) if j["type"] == "prismatic" else dot(ax, fn)) + self.arm[i] * dec(a[i])
            par = j["parent"]
            if par >= 0:
                r, p = xs[i]
                rf = mv(r, ff)
                rn = add(mv(r, fn), cross(p, rf))
                frc[par][0] = add(frc[par][0], rn)
                frc[par][1] = add(frc[par][1], rf)
        return tau


def amax(x):
    return max(abs(float(t)) for t in x)


def main():
    ours_all = json.load(open(sys.argv[1]))
    print("r / scale over the states of each fixture (exact residual), and the largest |r|∞")
    print(f"{'fixture':32} {'max ours':>9} {'pinocchio':>9} {'ratio':>5}   "
          f"{'median ours':>11} {'pinocchio':>9} {'ratio':>5}   {'max |r| ours':>12} {'pinocchio':>9}")
    for name, ours_list in ours_all.items():
        fx = json.load(open(os.path.join(FIXTURES, name)))
        ex = Exact(fx)
        e_o, e_p, a_o, a_p = [], [], [], []
        for s, ours in zip(fx["samples"], ours_list):
            q, v, tau = s["q"], s["v"], s["tau"]
            nle = s["nle"]
            mq = np.abs(np.array(s["crba"])).sum(axis=1).max()
            for qdd, out, ab in ((ours, e_o, a_o), (s["aba"], e_p, a_p)):
                r = [t - dec(x) for t, x in zip(ex.rnea(q, v, qdd), tau)]
                sc = amax(tau) + amax(nle) + mq * amax(qdd)
                out.append(amax(r) / sc)
                ab.append(amax(r))
        e_o, e_p = np.array(e_o), np.array(e_p)
        print(f"{name:32} {e_o.max():9.2e} {e_p.max():9.2e} {e_o.max() / e_p.max():5.1f}   "
              f"{np.median(e_o):11.2e} {np.median(e_p):9.2e} {np.median(e_o) / np.median(e_p):5.1f}   "
              f"{max(a_o):12.2e} {max(a_p):9.2e}")


if __name__ == "__main__":
    main()
