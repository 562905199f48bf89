# Takes 10 MB a turn and keeps it (allocate, yield, allocate): its share holds across its turns.
import time
import robot
R = robot.Robot()
heap = []
try:
    while True:
        heap.append(bytearray(10 * 1024 * 1024))
        time.sleep(0.02)
except MemoryError:
    print("sipped", len(heap) * 10, "MB")
time.sleep(2)
heap.append(bytearray(10 * 1024 * 1024))
