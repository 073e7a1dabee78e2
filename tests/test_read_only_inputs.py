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
