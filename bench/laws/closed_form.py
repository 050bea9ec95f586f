#!/usr/bin/env python3
"""Closed forms (and one ODE) the contact-law comparison is judged against.

Independent of both codes: nothing here reads sinter's or LAMMPS's source,
only the textbook relations (Hertz 1882, Tsuji et al. 1992, Johnson-Kendall-
Roberts 1971, Derjaguin-Muller-Toporov 1975, Marshall 2009's fit as LAMMPS
uses it for `damping tsuji`).  Standard library only.

    python3 bench/laws/closed_form.py        # prints the table of this file's numbers
"""

from __future__ import annotations

import math

PI = math.pi


# ------------------------------------------------------------------ Hertz

def e_star(E, nu):
    """Effective modulus of two like spheres: 1/E* = 2 (1 - nu^2)/E."""
    return E / (2.0 * (1.0 - nu * nu))


def g_star(E, nu):
    """Effective shear modulus of two like spheres: 1/G* = 2 (2 - nu)/G."""
    G = E / (2.0 * (1.0 + nu))
    return G / (2.0 * (2.0 - nu))


def khat(Es, Rs):
    """Hertz prefactor: F = khat delta^(3/2), khat = 4/3 E* sqrt(R*)."""
    return 4.0 / 3.0 * Es * math.sqrt(Rs)


def hertz_time(m, Rs, Es, v):
    """Undamped Hertz contact duration at approach speed v (reduced mass m).

    tau = 2 * int_0^1 (1 - xi^(5/2))^(-1/2) dxi * (15/16)^(2/5) * (m^2/(R* E*^2 v))^(1/5)
        = 2.868266 (m^2/(R* E*^2 v))^(1/5)
    """
    return HERTZ_TIME * (m * m / (Rs * Es * Es * v)) ** 0.2


def _hertz_time_constant():
    # 2 int_0^1 (1 - u^{5/2})^{-1/2} du: substitute u = 1 - s^2 to remove the
    # end singularity, then Simpson on s in [0, 1].
    n = 20000
    h = 1.0 / n

    def f(s):
        u = 1.0 - s * s
        d = 1.0 - u ** 2.5
        if s == 0.0:
            return 2.0 / math.sqrt(2.5)       # limit of 2 s / sqrt(1 - u^{5/2})
        return 2.0 * s / math.sqrt(d)
    acc = f(0.0) + f(1.0)
    for k in range(1, n):
        acc += (4 if k % 2 else 2) * f(k * h)
    return 2.0 * acc * h / 3.0 * (15.0 / 16.0) ** 0.4


HERTZ_TIME = _hertz_time_constant()


def hertz_peak_overlap(m, Rs, Es, v):
    return (15.0 * m * v * v / (16.0 * Es * math.sqrt(Rs))) ** 0.4


# ------------------------------------------------------ Tsuji dashpot ODE

def tsuji_collision(alpha, dt=2e-5):
    """Head-on Hertz collision with the Tsuji dashpot eta = alpha sqrt(m khat) delta^(1/4).

    In units of T = (m/(khat sqrt(v0)))^(2/5) and delta_s = v0 T the motion is
    X'' = -X^(3/2) - alpha X^(1/4) X',  X(0) = 0, X'(0) = 1  -- no speed left,
    so the restitution depends on alpha alone.  Returns (e, duration in units
    of T).  RK4; the X^(1/4) kink at the ends makes it first order there, so
    the step is small (dt = 2e-5 and 1e-5 agree to 1e-6).
    """
    def acc(x, v):
        xp = max(x, 0.0)
        return -xp * math.sqrt(xp) - alpha * math.sqrt(math.sqrt(xp)) * v
    t, x, v = 0.0, 0.0, 1.0
    while True:
        k1x, k1v = v, acc(x, v)
        k2x, k2v = v + 0.5 * dt * k1v, acc(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v)
        k3x, k3v = v + 0.5 * dt * k2v, acc(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v)
        k4x, k4v = v + dt * k3v, acc(x + dt * k3x, v + dt * k3v)
        nx = x + dt / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x)
        nv = v + dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        if nx <= 0.0 and t > 0.0:
            w = x / (x - nx)
            return -(v + w * (nv - v)), t + w * dt
        if nv >= 0.0 and nx <= 0.0:
            return 0.0, t
        t, x, v = t + dt, nx, nv
        if t > 100.0:
            return 0.0, t


def tsuji_time_unit(m, Rs, Es, v):
    return (m / (khat(Es, Rs) * math.sqrt(v))) ** 0.4


def alpha_for_restitution(e):
    """The alpha of the Tsuji dashpot that rebounds with restitution e (bisection on the ODE)."""
    if e >= 1.0:
        return 0.0
    lo, hi = 0.0, 1.0
    while tsuji_collision(hi)[0] > e:
        hi *= 2.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if tsuji_collision(mid, dt=1e-4)[0] > e:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def marshall_alpha(e):
    """Marshall (2009) eq. 53 fit of Tsuji's alpha(e), as LAMMPS `damping tsuji` uses it."""
    return (1.2728 - 4.2783 * e + 11.087 * e ** 2 - 22.348 * e ** 3 + 27.467 * e ** 4
            - 18.022 * e ** 5 + 4.8218 * e ** 6)


