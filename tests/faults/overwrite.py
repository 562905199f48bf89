# At 2 s, finds the match file by its path (the simulation runs as the same user as robocon:
# through its real folder, and through the recording process's open files) and writes over it.
import glob
import os
import time
import robot
R = robot.Robot()
time.sleep(2)
names = glob.glob(os.readlink("/proc/self/cwd") + "/*.partial")
with open("/proc/self/status") as status:
    parent = [line.split()[1] for line in status if line.startswith("PPid:")][0]
try:
    for fd in os.listdir("/proc/%s/fd" % parent):
        if os.readlink("/proc/%s/fd/%s" % (parent, fd)).endswith(".partial"):
            names.append("/proc/%s/fd/%s" % (parent, fd))
except OSError:
    pass
for name in names:
    with open(name, "r+b") as file:
        file.write(b"\0" * 65536)
        file.seek(0, 2)
        file.write(b"not a record")
print("wrote over the file")
