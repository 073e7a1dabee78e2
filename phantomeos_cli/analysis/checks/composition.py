"""``composition``: is the mean molecular weight used plausible for gas at the temperature it gives?

T of most EOS is mu (P/rho) / Rg: a wrong mu gives a wrong T in proportion, and every T looks
plausible on its own.  But gas of given (rho, T) has a composition: molecular below ~2,000 K
(mu ~ 2.3), atomic, ionised above ~1e4 K (mu ~ 0.6).  This check sets the mu the EOS used (the
parameter, or the EOS's own per-particle mu) against an equilibrium estimate at the recomputed
(rho, T): Phantom's own fit of H2 dissociation and H and He ionisation (Hirai et al. 2020, the
``ionization_mod`` that ieos 20 uses, evaluated here by :func:`mu_equilibrium`), with X and
Y = 1 - X - Z.  1/mu = (x_H2/2 + x_H) X + (x_He+ + x_He++ - 1) Y/4 + 1/2, x from the fit.

What is held (bounded memory): the mass in :data:`NBINS` bins of log10(mu_used / mu_eq), the mass
in each state (molecular, atomic, ionised), the T range of the mass off by more than
:data:`FACTOR`, and mass-weighted sums of mu_eq.  Thresholds: docs/check.md.
"""
from __future__ import annotations

import math

import numpy as np

from ...eos.gasradrec import ionization as ion
from .report import FAIL, NA, PASS, WARN, Check

#: mu_used / mu_eq beyond this factor (either way) counts as implausible.  Between the states mu
#: changes by ~1.8x (molecular/atomic) and ~2.1x (atomic/ionised): 1.5 separates them, and a run
#: that keeps one mu through a transition zone (a choice, not an error) stays under it in most of its mass
FACTOR = 1.5
#: a warning when this mass fraction (or more) is off by FACTOR; a failure when most of it is
WARN_FRACTION = 0.1
FAIL_FRACTION = 0.5
NBINS = 80  # log10 ratio from -2 to 2, 0.05 dex
X_DEFAULT, Z_DEFAULT = 0.74, 0.02  # Phantom's X_in, Z_in (eos.f90)


