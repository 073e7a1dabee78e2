"""Write the small sample dumps shipped in sample_dumps/ (native Phantom format, via sarracen).

    python sample_dumps/make_samples.py      # rewrites disc_00000, cbdisc_00000, star_00000 and .in files

Three runs a user meets first:
* ``disc_00000``   locally isothermal disc around one 1 Msun star (ieos 3), au / Msun units, 3000 gas;
* ``cbdisc_00000`` circumbinary disc around a 1 + 0.5 Msun binary (ieos 14), 3000 gas, 2 sinks;
* ``star_00000``   adiabatic star with stored u (ieos 2), Rsun / Msun units, 3000 gas: rho ~ (1 - r^2)^1.5
  (close to an n = 1.5 polytrope) and u from its hydrostatic equilibrium (``check``'s virial ratio ~1).
The particle distributions are random draws from smooth models (deterministic seed); h is set
from the model density, h = hfact (m/rho)^(1/3), and stored as float32 as Phantom does.
"""
from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
AU, MSUN, RSUN, G = 1.496e13, 1.9891e33, 6.9595e10, 6.672041e-8  # Phantom's physcon values
N = 3000
HFACT = 1.2


def _utime(udist: float, umass: float) -> float:
    return math.sqrt(udist ** 3 / (G * umass))


def _header(ieos: int, udist: float, umass: float, mass: float, **eos) -> dict:
    p = {"file_identifier": "FT:Phantom:phantom-eos sample: (hydro): written by make_samples.py",
         "ieos": np.int32(ieos), "nblocks": np.int32(1), "isink": np.int32(eos.pop("isink", 0)), "time": 0.0,
         "dtmax": 1.0,
         "hfact": HFACT, "tolh": 1e-4, "C_cour": 0.3, "C_force": 0.25, "alpha": 0.1,
         "massoftype": mass, "gamma": eos.pop("gamma", 1.0), "RK2": 1.5 * eos.pop("polyk", 0.0),
         "polyk2": 0.0, "qfacdisc": eos.pop("qfacdisc", 0.75), "qfacdisc2": 0.75, "cs_min": 0.0,
         "udist": udist, "umass": umass, "utime": _utime(udist, umass), "umagfd": 1.0}
    assert not eos, eos
    return p


def _disc_particles(rng, rin, rout, p_index, hr_ref, r_ref, q, mdisc):
    """Positions in a disc with surface density ~ R^-p and H = (H/R)_ref R_ref (R/R_ref)^(1.5-q)."""
    u = rng.random(N)
    a = 2.0 - p_index
    R = (rin ** a + u * (rout ** a - rin ** a)) ** (1.0 / a)
    phi = rng.random(N) * 2 * np.pi
    H = hr_ref * r_ref * (R / r_ref) ** (1.5 - q)
    z = rng.normal(0.0, H)
    sigma0 = mdisc * a / (2 * np.pi * (rout ** a - rin ** a))
    rho = sigma0 * R ** (-p_index) / (np.sqrt(2 * np.pi) * H) * np.exp(-0.5 * (z / H) ** 2)
    return R * np.cos(phi), R * np.sin(phi), z, rho


def _write(name: str, columns: dict, params: dict, sinks: dict | None, infile_lines: list[str]) -> None:
    import pandas as pd
    import sarracen

    sdf = sarracen.SarracenDataFrame(pd.DataFrame(columns), params=params)
    sink_df = sarracen.SarracenDataFrame(pd.DataFrame(sinks), params=params) if sinks else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sarracen.write_phantom(str(HERE / name), sdf, sink_df)
    prefix = name.rsplit("_", 1)[0]
    text = ["# Runtime options file for Phantom (sample written by phantom-eos make_samples.py)", ""]
    text += [f"{line}" for line in infile_lines]
    (HERE / f"{prefix}.in").write_text("\n".join(text) + "\n")
    back = sarracen.read_phantom(str(HERE / name))
    n_back = len(back[0] if isinstance(back, list) else back)
    assert n_back == N, (name, n_back)


def _opt(name: str, value, comment: str) -> str:
    return f"{name:>20} = {value:>12}    ! {comment}"


def make_disc(rng) -> None:
    mass = 0.01 / N
    x, y, z, rho = _disc_particles(rng, 1.0, 30.0, 1.0, 0.05, 10.0, 0.25, 0.01)
    h = (HFACT * (mass / rho) ** (1.0 / 3.0)).astype(np.float32)
    polyk = (0.05 * math.sqrt(1.0 / 10.0)) ** 2 * 10.0 ** (2 * 0.25)  # cs^2 at R = 1: (H/R * v_K)^2 R^2q
    params = _header(3, AU, MSUN, mass, polyk=polyk, qfacdisc=0.25)
    cols = {"x": x, "y": y, "z": z, "h": h}
    sinks = {"x": [0.0], "y": [0.0], "z": [0.0], "m": [1.0], "h": [1.0]}
    _write("disc_00000", cols, params, sinks,
           ["# options controlling equation of state", _opt("ieos", 3, "eqn of state (3=locally iso)"),
            _opt("mu", 2.381, "mean molecular weight")])


