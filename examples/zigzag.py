"""Zigzag across the arena, steering by running one wheel faster than the other."""

import time

import robot

R = robot.Robot()
start = time.time()
swing = 1
while time.time() - start < 170:
    R.motors[1] = 60 + 30 * swing
    R.motors[2] = 60 - 30 * swing
    time.sleep(1.5)
    swing = -swing
R.motors.stop()
print("zigzag finished")
