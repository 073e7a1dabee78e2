import numpy as np, phantomeos_cli as pe
sdf = pe.add_columns("sample_dumps/disc_00000")  # sarracen's DataFrame of the dump, with P, cs, T added
sdf.assign(R=np.hypot(sdf.x, sdf.y)).plot.scatter("R", "T", s=1, loglog=True).figure.savefig("disc_T_R.png")
