# Legitimate heavy work without end: about 0.3 s of real CPU each simulated second.
import time
import robot
R = robot.Robot()
i = 0
while True:
    sum(range(3_000_000))
    print("worked", i)
    i += 1
    time.sleep(1)
