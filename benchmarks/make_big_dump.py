"""Write a large native Phantom dump (any N) with only the columns an EOS needs, in bounded memory.

    python benchmarks/make_big_dump.py OUT_DIR --n 100000000 [--ieos 2] [--blocks 1] [--geometry star]

The file has Phantom's native layout (capture pattern, identifier, the 8 header types, block headers,
tagged arrays; gfortran subrecords for records over 2 GiB, MPI blocks with ``--blocks``): h (real*4)
and, by ieos, u (ieos 2, 12) or x, y, z (ieos 3), as real*8.  Values are random but physical: a
power-law density, u in [1, 2].  Written chunk by chunk; the run's .in file beside it.  Used by
bench_scale.py.

``--geometry star`` (ieos 2 only) writes a whole star instead, for plots: x, y, z, u (real*8) and h
(real*4) of a sphere of radius 1 R_sun and 1 M_sun (solar units, G = 1) with rho ~ (1 - r^2)^1.5 (close
to an n = 1.5 polytrope, as sample_dumps/star_00000) and u = 0.5 (1 - r^2) + 0.005, h from the model
density at the particle's radius; named bigNstar_N_00000.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from phantomeos_cli.io.native import MAX_SUBRECORD  # noqa: E402

E = "<"


def _rec(fh, payload: bytes) -> None:
    m = np.array([len(payload)], dtype=E + "i4").tobytes()
    fh.write(m + payload + m)


def _header(fh, values: dict) -> None:
    """The 8 header types (default int, i1, i2, i4, i8, default real, r4, r8) with our keys."""
    kinds = {"i4": [], "r8": []}
    for k, v in values.items():
        kinds["i4" if isinstance(v, int) else "r8"].append((k, v))
    order = ["i4d", "i1", "i2", "i4", "i8", "r8d", "r4", "r8"]
    for t in order:
        items = kinds["i4"] if t == "i4d" else kinds["r8"] if t == "r8d" else []
        _rec(fh, np.array([len(items)], dtype=E + "i4").tobytes())
        if items:
            _rec(fh, b"".join(k.ljust(16).encode() for k, _ in items))
            dt = E + ("i4" if t == "i4d" else "f8")
            _rec(fh, np.array([v for _, v in items], dtype=dt).tobytes())


def _big_record(fh, n: int, dtype: str, fill, chunk: int) -> None:
    """A record of n values written chunk by chunk, split in subrecords past gfortran's limit."""
    total = n * np.dtype(dtype).itemsize
    left, first = total, True
    pos = 0  # values written
    buf = b""
    while True:
        sub = min(left, MAX_SUBRECORD)
        more = left > sub
        fh.write(np.array([-sub if more else sub], dtype=E + "i4").tobytes())
        need = sub
        while need:
            if not buf:
                k = min(chunk, n - pos)
                buf = np.ascontiguousarray(fill(pos, k), dtype=E + dtype[-2:]).tobytes()
                pos += k
            take = buf[:need]
            fh.write(take)
            buf = buf[len(take):]
            need -= len(take)
        fh.write(np.array([sub if first else -sub], dtype=E + "i4").tobytes())
        left -= sub
        first = False
        if not more:
            break


#: Phantom's solar radius and mass (cm, g) and G (cgs): a star's units
RSUN, MSUN, GCGS = 6.9595e10, 1.9891e33, 6.672041e-8


def _star_radius(u: np.ndarray) -> np.ndarray:
    """Radii (in units of the star's radius, below 0.995) of particles drawn with mass density
    ~ (1 - r^2)^1.5: the inverse of the enclosed-mass fraction, tabulated, at uniform ``u``."""
    r = np.linspace(0.0, 0.995, 4097)
    dm = r * r * (1.0 - r * r) ** 1.5
    m = np.concatenate([[0.0], np.cumsum(0.5 * (dm[1:] + dm[:-1]) * np.diff(r))])
    return np.interp(u, m / m[-1], r)


def _star_fill(name: str, seed: int, hfact: float, m: float):
    """A chunk (start, k) of column ``name`` of the star (see the module docstring)."""
    r_grid = np.linspace(0.0, 0.995, 4097)
    dm = r_grid * r_grid * (1.0 - r_grid * r_grid) ** 1.5
    norm = 4.0 * math.pi * float(np.sum(0.5 * (dm[1:] + dm[:-1]) * np.diff(r_grid)))  # total mass 1 within 0.995

    def f(start, k):
        r = _star_radius(np.random.default_rng([seed, start, 7]).uniform(0.0, 1.0, k))
        if name == "h":
            rho = (1.0 - r * r) ** 1.5 / norm
            return (hfact * (m / rho) ** (1.0 / 3.0)).astype(np.float32)
        if name == "u":
            return 0.5 * (1.0 - r * r) + 0.005
        mu = np.random.default_rng([seed, start, 9]).uniform(-1.0, 1.0, k)
        if name == "z":
            return r * mu
        phi = np.random.default_rng([seed, start, 8]).uniform(0, 2 * math.pi, k)
        s = r * np.sqrt(1.0 - mu * mu)
        return s * np.cos(phi) if name == "x" else s * np.sin(phi)
    return f


