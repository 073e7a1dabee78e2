from pathlib import Path

import h5py
import pandas as pd

history = pd.read_csv("eos/phantom-eos-run.csv")  # one row per dump: time, N, min/median/max of T, P, cs
print(history[["dump", "time", "n", "T_min", "T_median", "T_max"]])

for out in sorted(Path("eos").glob("*.eos.h5")):
    with h5py.File(out) as f:
        T = f["temperature"][()]
        print(out.name, f.attrs["ieos"], f.attrs["eos_name"], T.min(), T.max())