def make_cbdisc(rng) -> None:
    mass = 0.005 / N
    x, y, z, rho = _disc_particles(rng, 2.5, 12.0, 1.0, 0.1, 2.5, 0.375, 0.005)
    h = (HFACT * (mass / rho) ** (1.0 / 3.0)).astype(np.float32)
    polyk = (0.1 * math.sqrt(1.5 / 2.5)) ** 2 * 2.5 ** (2 * 0.375)
    params = _header(14, AU, MSUN, mass, polyk=polyk, qfacdisc=0.375)
    cols = {"x": x, "y": y, "z": z, "h": h}
    a = 1.0
    sinks = {"x": [-a / 3.0, 2.0 * a / 3.0], "y": [0.0, 0.0], "z": [0.0, 0.0], "m": [1.0, 0.5], "h": [0.1, 0.1]}
    _write("cbdisc_00000", cols, params, sinks,
           ["# options controlling equation of state",
            _opt("ieos", 14, "eqn of state (14=Farris binary)"), _opt("mu", 2.381, "mean molecular weight")])


def _hydrostatic_u(r, gamma, n_grid=20001):
    """u = P / ((gamma - 1) rho) with P(r) = int_r^1 G M(r') rho(r') / r'^2 dr' for rho ~ (1 - r^2)^1.5
    (code units, G = M = R = 1): the star is in hydrostatic equilibrium (virial ratio 1), as a relaxed
    Phantom star is; a floor of 1e-6 at the surface, where P and u go to 0."""
    grid = np.linspace(0.0, 1.0, n_grid)
    rho = (1 - grid ** 2) ** 1.5
    shell = 4 * np.pi * grid ** 2 * rho
    m = np.concatenate([[0.0], np.cumsum(0.5 * (shell[1:] + shell[:-1]) * np.diff(grid))])
    rho, m = rho / m[-1], m / m[-1]  # normalised to M = 1
    g = np.where(grid > 0, m * rho / np.where(grid > 0, grid, 1.0) ** 2, 0.0)
    p = np.concatenate([np.cumsum((0.5 * (g[1:] + g[:-1]) * np.diff(grid))[::-1])[::-1], [0.0]])
    rho_r = np.interp(r, grid, rho)
    return np.maximum(np.interp(r, grid, p) / ((gamma - 1.0) * np.maximum(rho_r, 1e-300)), 1e-6)


def make_star(rng) -> None:
    """n = 1.5 polytrope approximated by rho ~ (1 - r^2)^1.5, u from hydrostatic equilibrium of that profile."""
    mass = 1.0 / N
    r = []
    while sum(map(len, r)) < N:  # rejection sampling of the density profile
        cand = rng.random(4 * N)
        # radii drawn from dM/dr ~ r^2 rho(r) (max of r^2 (1 - r^2)^1.5 is 0.1859 at r^2 = 0.4), so the
        # particles follow the density that sets their h
        keep = rng.random(4 * N) * 0.186 < cand ** 2 * (1 - cand ** 2) ** 1.5
        r.append(cand[keep])
    r = np.concatenate(r)[:N]
    cost = 2 * rng.random(N) - 1
    phi = 2 * np.pi * rng.random(N)
    sint = np.sqrt(1 - cost ** 2)
    x, y, z = r * sint * np.cos(phi), r * sint * np.sin(phi), r * cost
    rho = 1.0 / (4 * np.pi * 0.0953) * (1 - r ** 2) ** 1.5  # normalised to M = 1
    u = _hydrostatic_u(r, 1.66666667)
    h = (HFACT * (mass / rho) ** (1.0 / 3.0)).astype(np.float32)
    params = _header(2, RSUN, MSUN, mass, gamma=1.66666667)
    cols = {"x": x, "y": y, "z": z, "h": h, "u": u}
    _write("star_00000", cols, params, None,
           ["# options controlling equation of state", _opt("ieos", 2, "eqn of state (2=adiab)"),
            _opt("mu", 0.6, "mean molecular weight")])


if __name__ == "__main__":
    rng = np.random.default_rng(20261213)
    make_disc(rng)
    make_cbdisc(rng)
    make_star(rng)
    print("wrote", ", ".join(sorted(p.name for p in HERE.iterdir() if p.suffix in ("", ".in") and p.is_file())))