def make(out_dir: Path, n: int, ieos: int = 2, blocks: int = 1, seed: int = 1, chunk: int = 1 << 22,
         geometry: str | None = None) -> Path:
    """The dump ``out_dir/big{ieos}_{n}_00000`` (``geometry='star'``: ``big{ieos}star_{n}_00000``), made
    once (an existing file is returned as it is), with its .in file beside it."""
    if geometry not in (None, "star"):
        raise ValueError(f"geometry {geometry!r}: None (by ieos) or 'star'")
    if geometry == "star" and ieos != 2:
        raise ValueError("geometry 'star' is written for ieos 2 (x, y, z, h and u)")
    out_dir.mkdir(parents=True, exist_ok=True)
    prefix = f"big{ieos}{geometry or ''}_{n}"
    path = out_dir / f"{prefix}_00000"
    if path.exists():
        return path
    hfact, mtot = 1.2, 1.0
    header = {"nparttot": n, "ntypes": 8, "npartoftype": n, "nblocks": blocks, "ieos": ieos, "isink": 0,
              "time": 0.0, "hfact": hfact, "massoftype": mtot / n, "gamma": 5.0 / 3.0, "RK2": 1.5 * 2.5e-3,
              "polyk2": 0.0, "qfacdisc": 0.25, "qfacdisc2": 0.75, "cs_min": 0.0,
              "udist": 1.496e13, "umass": 1.9891e33, "utime": 5.0226e6}
    cols = [("h", "f4")] + ([("u", "f8")] if ieos in (2, 12, 20) else []) + \
        ([("x", "f8"), ("y", "f8"), ("z", "f8")] if ieos in (3, 6, 7, 13, 14) or geometry == "star" else [])
    if geometry == "star":
        header.update(udist=RSUN, umass=MSUN, utime=math.sqrt(RSUN ** 3 / (GCGS * MSUN)))
    rng = np.random.default_rng(seed)
    del rng
    m = mtot / n

    disc = any(c == "x" for c, _ in cols)

    def fill(name):
        if geometry == "star":
            return _star_fill(name, seed, hfact, m)

        def f(start, k):
            r = np.random.default_rng([seed, start])
            if name == "h" and disc:  # a disc: rho = 1e-4 R^-2.25 at the particle's own radius (h ~ R^0.75)
                rr = 10.0 ** np.random.default_rng([seed, start, 7]).uniform(-1, 2, k)
                return (hfact * (m / (1e-4 * rr ** -2.25)) ** (1.0 / 3.0)).astype(np.float32)
            if name == "h":  # rho = m (hfact/h)^3 spanning decades
                rho = 10.0 ** r.uniform(-12, -2, k)
                return (hfact * (m / rho) ** (1.0 / 3.0)).astype(np.float32)
            if name == "u":
                return r.uniform(1.0, 2.0, k)
            rr = 10.0 ** np.random.default_rng([seed, start, 7]).uniform(-1, 2, k)  # the radius h was made for
            phi = np.random.default_rng([seed, start, 8]).uniform(0, 2 * math.pi, k)
            return {"x": rr * np.cos(phi), "y": rr * np.sin(phi), "z": r.uniform(-0.05, 0.05, k)}[name]
        return f

    tmp = path.with_name(path.name + ".part")
    with open(tmp, "wb") as fh:
        _rec(fh, np.array([60769], E + "i4").tobytes() + np.array([60878.0], E + "f8").tobytes()
             + np.array([60878, 1, 690706], E + "i4").tobytes())
        _rec(fh, b"FT:Phantom:phantom-eos benchmark dump (hydro)".ljust(100))
        _header(fh, header)
        _rec(fh, np.array([2 * blocks], E + "i4").tobytes())
        per = [n // blocks + (1 if i < n % blocks else 0) for i in range(blocks)]
        start = 0
        for nb in per:
            n4 = sum(1 for _, t in cols if t == "f4")
            n8 = sum(1 for _, t in cols if t == "f8")
            nums = np.zeros(8, dtype=E + "i4")
            nums[6], nums[7] = n4, n8
            _rec(fh, np.array([nb], E + "i8").tobytes() + nums.tobytes())
            _rec(fh, np.array([0], E + "i8").tobytes() + np.zeros(8, E + "i4").tobytes())
            for t in ("f4", "f8"):
                for name, tt in cols:
                    if tt != t:
                        continue
                    _rec(fh, name.ljust(16).encode())
                    f = fill(name)
                    _big_record(fh, nb, E + t, lambda a, k, f=f, s=start: f(s + a, k), chunk)
            start += nb
    tmp.rename(path)
    (out_dir / f"{prefix}.in").write_text(f"ieos = {ieos}\nmu = {0.6 if geometry == 'star' else 2.381}\n")
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out_dir", type=Path)
    ap.add_argument("--n", type=int, default=10_000_000)
    ap.add_argument("--ieos", type=int, default=2)
    ap.add_argument("--blocks", type=int, default=1)
    ap.add_argument("--geometry", choices=("star",), default=None,
                    help="star: a whole star (x, y, z, h, u; ieos 2) for plots")
    a = ap.parse_args()
    print(make(a.out_dir, a.n, a.ieos, a.blocks, geometry=a.geometry))


if __name__ == "__main__":
    main()
