phantom-eos check sample_dumps/disc_00000 sample_dumps/star_00000   # one line per dump: OK / WARN and why
