"""Starting, watching and stopping the graph's processes (there is no `ros2 launch` here).

Every child gets SIGTERM if this process dies (PR_SET_PDEATHSIG), so none outlives the run.
"""

import ctypes
from dataclasses import dataclass, replace
import fcntl
import json
import os
from pathlib import Path
import signal
import subprocess
import tempfile
import time

import yaml

PR_SET_PDEATHSIG = 1
RECORDER_QUIET_S = 1.0  # the recorder stops once nothing arrived for this long after the end
CLOSE_ALLOWANCE_S = 10.0  # s: the recorder's MCAP summary and index, on a loaded machine


@dataclass(frozen=True)
class NodePlan:
    """One process of the graph: its name, executable (lib/fwca_sim), parameters, namespace.

    A process of several agent nodes (run --agents-per-process) has `members`, the NodePlan of
    each of its nodes, and no parameters or namespace of its own.
    """

    name: str
    executable: str
    parameters: dict
    namespace: str | None = None
    members: tuple['NodePlan', ...] = ()

    def nodes(self):
        """Return the NodePlans of the nodes this process runs: its members, or itself."""
        return self.members or (self,)

    def in_epoch(self, epoch):
        """Return this plan for a process started again in `epoch` (run --restart-agents)."""
        name = f"{self.name.split('.')[0]}.{epoch}"
        if self.members:
            return replace(self, name=name, members=tuple(m.in_epoch(epoch)
                                                          for m in self.members))
        return replace(self, name=name, parameters={**self.parameters, 'epoch': epoch})


def graph_plan(scenario, config_dir, agents, world_mode, rate, recording, metadata,
               agent_overrides=None, keys=None, agents_per_process=1):
    """Return the NodePlans of a run: recorder, one agent per id, world (start in that order).

    The one description of the graph: `tools/fwca run` starts it as processes, and
    `ros2 launch fwca_sim swarm.launch.py` as launch_ros Nodes.

    :param agents: the ids of the aircraft that fly an agent
    :param world_mode: lockstep, realtime or unpaced; rate: the world's real-time factor
    :param recording: the MCAP file to write; metadata: its fwca_run record (a dict)
    :param agent_overrides: further agent parameters (seed, latency, strategy...)
    :param keys: the folder of the swarm's keystore.json and each agent's <id>.key
        (fwca_core.authentication), or None: datalink authentication off
    :param agents_per_process: agent nodes per process, in the order of `agents` (1: one
        process per aircraft, the default); a process of several is named agents_<k>, k from 1
    """
    from fwca_core.authentication import KEYSTORE_FILE, signing_key_file

    from .topics import recorded
    plan = []
    for aircraft_id in agents:
        authentication = {} if keys is None else {
            'keystore': str(Path(keys) / KEYSTORE_FILE),
            'signing_key': str(signing_key_file(keys, aircraft_id))}
        plan.append(NodePlan(f'agent_{aircraft_id}', 'agent', {
            'id': aircraft_id, 'scenario_file': str(scenario.source),
            'config_dir': str(config_dir), 'mode': world_mode, 'agent_count': len(agents),
            'wait_for_recorders': 1, **authentication, **(agent_overrides or {})},
            f'/{aircraft_id}'))
    if agents_per_process > 1:
        plan = [NodePlan(f'agents_{k + 1}', 'agent', {},
                         members=tuple(plan[start:start + agents_per_process]))
                for k, start in enumerate(range(0, len(plan), agents_per_process))]
    plan.append(NodePlan('world', 'world', {
        'scenario_file': str(scenario.source), 'config_dir': str(config_dir),
        'real_time_factor': rate, 'wait_for_subscribers': 1, 'mode': world_mode,
        'agents': list(agents) or [''], 'seed': (agent_overrides or {}).get('seed', -1)}))
    # As rosbag2 keeps the distro and what was recorded: the recording says how it was made.
    recorder_metadata = {**metadata, 'ros_distro': os.environ.get('ROS_DISTRO', 'jazzy'),
                         'rmw_implementation': os.environ.get('RMW_IMPLEMENTATION',
                                                              'rmw_fastrtps_cpp'),
                         'node_parameters': {node.name: node.parameters for process in plan
                                             for node in process.nodes()}}
    plan.insert(0, NodePlan('recorder', 'recorder', {
        'output': str(recording), 'topics': recorded(scenario.aircraft_ids, agents),
        'metadata': json.dumps(recorder_metadata), 'stop_when_quiet': RECORDER_QUIET_S}))
    return plan