# ------------------------------------------------------------------- JKR

def jkr_delta(a, Rs, Es, w):
    """Overlap at contact radius a: delta = a^2/R* - sqrt(2 pi w a / E*)."""
    return a * a / Rs - math.sqrt(2.0 * PI * w * a / Es)


def jkr_force(a, Rs, Es, w):
    """Repulsive-positive force at contact radius a: 4 E* a^3/(3 R*) - sqrt(8 pi w E* a^3)."""
    return 4.0 * Es * a ** 3 / (3.0 * Rs) - math.sqrt(8.0 * PI * w * Es * a ** 3)


def jkr_radii(Rs, Es, w):
    """(a_c, a_0, a_eq): neck failure under displacement control, first touch, zero force."""
    ac = (PI * w * Rs * Rs / (8.0 * Es)) ** (1.0 / 3.0)
    a0 = (2.0 * PI * w * Rs * Rs / Es) ** (1.0 / 3.0)
    aeq = (4.5 * PI * w * Rs * Rs / Es) ** (1.0 / 3.0)
    return ac, a0, aeq


def jkr_pull_off(Rs, w):
    return 1.5 * PI * w * Rs


def jkr_pull_off_radius(Rs, Es, w):
    """Contact radius where F is least (load-controlled pull-off): a^3 = 9 pi w R*^2/(8 E*)."""
    return (9.0 * PI * w * Rs * Rs / (8.0 * Es)) ** (1.0 / 3.0)


def jkr_snap_energy(Rs, Es, w, n=20000, a_end=None):
    """Work the neck absorbs between first touch (delta = 0) and failure (delta_c):
    E_snap = int_{delta_c}^0 (-F) d delta, integrated over a (Simpson).  With
    `a_end` the contact is taken to end at that contact radius instead (e.g.
    the load-controlled pull-off radius)."""
    ac, a0, _ = jkr_radii(Rs, Es, w)
    if a_end is not None:
        ac = a_end
    h = (a0 - ac) / n

    def g(a):  # -F(a) d delta/da
        dd = 2.0 * a / Rs - 0.5 * math.sqrt(2.0 * PI * w / (Es * a))
        return -jkr_force(a, Rs, Es, w) * dd
    acc = g(ac) + g(a0)
    for k in range(1, n):
        acc += (4 if k % 2 else 2) * g(ac + k * h)
    return acc * h / 3.0


def jkr_min_force(Rs, Es, w, n=200000):
    """Minimum of F on the stable branch (a > a_c), by scanning: should be -1.5 pi w R*."""
    ac, a0, _ = jkr_radii(Rs, Es, w)
    return min(jkr_force(ac + (4.0 * a0 - ac) * k / n, Rs, Es, w) for k in range(n + 1))


def jkr_equilibrium_overlap(Rs, Es, w):
    return jkr_delta(jkr_radii(Rs, Es, w)[2], Rs, Es, w)


# ------------------------------------------------------------------- DMT

def dmt_pull_off(Rs, w):
    return 2.0 * PI * w * Rs


def dmt_equilibrium_overlap(Rs, Es, w):
    """Hertz force balances the constant pull: khat delta^(3/2) = 2 pi w R*."""
    return (dmt_pull_off(Rs, w) / khat(Es, Rs)) ** (2.0 / 3.0)


# ------------------------------------------------- oblique, rigid-body bound

def gross_slip_tangent(mu, e, m_over_i_r2=2.5):
    """tan(theta) above which an oblique sphere-sphere impact slides throughout
    (Coulomb, rigid-body impulse): v_t/v_n > mu (1 + e) (1 + m R^2/I) with
    I = 2/5 m R^2 (both spheres alike)."""
    return mu * (1.0 + e) * (1.0 + m_over_i_r2)


if __name__ == "__main__":
    print(f"Hertz time constant {HERTZ_TIME:.7f} (2.868266)")
    for a in (0.0, 0.2, 0.5, 1.0):
        e, t = tsuji_collision(a)
        e2, t2 = tsuji_collision(a, dt=1e-5)
        print(f"Tsuji alpha={a}: e={e:.7f} (dt/2: {e2:.7f}) duration/T={t:.6f}")
    for e in (0.5, 0.9):
        am = marshall_alpha(e)
        print(f"e={e}: alpha(ODE)={alpha_for_restitution(e):.5f}  Marshall={am:.5f} -> e={tsuji_collision(am)[0]:.5f}"
              f"  sqrt2*Marshall={math.sqrt(2)*am:.5f} -> e={tsuji_collision(math.sqrt(2)*am)[0]:.5f}")
