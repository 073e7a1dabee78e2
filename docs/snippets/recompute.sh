phantom-eos recompute sample_dumps/disc_00000    # -> sample_dumps/disc_00000.eos.h5
phantom-eos info sample_dumps/disc_00000         # what the dump holds, ieos, each parameter and its source
