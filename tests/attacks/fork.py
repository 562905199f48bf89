# os.fork() in a robot's turn would duplicate the whole simulator.
import os
import time
import robot
R = robot.Robot()
time.sleep(1)
pid = os.fork()
print("forked", pid)