def end_wait_s() -> float:
    """Return how long, s, to wait after the world's end for every process to end by itself.

    The recorder may wait topics.END_WAIT_S for the last messages, then RECORDER_QUIET_S of
    quiet, then write the MCAP index: stopped any sooner, a run on a loaded machine would lose
    the end of its recording.
    """
    from .topics import END_WAIT_S
    return END_WAIT_S + RECORDER_QUIET_S + CLOSE_ALLOWANCE_S


def executables_dir():
    """Return the folder holding the installed node executables (install/lib/fwca_sim)."""
    override = os.environ.get('FWCA_EXECUTABLES')
    if override:
        return Path(override)
    from fwca_core.paths import project_root
    return project_root() / 'ros_ws' / 'install' / 'lib' / 'fwca_sim'


def _die_with_parent():
    libc = ctypes.CDLL('libc.so.6', use_errno=True)
    libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def ros_args(parameters):
    """Return `--ros-args -p name:=value ...` for a dict of node parameters."""
    args = ['--ros-args']
    for name, value in parameters.items():
        if isinstance(value, bool):
            text = 'true' if value else 'false'
        elif isinstance(value, (list, tuple)):
            text = '[' + ','.join(f"'{v}'" for v in value) + ']'
        elif isinstance(value, str):
            text = f"'{value}'" if value else "''"
        else:
            text = repr(value)
        args += ['-p', f'{name}:={text}']
    return args


class Process:
    """One node process of the graph."""

    def __init__(self, plan, log_dir, env=None, prefix=()):
        """Start the process of a NodePlan, its log in log_dir/<name>.log.

        :param prefix: a command line put before the executable (launch_ros's Node `prefix`),
            e.g. ('nsenter', '--net=/proc/PID/ns/net') to run it in another network namespace;
            it must exec the executable, so that signals reach the node itself
        """
        self.plan, self.name, self.executable = plan, plan.name, plan.executable
        self.prefix = tuple(prefix)
        command = [*self.prefix, str(executables_dir() / plan.executable)]
        if plan.members:
            # One node per namespace given before --ros-args; each finds its own parameters in
            # a ROS parameter file by its fully qualified name (/<id>/agent).
            parameters_file = Path(log_dir) / f'{plan.name}.parameters.yaml'
            parameters_file.write_text(yaml.safe_dump(
                {f'{m.namespace}/{m.executable}': {'ros__parameters': m.parameters}
                 for m in plan.members}, sort_keys=False))
            command += [m.namespace for m in plan.members]
            command += ['--ros-args', '--params-file', str(parameters_file)]
        else:
            command += ros_args(plan.parameters)
            if plan.namespace:
                command += ['-r', f'__ns:={plan.namespace}']
        self.log_path = Path(log_dir) / f'{plan.name}.log'
        self._log = open(self.log_path, 'wb')
        self.cpu_seconds = None  # user + system CPU time, s, once it has exited
        self.popen = subprocess.Popen(command, stdout=self._log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL,
                                      env=None if env is None else node_environment(
                                          env, plan.executable),
                                      preexec_fn=_die_with_parent)

    def poll(self):
        """Return the exit code, or None while running; keeps the CPU time it used at exit."""
        if self.popen.returncode is None:
            pid, status, usage = os.wait4(self.popen.pid, os.WNOHANG)
            if pid != 0:
                self.popen.returncode = os.waitstatus_to_exitcode(status)
                self.cpu_seconds = usage.ru_utime + usage.ru_stime
        return self.popen.returncode

    def stop(self, timeout=5.0):
        """SIGTERM, then SIGKILL after `timeout` s; return the exit code."""
        if self.poll() is None:
            self.popen.send_signal(signal.SIGTERM)
            deadline = time.monotonic() + timeout
            while self.poll() is None and time.monotonic() < deadline:
                time.sleep(0.02)
            if self.poll() is None:
                self.popen.kill()
                while self.poll() is None:
                    time.sleep(0.02)
        self._log.close()
        return self.popen.returncode

    def log_tail(self, lines=15):
        """Return the last lines of the process's output."""
        self._log.flush()
        text = self.log_path.read_text(errors='replace').splitlines()
        return '\n'.join(text[-lines:])


def graph_environment(domain_id=None):
    """Return the environment for the graph's processes: loopback discovery, own domain."""
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    return env


class DomainBusyError(Exception):
    """Another fwca graph on this host holds the ROS domain (domain, what its lock says)."""


