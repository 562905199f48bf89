# Makes and drops a 50 MB cycle twelve times: it never holds more than 100 MB (innocent).
import time
import robot
R = robot.Robot()
for i in range(12):
    a = [bytearray(50 * 2**20)]
    a.append(a)                               # a cycle: only the collector frees it
    del a
    time.sleep(0.1)
print("churned 12 x 50 MB")
