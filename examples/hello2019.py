# The 2019 docs' hello world, as the 2019 robot ran it: Python 2.7. robocon reads it as Python 2
# (it is not valid Python 3), so `print` is a statement and 3 / 2 is 1, as on the robot.
import time
import robot

R = robot.Robot()
print "Hello, world! I am robot", R.zone

speed = 50
R.motors[1] = speed
R.motors[2] = speed
time.sleep(3 / 2)          # one second: Python 2 divides integers to an integer
R.motors.stop()
print "I drove for", 3 / 2, "second at", speed, "%"
