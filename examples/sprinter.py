"""Drive out of the zone, then patrol back and forth in front of it."""

import robot
from drive import forward, turn

R = robot.Robot()
print("zone", R.zone, "sprinting out")
forward(R, 2.0, power=80)
for lap in range(20):
    turn(R, 1.1)
    forward(R, 2.0)
    print("lap", lap, "done")
