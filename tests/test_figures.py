"""The figures of a recorded run (fwca_core.figures): files, pixel sizes, content, CSV matrix."""

import csv
import os

from matplotlib.image import imread
import numpy as np
import pytest
import yaml

from fwca_core import figures
from fwca_core.airframe import airframe_path, load_airframe
from fwca_core.engine import Engine
from fwca_core.paths import config_dir, project_root, scenarios_dir
from fwca_core.recording import read_metadata, summarise
from fwca_core.runfiles import write_recording
from fwca_core.scenario import load_scenario, scenario_from_dict
from fwca_core.swarm import dense_swarm
from fwca_sim import cli

FORMATS = ('png', 'svg')
EXPECTED_SHAPE = (round(figures.FIGURE_SIZE[1] * figures.DPI),
                  round(figures.FIGURE_SIZE[0] * figures.DPI))  # PNG rows, columns


def _record(scenario, path, avoidance=True):
    """Fly a scenario in the engine and write its run.mcap as `tools/fwca sim` does."""
    result = Engine(scenario, config_dir(), avoidance=avoidance).run()
    metadata = {'scenario': scenario.name, 'scenario_file': str(scenario.source),
                'aircraft': list(scenario.aircraft_ids), 'duration': scenario.duration,
                'safe_distance': scenario.safe_distance, 'avoidance': avoidance,
                'mode': 'in-process', 'engine': 'in-process'}
    with pytest.MonkeyPatch.context() as patch:
        # The writer finds the message schemas under AMENT_PREFIX_PATH (tools/fwca sets it).
        prefixes = [os.environ.get('AMENT_PREFIX_PATH', ''),
                    str(project_root() / 'ros_ws' / 'install'), str(project_root() / '.venv')]
        patch.setenv('AMENT_PREFIX_PATH', os.pathsep.join(p for p in prefixes if p))
        write_recording(result, metadata, path)
    return path


@pytest.fixture(scope='module')
def eight(tmp_path_factory):
    """Fly eight_aircraft with avoidance; return (recording, figures folder, files written)."""
    folder = tmp_path_factory.mktemp('eight_aircraft')
    scenario = load_scenario(scenarios_dir() / 'eight_aircraft.yaml', config_dir())
    recording = _record(scenario, folder / 'run.mcap')
    written = figures.write_figures(recording, folder / 'figures')
    return recording, folder / 'figures', written


@pytest.fixture(scope='module')
def eight_summary(eight):
    """Return summarise() of the eight-aircraft recording."""
    return summarise(eight[0])


@pytest.fixture(scope='module')
def swarm16(tmp_path_factory):
    """Fly a 16-aircraft dense swarm; return (recording, figures folder, files written)."""
    folder = tmp_path_factory.mktemp('swarm16')
    scenario = scenario_from_dict(dense_swarm(16, seed=1), 'swarm16', config_dir())
    recording = _record(scenario, folder / 'run.mcap')
    written = figures.write_figures(recording, folder / 'figures')
    return recording, folder / 'figures', written


def _check_images(folder, written):
    expected = {folder / f'{name}.{extension}' for name in figures.FIGURE_NAMES
                for extension in FORMATS}
    assert expected | {folder / figures.TABLE_CSV} == set(written)
    for path in sorted(expected):
        assert path.is_file() and path.stat().st_size > 1000, path
    for name in figures.FIGURE_NAMES:
        image = imread(folder / f'{name}.png')
        assert image.shape[:2] == EXPECTED_SHAPE, name
        assert float(np.var(image[..., :3])) > 0.0, f'{name}.png is blank'
        svg = (folder / f'{name}.svg').read_text()
        assert svg.lstrip().startswith('<?xml') and '</svg>' in svg, name


def _read_matrix(path):
    with open(path, newline='') as stream:
        rows = list(csv.reader(stream))
    ids = rows[0][1:]
    matrix = np.array([[float(v) if v else np.nan for v in row[1:]] for row in rows[1:]])
    return rows[0][0], [row[0] for row in rows[1:]], ids, matrix


def test_every_figure_is_written_as_png_and_svg(eight):
    """Four figures, PNG and SVG each, the PNGs 10 x 8 in at DPI, none of them blank."""
    _, folder, written = eight
    _check_images(folder, written)


def test_csv_matrix_is_symmetric_and_matches_the_summary(eight, eight_summary):
    """The CSV matrix: ids on both axes, symmetric, empty diagonal, summarise()'s minima."""
    _, folder, _ = eight
    corner, row_ids, column_ids, matrix = _read_matrix(folder / figures.TABLE_CSV)
    summary = eight_summary
    assert corner == 'id'
    assert row_ids == column_ids == summary['aircraft'] == list('ABCDEFGH')
    assert np.all(np.isnan(np.diag(matrix)))
    off = ~np.eye(len(row_ids), dtype=bool)
    assert np.array_equal(matrix[off], matrix.T[off])
    index = {aircraft_id: k for k, aircraft_id in enumerate(row_ids)}
    for pair in summary['pairs']:
        value = matrix[index[pair['a']], index[pair['b']]]
        assert value == pytest.approx(pair['min_distance'], abs=0.1), pair