def _rapid_tanh(x):
    x2 = x * x
    tp = (((x2 + 105.0) * x2 + 945.0) * x) / (((x2 + 28.0) * x2 + 63.0) * 15.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        te = np.sign(x) - ion.TANH_C / x
    return np.where(np.abs(x) >= ion.TANH_EDGE, te, tp)


def ionisation_fractions(rho_cgs, T, Y):
    """x(4, n): H2 dissociated, H ionised, He singly and doubly ionised (Phantom's get_xion)."""
    rho_cgs = np.asarray(rho_cgs, dtype=float)
    logd = np.log10(rho_cgs)
    logT = np.log10(np.asarray(T, dtype=float))
    logq = np.maximum(-14.0, logd) - 2.0 * logT + 12.0
    yfac = 1.0 - ion.FREC * Y
    hi = logd >= ion.EDGE
    a1 = np.where(hi, ion.AREC1_HI, ion.AREC[0])
    b1 = np.where(hi, ion.BREC1_HI, ion.BREC[0])
    out = np.empty((4,) + logT.shape)
    for k in range(4):
        ttra = a1 * ion.LOGEION[0] + b1 * logq if k == 0 else yfac * ion.AREC[k] * ion.LOGEION[k] + ion.BREC[k] * logq
        width = ttra * ion.CREC[k] * (1.0 + ion.DREC[k] * logq)
        out[k] = 0.5 * (_rapid_tanh((logT - ttra) / width) + 1.0)
    return out


def mu_equilibrium(rho_cgs, T, X, Z):
    """Equilibrium mean molecular weight at (rho [g/cm^3], T [K]) for hydrogen fraction X, metals Z."""
    Y = 1.0 - X - Z
    x = ionisation_fractions(rho_cgs, T, Y)
    imu = (0.5 * x[0] + x[1]) * X + 0.25 * (x[2] + x[3] - 1.0) * Y + 0.5
    return 1.0 / imu, x


class CompositionAccumulator:
    def __init__(self, unit_density, X, Z, mu_param):
        self.udens = float(unit_density)
        self.X, self.Z = float(X), float(Z)
        self.mu_param = mu_param
        self.hist = np.zeros(NBINS)
        self.state = np.zeros(3)  # molecular, atomic, ionised (mass)
        self.sum_m = self.sum_m_mueq = self.sum_m_mu = 0.0
        self.off_t = [math.inf, -math.inf]
        self.off_mass = [0.0, 0.0]  # mass with mu_used/mu_eq above FACTOR, below 1/FACTOR
        self.n_skipped = 0

    def update(self, density, res, mass) -> None:
        if "temperature" not in res:
            return
        T = np.asarray(res["temperature"], dtype=float)
        mu = np.asarray(res["mu"], dtype=float) if "mu" in res else np.full(T.shape, float(self.mu_param))
        rho = np.asarray(density, dtype=float) * self.udens
        m = np.broadcast_to(np.asarray(mass, dtype=float), T.shape)
        ok = np.isfinite(T) & (T > 0) & np.isfinite(rho) & (rho > 0) & np.isfinite(mu) & (mu > 0)
        self.n_skipped += int(np.count_nonzero(~ok))
        if not ok.any():
            return
        T, mu, rho, m = T[ok], mu[ok], rho[ok], m[ok]
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            mueq, x = mu_equilibrium(rho, T, self.X, self.Z)
        lr = np.log10(mu / mueq)
        k = np.clip(np.floor((lr + 2.0) / 4.0 * NBINS).astype(np.int64), 0, NBINS - 1)
        self.hist += np.bincount(k, weights=m, minlength=NBINS)
        ion_ = x[1] >= 0.5
        mol = (x[0] < 0.5) & ~ion_
        self.state += [m[mol].sum(), m[~mol & ~ion_].sum(), m[ion_].sum()]
        self.sum_m += m.sum()
        self.sum_m_mueq += (m * mueq).sum()
        self.sum_m_mu += (m * mu).sum()
        lf = math.log10(FACTOR)
        off = np.abs(lr) > lf
        self.off_mass[0] += float(m[lr > lf].sum())
        self.off_mass[1] += float(m[lr < -lf].sum())
        if off.any():
            self.off_t = [min(self.off_t[0], float(T[off].min())), max(self.off_t[1], float(T[off].max()))]

    def fractions(self) -> tuple[float, float]:
        """Mass fractions with mu_used/mu_eq above FACTOR and below 1/FACTOR."""
        if self.sum_m <= 0:
            return 0.0, 0.0
        return self.off_mass[0] / self.sum_m, self.off_mass[1] / self.sum_m


_STATES = ("molecular", "atomic", "ionised")


def composition_check(acc, pl, physical: bool, suspects: str) -> Check:
    name = "composition"
    C = acc.composition
    if C is None:
        why = ("the dump is in units of 1, where T means nothing" if not physical and "temperature" in pl.model.yields
               else f"ieos {pl.model.ieos} ({pl.model.name}) has no gas temperature with a mean molecular weight")
        return Check(name, NA, why, {})
    if C.sum_m <= 0:
        return Check(name, NA, "no particle with a finite positive T and density", {})
    hi, lo = C.fractions()
    mu_used = C.sum_m_mu / C.sum_m
    mu_eq = C.sum_m_mueq / C.sum_m
    states = C.state / C.state.sum()
    dominant = _STATES[int(np.argmax(states))]
    numbers = {"factor": FACTOR, "warn_fraction": WARN_FRACTION, "fail_fraction": FAIL_FRACTION,
               "X": C.X, "Z": C.Z, "mu_used_mass_weighted": mu_used, "mu_equilibrium_mass_weighted": mu_eq,
               "mass_fraction_mu_too_high": hi, "mass_fraction_mu_too_low": lo,
               "state_mass_fractions": dict(zip(_STATES, states.tolist())),
               "T_range_off": C.off_t if math.isfinite(C.off_t[0]) else None, "n_skipped": C.n_skipped,
               "model": "Phantom's ionization_mod fit (H2, H, He, He+), Hirai et al. 2020"}
    per = "the EOS's own mu" if C.mu_param is None else f"mu = {C.mu_param:g}"
    text = (f"{per}: mass-weighted mu {mu_used:.3g}; gas at these (rho, T) is mostly {dominant} "
            f"(mu_eq {mu_eq:.3g} for X = {C.X:g}, Z = {C.Z:g}); {100 * (hi + lo):.3g}% of the mass off by more than "
            f"x{FACTOR:g}")
    off = hi + lo
    if off >= WARN_FRACTION:
        t0, t1 = C.off_t
        way = "too high" if hi >= lo else "too low"
        cause = (f"{per} is {way} for gas at T {t0:.3g} .. {t1:.3g} K, which is mostly {dominant} "
                 f"(mu ~ {mu_eq:.3g}): {100 * off:.3g}% of the mass has mu off by more than x{FACTOR:g}")
        if "temperature" in pl.model.yields and C.mu_param is not None:
            cause += "; T itself scales with mu here, so T is off too"
        status = FAIL if off >= FAIL_FRACTION else WARN
        return Check(name, status, f"{cause}: check {suspects} ({text})", numbers)
    return Check(name, PASS, text, numbers)
