# signal.alarm would deliver SIGALRM to the whole simulator one real second later.
import signal
import time
import robot
R = robot.Robot()
signal.alarm(1)
while True:
    time.sleep(0.1)