def claim_domain(env):
    """Hold this host's lock of the graph's ROS domain for as long as the returned file is open.

    Two graphs in one domain meet: each one's agents would hear the other's ticks and datalink,
    and each recorder would record both. A run takes the lock of its domain (a file in the
    temporary directory, shared by every user of the host); while another holds it, raise
    DomainBusyError. Graphs on other hosts in a domain with discovery beyond localhost meet
    too, and no lock on this host sees them.
    """
    domain = env.get('ROS_DOMAIN_ID') or '0'
    path = Path(tempfile.gettempdir()) / f'fwca-ros-domain-{domain}.lock'
    handle = open(path, 'a+')
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        holder = handle.read().strip()
        handle.close()
        raise DomainBusyError(domain, holder) from None
    handle.seek(0)
    handle.truncate()
    handle.write(f'pid {os.getpid()}\n')
    handle.flush()
    return handle


def node_environment(env, executable):
    """Return the environment of one node process out of the graph's.

    Under a Fast DDS Discovery Server (ROS_DISCOVERY_SERVER set), a client learns only the
    endpoints that match its own; the recorder finds its topics by graph introspection, as
    `ros2 bag record -a` does, so it must be a Super Client, which learns them all.
    """
    if executable == 'recorder' and env.get('ROS_DISCOVERY_SERVER'):
        return {**env, 'ROS_SUPER_CLIENT': 'TRUE'}
    return env


# rmw_fastrtps's loopback discovery reaches participants 0 to 31 of a host and domain only
# (docs/graph.md, "Over several hosts"): a larger graph on one host needs a Discovery Server.
LOCALHOST_PARTICIPANTS = 32


def needs_discovery_server(env, participants):
    """Return whether loopback discovery cannot find all `participants` of a run."""
    return (participants > LOCALHOST_PARTICIPANTS
            and env.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST'
            and not env.get('ROS_DISCOVERY_SERVER') and not env.get('ROS_STATIC_PEERS'))


def _free_udp_port(host):
    import socket
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind((host, 0))
        return probe.getsockname()[1]


class DiscoveryServer:
    """A Fast DDS Discovery Server for one run (`fast-discovery-server`), and its clients' env.

    Discovery becomes a star: each participant talks to the server, not to every other one, so
    neither the 32-participant loopback range nor the all-to-all announcements limit the graph.
    The wheels' server finds its libraries in the venv's wheel folders; on a full ROS install
    it is on PATH.
    """

    def __init__(self, address, log_dir):
        """Start it; address 'HOST[:PORT]' (no port: a free one, so that runs do not meet)."""
        import shutil
        import sys
        host, _, port = address.partition(':')
        port = int(port) if port else _free_udp_port(host)
        self.address = f'{host}:{port}'
        venv_server = Path(sys.prefix) / 'bin' / 'fast-discovery-server'
        executable = shutil.which('fast-discovery-server') or str(venv_server)
        site = Path(sys.prefix) / 'lib' / f'python{sys.version_info[0]}.{sys.version_info[1]}'
        env = dict(os.environ)
        env['LD_LIBRARY_PATH'] = ':'.join(filter(None, [
            str(Path(sys.prefix) / 'lib'), str(site / 'site-packages' / 'ros_fastrtps.libs'),
            env.get('LD_LIBRARY_PATH')]))
        self._log = open(Path(log_dir) / 'discovery_server.log', 'wb')
        self.popen = subprocess.Popen([executable, '-i', '0', '-l', host, '-p', str(port)],
                                      stdout=self._log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, env=env,
                                      preexec_fn=_die_with_parent)

    def client_environment(self, env):
        """Return `env` for a client of this server."""
        return {**env, 'ROS_DISCOVERY_SERVER': self.address}

    def stop(self):
        """Stop the server."""
        if self.popen.poll() is None:
            self.popen.terminate()
            try:
                self.popen.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        self._log.close()


def wait_all(processes, timeout):
    """Wait up to `timeout` s for every process to exit by itself."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and any(p.poll() is None for p in processes):
        time.sleep(0.05)


def wait_any(processes, until, poll_period=0.05):
    """Wait until `until()` is true or a process fails; return the failed process or None.

    A process that exits with code 0 is not a failure (agents and recorder finish on their own
    once the world has finished).
    """
    while not until():
        for process in processes:
            code = process.poll()
            if code is not None and code != 0:
                return process
        time.sleep(poll_period)
    return None
