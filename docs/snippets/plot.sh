phantom-eos plot sample_dumps/disc_00000    # -> sample_dumps/disc_00000.temperature.profile.png, T against R
