#!/usr/bin/env python3
"""Linear model of the coupled step's membrane-viscosity split with thermal noise
(docs/notes/2026-12-23-coupled-noise-both.md). Pure Python, no packages.

Modes X (n of them) with elastic stiffness kappa, plasma mobility M, membrane viscosity K,
local mobility m = the split's implicit part, step dt:
    V_n = (I + mK)^-1 [ -M kappa X_n + (mK - MK) V_{n-1} + eta_n ],   X_{n+1} = X_n + dt V_n
eta = W + M F_R: W the plasma's noise (covariance 2 kT M/dt), F_R the membrane random force
(covariance 2 kT K/dt). Prints the stationary <X X^T> kappa / kT per mode (1 = equipartition),
from the discrete Lyapunov equation, or "unstable".
"""
import random


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(len(b))) for j in range(len(b[0]))] for i in range(len(a))]


def tr(a):
    return [list(r) for r in zip(*a)]


def add(a, b, s=1.0):
    return [[a[i][j] + s * b[i][j] for j in range(len(a[0]))] for i in range(len(a))]


def scale(a, s):
    return [[s * x for x in r] for r in a]


def eye(n):
    return [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]


def inv(a):
    n = len(a)
    m = [r[:] + e for r, e in zip(a, eye(n))]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(m[r][c]))
        m[c], m[p] = m[p], m[c]
        pv = m[c][c]
        m[c] = [x / pv for x in m[c]]
        for r in range(n):
            if r != c:
                f = m[r][c]
                m[r] = [x - f * y for x, y in zip(m[r], m[c])]
    return [r[n:] for r in m]


def lyapunov(a, q):
    """S = A S A^T + Q by doubling; None if A is unstable."""
    s, ak = [r[:] for r in q], [r[:] for r in a]
    for _ in range(60):
        s = add(s, mul(mul(ak, s), tr(ak)))
        ak = mul(ak, ak)
        big = max(abs(x) for r in ak for x in r)
        if big > 1e80:
            return None
        if big < 1e-200:
            break
    return s


def equipartition(mob, visc, kappa, m, dt, noise):
    n = len(mob)
    d = inv(add(eye(n), scale(visc, m)))
    ax = scale(mul(d, mul(mob, kappa)), -1.0)
    av = mul(d, add(scale(visc, m), mul(mob, visc), -1.0))
    a = [[0.0] * 2 * n for _ in range(2 * n)]
    b = [[0.0] * n for _ in range(2 * n)]
    for i in range(n):
        for j in range(n):
            a[i][j] = (i == j) + dt * ax[i][j]
            a[i][n + j] = dt * av[i][j]
            a[n + i][j], a[n + i][n + j] = ax[i][j], av[i][j]
            b[i][j], b[n + i][j] = dt * d[i][j], d[i][j]
    c = [[0.0] * n for _ in range(n)]
    if "fluid" in noise:
        c = add(c, scale(mob, 2.0 / dt))
    if "membrane" in noise:
        c = add(c, scale(mul(mul(mob, visc), tr(mob)), 2.0 / dt))
    s = lyapunov(a, mul(mul(b, c), tr(b)))
    if s is None:
        return "unstable"
    r = mul(kappa, [row[:n] for row in s[:n]])
    return " ".join(f"{r[i][i]:.3f}" for i in range(n))


def spd(n, size, rng):
    g = [[rng.gauss(0, 1) for _ in range(n)] for _ in range(n)]
    return scale(mul(g, tr(g)), size / n)


if __name__ == "__main__":
    noises = ("fluid", "membrane", "fluid+membrane")
    print("one mode, M = kappa = 1, dt = 0.01 (columns: plasma noise, membrane noise, both)")
    for m in (0.5, 1.0, 2.0):
        for k in (0.5, 2.0, 10.0, 50.0):
            row = [equipartition([[1.0]], [[k]], [[1.0]], m, 0.01, z) for z in noises]
            print(f"  m/M = {m:4}  MK = {k:5}:  " + "   ".join(row))
    print("three modes, random SPD M, K (size 5), kappa, dt = 0.01; m = 2")
    rng = random.Random(3)
    for trial in range(3):
        mob, visc, kappa = spd(3, 1.0, rng), spd(3, 5.0, rng), spd(3, 1.0, rng)
        row = [equipartition(mob, visc, kappa, 2.0, 0.01, z) for z in noises]
        print(f"  draw {trial}:  " + "   |   ".join(row))
