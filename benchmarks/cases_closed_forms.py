"""Benchmark cases for the closed-form EOS (ieos 1-6, 11, 13, 14); references are the formulas."""
import numpy as np

AU_UNITS = {"udist": 1.496e13, "umass": 1.9891e33, "utime": 5.022728790082334e6}


def _r2(xyz, c):
    d = xyz - np.asarray(c)
    return np.einsum("ij,ij->i", d, d)


def cases(n, rng):
    rho = 10 ** rng.uniform(-12, -2, n)
    u = 10 ** rng.uniform(-3, 1, n)
    xyz = rng.normal(size=(n, 3)) * 20
    sinks = np.array([[-1 / 3, 0, 0, 1.0], [2 / 3, 0, 0, 0.5]])
    q = 0.25
    m_r = sum(m / np.sqrt(_r2(xyz, s[:3])) for s, m in zip(sinks, sinks[:, 3]))
    return [
        dict(label="ieos 1 isothermal", ieos=1, kwargs=dict(rho=rho, params={"polyk": 2.5e-3}, units=AU_UNITS),
             reference={"pressure": 2.5e-3 * rho}),
        dict(label="ieos 2 ideal gas (u stored)", ieos=2,
             kwargs=dict(rho=rho, u=u, params={"gamma": 5 / 3}, units=AU_UNITS),
             reference={"pressure": (2 / 3) * rho * u}),
        dict(label="ieos 3 locally isothermal", ieos=3,
             kwargs=dict(rho=rho, xyz=xyz, params={"polyk": 1e-3, "qfacdisc": q}, units=AU_UNITS),
             reference={"pressure": 1e-3 * _r2(xyz, (0, 0, 0)) ** -q * rho}),
        dict(label="ieos 6 about sink 2", ieos=6,
             kwargs=dict(rho=rho, xyz=xyz, sinks=sinks, params={"polyk": 1e-3, "qfacdisc": q, "isink": 2},
                         units=AU_UNITS),
             reference={"pressure": 1e-3 * _r2(xyz, sinks[1, :3]) ** -q * rho}),
        dict(label="ieos 14 Farris binary", ieos=14,
             kwargs=dict(rho=rho, xyz=xyz, sinks=sinks, params={"polyk": 1e-3, "qfacdisc": q}, units=AU_UNITS),
             reference={"pressure": 1e-3 * (m_r / 1.5) ** (2 * q) * rho}),
        dict(label="ieos 4 GR isothermal", ieos=4, kwargs=dict(rho=rho, params={"polyk": 2.5e-3, "gamma": 5 / 3},
                                                              units=AU_UNITS),
             reference={"pressure": (2 / 3) * 2.5e-3 * rho}),
        dict(label="ieos 5 ideal gas (as ieos 2)", ieos=5,
             kwargs=dict(rho=rho, u=u, params={"gamma": 5 / 3}, units=AU_UNITS),
             reference={"pressure": (2 / 3) * rho * u}),
        dict(label="ieos 11 zero pressure", ieos=11, kwargs=dict(rho=rho, params={"polyk": 2.5e-3}, units=AU_UNITS),
             reference={"pressure": 0.0 * rho}),
        dict(label="ieos 13 Farris, 2 sinks", ieos=13,
             kwargs=dict(rho=rho, xyz=xyz, sinks=sinks, params={"polyk": 1e-3, "qfacdisc": q}, units=AU_UNITS),
             reference={"pressure": 1e-3 * (m_r / 1.5) ** (2 * q) * rho}),
    ]
