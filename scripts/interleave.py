#!/usr/bin/env python3
"""Time whole commands side by side, interleaved run by run, so that a virtual machine whose
speed drifts within minutes slows every command alike (hyperfine runs each command's runs
together). Prints each command's median, first quartile and mean wall time in ms; the
first three rounds are warm-up.

    scripts/interleave.py 60 'old/plumb calibrate f.mat --units raw' 'target/release/plumb calibrate f.mat --units raw'

A leading VAR=value sets an environment variable for that command. Output goes to /dev/null.
The wall time includes spawning the process from Python (the same for every command).
"""
import os
import shlex
import statistics
import sys
import time


def main() -> None:
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    rounds, commands = int(sys.argv[1]), sys.argv[2:]
    parsed = []
    for c in commands:
        argv, env = shlex.split(c), dict(os.environ)
        while argv and "=" in argv[0] and not argv[0].startswith(("/", ".")):
            k, v = argv.pop(0).split("=", 1)
            env[k] = v
        parsed.append((argv, env))
    devnull = os.open(os.devnull, os.O_WRONLY)
    quiet = [(os.POSIX_SPAWN_DUP2, devnull, 1), (os.POSIX_SPAWN_DUP2, devnull, 2)]
    times = [[] for _ in commands]
    for r in range(rounds + 3):
        for i, (argv, env) in enumerate(parsed):
            t = time.perf_counter()
            pid = os.posix_spawnp(argv[0], argv, env, file_actions=quiet)
            os.waitpid(pid, 0)
            if r >= 3:
                times[i].append((time.perf_counter() - t) * 1e3)
    for c, ts in zip(commands, times):
        ts.sort()
        print(f"median {statistics.median(ts):7.2f} ms  p25 {ts[len(ts) // 4]:7.2f}  mean {statistics.mean(ts):7.2f}  {c}")


if __name__ == "__main__":
    main()
