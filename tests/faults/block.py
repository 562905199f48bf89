# One call that blocks for good without using the CPU (select on nothing), from 2 s.
import select
import time
import robot
R = robot.Robot()
time.sleep(2)
select.select([], [], [], 100000)
