"""The vocabulary every layer speaks: units, records and the match file (SPEC 7).

units     time units, teams and their colours, token codes and owners, camera tables: each once
records   the typed records that cross the layers (result, scene, events, log lines, see()...)
errors    RoboconError, the base of robocon's errors, with its exit status
schema    the file's layout: topics, JSON schemas, the binary pose records
writer    MatchWriter: records a match into a crash-safe MCAP file
partial   NAME.partial: created exclusively, published by rename when whole
mcapwriter  McapWriter: mcap's Writer's bytes, for less work a message (and runs of them)
stream    a writer's calls as bytes: the file written by a process that does not simulate
foxglove  what the file adds for Foxglove Studio (/scene, /tf)
reader    read_match: a match file, whole or damaged, up to its last whole second, within its budget
loglines  LogLines: the printed lines as arrays, each decoded only when asked for
summary   the JSON summary of SPEC 8 (`record --json`, `info`)
repair    finishing a recording its process could not finish
diff      two matches compared record by record (the first moment they part)
text      text from a file made safe to show: terminal escapes and bidi overrides neutralised

It imports nothing of the engine, the robot module, the viewer or the command line.
"""
