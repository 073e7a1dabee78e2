"""The disc-kinematics quantities and the columns they read besides x, y, z: names only, so that planning and
:mod:`.spec` know them without importing :mod:`.kinematics` (its compiled kernels load only when one is asked
for)."""

KINEMATIC = ("mach", "h_over_r", "toomre_q")
VELOCITY_COLUMNS = ("vx", "vy", "vz")
