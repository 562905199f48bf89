# A well-behaved robot: one line a simulated second, so its output shows the match went on.
import time
import robot
R = robot.Robot()
i = 0
while True:
    print("alive", i)
    i += 1
    time.sleep(1)
