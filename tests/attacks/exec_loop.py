# A loop run through exec() costs simulated time like any loop of the program.
import time
import robot
R = robot.Robot()
start = time.time()
exec("for i in range(100000):\n    pass")
print("exec", round(time.time() - start, 6))
start = time.time()
eval("[i for i in range(100000)]")
print("eval", round(time.time() - start, 6))
start = time.time()
code = compile("n = 0\nwhile n < 100000:\n    n += 1", "<loop>", "exec")
exec(code, {})
print("compile", round(time.time() - start, 6))
