"""State-vector layouts of the two plants and the kind codes the kernels dispatch on.

Paper plant (12): pos_ned[0:3] m, vel_ned[3:6] m/s, euler[6:9] rad (roll, pitch, yaw),
euler_rates[9:12] rad/s.
Full plant (17): pos_ned[0:3], vel_ned[3:6], quat[6:10] (w, x, y, z; body FRD to NED),
rates_body[10:13] rad/s, rotor speeds[13:16] rad/s (front-right, front-left, tail),
tail_tilt[16] rad.
Both plants take a 4-vector input: paper = (U1 N, U2, U3, U4 N m); full = commanded rotor
speeds (3, rad/s) and the commanded tail tilt (rad).
"""

PLANT_PAPER = 0
PLANT_FULL = 1
PLANT_NAMES = {"paper": PLANT_PAPER, "full": PLANT_FULL}

PAPER_STATE_SIZE = 12
FULL_STATE_SIZE = 17
STATE_SIZE = {PLANT_PAPER: PAPER_STATE_SIZE, PLANT_FULL: FULL_STATE_SIZE}

# Full-plant slots.
QW = 6
RATES = 10
ROTORS = 13
TILT = 16
