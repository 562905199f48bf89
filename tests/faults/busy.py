# Legitimate heavy work: each simulated second, about 0.3 s of real CPU in one C call.
import time
import robot
R = robot.Robot()
for i in range(6):
    sum(range(3_000_000))
    print("worked", i)
    time.sleep(1)
