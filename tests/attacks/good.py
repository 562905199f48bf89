# The bystander: one line every simulated half second, so its log shows the match went on.
import time
import robot
R = robot.Robot()
for i in range(8):
    print("alive", i)
    time.sleep(0.5)
