# Keeps small objects in every turn, so Python's garbage collector runs in its turns (innocent).
import time
import robot
R = robot.Robot()
kept = []
for i in range(300):
    kept.append([[j] for j in range(300)])
    time.sleep(0.01)
print("kept", len(kept))
