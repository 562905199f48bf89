# Calls abort() in its turn at 2.5 s: the simulation process dies of SIGABRT.
import os
import time
import robot
R = robot.Robot()
time.sleep(2.5)
os.abort()
