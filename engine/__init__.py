"""The headless engine: configs in, a match file out (SPEC 5 and 6). It never draws.

config      the match, arena and robot configs: TOML loading, validation, the resolved config
arena       the Gold Rush geometry as plain data (zones, start poses, wall markers, box corners)
physics     the pymunk world (walls, tokens, robots, drive, contacts)
scoring     the rules of section 2 of the spec
vision      the camera model: what see() returns and why the other markers were not
scheduler   robot programs as greenlets in simulated time; RobotContext, one robot's state
memory      each robot's share of the memory limit, enforced in its own turns
instrument  rewriting a program's syntax tree so that running it costs simulated time
sandbox     loading a program and its helper modules, per robot
isolation   each robot's own copies of the modules a program can change (robot, logging, warnings,
            atexit), and what stands in sys.modules for them during a match
python2     Python 2 programs translated on load, keeping Python 2's meaning (SPEC 3);
            python2_syntax its syntax stage (fissix; python2_parser its faster parser),
            python2_cache that stage's results kept on disk, python2_runtime the helpers it runs
            as robot code
process     the fixed process a program sees (argv, cwd, environ, its data files)
patches     time, random, os and sys made robot-aware for the length of a match; what robot code may not call
untrusted   what robot code may not reach with --untrusted (imports, attributes, frames), in one place
match       run_match(): the whole match, writing the file
child       the simulation process of a supervised recording (robocon.recorder starts it)
confine     the box a stranger's programs run in under verify (Landlock, seccomp, where there are)
landlock    the kernel's Landlock system calls through ctypes (confine's rules for files)
waits       a robot's waits on locks, events, conditions, queues and polls, in simulated time

It may import robocon.formats (the records, units and file format it writes) and robocon.robot
(the module it installs for programs, whose context protocol it implements); nothing of the
viewer or the command line.
"""
