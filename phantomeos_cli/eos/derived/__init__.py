"""Derived quantities of the gas state, defined as Phantom's own routines define them: entropy
(``eos::entropy``), ionisation fractions (``ionization_mod::get_xion`` for ieos 20, the Saha solution
``ionisation_fraction`` for other gas EOS), recombination energy (``get_erec_components``), the
radiation-pressure fraction, and the quantity specs tying them to the EOS registry (:mod:`.spec`).

Kernels (compiled, module level, cgs in and out) live in :mod:`.entropy`, :mod:`.saha`,
:mod:`.xion`, :mod:`.radiation`; their independent numpy statements are the tests' oracles
(``tests/oracles/derived.py``).  This package holds no EOS model (the registry skips it).
"""
