"""Writers of small synthetic tables in Phantom's own formats (for tests and benchmarks).

One module per tabulated family (e.g. ``mesa_tables.py``); each writes files that Phantom's reader
would accept, from an analytic model, so that interpolation can be checked against the model.
"""
