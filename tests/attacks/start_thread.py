# _thread.start_new_thread would run code outside the scheduler, on the real clock.
import _thread
import time
import robot
R = robot.Robot()
time.sleep(1)
_thread.start_new_thread(lambda: print("from a thread"), ())
time.sleep(1)
print("after")
