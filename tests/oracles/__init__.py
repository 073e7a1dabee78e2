"""Independent numpy re-statements of the compiled EOS kernels, used by the tests as oracles.

They are not on the run-time path (phantomeos_cli never imports them): the kernels in
``phantomeos_cli/eos`` are the only implementation the program runs.  Each oracle states the same
algorithm in array form; tests hold kernel and oracle equal (bit for bit where the arithmetic is
the same, to a stated tolerance where the kernel reorders it), and both against Phantom's numbers.
"""
from __future__ import annotations

import contextlib
import dataclasses


@contextlib.contextmanager
def model_replaced(ieos: int, func):
    """Inside the block, ``compute(ieos, ...)`` (and everything else that looks the model up) runs
    ``func`` -- an oracle's model function -- in place of the registered one: the oracle then goes
    through the same parameter resolution, validation and flag counting as the kernel."""
    from phantomeos_cli.eos import registry

    model = registry.get_model(ieos)
    registry._REGISTRY[ieos] = dataclasses.replace(model, func=func)
    try:
        yield
    finally:
        registry._REGISTRY[ieos] = model
