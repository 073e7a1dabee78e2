phantom-eos check sample_dumps/disc_00000 sample_dumps/star_00000   # PASS / WARN / FAIL per dump, then a report of each
