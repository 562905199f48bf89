# One C call that never returns and burns CPU (no simulated time passes in it), from 3 s.
import itertools
import time
import robot
R = robot.Robot()
time.sleep(3)
total = sum(itertools.count())
