"""The headless engine: configs in, a match log out.

scheduler  robot programs as greenlets in simulated time
sandbox    loading a program and its helper modules, per robot
physics    the pymunk world (walls, tokens, robots, drive)
arena      the Gold Rush geometry as plain data
scoring    the rules of section 2 of the spec
match      run_match(): the whole match, writing the log
"""
