"""Faults made on purpose, for tests and docs/RELIABILITY.md: a graph process killed mid-flight.

    code, stderr, children, out = kill_mid_run(fwca, run_args, out, "id:='C'", env)

Linux only (it reads /proc to find the run's child processes).
"""

import os
from pathlib import Path
import signal
import subprocess
import time


def children_of(pid):
    """Return the pids of a process's children."""
    path = Path(f'/proc/{pid}/task/{pid}/children')
    return [int(p) for p in path.read_text().split()] if path.exists() else []


def command_line(pid):
    """Return a process's command line as one string ('' once it is gone)."""
    try:
        return Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ').decode()
    except OSError:
        return ''


def alive(pid):
    """Return whether a process exists and is not a zombie."""
    try:
        return 'zombie' not in Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return False


def kill_mid_run(fwca, run_args, out, marker, env, agents=4, after_s=3.0, timeout=60.0):
    """Start `fwca run`; SIGKILL its child whose command line holds `marker` mid-flight.

    :param fwca: the command that is tools/fwca (a list); run_args: SCENARIO and options
    :param agents: the agent processes to wait for; after_s: wall s of flight before the kill
    :returns: (the run's exit code, its stderr, the pids of its children, the run's folder)
    """
    out = Path(out)
    cli = subprocess.Popen([*fwca, 'run', *run_args, '--out', str(out)], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + timeout
        started = []
        while len(started) < agents and time.monotonic() < deadline:
            time.sleep(0.2)
            started = [p for p in children_of(cli.pid) if 'fwca_sim/agent' in command_line(p)]
        if len(started) < agents:
            raise RuntimeError(f'{agents} agent processes should run; {len(started)} did')
        world_log = out / 'world.log'  # the world says when it starts flying
        while time.monotonic() < deadline and 'flying' not in (
                world_log.read_text() if world_log.exists() else ''):
            time.sleep(0.2)
        time.sleep(after_s)
        # The world starts after the agents: only now is every child there (on a loaded
        # machine the agents may be seen well before it).
        children = children_of(cli.pid)
        victim = next(p for p in children if marker in command_line(p))
        os.kill(victim, signal.SIGKILL)
        _, stderr = cli.communicate(timeout=timeout + 240)
    except BaseException:
        # A failed check or a run that never ends leaves no process behind (one that spun on
        # for an hour slowed everything after it).
        for pid in children_of(cli.pid):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        cli.kill()
        cli.wait()
        raise
    time.sleep(0.5)
    return cli.returncode, stderr, children, out
