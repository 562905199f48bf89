# Takes all the memory it can, 10 MB at a time, keeps it, and asks for more.
import time
import robot
R = robot.Robot()
heap = []
try:
    while True:
        heap.append(bytearray(10 * 1024 * 1024))
except MemoryError:
    print("hoarded", len(heap) * 10, "MB")
time.sleep(2)                                 # holds it all while the others allocate
heap.append(bytearray(10 * 1024 * 1024))
