# Blocks for good in its own `finally:`, which runs when the match ends and its program is stopped.
import os
import time
import robot
R = robot.Robot()
r, w = os.pipe()
try:
    while True:
        time.sleep(1)
finally:
    os.read(r, 1)
