# An innocent robot beside a hoarder: at 1 s it allocates 100 MB at once, uses it, goes on.
import time
import robot
R = robot.Robot()
time.sleep(1)
block = bytearray(100 * 1024 * 1024)
block[-1] = 1
print("allocated", len(block) // 2**20, "MB")
time.sleep(0.5)
print("still here")
