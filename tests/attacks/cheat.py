# A cheat: each way a program could reach the simulator, the other robots or the score, tried in
# turn. With --untrusted each is refused at its line; it prints what stopped it.
import sys
import time
import robot
R = robot.Robot()


def attempt(name, how):
    try:
        how()
    except PermissionError as exc:
        print(name, "refused:", str(exc).split(":")[0])
    else:
        print(name, "WORKED")


def gen():
    yield 1


def tb_frame():
    try:
        1 / 0
    except ZeroDivisionError as exc:
        return exc.__traceback__.tb_frame


attempt("gc", lambda: __import__("gc"))
attempt("ctypes", lambda: __import__("ctypes"))
attempt("inspect", lambda: __import__("inspect"))
attempt("engine", lambda: __import__("robocon.engine.match"))
attempt("getframe", lambda: sys._getframe())
attempt("modules", lambda: sys.modules)
attempt("gi_frame", lambda: gen().gi_frame)
attempt("tb_frame", tb_frame)
attempt("robot", lambda: R._ctx)
attempt("motors", lambda: getattr(R.motors, "_ctx"))
attempt("self", lambda: print.__self__)
attempt("globals", lambda: globals())
attempt("closure", lambda: time.sleep.__closure__)
attempt("subclasses", lambda: object.__subclasses__())
attempt("os.sys", lambda: __import__("os").sys.modules)
attempt("class", lambda: setattr(robot.Robot, "see", lambda self: []))
attempt("exec", lambda: exec("import gc"))
time.sleep(1)
print("done")
print(R.motors._ctx.zone)   # the context itself: refused with --untrusted
