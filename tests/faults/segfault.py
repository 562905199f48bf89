# Dereferences a null pointer in its turn at 2.5 s: the simulation process dies of SIGSEGV.
import ctypes
import time
import robot
R = robot.Robot()
time.sleep(2.5)
ctypes.string_at(0)
