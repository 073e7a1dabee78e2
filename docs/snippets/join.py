import sarracen

import phantomeos_cli as pe

gas, sinks = sarracen.read_phantom("sample_dumps/disc_00000")  # sarracen: [gas, sinks] when there are sinks
dr = pe.recompute([gas, sinks], path="sample_dumps/disc_00000")  # path=: finds disc.in, as for a path
eos = dr.to_frame()  # one row per gas particle: rho, P, cs, T (code units; T in K)

# the rows are labelled as sarracen labels them: the dump's 1-based index minus 1
assert (eos.index == dr.index - 1).all()
joined = gas.join(eos)  # line up by label
print(joined[["x", "y", "h", "rho", "P", "cs", "T"]].describe())

# or let phantom-eos add the columns to sarracen's frame, as sdf['P'] = ... would
sdf = pe.add_columns(gas, sinks=sinks, path="sample_dumps/disc_00000", system="cgs")
print(sdf[["P", "cs", "T"]].head())  # dyn/cm^2, cm/s, K

# with units: unyt arrays (pip install 'phantom-eos[units]')
P = dr.with_units()["pressure"]
print(P.to("Pa")[:3], dr.with_units()["sound_speed"].to("km/s")[:3])
