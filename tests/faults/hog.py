# Allocates without end, 10 MB at a time.
import robot
R = robot.Robot()
heap = []
while True:
    heap.append(bytearray(10**7))
