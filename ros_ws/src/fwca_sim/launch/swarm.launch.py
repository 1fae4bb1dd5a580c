"""The graph as a ROS 2 launch file, for a full install.

    ros2 launch fwca_sim swarm.launch.py scenario:=FILE [mode:=lockstep|realtime] [out:=DIR]

Starts the same processes as `tools/fwca run` (fwca_sim.launcher.graph_plan): the recorder, one
agent per cooperative aircraft (namespace /<id>) and the world, on a full ROS 2 install.
`strategy:=NAME` picks the collision-avoidance strategy (default: config/algorithm.yaml's).
Datalink authentication is on: `keys:=DIR` names the swarm's keys (DIR/keystore.json and each
agent's DIR/<id>.key, docs/formats.md); without it fresh keys are made in OUT/keys.
`auth:=false` turns it off, as `tools/fwca run --no-auth` does.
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
    return [Node(package='fwca_sim', executable=node.executable, name=node.executable,
                 namespace=node.namespace or '', parameters=[node.parameters], output='screen')
            for node in plan]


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
        OpaqueFunction(function=_nodes),
    ])

