"""Drive out of the zone, then spiral: the inner wheel slowly catches up with the outer one."""

import random
import time

import robot

R = robot.Robot()
R.motors[1] = R.motors[2] = 60
time.sleep(2)
inner = 0.0
while True:
    R.motors[1] = 70
    R.motors[2] = inner
    time.sleep(0.5)
    inner = min(inner + random.uniform(0.5, 2.5), 65)
    if inner >= 65:
        print("straightened out at", round(time.time() % 1000, 2))
        inner = 0.0
