"""Drive squares of growing size in front of the zone."""

import time

from robot import *
import drive

R = Robot()
side = 1.0
while True:
    for corner in range(4):
        drive.forward(R, side, power=70)
        drive.turn(R, 0.75, power=-40)   # about a quarter turn to the left
    print(f"square of {side:.1f} s sides done after {drive.moves} moves, t = {time.time():.2f}")
    side = min(side + 0.5, 3.0)
