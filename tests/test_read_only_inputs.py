"""Models get read-only inputs (registry.EOSState.read_only), so that a caller's writable arrays, a dump's
read-only ones, a single mu/gamma and a per-particle one share one compiled specialisation of a kernel."""
import subprocess
import sys

import numpy as np
from oracles import model_replaced

import phantomeos_cli as pe
from phantomeos_cli.eos import get_model
from phantomeos_cli.eos.common import per_particle

HEADER = {"gamma": 5 / 3, "RK2": 1e-3}


def _inputs(n=64):
    rng = np.random.default_rng(5)
    return 10.0 ** rng.uniform(-4, -2, n), rng.uniform(1e-3, 1e-2, n)


def test_the_model_function_is_handed_read_only_arrays():
    seen = []
    real = get_model(2).func

    def spy(state, p):
        seen.append(state)
        return real(state, p)

    rho, u = _inputs()
    assert rho.flags.writeable and u.flags.writeable
    with model_replaced(2, spy):
        res = pe.compute(2, rho, u=u, header=HEADER)
    assert np.isfinite(res["pressure"]).all()
    state = seen[-1]
    assert not state.rho.flags.writeable and not state.u.flags.writeable
    assert rho.flags.writeable and u.flags.writeable  # the caller's arrays are left as they were


def test_single_and_per_particle_parameters_are_both_read_only():
    one, s1 = per_particle(5 / 3, 10)
    many, s2 = per_particle(np.full(10, 1.4), 10)
    assert (s1, s2) == (0, 1)
    assert not one.flags.writeable and not many.flags.writeable


_SHARED = """
import numpy as np, phantomeos_cli as pe
from phantomeos_cli.eos import ideal
rng = np.random.default_rng(5)
rho, u = 10.0 ** rng.uniform(-4, -2, 64), rng.uniform(1e-3, 1e-2, 64)
ro_rho, ro_u = rho.view(), u.view()
ro_rho.flags.writeable = ro_u.flags.writeable = False
h = {"gamma": 5 / 3, "RK2": 1e-3}
pe.compute(2, ro_rho, u=ro_u, header=h)  # the specialisation a dump's arrays get
before = len(ideal._ideal.signatures)
pe.compute(2, rho, u=u, header=h)  # a caller's writable arrays
pe.compute(2, rho, u=u, header=h, params={"gamma": np.full(rho.size, 1.4)})  # per-particle gamma
print(before, len(ideal._ideal.signatures))
"""


def test_writable_read_only_and_per_particle_inputs_share_one_specialisation():
    """In a fresh process (no specialisation loaded by another test): the three calls use one."""
    out = subprocess.run([sys.executable, "-c", _SHARED], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["1", "1"], out


_PLACEHOLDERS = """
import numpy as np, phantomeos_cli as pe
from phantomeos_cli.eos import ideal, hiir
from phantomeos_cli.eos.gasradrec import kernels as grk
rng = np.random.default_rng(5)
rho, u = 10.0 ** rng.uniform(-4, -2, 64), rng.uniform(1e-3, 1e-2, 64)
T = np.where(rng.uniform(size=64) < 0.5, 1e4, 100.0)
ro = [a.view() for a in (rho, u, T)]
for a in ro:
    a.flags.writeable = False
h = {"gamma": 5 / 3, "RK2": 1e-3}
counts = []
pe.compute(2, ro[0], u=ro[1], header=h)
a = len(ideal._ideal.signatures)
pe.compute(2, rho, header=h, params={"polyk": 0.3})  # no u: P = K rho^gamma
counts.append((a, len(ideal._ideal.signatures)))
pe.compute(21, ro[0], temperature=ro[2], header=h)
a = len(hiir._hiir_iso.signatures)
pe.compute(21, rho, header=h, params={"hii_stored_T": 0})
counts.append((a, len(hiir._hiir_iso.signatures)))
un = {"udist": 6.9595e10, "umass": 1.9891e33, "utime": 1593.7103639003628}
pe.compute(20, ro[0], u=ro[1], units=un, params={"X": 0.7, "Z": 0.02})
a = len(grk._run_all.signatures)
pe.compute(20, rho, u=u, units=un, params={"X": np.full(64, 0.7), "Z": 0.02})
pe.compute(20, rho, u=u, units=un, temperature=np.full(64, 1e4), params={"X": 0.7, "Z": np.full(64, 0.02)})
counts.append((a, len(grk._run_all.signatures)))
print(counts)
"""


def test_placeholders_and_copies_made_inside_a_model_are_read_only_too():
    """An input a model makes itself has the given one's type: ieos 2 without u (P = K rho^gamma), ieos 21
    with hii_stored_T=0 (no T), ieos 20 with a single X, Z broadcast to every particle or a T guess.  Each
    used to be a second (third) specialisation, compiled at the user's first such call: 2, 2 and 3."""
    out = subprocess.run([sys.executable, "-c", _PLACEHOLDERS], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[(1, 1), (1, 1), (1, 1)]", out
