# Assigning sys.stdout (directly, and through contextlib) must change this robot's output only.
import contextlib
import io
import os
import sys
import time
import robot
R = robot.Robot()
print("before")
sys.stdout = open(os.devnull, "w")
print("into the void")
time.sleep(1)
sys.stdout = sys.__stdout__
print("back")
buffer = io.StringIO()
with contextlib.redirect_stdout(buffer):
    print("captured")
    time.sleep(1)
print("buffer held", repr(buffer.getvalue()))
sys.stderr = io.StringIO()
time.sleep(2)
