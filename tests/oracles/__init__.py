"""Independent numpy re-statements of the compiled EOS kernels, used by the tests as oracles.

They are not on the run-time path (phantomeos_cli never imports them): the kernels in
``phantomeos_cli/eos`` are the only implementation the program runs.  Each oracle states the same
algorithm in array form; tests hold kernel and oracle equal (bit for bit where the arithmetic is
the same, to a stated tolerance where the kernel reorders it), and both against Phantom's numbers.
"""
