"""The graph as a ROS 2 launch file, for a full install.

    ros2 launch fwca_sim swarm.launch.py scenario:=FILE [mode:=lockstep|realtime] [out:=DIR]

Starts the same processes as `tools/fwca run` (fwca_sim.launcher.graph_plan): the recorder, one
agent per cooperative aircraft (namespace /<id>) and the world, on a full ROS 2 install.
`strategy:=NAME` picks the collision-avoidance strategy (default: config/algorithm.yaml's).
Datalink authentication is on: `keys:=DIR` names the swarm's keys (DIR/keystore.json and each
agent's DIR/<id>.key, docs/formats.md); without it fresh keys are made in OUT/keys.
`auth:=false` turns it off, as `tools/fwca run --no-auth` does.

Over several hosts (docs/graph.md, "Over several hosts"), each host starts its share of the same
plan: `start:=world` the recorder and the world, `start:=A,B` the agents of aircraft A and B;
`start:=all` (the default) everything.
"""

from argparse import Namespace
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context):
    from fwca_core.authentication import KEYSTORE_FILE, make_keys
    from fwca_core.paths import config_dir
    from fwca_core.scenario import load_scenario
    from fwca_sim.cli import run_metadata
    from fwca_sim.launcher import graph_plan
    scenario = load_scenario(LaunchConfiguration('scenario').perform(context), config_dir())
    mode = LaunchConfiguration('mode').perform(context)
    strategy = LaunchConfiguration('strategy').perform(context)
    out = Path(LaunchConfiguration('out').perform(context) or '.')
    out.mkdir(parents=True, exist_ok=True)
    agents = [s.id for s in scenario.aircraft if s.cooperative]
    metadata = run_metadata(scenario, Namespace(no_ca=False, mode=mode, seed=None,
                                                strategy=strategy or None))
    keys = None
    if LaunchConfiguration('auth').perform(context).lower() not in ('false', '0', 'no'):
        keys = Path(LaunchConfiguration('keys').perform(context) or out / 'keys')
        if not (keys / KEYSTORE_FILE).exists():
            make_keys(keys, agents)
    metadata.update(engine='ros2 launch', agents=agents, world_mode=mode,
                    authentication=keys is not None)
    rate = 1.0 if mode == 'realtime' else 0.0
    plan = graph_plan(scenario, config_dir(), agents, mode, rate, out / 'run.mcap', metadata,
                      {'strategy': strategy} if strategy else None, keys)
    share = _share(LaunchConfiguration('start').perform(context), agents)
    return [Node(package='fwca_sim', executable=node.executable, name=node.executable,
                 namespace=node.namespace or '', parameters=[node.parameters], output='screen',
                 additional_env=_own_environment(node.executable))
            for node in plan if share(node)]


def _own_environment(executable):
    """Return what a node's environment adds to the launch's (launcher.node_environment)."""
    import os

    from fwca_sim.launcher import node_environment
    env = dict(os.environ)
    return {k: v for k, v in node_environment(env, executable).items() if env.get(k) != v}


def _share(start, agents):
    """Return whether a NodePlan is this host's to start, by the `start` argument."""
    if start == 'all':
        return lambda node: True
    if start == 'world':
        return lambda node: node.executable != 'agent'
    ids = [name.strip() for name in start.split(',') if name.strip()]
    unknown = sorted(set(ids) - set(agents))
    if not ids or unknown:
        raise ValueError(f"start:={start}: expected all, world or agent ids out of "
                         f"{','.join(agents)}" + (f"; no agent {', '.join(unknown)}"
                                                  if unknown else ''))
    return lambda node: node.executable == 'agent' and node.parameters['id'] in ids


def generate_launch_description():
    """Return the launch description: the arguments, then the graph's nodes."""
    return LaunchDescription([
        DeclareLaunchArgument('scenario', description='scenario YAML file to fly'),
        DeclareLaunchArgument('mode', default_value='lockstep',
                              description='lockstep or realtime'),
        DeclareLaunchArgument('strategy', default_value='',
                              description='collision-avoidance strategy (empty: configured)'),
        DeclareLaunchArgument('out', default_value='',
                              description='folder for run.mcap (default: here)'),
        DeclareLaunchArgument('auth', default_value='true',
                              description='datalink authentication (true or false)'),
        DeclareLaunchArgument('keys', default_value='',
                              description="the swarm's keys folder (default: fresh, OUT/keys)"),
        DeclareLaunchArgument('start', default_value='all',
                              description="this host's share: all, world (world and recorder) "
                              'or agent ids, comma-separated'),
        OpaqueFunction(function=_nodes),
    ])

