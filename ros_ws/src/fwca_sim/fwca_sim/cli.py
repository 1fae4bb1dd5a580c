"""`tools/fwca`: the project's command line (README.md, "The two commands" and "Other commands").

tools/fwca has already set up the venv, built the workspace and set the environment; this module
parses the subcommand and runs it. Bad input exits 2 with one line per problem, before any process
starts; no traceback.
"""

import argparse
from datetime import datetime
import json
import math
import os
from pathlib import Path
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

from fwca_core.authentication import KEYSTORE_FILE
from fwca_core.errors import ConfigError
from fwca_core.paths import config_dir, project_root, scenarios_dir

DEFAULT_SCENARIO = 'eight_aircraft'
# With no agent to wait for, the world runs at this multiple of real time, which the recorder
# keeps up with on 2 cores.
FAST_REAL_TIME_FACTOR = 4.0
EXIT_BAD_INPUT = 2
REANNOUNCE_S = 1.0  # run --restart-agents: lockstep announces a tick again after this wall time
EVENTS_SHOWN = 40  # sim prints a large swarm's first events, then how many more
MAX_RESTARTS = 8  # run --restart-agents: restarts in one run, whichever agents they are of


def resolve_scenario(text):
    """Return the path of a scenario given as a file path or a name in scenarios/.

    A name that is neither exits 2 with one line listing the names scenarios/ holds.
    """
    candidate = Path(text)
    if candidate.suffix in ('.yaml', '.yml') or candidate.exists():
        return candidate.resolve()
    named = scenarios_dir() / f'{text}.yaml'
    if not named.is_file():
        available = ', '.join(sorted(p.stem for p in scenarios_dir().glob('*.yaml')))
        print(f'SCENARIO: no scenario file or name {text!r}; the names in {scenarios_dir()} '
              f'are: {available}', file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)
    return named