def test_run_data_carries_safe_distance_masd_and_events(eight, eight_summary):
    """MASD is the scenario's DSD (1.2 m) + two paper_uav spans; events are the activations."""
    recording, _, _ = eight
    run = figures.load_run(recording)
    assert run.safe_distance == 42.0
    assert run.masd == pytest.approx(1.2 + 2 * 10.4)
    assert run.avoidance is True
    kinds = {event['kind'] for event in run.events}
    assert 'activation' in kinds
    activations = [e for e in run.events if e['kind'] in figures.MANEUVER_KINDS]
    assert len(activations) == len(eight_summary['activations'])


def test_sixteen_aircraft_render_every_figure(swarm16):
    """A 16-aircraft swarm (120 pairs) renders all figures; MASD falls back to the defaults."""
    recording, folder, written = swarm16
    _check_images(folder, written)
    _, row_ids, _, matrix = _read_matrix(folder / figures.TABLE_CSV)
    assert len(row_ids) == 16 and matrix.shape == (16, 16)
    run = figures.load_run(recording)
    assert len(run.pairs) == 120
    assert run.masd == pytest.approx(19.2 + 2 * 10.4)  # no scenario file: algorithm.yaml's dsd
    assert len(set(figures.aircraft_colours(16))) == 16


def test_a_large_swarm_lists_its_close_pairs_and_sums_up_the_rest(tmp_path):
    """60 aircraft (1770 pairs): summary.json lists the pairs within 3 safe distances.

    Exactly those pairwise_minima finds under that, in its order; the others are summed up in
    `pairs_beyond`; the terminal shows the closest pairs; the table figure and the CSV hold the
    listed pairs as rows; every figure is drawn.
    """
    from fwca_core.recording import read_truth
    from fwca_core.summary import format_table, LISTED_WITHIN_SAFE_DISTANCES, pairwise_minima
    scenario = scenario_from_dict(dense_swarm(60, seed=3, duration=4.0), 'swarm60',
                                  config_dir())
    recording = _record(scenario, tmp_path / 'run.mcap', avoidance=False)
    summary = summarise(recording)
    tracks = read_truth(recording, scenario.aircraft_ids)
    within = LISTED_WITHIN_SAFE_DISTANCES * scenario.safe_distance
    every = pairwise_minima(tracks.ids, tracks.times, tracks.positions)
    assert summary['pairs'] == [p for p in every if p['min_distance'] < within]
    beyond = summary['pairs_beyond']
    assert 0 < len(summary['pairs']) and beyond['count'] == len(every) - len(summary['pairs'])
    assert sum(beyond['histogram']['counts']) == beyond['count']
    assert beyond['min_distance_quantiles_m']['0'] >= within
    rest = min(p['min_distance'] for p in every if p['min_distance'] >= within)
    assert beyond['min_distance_quantiles_m']['0'] == pytest.approx(rest, abs=0.5)
    assert summary['separation_kept'] == all(p['min_distance'] >= scenario.safe_distance
                                             for p in every)
    text = format_table(summary)
    assert '60 aircraft, 1770 pairs' in text and len(text.splitlines()) <= 13
    written = figures.write_figures(recording, tmp_path / 'figures')
    _check_images(tmp_path / 'figures', written)
    with open(tmp_path / 'figures' / figures.TABLE_CSV, newline='') as stream:
        rows = list(csv.DictReader(stream))
    assert [(r['a'], r['b']) for r in rows] == [(p['a'], p['b']) for p in summary['pairs']]


def test_a_recording_cut_short_reads_up_to_the_cut(tmp_path):
    """A run.mcap whose writer died (no summary, no footer, a torn chunk) still summarises.

    What it held before the cut is read from its start: the truth up to there, not completed.
    """
    from mcap.writer import Writer
    scenario = load_scenario(scenarios_dir() / 'head_on.yaml', config_dir())
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(Writer, '__init__', _small_chunks(Writer.__init__))
        recording = _record(scenario, tmp_path / 'run.mcap')
    whole = summarise(recording)
    cut = tmp_path / 'cut.mcap'
    data = recording.read_bytes()
    cut.write_bytes(data[:len(data) // 2])
    partial = summarise(cut)
    assert whole['completed'] and partial['completed'] is False
    assert 0.0 < partial['sim_time'] < whole['sim_time']
    assert partial['aircraft'] == whole['aircraft']  # the metadata, first in the file, read


def _small_chunks(init):
    def patched(self, output, **options):
        init(self, output, **{**options, 'chunk_size': 16 * 1024})
    return patched


def test_a_recording_draws_its_own_masd_without_its_scenario_file(tmp_path, capsys):
    """The figures' MASD is the run's even once its scenario file is gone.

    `sim` keeps every wing span and the DSD in the recording (the figures used to read them
    from the scenario file, and fell back on the defaults without it).
    """
    document = yaml.safe_load((scenarios_dir() / 'mixed.yaml').read_text())
    document.update(duration=1.0, dsd=7.5)
    source = tmp_path / 'mixed_short.yaml'
    source.write_text(yaml.safe_dump(document))
    cli.main(['sim', str(source), '--out', str(tmp_path / 'out')])
    capsys.readouterr()
    source.unlink()
    recording = tmp_path / 'out' / 'run.mcap'
    spans = {name: load_airframe(airframe_path(config_dir(), name)).wing_span
             for name in ('paper_uav', 'aerosonde')}
    assert read_metadata(recording)['wing_spans'] == {
        spec['id']: spans[spec['type']] for spec in document['aircraft']}
    run = figures.load_run(recording)
    assert run.masd == pytest.approx(7.5 + 2 * spans['paper_uav'])
