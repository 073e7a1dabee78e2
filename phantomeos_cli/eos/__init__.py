"""Equations of state, one module per Phantom family; see :mod:`.registry`."""
from .registry import EOSModel, EOSState, ParamSpec, all_models, get_model, register, supported

__all__ = ["EOSModel", "EOSState", "ParamSpec", "all_models", "get_model", "register", "supported"]
