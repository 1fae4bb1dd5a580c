"""The command line's clean failures: exit 2, one line per problem, nothing created."""

import json

import pytest

from fwca_core.strategies import strategy_names
from fwca_sim import cli


def _exit_code(argv):
    try:
        return cli.main(argv)
    except SystemExit as stop:
        return stop.code


def test_report_of_a_missing_or_damaged_recording_is_one_line(tmp_path, capsys):
    """A missing recording and a file that is not MCAP each give exit 2 and one line."""
    assert _exit_code(['report', str(tmp_path / 'missing.mcap')]) == cli.EXIT_BAD_INPUT
    junk = tmp_path / 'junk.mcap'
    junk.write_text('not a recording')
    assert _exit_code(['report', str(junk), '--out', str(tmp_path / 'o')]) == \
        cli.EXIT_BAD_INPUT
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == [f'fwca: {tmp_path / "missing.mcap"}: no such recording',
                     lines[1]] and 'cannot read the recording' in lines[1]


@pytest.mark.parametrize('option, value, message', [
    ('--loss', '2', '--loss: must be in [0, 1], got 2.0'),
    ('--jitter', '-0.1', '--jitter: must be a finite number >= 0 s, got -0.1'),
    ('--latency', '-1', '--latency: must be a finite number >= 0 s, got -1.0'),
    ('--latency', 'inf', '--latency: must be a finite number >= 0 s, got inf'),
    ('--jitter', 'nan', '--jitter: must be a finite number >= 0 s, got nan'),
    ('--seed', str(2 ** 63), f'--seed: must be in [0, {2 ** 63 - 1}], got {2 ** 63}'),
    ('--strategy', 'voodoo', "--strategy: unknown strategy 'voodoo'; known: "
     + ', '.join(strategy_names())),
    ('--strategy', 'paper,joint', "--strategy: one strategy flies a scenario, got "
     "'paper,joint'; known: " + ', '.join(strategy_names())),
])
def test_sim_with_a_bad_override_creates_nothing(tmp_path, capsys, option, value, message):
    """A bad datalink override stops sim before its output folder exists."""
    out = tmp_path / 'out'
    assert _exit_code(['sim', 'head_on', option, value, '--out', str(out)]) == \
        cli.EXIT_BAD_INPUT
    assert capsys.readouterr().err.strip() == message
    assert not out.exists()


def test_run_with_no_agents_per_process_starts_nothing(tmp_path, capsys):
    """--agents-per-process 0: exit 2 before the output folder or any process exists."""
    out = tmp_path / 'out'
    assert _exit_code(['run', 'head_on', '--agents-per-process', '0', '--out', str(out)]) == \
        cli.EXIT_BAD_INPUT
    assert capsys.readouterr().err.strip() == '--agents-per-process: must be >= 1, got 0'
    assert not out.exists()


def test_an_unknown_scenario_name_lists_the_available_ones(capsys):
    """The message names every scenario in scenarios/."""
    assert _exit_code(['sim', 'head_onn']) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "no scenario file or name 'head_onn'" in err
    for name in ('crossing', 'eight_aircraft', 'formation', 'four_aircraft', 'head_on',
                 'rear_end'):
        assert name in err


@pytest.mark.parametrize('argv, passed', [
    (['test', '-k', 'graph or cli', '-x'], ['-k', 'graph or cli', '-x']),
    (['test', '--', '-k', 'graph'], ['-k', 'graph']),
    (['test', 'tests/test_cli.py'], ['tests/test_cli.py']),
])
def test_test_passes_pytest_arguments_in_their_order(monkeypatch, argv, passed):
    """`tools/fwca test -k EXPRESSION`: the expression stays after its -k."""
    seen = []
    monkeypatch.setattr(cli, 'command_test', lambda options: seen.append(options.pytest_args))
    cli.main(argv)
    assert seen == [passed]


def test_sim_takes_run_s_mode_and_paces_realtime_to_the_wall_clock(tmp_path):
    """Sim --mode realtime flies the lockstep flight, a simulated second per wall second."""
    scenario = tmp_path / 'short.yaml'
    scenario.write_text(
        'name: short\nduration: 2.0\nsafe_distance: 60\naircraft:\n'
        '  - {id: A, type: paper_uav, position: [0, 0, 1000], heading: 0, speed: 60}\n'
        '  - {id: B, type: paper_uav, position: [0, 900, 1000], heading: 180, speed: 60}\n')
    summaries = {}
    for mode in ('lockstep', 'realtime'):
        out = tmp_path / mode
        assert _exit_code(['sim', str(scenario), '--mode', mode, '--out', str(out)]) == 0
        summaries[mode] = json.loads((out / 'summary.json').read_text())
    assert summaries['realtime']['wall_time'] >= 2.0 - 0.05
    assert summaries['realtime']['missed_deadlines'] == 0
    assert summaries['realtime']['pairs'] == summaries['lockstep']['pairs']
