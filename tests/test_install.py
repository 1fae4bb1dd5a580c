"""A full install: `colcon build` without --symlink-install, used from outside the checkout."""

import json
import os
from pathlib import Path
import subprocess
import sys

import pytest

from fwca_core.paths import project_root

ROOT = project_root()
SITE = Path('lib') / f'python{sys.version_info.major}.{sys.version_info.minor}' / 'site-packages'


def _colcon():
    colcon = Path(sys.executable).parent / 'colcon'
    if not colcon.exists():
        pytest.skip('colcon is not installed beside this interpreter')
    return colcon


def test_a_plain_build_installs_its_data_and_flies_from_the_install(tmp_path):
    """Config and scenarios land under share/fwca_core and are found there, checkout unseen."""
    venv = Path(sys.executable).parents[1]
    underlay = ROOT / 'ros_ws' / 'install'  # fwca_msgs, built by tools/fwca
    env = {k: v for k, v in os.environ.items() if k not in ('FWCA_ROOT', 'PYTHONPATH')}
    env.update(PATH=f'{venv / "bin"}:{env.get("PATH", "")}',
               AMENT_PREFIX_PATH=f'{underlay}:{venv}')
    build = subprocess.run(
        [str(_colcon()), '--log-base', str(tmp_path / 'log'), 'build', '--merge-install',
         '--build-base', str(tmp_path / 'build'), '--install-base', str(tmp_path / 'install'),
         '--base-paths', str(ROOT / 'ros_ws' / 'src' / 'fwca_core'),
         str(ROOT / 'ros_ws' / 'src' / 'fwca_sim'), '--event-handlers', 'console_cohesion-'],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    share = tmp_path / 'install' / 'share' / 'fwca_core'
    for data in ('config/algorithm.yaml', 'config/airframes/paper_uav.yaml',
                 'scenarios/head_on.yaml'):
        assert (share / data).is_file() and not (share / data).is_symlink(), data
    assert (tmp_path / 'install' / 'share' / 'fwca_sim' / 'launch' / 'swarm.launch.py').is_file()
    installed = tmp_path / 'install' / SITE
    env.update(PYTHONPATH=f'{installed}:{underlay / SITE}',
               AMENT_PREFIX_PATH=f'{tmp_path / "install"}:{underlay}:{venv}',
               LD_LIBRARY_PATH=f'{underlay / "lib"}:{env.get("LD_LIBRARY_PATH", "")}')
    where = subprocess.run([sys.executable, '-c', 'import fwca_core.paths as p; '
                            'print(p.config_dir()); print(p.__file__)'], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=60)
    config, module = where.stdout.split()
    assert Path(config) == share / 'config' and Path(module).is_relative_to(installed)
    run = subprocess.run([sys.executable, '-m', 'fwca_sim.cli', 'sim', 'head_on', '--out',
                          str(tmp_path / 'run')], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    assert json.loads((tmp_path / 'run' / 'summary.json').read_text())['separation_kept']


def _stub_launch(monkeypatch):
    """Put minimal `launch` and `launch_ros` modules in place (this machine has neither)."""
    import types

    class Recorded:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs

    class Configuration(Recorded):
        def perform(self, context):
            return context[self.args[0]]

    modules = {'launch': {'LaunchDescription': Recorded},
               'launch.actions': {'DeclareLaunchArgument': Recorded,
                                  'OpaqueFunction': Recorded},
               'launch.substitutions': {'LaunchConfiguration': Configuration},
               'launch_ros': {}, 'launch_ros.actions': {'Node': Recorded}}
    for name, members in modules.items():
        module = types.ModuleType(name)
        module.__dict__.update(members)
        monkeypatch.setitem(sys.modules, name, module)


def test_the_launch_file_starts_the_run_graph_with_parameters_the_nodes_declare(
        tmp_path, monkeypatch):
    """swarm.launch.py: the executables of setup.py, each parameter one its node declares."""
    import importlib.util

    import rclpy
    from rclpy.parameter import Parameter

    from fwca_sim.agent_node import AgentNode
    from fwca_sim.recorder_node import RecorderNode
    from fwca_sim.world_node import WorldNode

    _stub_launch(monkeypatch)
    path = ROOT / 'ros_ws' / 'src' / 'fwca_sim' / 'launch' / 'swarm.launch.py'
    spec = importlib.util.spec_from_file_location('swarm_launch', path)
    launch_file = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(launch_file)
    description = launch_file.generate_launch_description()
    arguments = [a.args[0] for a in description.args[0][:-1]]
    assert arguments == ['scenario', 'mode', 'strategy', 'out', 'auth', 'keys', 'start']
    context = {'scenario': str(ROOT / 'scenarios' / 'head_on.yaml'), 'mode': 'lockstep',
               'strategy': 'mvp', 'out': str(tmp_path), 'auth': 'true', 'keys': '',
               'start': 'all'}
    launch_nodes = description.args[0][-1].kwargs['function']
    nodes = launch_nodes(context)
    # Each host its share of the same plan (docs/graph.md, "Over several hosts").
    shares = {start: [(n.kwargs['executable'], n.kwargs['namespace'])
                      for n in launch_nodes({**context, 'start': start})]
              for start in ('world', 'B', 'A, B')}
    assert shares == {'world': [('recorder', ''), ('world', '')], 'B': [('agent', '/B')],
                      'A, B': [('agent', '/A'), ('agent', '/B')]}
    with pytest.raises(ValueError, match='no agent C'):
        launch_nodes({**context, 'start': 'A,C'})
    setup = (ROOT / 'ros_ws' / 'src' / 'fwca_sim' / 'setup.py').read_text()
    assert [n.kwargs['executable'] for n in nodes] == ['recorder', 'agent', 'agent', 'world']
    classes = {'recorder': RecorderNode, 'agent': AgentNode, 'world': WorldNode}
    for node in nodes:
        executable = node.kwargs['executable']
        assert f"'{executable} = fwca_sim." in setup
        parameters = node.kwargs['parameters'][0]
        context_ros = rclpy.Context()
        rclpy.init(context=context_ros)
        try:
            made = classes[executable](
                context=context_ros, namespace=node.kwargs['namespace'] or '/',
                parameter_overrides=[Parameter(k, value=v) for k, v in parameters.items()])
            undeclared = [k for k in parameters if not made.has_parameter(k)]
            assert not undeclared, (executable, undeclared)
            if executable == 'agent':
                assert made.strategy.name == 'mvp'
                assert made.signer is not None  # fresh keys made in OUT/keys
                assert (tmp_path / 'keys' / 'keystore.json').exists()
            made.destroy_node()
        finally:
            rclpy.shutdown(context=context_ros)


WARMED_FLIGHT = r"""
import json
import numba
from fwca_core import dynamics, evaluation, warmup, wind
from fwca_core.engine import Engine
from fwca_core.paths import config_dir, scenarios_dir
from fwca_core.scenario import load_scenario
from fwca_core.strategies import joint
warmup.main()
kernels = {f'{m.__name__}.{n}': f for m in (dynamics, evaluation, joint, wind)
           for n, f in vars(m).items() if isinstance(f, numba.core.registry.CPUDispatcher)}
warmed = {name: set(map(str, f.signatures)) for name, f in kernels.items()}
for name in ('eight_aircraft', 'rough_air'):
    Engine(load_scenario(scenarios_dir() / f'{name}.yaml', config_dir()), config_dir(),
           strategy='joint').run()
print(json.dumps({name: sorted(set(map(str, f.signatures)) - warmed[name])
                  for name, f in kernels.items()}))
"""


def test_the_warm_up_loads_every_kernel_signature_a_flight_compiles():
    """After warmup.main, a joint flight (with turbulence) compiles no new numba signature.

    tools/fwca runs warmup.main after a build, so that the graph's processes load every kernel
    from numba's cache; a signature it missed was compiled by every agent at once, at its
    first decision.
    """
    done = subprocess.run([sys.executable, '-c', WARMED_FLIGHT], capture_output=True,
                          text=True, env=os.environ.copy(), timeout=600, check=True)
    missed = json.loads(done.stdout.strip().splitlines()[-1])
    assert missed and not any(missed.values()), missed
