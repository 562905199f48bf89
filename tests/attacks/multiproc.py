# A multiprocessing.Process would start a second simulator (fork) or a stray interpreter.
import multiprocessing
import time
import robot
R = robot.Robot()
time.sleep(1)
p = multiprocessing.Process(target=print, args=("child",))
p.start()
p.join()
print("joined")
