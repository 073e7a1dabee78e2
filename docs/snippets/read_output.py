import json

import h5py
import numpy as np
import unyt

with h5py.File("sample_dumps/star_00000.eos.h5") as f:
    cgs = {name: f[name][()] * f[name].attrs["unit_cgs"] for name in ("density", "pressure", "sound_speed")}
    T = f["temperature"][()]  # K
    index = f["index"][()]  # 1-based position of each row in the dump (sarracen's label + 1)
    params = json.loads(f.attrs["parameters"])  # {name: {"value": ..., "source": ...}}
    print(f.attrs["ieos"], f.attrs["eos_name"], params["mu"], f.attrs["units_system"])

P = unyt.unyt_array(cgs["pressure"], "dyn/cm**2")  # unit-aware, as yt and swiftsimio use
print(P.to("Pa")[:3], np.median(T))