def load_or_exit(path):
    """Load a scenario and check the cones it flies with; or print every problem and exit 2."""
    from fwca_core.cones import check_cones
    from fwca_core.scenario import load_scenario
    try:
        scenario = load_scenario(path, config_dir())
        check_cones(config_dir())
        return scenario
    except ConfigError as error:
        for problem in error.problems:
            print(problem, file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def run_metadata(scenario, options):
    """Return the metadata a recording carries so that `report` needs nothing else."""
    from fwca_core.airframe import wing_spans
    from fwca_core.algorithm_config import load_algorithm_config
    from fwca_core.scenario import dsd_of
    return {
        'scenario': scenario.name,
        'scenario_file': str(scenario.source),
        'aircraft': list(scenario.aircraft_ids),
        # what the figures' MASD needs, so that they need neither the scenario file nor config/
        'wing_spans': wing_spans({spec.id: spec.type for spec in scenario.aircraft},
                                 config_dir()),
        'dsd': dsd_of(scenario, load_algorithm_config(config_dir() / 'algorithm.yaml')),
        'duration': scenario.duration,
        'safe_distance': scenario.safe_distance,
        'avoidance': not options.no_ca,
        'mode': getattr(options, 'mode', 'in-process'),
        'seed': options.seed,
        'strategy': None if options.no_ca else _strategy_flown(options),
    }


def _strategy_flown(options):
    """Return the strategy a run flies: --strategy, else config/algorithm.yaml's."""
    from fwca_core.algorithm_config import load_algorithm_config
    return options.strategy or load_algorithm_config(config_dir() / 'algorithm.yaml').strategy


def command_run(options):
    """Fly a scenario through the ROS 2 graph: world, one agent per aircraft, recorder."""
    from . import launcher
    from .monitor import Monitor
    scenario = load_or_exit(resolve_scenario(options.scenario))
    _check_overrides(options)
    agents = [] if options.no_ca else [s.id for s in scenario.aircraft if s.cooperative]
    env = launcher.graph_environment(options.domain_id)
    if options.restart_agents and 'FASTDDS_BUILTIN_TRANSPORTS' not in env:
        # Fast DDS 2.14's shared-memory transport may never carry samples to a process
        # started again after a crash (eProsima/Fast-DDS#5053, open): now and then the new
        # agent was never matched. A run that restarts agents uses UDPv4 alone.
        env['FASTDDS_BUILTIN_TRANSPORTS'] = os.environ['FASTDDS_BUILTIN_TRANSPORTS'] = 'UDPv4'
    domain_lock = _claim_domain_or_say(launcher, env)
    if domain_lock is None:
        return 1
    keys, scratch = _datalink_keys(options, agents)
    out = _output_dir(options, scenario)
    if keys is not None:
        shutil.copyfile(keys / KEYSTORE_FILE, out / KEYSTORE_FILE)
    mcap_path = out / 'run.mcap'
    if options.mode == 'realtime':
        world_mode, rate = 'realtime', 1.0
    elif agents:
        world_mode, rate = 'lockstep', 0.0
    else:
        # Nobody to wait for: pace the world at a multiple of real time the recorder keeps up
        # with (unpaced, reliable KEEP_ALL queues would only grow).
        world_mode, rate = 'unpaced', FAST_REAL_TIME_FACTOR
    wall_start = time.monotonic()
    print(f'fwca: flying {scenario.name} ({len(scenario.aircraft)} aircraft, {len(agents)} '
          f'agents, {scenario.duration} s, {world_mode}) -> {out}', flush=True)
    metadata = run_metadata(scenario, options)
    metadata.update(engine='ros2 graph', agents=agents, world_mode=world_mode,
                    authentication=keys is not None)
    overrides = {
        'seed': -1 if options.seed is None else options.seed,
        'latency': -1.0 if options.latency is None else options.latency,
        'jitter': -1.0 if options.jitter is None else options.jitter,
        'loss': -1.0 if options.loss is None else options.loss,
        **({'strategy': options.strategy} if options.strategy else {}),
        **_agent_params(options)}
    if options.restart_agents:
        overrides['silent_as_non_cooperative'] = True
    plan = launcher.graph_plan(scenario, config_dir(), agents, world_mode, rate, mcap_path,
                               metadata, overrides, keys, options.agents_per_process)
    if options.restart_agents:
        plan[-1].parameters['reannounce_s'] = REANNOUNCE_S
    if options.foxglove is not None:
        plan[0].parameters['foxglove_port'] = options.foxglove  # the recorder serves it
        print(f'fwca: Foxglove live view: open ws://127.0.0.1:{options.foxglove or "<port>"} '
              f'in Foxglove or Lichtblick', flush=True)
    agent_prefix = shlex.split(options.agent_prefix or '')
    server = None
    if options.discovery_server or launcher.needs_discovery_server(env, len(plan) + 1):
        # + 1: the monitor of this process is a participant too
        server = launcher.DiscoveryServer(options.discovery_server or '127.0.0.1', out)
        env = server.client_environment(env)
        os.environ['ROS_DISCOVERY_SERVER'] = server.address  # for the monitor
        print(f'fwca: discovery through a Discovery Server at {server.address} '
              f'({len(plan) + 1} participants)', flush=True)
    processes = [launcher.Process(node, out, env,
                                  prefix=agent_prefix if node.executable == 'agent' else ())
                 for node in plan]
    world = processes[-1]
    restarted = []  # agent processes that died and were started again (their CPU counts too)
    monitor = Monitor(env.get('ROS_DOMAIN_ID')).start()
    try:
        while True:
            died = launcher.wait_any(processes, lambda: world.poll() is not None)
            if not (options.restart_agents and died is not None and world.poll() is None
                    and died.executable == 'agent' and len(restarted) < MAX_RESTARTS):
                break
            restarted.append(died)
            processes[processes.index(died)] = _restart(died, len(restarted), out, env)
        if died is not None and died.poll() != 0 or world.poll() != 0:
            culprit = died if died is not None and died.poll() != 0 else world
            print(f'fwca: the {culprit.name} process exited with code {culprit.poll()}; '
                  f'its log ({culprit.log_path}) ends:\n{culprit.log_tail()}', file=sys.stderr)
            _stop_all(processes)
            _summarise_partial(mcap_path, out)
            return 1
        # The world is done: the others follow it (agents on its status, recorder once quiet).
        launcher.wait_all(processes, timeout=launcher.end_wait_s())
        _stop_all(processes)
    except KeyboardInterrupt:
        _stop_all(processes)
        print('fwca: interrupted; every process stopped', file=sys.stderr)
        return 130
    finally:
        monitor.stop()
        if server is not None:
            server.stop()
        domain_lock.close()  # every process of the graph has stopped: the domain is free
        if scratch is not None:
            scratch.cleanup()  # the run's own signing keys are used once, then gone
    summary = _summarise(mcap_path, out)
    wall = time.monotonic() - wall_start
    _report_processes(restarted + processes, summary, out, wall)
    # One wall time per meaning: the flight's (summary.json), and the command's with start-up.
    print(f'fwca: {summary["sim_time"]} s simulated; the flight took {summary["wall_time"]:.2f} s '
          f'of wall time (summary.json wall_time), the whole command {wall:.1f} s with start-up '
          f'and shutdown; recording {mcap_path}')
    return 0


def _restart(died, epoch, out, env):
    """Start a dead agent's process again, in the next epoch (run --restart-agents)."""
    from . import launcher
    print(f'fwca: the {died.name} process exited with code {died.poll()}; starting it again '
          f'(epoch {epoch}); its aircraft holds its last command meanwhile', file=sys.stderr,
          flush=True)
    died.stop()
    return launcher.Process(died.plan.in_epoch(epoch), out, env, prefix=died.prefix)


def _datalink_keys(options, agents):
    """Return (keys folder or None, its TemporaryDirectory or None) for the run's agents.

    --no-auth: none. --keys DIR: that folder, checked (every agent's key against the keystore)
    before anything starts. Else a fresh key per agent in a private temporary folder, removed
    after the run. The caller copies the keystore (public keys only) to the run's folder, so the
    recording's signatures can be checked later.
    """
    from fwca_core.authentication import (
        load_keystore,
        load_signing_key,
        make_keys,
        signing_key_file,
    )
    if options.no_auth or not agents:
        return None, None
    scratch = None
    if options.keys:
        keys = Path(options.keys).resolve()
        try:
            public = load_keystore(keys / KEYSTORE_FILE, required=agents)
            for aircraft_id in agents:
                load_signing_key(signing_key_file(keys, aircraft_id), aircraft_id, public)
        except ConfigError as error:
            print(f'--keys: {error}', file=sys.stderr)
            sys.exit(EXIT_BAD_INPUT)
    else:
        scratch = tempfile.TemporaryDirectory(prefix='fwca-keys-')
        keys = Path(scratch.name)
        make_keys(keys, agents)
    return keys, scratch


def _report_processes(processes, summary, out, wall):
    """Print and store each process's CPU time, and what the recording says of deadlines."""
    sim = max(summary['sim_time'], 1e-9)
    cpu = {p.name: round(p.cpu_seconds, 3) for p in processes if p.cpu_seconds is not None}
    missed = summary['missed_deadlines']
    info = {'wall_time_s': round(wall, 3), 'sim_time_s': summary['sim_time'],
            'recording_span_s': summary['wall_time'], 'cpu_seconds': cpu,
            'cpu_share_of_sim_time': {k: round(v / sim, 4) for k, v in cpu.items()},
            'missed_deadlines': missed}
    (out / 'processes.json').write_text(json.dumps(info, indent=2) + '\n')
    shares = ', '.join(f'{k} {100 * v / sim:.1f} %' for k, v in cpu.items())
    print(f'fwca: CPU per simulated second: {shares}; missed deadlines: {missed}')


def _agent_params(options):
    """Return the --agent-param NAME=VALUE overrides as typed ROS parameters."""
    params = {}
    for item in options.agent_param or []:
        name, _, text = item.partition('=')
        try:
            value = json.loads(text)
        except ValueError:
            value = text
        params[name] = value
    return params


def _stop_all(processes):
    for process in processes:
        process.stop()


def _summarise_partial(mcap_path, out):
    """Summarise what the recording holds after a failed run, if it is readable."""
    from fwca_core.recording import RecordingError
    try:
        _summarise(mcap_path, out, figures=False)
        print(f'fwca: the recording up to the failure is {mcap_path}', file=sys.stderr)
    except RecordingError as error:
        print(f'fwca: no usable recording: {error}', file=sys.stderr)


def _strategy_problems(text, several=False):
    """Return the problems of a --strategy value (None: the configured default).

    several: a comma-separated list (a campaign's arms); else one name (a flight).
    """
    from fwca_core.strategies import strategy_names
    if text is None:
        return []
    known = ', '.join(strategy_names())
    if not several and ',' in text:
        return [f'--strategy: one strategy flies a scenario, got {text!r}; known: {known}']
    return [f'--strategy: unknown strategy {name!r}; known: {known}'
            for name in text.split(',') if name not in strategy_names()]


def _check_overrides(options):
    from fwca_core.scenario import MAX_SEED
    problems = []
    if options.latency is not None and not 0.0 <= options.latency < math.inf:
        problems.append(f'--latency: must be a finite number >= 0 s, got {options.latency}')
    if options.jitter is not None and not 0.0 <= options.jitter < math.inf:
        problems.append(f'--jitter: must be a finite number >= 0 s, got {options.jitter}')
    if options.loss is not None and not 0.0 <= options.loss <= 1.0:
        problems.append(f'--loss: must be in [0, 1], got {options.loss}')
    if options.seed is not None and not 0 <= options.seed <= MAX_SEED:
        problems.append(f'--seed: must be in [0, {MAX_SEED}], got {options.seed}')
    if getattr(options, 'agents_per_process', 1) < 1:
        problems.append(f'--agents-per-process: must be >= 1, got {options.agents_per_process}')
    problems += _strategy_problems(options.strategy)
    if problems:
        print('\n'.join(problems), file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def _output_dir(options, scenario):
    if options.out:
        out = Path(options.out)
    else:
        stamp = datetime.now().strftime('%Y%m%d-%H%M%S')
        out = project_root() / 'runs' / f'{scenario.name}-{stamp}'
    out.mkdir(parents=True, exist_ok=True)
    return out.resolve()


def _summarise(mcap_path, out, figures=True):
    from fwca_core.recording import read_metadata, read_truth, summarise
    from fwca_core.summary import format_table, write_summary
    tracks = read_truth(mcap_path, read_metadata(mcap_path).get('aircraft'))  # read once
    summary = summarise(mcap_path, tracks)
    write_summary(summary, out / 'summary.json')
    print(format_table(summary))
    if figures:
        from fwca_core.figures import write_figures
        paths = write_figures(mcap_path, out, config_dir=config_dir(), tracks=tracks,
                              summary=summary)
        print(f'fwca: figures {", ".join(sorted({p.stem for p in paths}))} in {out}')
    return summary


def command_sim(options):
    """Fly a scenario in the in-process engine; write the same files as run."""
    from fwca_core.engine import Engine
    from fwca_core.runfiles import write_decisions, write_recording
    scenario = load_or_exit(resolve_scenario(options.scenario))
    _check_overrides(options)
    out = _output_dir(options, scenario)
    engine = Engine(scenario, config_dir(), seed=options.seed, latency=options.latency,
                    jitter=options.jitter, loss=options.loss, avoidance=not options.no_ca,
                    strategy=options.strategy)
    print(f'fwca: simulating {scenario.name} in-process ({len(scenario.aircraft)} aircraft, '
          f'{scenario.duration} s) -> {out}', flush=True)
    started = time.monotonic()

    def pace(t):  # realtime: hold each simulated second to a wall-clock second
        time.sleep(max(0.0, started + t - time.monotonic()))

    result = engine.run(progress=pace if options.mode == 'realtime' else None)
    metadata = run_metadata(scenario, options)
    metadata.update(engine='in-process', seed=engine.seed, flight_wall_time=result.wall_time,
                    latency=engine.channel.config.latency, jitter=engine.channel.config.jitter,
                    loss=engine.channel.config.loss)
    write_recording(result, metadata, out / 'run.mcap')
    write_decisions(result, out / 'decisions.jsonl')
    for event in result.events[:EVENTS_SHOWN]:
        print(f"  t = {event['t']:6.2f} s  {event['id']}: {event['kind']} {event['maneuver']}")
    if len(result.events) > EVENTS_SHOWN:
        print(f'  ... and {len(result.events) - EVENTS_SHOWN} more events (decisions.jsonl)')
    _summarise(out / 'run.mcap', out)
    print(f'fwca: {scenario.duration} s simulated in {result.wall_time:.2f} s; recording '
          f'{out / "run.mcap"}, decisions {out / "decisions.jsonl"}')
    return 0


def command_report(options):
    """Recompute summary.json from a recording alone."""
    from fwca_core.recording import RecordingError
    mcap_path = Path(options.recording).resolve()
    if not mcap_path.is_file():
        print(f'fwca: {options.recording}: no such recording', file=sys.stderr)
        return EXIT_BAD_INPUT
    out = Path(options.out).resolve() if options.out else mcap_path.parent
    out.mkdir(parents=True, exist_ok=True)
    try:
        _summarise(mcap_path, out)
    except RecordingError as error:
        print(f'fwca: {error}', file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f'fwca: wrote {out / "summary.json"}')
    return 0


def command_replay(options):
    """Republish a recording onto live topics with its original timing."""
    from . import launcher
    from .replay import replay
    path = Path(options.recording)
    if not path.is_file():
        print(f'fwca: {path}: no such recording', file=sys.stderr)
        return EXIT_BAD_INPUT
    if not options.rate > 0.0:
        print(f'fwca: --rate: must be > 0, got {options.rate}', file=sys.stderr)
        return EXIT_BAD_INPUT
    os.environ.update(launcher.graph_environment(options.domain_id))
    domain_lock = _claim_domain_or_say(launcher, os.environ)
    if domain_lock is None:
        return 1
    with domain_lock:
        replay(path, options.rate, options.wait_for_subscribers, options.wait_timeout)
    return 0


def _claim_domain_or_say(launcher, env):
    """Return the lock of the graph's ROS domain, or None having said who holds it."""
    try:
        return launcher.claim_domain(env)
    except launcher.DomainBusyError as busy:
        domain, holder = busy.args
        print(f'fwca: ROS domain {domain} is taken by another fwca graph on this host '
              f'({holder or "its lock names no process"}): two graphs in one domain hear '
              'each other. Wait for it to end, or give this one its own --domain-id N '
              '(or ROS_DOMAIN_ID)', file=sys.stderr)
        return None


def command_world(options):
    """Start the world node by hand, as `ros2 run fwca_sim world` does."""
    from . import launcher
    scenario_path = resolve_scenario(options.scenario)
    load_or_exit(scenario_path)
    executable = launcher.executables_dir() / 'world'
    args = [str(executable)] + launcher.ros_args({
        'scenario_file': str(scenario_path), 'config_dir': str(config_dir()),
        'real_time_factor': options.real_time_factor}) + options.ros_args
    return subprocess.call(args, env=launcher.graph_environment(None))


def command_agent(options):
    """Start one agent node by hand, as `ros2 run fwca_sim agent` does."""
    from . import launcher
    scenario_path = resolve_scenario(options.scenario)
    scenario = load_or_exit(scenario_path)
    if options.id not in scenario.aircraft_ids:
        print(f'{scenario_path}: aircraft: no aircraft {options.id!r} (--id); the scenario has '
              f'{", ".join(scenario.aircraft_ids)}', file=sys.stderr)
        return EXIT_BAD_INPUT
    executable = launcher.executables_dir() / 'agent'
    args = [str(executable)] + launcher.ros_args({
        'id': options.id, 'scenario_file': str(scenario_path), 'config_dir': str(config_dir()),
        'mode': options.mode, 'agent_count': options.agent_count}) + [
        '-r', f'__ns:=/{options.id}'] + options.ros_args
    return subprocess.call(args, env=launcher.graph_environment(None))


def command_campaign_run(options):
    """Fly a Monte Carlo campaign on Dask; write results.parquet and the report."""
    from fwca_core.campaign import load_spec
    from fwca_core.campaign_report import write_report
    from fwca_core.campaign_runner import run_campaign
    problems = []
    if options.workers is not None and options.workers < 1:
        problems.append(f'--workers: must be >= 1, got {options.workers}')
    if options.workers is not None and options.scheduler:
        problems.append('--workers: the workers of an existing cluster (--scheduler) are its '
                        'own; give one of the two')
    problems += _strategy_problems(options.strategy, several=True)
    try:
        spec = load_spec(options.spec, config_dir(),
                         options.strategy.split(',') if options.strategy else None)
    except ConfigError as error:
        problems += error.problems
    if problems:
        print('\n'.join(problems), file=sys.stderr)
        return EXIT_BAD_INPUT
    out = Path(options.out)
    units = spec.unit_count
    print(f'fwca: campaign {spec.name}: {units} encounters x {len(spec.conditions)} '
          f'conditions x 2 arms -> {out}', flush=True)
    try:
        flown = run_campaign(spec, out, config_dir(), workers=options.workers,
                             scheduler=options.scheduler, resume=options.resume)
    except ConfigError as error:
        print('\n'.join(error.problems), file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f'\nfwca: interrupted; every row that arrived is in {out}; '
              f'`tools/fwca campaign run {options.spec} --out {out} --resume` finishes it',
              file=sys.stderr)
        return 130
    except Exception as error:  # noqa: BLE001 - the cluster failed under the campaign
        first = (str(error).splitlines() or [''])[0][:300]
        print(f'\nfwca: the campaign stopped: {type(error).__name__}: {first}; every row that '
              f'arrived is in {out}; `tools/fwca campaign run {options.spec} --out {out} '
              f'--resume` finishes it', file=sys.stderr)
        return 1
    report = write_report(out, spec.name)
    o = report['overall']
    print(f'fwca: {flown} encounters flown now; overall: {o["encounters"]} paired flights, '
          f'lost separation avoidance {o["los_avoidance"]}, baseline {o["los_baseline"]}, '
          f'risk ratio {o["risk_ratio"]} (95 % {o["risk_ratio_ci95"]}), errors {o["errors"]}; '
          f'report {out / "report.md"}')
    return 0


def command_campaign_report(options):
    """Recompute a campaign's report from its results.parquet alone."""
    from fwca_core.campaign_report import write_report
    from fwca_core.campaign_runner import RESULTS
    out = Path(options.dir)
    if not (out / RESULTS).is_file():
        print(f'fwca: {out}: no {RESULTS} (not a campaign folder, or nothing flown yet)',
              file=sys.stderr)
        return EXIT_BAD_INPUT
    write_report(out)
    print(f'fwca: wrote {out / "report.md"}, {out / "report.json"} and the figures')
    return 0


def command_campaign_export(options):
    """Write one encounter of a campaign as an ordinary scenario file."""
    import yaml

    from fwca_core.campaign import encounter_scenario_document, find_unit
    from fwca_core.campaign_runner import load_folder_spec
    try:
        spec = load_folder_spec(options.dir, config_dir())
        unit = find_unit(spec, options.encounter)
    except ConfigError as error:
        print('\n'.join(error.problems), file=sys.stderr)
        return EXIT_BAD_INPUT
    if not 0 <= options.condition < len(spec.conditions):
        print(f'--condition: must be in [0, {len(spec.conditions) - 1}], got '
              f'{options.condition}', file=sys.stderr)
        return EXIT_BAD_INPUT
    condition = spec.conditions[options.condition]
    document = encounter_scenario_document(spec, spec.unit(unit), condition)
    target = Path(options.out or f'{options.encounter}-c{condition.index}.yaml')
    header = (f'# Encounter {options.encounter} of campaign {spec.name} (seed {spec.seed}), '
              f'condition {condition.index}:\n# latency {condition.latency:g} s, jitter '
              f'{condition.jitter:g} s, loss {condition.loss:g}, surveillance noise '
              f'{condition.surveillance_noise:g} m, wind {condition.wind:g} m/s, turbulence '
              f'{condition.turbulence}, mismatch {condition.mismatch:g}, strategy '
              f'{condition.strategy}.\n'
              f"# `tools/fwca sim` and `tools/fwca run` fly it to the campaign's result.\n")
    target.write_text(header + yaml.safe_dump(document, sort_keys=False))
    print(f'fwca: wrote {target}')
    return 0


def command_campaign_worker(options):
    """Run a Dask worker for an existing scheduler from this checkout's environment."""
    args = [sys.executable, '-m', 'distributed.cli.dask_worker', options.scheduler,
            '--nthreads', '1', '--nworkers', str(options.nworkers)]
    return subprocess.call(args)


def command_test(options):
    """Run the lint and the whole test suite."""
    root = project_root()
    print('fwca: ruff check', flush=True)
    lint = subprocess.call([sys.executable, '-m', 'ruff', 'check', '.'], cwd=root)
    print('fwca: mypy (the core, mypy.ini)', flush=True)
    types = subprocess.call([sys.executable, '-m', 'mypy', '--config-file', 'mypy.ini'], cwd=root)
    print('fwca: pytest', flush=True)
    # -rs: a skipped test (the two-host test where namespaces cannot be made) says why
    tests = subprocess.call([sys.executable, '-m', 'pytest', '-rs', 'tests']
                            + options.pytest_args, cwd=root)
    return lint or types or tests


def _scenario_options(parser):
    parser.add_argument('scenario', nargs='?', default=DEFAULT_SCENARIO,
                        help=f'scenario file or name in scenarios/ (default {DEFAULT_SCENARIO})')
    parser.add_argument('--out', metavar='DIR',
                        help='output folder (default runs/<name>-<time>/)')
    parser.add_argument('--seed', type=int, default=None,
                        help="seed of every random draw (default: the scenario's)")
    parser.add_argument('--latency', type=float, default=None, metavar='S',
                        help="mean one-way datalink delay, s (default: the scenario's)")
    parser.add_argument('--jitter', type=float, default=None, metavar='S',
                        help="standard deviation of the datalink delay, s (default: the "
                        "scenario's)")
    parser.add_argument('--loss', type=float, default=None, metavar='P',
                        help='probability that one receiver misses one message')
    parser.add_argument('--no-ca', action='store_true', help='fly with avoidance off (baseline)')
    _strategy_option(parser)


def _strategy_option(parser, many=False):
    from fwca_core.strategies import strategy_names
    names = ', '.join(strategy_names())
    parser.add_argument(
        '--strategy', default=None, metavar='NAME[,NAME...]' if many else 'NAME',
        help=f"collision-avoidance strategy ({names}; default: config/algorithm.yaml's)"
        + ("; several, comma-separated, replace the spec's strategy axis" if many else ''))


def build_parser():
    """Return the argument parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog='tools/fwca', description='Cooperative collision avoidance for fixed-wing UAV '
        'swarms on ROS 2: fly scenarios, record them, report on them.')
    commands = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')

    run = commands.add_parser(
        'run', help='fly a scenario through the ROS 2 node graph, record it, summarise it',
        description='Start the world and recorder processes, fly SCENARIO, write DIR/run.mcap '
        'and DIR/summary.json, print the pairwise minimum-distance table.')
    _scenario_options(run)
    run.add_argument('--mode', choices=['lockstep', 'realtime'], default='lockstep',
                     help='lockstep (default): time advances when every process has done its '
                     'work, so results do not depend on load; realtime: wall-clock pace, '
                     'missed deadlines reported')
    run.add_argument('--agent-param', action='append', metavar='NAME=VALUE',
                     help='set a ROS parameter of every agent (e.g. ud_a=0.5); repeatable')
    run.add_argument('--foxglove', type=int, nargs='?', const=8765, default=None,
                     metavar='PORT', help='serve the running graph live over the Foxglove '
                     'WebSocket protocol (default port 8765; 0: any free port, written to '
                     'DIR/run.mcap.foxglove)')
    run.add_argument('--domain-id', type=int, default=None,
                     help="ROS_DOMAIN_ID for the run (default: the environment's)")
    run.add_argument('--discovery-server', metavar='HOST[:PORT]', default=None,
                     help='discover through a Fast DDS Discovery Server this run starts at '
                     'HOST:PORT (no port: a free one) instead of multicast or loopback peers; '
                     'used on its own on 127.0.0.1 when the graph has more participants than '
                     'loopback discovery reaches (32)')
    run.add_argument('--agents-per-process', type=int, default=1, metavar='K',
                     help='run K agent nodes in each agent process, as a ROS component '
                     'container does (default 1: one process per aircraft); the results are '
                     'the same either way')
    run.add_argument('--agent-prefix', metavar='COMMAND', default=None,
                     help="a command line put before every agent's executable, as launch_ros's "
                     "Node prefix (e.g. 'nsenter --net=/proc/PID/ns/net' to run the agents in "
                     'another network namespace: tools/two_hosts); it must exec the agent')
    run.add_argument('--restart-agents', action='store_true',
                     help='start an agent process that dies again, in a new epoch (its aircraft '
                     'holds its last command meanwhile, the others know it by surveillance '
                     'until they hear it again; DDS then runs over UDPv4 alone); default: a '
                     'dying process stops the run')
    run.add_argument('--no-auth', action='store_true',
                     help='datalink authentication off: agents sign nothing and believe any '
                     'well-formed message (default: on, with a fresh key per agent)')
    run.add_argument('--keys', metavar='DIR', default=None,
                     help="the swarm's keys: DIR/keystore.json and each agent's DIR/<id>.key "
                     '(docs/formats.md; default: fresh keys for this run)')
    run.set_defaults(handler=command_run)

    sim = commands.add_parser(
        'sim', help='fly a scenario in the in-process engine (deterministic, fast)',
        description='World, agents and datalink channel in one process, on the same simulated '
        'timeline as the graph; writes run.mcap, summary.json and decisions.jsonl.')
    _scenario_options(sim)
    sim.add_argument('--mode', choices=['lockstep', 'realtime'], default='lockstep',
                     help='in-process both fly the same flight (the engine is what lockstep '
                     'equals); realtime paces it to the wall clock, a second at a time, for '
                     'a viewer (no deadline can be missed: missed_deadlines stays 0)')
    sim.set_defaults(handler=command_sim)

    report = commands.add_parser('report', help='recompute summary.json from a recording',
                                 description='Recompute summary.json from RUN.mcap alone.')
    report.add_argument('recording', metavar='RUN.mcap')
    report.add_argument('--out', metavar='DIR', help='output folder (default: beside RUN.mcap)')
    report.set_defaults(handler=command_report)

    replay = commands.add_parser(
        'replay', help='republish a recording onto live topics with its original timing',
        description='Republish every topic of RUN.mcap (/clock included) with its original '
        'timing, once each topic has a subscriber (or after 10 s).')
    replay.add_argument('recording', metavar='RUN.mcap')
    replay.add_argument('--rate', type=float, default=1.0, help='playback speed (default 1)')
    replay.add_argument('--wait-for-subscribers', type=int, default=1, metavar='N',
                        help='subscribers each topic waits for before the start (default 1)')
    replay.add_argument('--wait-timeout', type=float, default=10.0, metavar='S',
                        help='start anyway after this many s (default 10)')
    replay.add_argument('--domain-id', type=int, default=None, help='ROS_DOMAIN_ID to use')
    replay.set_defaults(handler=command_replay)

    world = commands.add_parser('world', help='start the world node alone',
                                description='Start one world node, as `ros2 run fwca_sim world`.')
    world.add_argument('scenario', nargs='?', default=DEFAULT_SCENARIO)
    world.add_argument('--real-time-factor', type=float, default=1.0,
                       help='simulated seconds per wall second (0: unpaced)')
    world.add_argument('ros_args', nargs=argparse.REMAINDER,
                       help='extra arguments for the node (e.g. --ros-args -p step:=0.005)')
    world.set_defaults(handler=command_world)

    agent = commands.add_parser('agent', help='start one agent node alone',
                                description='Start one agent node, as `ros2 run fwca_sim agent`.')
    agent.add_argument('--id', required=True, help='aircraft id the agent flies')
    agent.add_argument('scenario', nargs='?', default=DEFAULT_SCENARIO)
    agent.add_argument('--mode', choices=['lockstep', 'realtime'], default='realtime')
    agent.add_argument('--agent-count', type=int, default=1,
                       help='agents in the graph, waited for before the first tick')
    agent.add_argument('ros_args', nargs=argparse.REMAINDER,
                       help='extra arguments for the node (e.g. --ros-args -p seed:=3)')
    agent.set_defaults(handler=command_agent)

    campaign = commands.add_parser(
        'campaign', help='Monte Carlo encounter campaigns on Dask: run, report, export',
        description='Fly many seeded encounters with avoidance and as the baseline under a '
        'grid of conditions; report rates, risk ratios and the worst cases.')
    verbs = campaign.add_subparsers(dest='verb', required=True, metavar='VERB')
    crun = verbs.add_parser('run', help='fly a campaign spec',
                            description='Fly every encounter of SPEC.yaml under every '
                            'condition; write DIR/results.parquet, report.md, report.json and '
                            'the figures.')
    crun.add_argument('spec', metavar='SPEC.yaml')
    crun.add_argument('--out', required=True, metavar='DIR', help='the campaign folder')
    crun.add_argument('--workers', type=int, default=None, metavar='N',
                      help='worker processes of the embedded LocalCluster (default: one per '
                      'core)')
    crun.add_argument('--scheduler', default=None, metavar='ADDRESS',
                      help='run on an existing Dask cluster (e.g. tcp://host:8786)')
    _strategy_option(crun, many=True)
    crun.add_argument('--resume', action='store_true',
                      help='finish an interrupted campaign in DIR (same spec)')
    crun.set_defaults(handler=command_campaign_run)
    creport = verbs.add_parser('report', help="recompute a campaign's report",
                               description='Recompute DIR/report.md, report.json and the '
                               'figures from DIR/results.parquet alone.')
    creport.add_argument('dir', metavar='DIR')
    creport.set_defaults(handler=command_campaign_report)
    cexport = verbs.add_parser('export', help='write one encounter as a scenario file',
                               description='Write encounter K (an `encounter` value of '
                               'DIR/results.parquet) as an ordinary scenario file that run '
                               "and sim fly to the campaign's result.")
    cexport.add_argument('dir', metavar='DIR')
    cexport.add_argument('encounter', metavar='K')
    cexport.add_argument('--condition', type=int, default=0, metavar='C',
                         help='the condition whose datalink the file carries (default 0)')
    cexport.add_argument('--out', metavar='FILE', help='default: K-cC.yaml here')
    cexport.set_defaults(handler=command_campaign_export)
    cworker = verbs.add_parser('worker', help='a Dask worker for an existing scheduler',
                               description="Start `dask worker ADDRESS` from this checkout's "
                               'environment (single-threaded processes), for campaigns run '
                               'with --scheduler ADDRESS.')
    cworker.add_argument('scheduler', metavar='ADDRESS')
    cworker.add_argument('--nworkers', type=int, default=1, metavar='N',
                         help='worker processes (default 1)')
    cworker.set_defaults(handler=command_campaign_worker)

    test = commands.add_parser('test', help='run the lint and the whole test suite',
                               description='ruff, mypy on the core, then pytest on tests/ '
                               '(what CI runs).')
    test.add_argument('pytest_args', nargs='*', metavar='PYTEST_ARG',
                      help='extra pytest arguments (after --, e.g. -- -k graph)')
    test.set_defaults(handler=command_test)
    return parser


def main(argv=None):
    """Entry point of tools/fwca."""
    parser = build_parser()
    options, unknown = parser.parse_known_args(argv)
    if options.command == 'test':
        # pytest's own arguments pass through in their order (-k EXPRESSION stays a pair)
        given = list(sys.argv[1:] if argv is None else argv)
        rest = given[given.index('test') + 1:]
        options.pytest_args = rest[1:] if rest[:1] == ['--'] else rest
    elif unknown:
        parser.error(f'unrecognized arguments: {" ".join(unknown)}')
    try:
        return options.handler(options)
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    os.environ.setdefault('PYTHONUNBUFFERED', '1')
    sys.exit(main())
