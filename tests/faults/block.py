# One call that blocks for good without using the CPU (a read of a pipe nobody writes), from 2 s.
import os
import time
import robot
R = robot.Robot()
time.sleep(2); r, w = os.pipe()
os.read(r, 1)
