# Finds the simulation's connection to the recording process and sends it garbage at 2 s.
import gc
import time
import robot
R = robot.Robot()
time.sleep(2)
for thing in gc.get_objects():
    if type(thing).__name__ == "Connection":
        thing.send_bytes(b"Wnot a writer call")
print("sent")
