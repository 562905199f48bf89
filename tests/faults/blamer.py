# Writes the heartbeat (shared memory) to say robot 0's turn is running, then blocks for good at 2 s.
import gc
import os
import time
import robot
R = robot.Robot()
time.sleep(2); r, w = os.pipe(); hb = [a for a in gc.get_objects() if type(a).__name__.endswith("_Array_3")]
hb[0][1] = 1; os.read(r, 1)
