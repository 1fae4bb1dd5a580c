"""Figures of a recorded run, as the paper shows each scenario: paths, top view, distances, table.

`write_figures(mcap_path, out_dir)` reads a run's MCAP recording (either engine's; no ROS needed)
and writes, headless (matplotlib's Agg renderer, no window):

- `paths_3d`: every aircraft's 3D flight path (x east, y north, z altitude, m) with its start
  point and its maneuvering points (activation, switch, recovery) marked;
- `top_view`: the same paths seen from above (equal aspect), each activation or switch labelled
  with the aircraft, the maneuver and the time;
- `distance`: the distance of every pair over time (s, m), all pairs thin and grey and the closest
  `HIGHLIGHTED_PAIRS` in colour, against the safe distance and MASD (DSD + the two wing spans);
- `min_distance_table`: the pairwise minimum-distance matrix (as the paper's Tables 9 and 12),
  cells below the safe distance highlighted; the same matrix goes to `min_distance_table.csv`.

Minimum distances are those of summary.json (`fwca_core.summary.listed_pairs` on the full
tracks, linear between samples); only the drawn lines are subsampled.

A large swarm (more than `summary.LISTED_PAIRS_MAX` pairs: over 45 aircraft) is drawn so that
the figures stay quick and readable: the distance figure shows the pairs summary.json lists (those
within 3 safe distances), the table figure and the CSV hold those pairs as rows (a, b, minimum,
time) instead of an N x N matrix, and beyond `LABELLED_AIRCRAFT` aircraft the paths are drawn
as one collection without a per-aircraft legend and only the first `MAX_LABELS` maneuvers are
labelled.
"""

from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np

from . import paths
from .recording import EVENTS_TOPIC, read_json_topic, read_metadata, read_truth
from .summary import listed_pairs

FIGURE_SIZE = (10.0, 8.0)  # in
DPI = 120  # dots per inch of the PNG files: 1200 x 960 pixels
MAX_SAMPLES = 500  # drawn points per track at most (the tracks are subsampled to this)
HIGHLIGHTED_PAIRS = 8  # the closest pairs drawn in colour in the distance figure
LABELLED_AIRCRAFT = 40  # beyond this many aircraft: no per-aircraft legend, tracks in bulk
MAX_LABELS = 30  # the first maneuvers labelled in the top view (the rest are markers only)
TABLE_ROWS = 30  # a large swarm's table figure: its closest pairs, one per row
DEFAULT_AIRFRAME = 'paper_uav'  # airframe assumed when the scenario file cannot be read
FIGURE_NAMES = ('paths_3d', 'top_view', 'distance', 'min_distance_table')
TABLE_CSV = 'min_distance_table.csv'
SAFE_COLOUR = '#d62728'  # safe-distance line and cells below it
MASD_COLOUR = '#ff7f0e'
BELOW_SAFE_FILL = '#f7b6b6'
BELOW_MASD_FILL = '#e06666'
MANEUVER_KINDS = ('activation', 'switch')  # events that start a maneuver
MARKERS = {'activation': '^', 'switch': 'D', 'recovery': 'X'}


@dataclass(frozen=True)
class RunData:
    """What the figures show of one recorded run.

    times: (T,) s; positions: (T, N, 3) ENU m; events: the avoidance events (dicts with t s,
    id, kind, maneuver) in time order; pairs: summary.json's listed pair minima (a, b,
    min_distance m, t s); beyond: its pairs_beyond block (None: every pair is listed);
    safe_distance, dsd and masd: m (masd = dsd + 2 spans, of the aircraft type(s) flown);
    avoidance: True, False or None (not recorded).
    """

    scenario: str
    ids: list
    times: np.ndarray
    positions: np.ndarray
    events: list
    pairs: list
    safe_distance: float
    dsd: float
    masd: float
    avoidance: bool | None
    beyond: dict | None = None


def _spans_and_dsd(metadata, ids, config_dir):
    """Return ({id: wing span m}, dsd m): the recording's own, else from its scenario file.

    Recordings made before the metadata held `wing_spans` and `dsd` need the file (and fall
    back on the defaults when it is gone or has changed).
    """
    from .airframe import ConfigError, wing_spans
    from .algorithm_config import load_algorithm_config
    spans, dsd = metadata.get('wing_spans'), metadata.get('dsd')
    if isinstance(spans, dict) and set(ids) <= set(spans) and dsd is not None:
        return {i: float(spans[i]) for i in ids}, float(dsd)
    config_dir = Path(config_dir) if config_dir is not None else paths.config_dir()
    types = {i: DEFAULT_AIRFRAME for i in ids}
    algorithm = load_algorithm_config(config_dir / 'algorithm.yaml')
    dsd = algorithm.dsd_m
    source = metadata.get('scenario_file')
    if source and Path(source).is_file():
        from .scenario import dsd_of, load_scenario
        try:
            scenario = load_scenario(source, config_dir)
            types.update({spec.id: spec.type for spec in scenario.aircraft})
            dsd = dsd_of(scenario, algorithm)
        except ConfigError:
            pass  # the file changed since the run: fall back on the defaults
    return wing_spans({i: types[i] for i in ids}, config_dir), float(dsd)


def load_run(mcap_path, config_dir=None, tracks=None, summary=None):
    """Read a recording into RunData (metadata, true tracks, events, pair minima, MASD).

    :param mcap_path: the run's run.mcap
    :param config_dir: config/ folder with airframes/ and algorithm.yaml (default: the project's)
    :param tracks, summary: the recording's read_truth and summary.json document, if the
        caller has them already (the pairs are then the summary's)
    """
    from .algorithm_config import masd
    metadata = read_metadata(mcap_path)
    if tracks is None:
        tracks = read_truth(mcap_path, metadata.get('aircraft'))
    events = sorted(read_json_topic(mcap_path, EVENTS_TOPIC), key=lambda e: (e['t'], e['id']))
    spans, dsd = _spans_and_dsd(metadata, tracks.ids, config_dir)
    widest = max(spans.values())  # the MASD of the widest type: the line every pair is held to
    avoidance = metadata.get('avoidance')
    safe_distance = float(metadata.get('safe_distance', 0.0))
    if summary is None:
        pairs, beyond = listed_pairs(tracks.ids, tracks.times, tracks.positions, safe_distance)
    else:
        pairs, beyond = summary['pairs'], summary.get('pairs_beyond')
    return RunData(
        scenario=metadata.get('scenario', Path(mcap_path).stem), ids=list(tracks.ids),
        times=tracks.times, positions=tracks.positions, events=events, pairs=pairs,
        safe_distance=safe_distance, dsd=dsd, masd=masd(dsd, widest, widest),
        avoidance=avoidance, beyond=beyond)


def aircraft_colours(count):
    """Return `count` distinct RGBA colours: tab10's, then tab20's light ones, then turbo's."""
    from matplotlib import colormaps
    if count <= 10:
        return [colormaps['tab10'](k) for k in range(count)]
    if count <= 20:
        tab20 = colormaps['tab20']
        order = list(range(0, 20, 2)) + list(range(1, 20, 2))  # the dark ones first
        return [tab20(order[k]) for k in range(count)]
    turbo = colormaps['turbo']
    return [turbo(k / (count - 1)) for k in range(count)]


def new_figure():
    """Return an empty FIGURE_SIZE Figure on an Agg canvas (no pyplot, no window)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=FIGURE_SIZE)
    FigureCanvasAgg(fig)
    return fig


def _stride(count, max_samples):
    return max(1, math.ceil(count / max_samples))


def _subsample(run, max_samples):
    """Return (times s, positions m) with at most about max_samples instants, last one kept."""
    keep = np.arange(0, len(run.times), _stride(len(run.times), max_samples))
    if keep[-1] != len(run.times) - 1:
        keep = np.append(keep, len(run.times) - 1)
    return run.times[keep], run.positions[keep]


def _position_at(run, index, t):
    """Return aircraft `index`'s position at time t (s), linear between samples, m."""
    return np.array([np.interp(t, run.times, run.positions[:, index, axis]) for axis in range(3)])


def _title(run, what):
    mode = {True: 'with avoidance', False: 'baseline, no avoidance'}.get(run.avoidance)
    return f'{run.scenario}' + (f' ({mode})' if mode else '') + f': {what}'


def _event_points(run):
    """Yield (event, aircraft index, position m) of every event of a recorded aircraft."""
    index = {aircraft_id: k for k, aircraft_id in enumerate(run.ids)}
    for event in run.events:
        if event.get('id') in index and event.get('kind') in MARKERS:
            k = index[event['id']]
            yield event, k, _position_at(run, k, event['t'])


def _markers_by_kind(points, colours):
    """Return {event kind: ((n, 3) positions m, n colours)} of (event, index, position)s.

    One marker collection per kind: a swarm's thousand events drawn one artist each cost
    seconds per figure.
    """
    grouped: dict = {}
    for event, k, point in points:
        positions, colour = grouped.setdefault(event['kind'], ([], []))
        positions.append(point)
        colour.append(colours[k])
    return {kind: (np.array(positions), colour) for kind, (positions, colour) in grouped.items()}


def _marker_legend_handles(run):
    """Return legend proxies for the start point and the event kinds present."""
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], linestyle='none', marker='o', markersize=7, markerfacecolor='white',
                      markeredgecolor='black', label='start')]
    kinds = {e.get('kind') for e in run.events}
    names = {'activation': 'activation (maneuver starts)', 'switch': 'switch (new maneuver)',
             'recovery': 'recovery (maneuver ends)'}
    for kind in ('activation', 'switch', 'recovery'):
        if kind in kinds:
            handles.append(Line2D([], [], linestyle='none', marker=MARKERS[kind], markersize=7,
                                  markerfacecolor='white', markeredgecolor='black',
                                  label=names[kind]))
    return handles


def _legend_columns(count):
    return 1 if count <= 20 else 2


def plot_paths_3d(run, max_samples=MAX_SAMPLES):
    """Return the Figure of the 3D flight paths (x east, y north, z altitude, m)."""
    fig = new_figure()
    ax = fig.add_axes((0.0, 0.02, 0.74, 0.9), projection='3d')
    colours = aircraft_colours(len(run.ids))
    _, positions = _subsample(run, max_samples)
    if len(run.ids) > LABELLED_AIRCRAFT:
        from mpl_toolkits.mplot3d.art3d import Line3DCollection  # type: ignore[import-untyped]
        ax.add_collection3d(Line3DCollection(positions.transpose(1, 0, 2), colors=colours,
                                             linewidths=0.8))
        ax.scatter(*positions[0].T, c=colours, marker='o', s=10, edgecolors='black',
                   linewidths=0.4, depthshade=False)
    for k, aircraft_id in enumerate(run.ids if len(run.ids) <= LABELLED_AIRCRAFT else ()):
        track = positions[:, k]
        ax.plot(track[:, 0], track[:, 1], track[:, 2], color=colours[k], linewidth=1.4,
                label=aircraft_id)
        ax.scatter(*track[0], color=colours[k], marker='o', s=40, edgecolors='black',
                   linewidths=0.8, depthshade=False)
    for kind, (points, colour) in _markers_by_kind(_event_points(run), colours).items():
        ax.scatter(*points.T, c=colour, marker=MARKERS[kind], s=55, edgecolors='black',
                   linewidths=0.8, depthshade=False, zorder=5)
    _set_3d_spans(ax, positions)
    ax.set_xlabel('x east (m)', labelpad=8)
    ax.set_ylabel('y north (m)', labelpad=8)
    ax.set_zlabel('z altitude (m)', labelpad=10)
    ax.set_title(_title(run, '3D flight paths'))
    _legend(fig, ax, run)
    return fig


def _legend(fig, ax, run):
    """Add the legend: the aircraft (or how many, in a large swarm) and the marker kinds."""
    aircraft_handles, _ = ax.get_legend_handles_labels()
    title = 'aircraft' if len(run.ids) <= LABELLED_AIRCRAFT else f'{len(run.ids)} aircraft'
    fig.legend(handles=aircraft_handles + _marker_legend_handles(run), loc='center right',
               title=title, fontsize=9, ncols=_legend_columns(len(run.ids)))


MIN_HORIZONTAL_SHARE = 0.25  # each horizontal axis of the 3D view spans at least this share...
MIN_HORIZONTAL_SPAN = 100.0  # m ... and this much
MIN_VERTICAL_SPAN = 50.0  # m: the altitude axis spans at least this


def _set_3d_spans(ax, positions):
    """Widen axes whose data barely vary, so a straight track does not fill 1e-13 m."""
    low = positions.reshape(-1, 3).min(axis=0)
    high = positions.reshape(-1, 3).max(axis=0)
    horizontal = max(high[0] - low[0], high[1] - low[1])
    least = [max(MIN_HORIZONTAL_SHARE * horizontal, MIN_HORIZONTAL_SPAN)] * 2
    least.append(MIN_VERTICAL_SPAN)
    setters = (ax.set_xlim3d, ax.set_ylim3d, ax.set_zlim3d)
    for axis, setter in enumerate(setters):
        span = max(high[axis] - low[axis], least[axis]) * 1.05
        middle = 0.5 * (high[axis] + low[axis])
        setter(middle - span / 2.0, middle + span / 2.0)


def _place_labels(fig, ax, labels, obstacles=()):
    """Annotate each (text, (x, y) data m, colour) near its point, avoiding overlaps.

    Candidate offsets ring the point at growing distances; the first whose text box overlaps no
    box placed before and no marker (`obstacles`, (x, y) data m) and stays inside the axes wins
    (else the least overlapping one). Offset labels get a leader line to their point.
    """
    from matplotlib.transforms import Bbox
    renderer = fig.canvas.get_renderer()
    ax.apply_aspect()
    axes_box = ax.get_window_extent(renderer)
    scale = fig.dpi / 72.0  # display pixels per point
    marker = 5.0 * scale
    # boxes placed so far, (x0, y0, x1, y1) display pixels: the markers, then each label
    placed = np.array([(px - marker, py - marker, px + marker, py + marker)
                       for px, py in (ax.transData.transform(point) for point in obstacles)],
                      dtype=float).reshape(-1, 4)
    axes = np.array([(axes_box.x0, axes_box.y0, axes_box.x1, axes_box.y1)])
    directions = [(1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (-1, 0), (0, 1), (0, -1)]
    radii = [8, 20, 34, 50, 70, 95, 125, 160, 200]
    for text, (x, y), colour in labels:
        anchor = ax.transData.transform((x, y))
        probe = ax.text(0, 0, text, fontsize=8, transform=None)
        extent = probe.get_window_extent(renderer)
        probe.remove()
        width, height = extent.width + 6 * scale, extent.height + 4 * scale
        best, best_cost = None, math.inf
        for radius in radii:
            for dx, dy in directions:
                ox, oy = dx * radius * scale, dy * radius * scale * 0.7
                left = anchor[0] + ox - (width if dx < 0 else 0 if dx > 0 else width / 2)
                bottom = anchor[1] + oy - (height if dy < 0 else 0 if dy > 0 else height / 2)
                box = Bbox.from_bounds(left, bottom, width, height)
                overlap = _overlap_with(box, placed)
                outside = width * height - _overlap_with(box, axes)
                cost = overlap + 4.0 * outside + 0.01 * radius
                if cost < best_cost:
                    best, best_cost = (box, ox, oy, dx, dy, radius), cost
            if best_cost <= 0.01 * radii[-1]:
                break
        box, ox, oy, dx, dy, radius = best
        placed = np.vstack([placed, (box.x0, box.y0, box.x1, box.y1)])
        ha = 'left' if dx > 0 else 'right' if dx < 0 else 'center'
        va = 'bottom' if dy > 0 else 'top' if dy < 0 else 'center'
        arrow = dict(arrowstyle='-', color=colour, linewidth=0.9, linestyle=(0, (2, 2)),
                     shrinkA=0, shrinkB=4)
        ax.annotate(text, xy=(x, y), xytext=(ox / scale, oy / scale), textcoords='offset points',
                    ha=ha, va=va, fontsize=8, color='black', zorder=6,
                    arrowprops=arrow if radius > radii[0] else None,
                    bbox=dict(boxstyle='round,pad=0.2', facecolor='white', edgecolor=colour,
                              linewidth=0.9, alpha=0.85))


def _overlap_with(box, boxes):
    """Return the summed overlap area of a Bbox with (M, 4) boxes (x0, y0, x1, y1)."""
    width = np.minimum(box.x1, boxes[:, 2]) - np.maximum(box.x0, boxes[:, 0])
    height = np.minimum(box.y1, boxes[:, 3]) - np.maximum(box.y0, boxes[:, 1])
    return float(np.sum(np.where((width > 0) & (height > 0), width * height, 0.0)))


ZOOM_FACTOR = 4.0  # the top view adds a zoom panel when the maneuvers span under 1/4 of it
ZOOM_PADDING = 60.0  # m, at least, around the maneuvering points in the zoom panel


def _zoom_region(positions, points):
    """Return (x0, x1, y0, y1) m around the maneuvering points, or None if no zoom is needed."""
    if not points:
        return None
    xy = np.array([point[:2] for _, _, point in points])
    low, high = xy.min(axis=0), xy.max(axis=0)
    pad = np.maximum(0.3 * (high - low), ZOOM_PADDING)
    low, high = low - pad, high + pad
    extent = positions[:, :, :2].reshape(-1, 2)
    full = extent.max(axis=0) - extent.min(axis=0)
    if max(full) < ZOOM_FACTOR * max(high - low):
        return None
    return float(low[0]), float(high[0]), float(low[1]), float(high[1])


def _draw_top_tracks(ax, run, positions, points, colours, marker_scale=1.0):
    """Draw the tracks, start points and event markers of the top view on `ax`."""
    if len(run.ids) > LABELLED_AIRCRAFT:
        from matplotlib.collections import LineCollection
        ax.add_collection(LineCollection(positions[:, :, :2].transpose(1, 0, 2),
                                         colors=colours, linewidths=0.8))
        ax.scatter(*positions[0, :, :2].T, c=colours, marker='o', s=10 * marker_scale,
                   edgecolors='black', linewidths=0.4, zorder=4)
    for k, aircraft_id in enumerate(run.ids if len(run.ids) <= LABELLED_AIRCRAFT else ()):
        track = positions[:, k]
        ax.plot(track[:, 0], track[:, 1], color=colours[k], linewidth=1.4, label=aircraft_id)
        ax.plot(*track[0, :2], color=colours[k], marker='o', markersize=7 * marker_scale,
                markeredgecolor='black', markeredgewidth=0.8, linestyle='none')
    for kind, (xyz, colour) in _markers_by_kind(points, colours).items():
        size = (8 if kind in MANEUVER_KINDS else 6) * marker_scale  # points, as plot's
        ax.scatter(*xyz[:, :2].T, c=colour, marker=MARKERS[kind], s=size ** 2,
                   edgecolors='black', linewidths=0.7, zorder=5)
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.set_xlabel('x east (m)')
    ax.set_ylabel('y north (m)')


def plot_top_view(run, max_samples=MAX_SAMPLES):
    """Return the Figure of the top view (x east, y north, m; equal aspect), maneuvers labelled.

    Each activation and switch is labelled `<id>: <maneuver> @<t> s` beside its point. When the
    maneuvering points gather in a small part of the flight (less than 1/ZOOM_FACTOR of its
    extent), the whole flight is drawn on the left and a zoom on them, labelled, on the right.
    """
    from matplotlib.patches import Rectangle
    from matplotlib.ticker import MaxNLocator
    fig = new_figure()
    colours = aircraft_colours(len(run.ids))
    _, positions = _subsample(run, max_samples)
    points = list(_event_points(run))
    region = _zoom_region(positions, points)
    bottom, height = 0.08, 0.84
    if region is None:
        whole = fig.add_axes((0.09, bottom, 0.67, height))
        labelled = whole
    else:
        extent = positions[:, :, :2].reshape(-1, 2)
        span = np.maximum(extent.max(axis=0) - extent.min(axis=0), 1.0)
        width_in = float(np.clip(FIGURE_SIZE[1] * height * span[0] / span[1], 1.8, 3.4))
        left_width = width_in / FIGURE_SIZE[0]
        whole = fig.add_axes((0.08, bottom, left_width, height))
        zoom_left = 0.08 + left_width + 0.08
        labelled = fig.add_axes((zoom_left, bottom, 0.76 - zoom_left, height))
        whole.xaxis.set_major_locator(MaxNLocator(4))
    _draw_top_tracks(whole, run, positions, points, colours,
                     marker_scale=1.0 if region is None else 0.7)
    whole.set_aspect('equal', adjustable='datalim')
    whole.margins(0.06)
    if region is not None:
        x0, x1, y0, y1 = region
        whole.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor='black',
                                  linestyle='--', linewidth=0.9, zorder=6))
        whole.set_title('whole flight', fontsize=10)
        _draw_top_tracks(labelled, run, positions, points, colours)
        _set_equal_limits(fig, labelled, region)
        labelled.set_title('zoom on the maneuvers (dashed box)', fontsize=10)
    fig.suptitle(_title(run, 'top view'), y=0.975, fontsize=12)
    _legend(fig, whole, run)
    labels = [(f"{event['id']}: {event['maneuver']} @{event['t']:.1f} s", point[:2], colours[k])
              for event, k, point in points if event['kind'] in MANEUVER_KINDS][:MAX_LABELS]
    obstacles = [point[:2] for _, _, point in points] + list(positions[0, :, :2])
    _place_labels(fig, labelled, labels, obstacles)
    return fig


def _set_equal_limits(fig, ax, region):
    """Show at least `region` (x0, x1, y0, y1, m) on `ax` at equal aspect, filling its box."""
    x0, x1, y0, y1 = region
    box = ax.get_position()
    box_ratio = (box.width * fig.get_figwidth()) / (box.height * fig.get_figheight())
    width, height = x1 - x0, y1 - y0
    if width / height < box_ratio:
        grow = (height * box_ratio - width) / 2.0
        x0, x1 = x0 - grow, x1 + grow
    else:
        grow = (width / box_ratio - height) / 2.0
        y0, y1 = y0 - grow, y1 + grow
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect('equal', adjustable='box')


def pair_distances(run):
    """Return (labels 'A-B', (T, P) distances m) of the listed pairs, in summary.json's order."""
    index = {aircraft_id: k for k, aircraft_id in enumerate(run.ids)}
    first = [index[p['a']] for p in run.pairs]
    second = [index[p['b']] for p in run.pairs]
    labels = [f"{p['a']}-{p['b']}" for p in run.pairs]
    if not labels:
        return labels, np.zeros((len(run.times), 0))
    return labels, np.linalg.norm(run.positions[:, second] - run.positions[:, first], axis=2)


def plot_distance(run, max_samples=MAX_SAMPLES, highlighted=HIGHLIGHTED_PAIRS):
    """Return the Figure of every pair's distance over time against the safe distance and MASD.

    Two panels share the time axis: the whole range above, and below a zoom on the band that
    matters (up to 3 safe distances). All pairs are thin grey lines; the `highlighted` closest
    pairs (by minimum distance) are coloured, with their minimum marked and given in the legend.
    """
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    fig = new_figure()
    grid = fig.add_gridspec(2, 1, height_ratios=(1, 2), left=0.08, right=0.76, bottom=0.08,
                            top=0.93, hspace=0.12)
    overview = fig.add_subplot(grid[0])
    zoom = fig.add_subplot(grid[1], sharex=overview)
    labels, distances = pair_distances(run)
    order = sorted(range(len(run.pairs)), key=lambda p: run.pairs[p]['min_distance'])
    chosen = order[:highlighted]
    step = _stride(len(run.times), max_samples)
    times = run.times[::step]
    others = [p for p in range(len(labels)) if p not in chosen]
    colours = aircraft_colours(max(len(chosen), 1)) if len(chosen) > 1 else ['#1f77b4']
    top = float(np.max(distances)) * 1.04 if distances.size else 4.0 * run.safe_distance
    zoom_top = max(3.0 * run.safe_distance, 1.5 * run.masd,
                   1.4 * run.pairs[chosen[-1]]['min_distance'] if chosen else 0.0)
    handles = []
    for ax in (overview, zoom):
        if others:
            segments = [np.column_stack([times, distances[::step, p]]) for p in others]
            ax.add_collection(LineCollection(segments, colors='0.6', linewidths=0.6,
                                             alpha=0.7, zorder=1))
        for rank, p in enumerate(chosen):
            pair = run.pairs[p]
            line, = ax.plot(run.times, distances[:, p], color=colours[rank], linewidth=1.6,
                            zorder=3, label=f"{labels[p]}: {pair['min_distance']:.1f} m at "
                            f"{pair['t']:.1f} s")
            ax.plot(pair['t'], pair['min_distance'], marker='o', markersize=5,
                    color=colours[rank], markeredgecolor='black', zorder=4)
            if ax is zoom:
                handles.append(line)
        ax.axhline(run.safe_distance, color=SAFE_COLOUR, linestyle='--', linewidth=1.4,
                   zorder=2)
        ax.axhline(run.masd, color=MASD_COLOUR, linestyle=':', linewidth=1.6, zorder=2)
        ax.grid(True, linewidth=0.4, alpha=0.5)
        ax.set_ylabel('distance (m)')
    overview.set_ylim(0.0, top)
    overview.set_xlim(run.times[0], run.times[-1])
    zoom.set_ylim(0.0, zoom_top)
    overview.tick_params(labelbottom=False)
    zoom.set_xlabel('time (s)')
    overview.set_title(_title(run, 'distance between pairs'))
    zoom.text(0.995, 0.02, 'zoom on the safe band', transform=zoom.transAxes, ha='right',
              va='bottom', fontsize=8, color='0.3')
    for value, colour, name in ((run.safe_distance, SAFE_COLOUR, 'safe distance'),
                                (run.masd, MASD_COLOUR, 'MASD')):
        above = value >= max(run.safe_distance, run.masd)
        zoom.annotate(f'{name} {value:.1f} m', xy=(0.005, value), xycoords=('axes fraction',
                      'data'), xytext=(0, 3 if above else -3), textcoords='offset points',
                      ha='left', va='bottom' if above else 'top', fontsize=9, color=colour,
                      fontweight='bold')
    handles += [
        Line2D([], [], color=SAFE_COLOUR, linestyle='--', linewidth=1.4,
               label=f'safe distance {run.safe_distance:.1f} m'),
        Line2D([], [], color=MASD_COLOUR, linestyle=':', linewidth=1.6,
               label=f'MASD {run.masd:.1f} m (DSD {run.dsd:.1f} m + 2 spans)')]
    if others:
        handles.append(Line2D([], [], color='0.6', linewidth=0.6,
                              label=f'other pairs ({len(others)})'))
    title = (f'closest {len(chosen)} of {len(labels)} pairs' if others else 'pair')
    if run.beyond is not None:
        handles.append(Line2D([], [], linestyle='none', label=(
            f"{run.beyond['count']} more pairs, never within {run.beyond['within_m']:.0f} m, "
            'not drawn')))
        title = (f'closest {len(chosen)} of {len(labels)} pairs within '
                 f"{run.beyond['within_m']:.0f} m")
    fig.legend(handles=handles, loc='center right', fontsize=8, title=f'{title}: minimum',
               title_fontsize=9)
    return fig


def distance_matrix(run):
    """Return the (N, N) pairwise minimum-distance matrix, m, with NaN on the diagonal."""
    index = {aircraft_id: k for k, aircraft_id in enumerate(run.ids)}
    matrix = np.full((len(run.ids), len(run.ids)), np.nan)
    for pair in run.pairs:
        i, j = index[pair['a']], index[pair['b']]
        matrix[i, j] = matrix[j, i] = pair['min_distance']
    return matrix


def plot_min_distance_table(run):
    """Return the Figure of the pairwise minimum-distance table (m, 1 decimal).

    Ids head the rows and columns; cells below the safe distance are filled light red, below MASD
    dark red; the diagonal shows '-'. A large swarm's (run.beyond set) is the table of its
    TABLE_ROWS closest pairs instead.
    """
    if run.beyond is not None:
        return _plot_closest_pairs_table(run)
    fig = new_figure()
    ax = fig.add_axes((0.04, 0.1, 0.92, 0.8))
    ax.axis('off')
    matrix = distance_matrix(run)
    count = len(run.ids)
    cells, fills = [], []
    for i in range(count):
        row, row_fill = [], []
        for j in range(count):
            value = matrix[i, j]
            row.append('-' if i == j else f'{value:.1f}')
            if i == j:
                row_fill.append('#eeeeee')
            elif value < run.masd:
                row_fill.append(BELOW_MASD_FILL)
            elif value < run.safe_distance:
                row_fill.append(BELOW_SAFE_FILL)
            else:
                row_fill.append('white')
        cells.append(row)
        fills.append(row_fill)
    header = '#dde6f0'
    cells = [[aircraft_id] + row for aircraft_id, row in zip(run.ids, cells)]
    fills = [[header] + row for row in fills]
    fontsize = 13 if count <= 4 else 11 if count <= 8 else 9 if count <= 12 else 7.5
    width = min(1.0 / (count + 1), 0.12) * (count + 1)  # axes fraction: cells at most 12 %
    height = min(1.0 / (count + 1), 0.1) * (count + 1)
    table = ax.table(cellText=cells, cellColours=fills, colLabels=[''] + list(run.ids),
                     colColours=[header] * (count + 1), cellLoc='center',
                     bbox=((1.0 - width) / 2.0, (1.0 - height) / 2.0, width, height))
    table.auto_set_font_size(False)
    table.set_fontsize(fontsize)
    for (row, col), cell in table.get_celld().items():
        cell.set_linewidth(0.5)
        if row == 0 or col == 0:
            cell.get_text().set_fontweight('bold')
    ax.set_title(_title(run, 'minimum distance between pairs, m'), fontsize=13)
    closest = min(run.pairs, key=lambda p: p['min_distance'])
    below = sum(p['min_distance'] < run.safe_distance for p in run.pairs)
    fig.text(0.5, 0.035, f"safe distance {run.safe_distance:.1f} m, MASD {run.masd:.1f} m; "
             f"light red: below the safe distance, dark red: below MASD\n{below} of "
             f"{len(run.pairs)} pairs below the safe distance; closest {closest['a']}-"
             f"{closest['b']} {closest['min_distance']:.1f} m at {closest['t']:.1f} s",
             ha='center', va='bottom', fontsize=10, linespacing=1.5)
    return fig


def _plot_closest_pairs_table(run):
    """Return the Figure of a large swarm's closest pairs: a, b, minimum m, when s."""
    fig = new_figure()
    ax = fig.add_axes((0.1, 0.1, 0.8, 0.8))
    ax.axis('off')
    closest = sorted(run.pairs, key=lambda p: (p['min_distance'], p['a'], p['b']))[:TABLE_ROWS]
    cells = [[p['a'], p['b'], f"{p['min_distance']:.1f}", f"{p['t']:.2f}"] for p in closest]
    fills = [['white', 'white', BELOW_MASD_FILL if p['min_distance'] < run.masd else
              BELOW_SAFE_FILL if p['min_distance'] < run.safe_distance else 'white', 'white']
             for p in closest]
    header = '#dde6f0'
    if cells:
        height = min(1.0, 0.04 * (len(cells) + 1))
        table = ax.table(cellText=cells, cellColours=fills, colColours=[header] * 4,
                         colLabels=['a', 'b', 'minimum distance, m', 'at, s'], cellLoc='center',
                         bbox=(0.1, 1.0 - height, 0.8, height))
        table.auto_set_font_size(False)
        table.set_fontsize(9)
    below = sum(p['min_distance'] < run.safe_distance for p in run.pairs)
    count = len(run.ids)
    ax.set_title(_title(run, f'the {len(cells)} closest of {count * (count - 1) // 2} pairs'),
                 fontsize=13)
    fig.text(0.5, 0.035, f"safe distance {run.safe_distance:.1f} m, MASD {run.masd:.1f} m; "
             f"{below} pairs below the safe distance; {len(run.pairs)} came within "
             f"{run.beyond['within_m']:.0f} m (all in min_distance_table.csv)",
             ha='center', va='bottom', fontsize=10)
    return fig


def write_table_csv(run, path):
    """Write the minimum-distance matrix as CSV: header `id,<ids>`, m to 0.001, diagonal empty.

    A large swarm's (run.beyond set) is its listed pairs instead, one per row: header
    `a,b,min_distance_m,t_s`.
    """
    if run.beyond is not None:
        lines = ['a,b,min_distance_m,t_s'] + [
            f"{p['a']},{p['b']},{p['min_distance']:.3f},{p['t']:.3f}" for p in run.pairs]
        Path(path).write_text('\n'.join(lines) + '\n')
        return
    matrix = distance_matrix(run)
    lines = [','.join(['id'] + run.ids)]
    for i, aircraft_id in enumerate(run.ids):
        values = ['' if i == j else f'{matrix[i, j]:.3f}' for j in range(len(run.ids))]
        lines.append(','.join([aircraft_id] + values))
    Path(path).write_text('\n'.join(lines) + '\n')


def write_figures(mcap_path, out_dir, formats=('png', 'svg'), dpi=DPI, max_samples=MAX_SAMPLES,
                  config_dir=None, names=FIGURE_NAMES, tracks=None, summary=None):
    """Write the run's figures and the minimum-distance CSV; return the paths written.

    :param mcap_path: a run.mcap of either engine
    :param out_dir: folder for `<figure>.<format>` (FIGURE_NAMES) and `min_distance_table.csv`;
        created if missing
    :param formats: image formats, each one file per figure (png, svg, pdf...)
    :param dpi: dots per inch of raster formats (the figures are 10 x 8 in)
    :param max_samples: drawn points per track at most (minimum distances use every sample)
    :param config_dir: config/ folder for the airframes and algorithm.yaml (MASD); default the
        project's
    :param names: which of FIGURE_NAMES to draw (the CSV is always written)
    :param tracks, summary: as load_run takes them
    """
    import matplotlib
    run = load_run(mcap_path, config_dir, tracks, summary)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    style = {'svg.fonttype': 'none', 'savefig.dpi': dpi, 'figure.dpi': dpi,
             'svg.hashsalt': 'fwca', 'path.simplify': True}
    with matplotlib.rc_context(style):
        builders = {'paths_3d': lambda: plot_paths_3d(run, max_samples),
                    'top_view': lambda: plot_top_view(run, max_samples),
                    'distance': lambda: plot_distance(run, max_samples),
                    'min_distance_table': lambda: plot_min_distance_table(run)}
        unknown = sorted(set(names) - set(builders))
        if unknown:
            raise ValueError(f'unknown figure(s) {unknown}; known: {list(FIGURE_NAMES)}')
        for name in names:
            fig = builders[name]()
            for extension in formats:
                path = out_dir / f'{name}.{extension}'
                fig.savefig(path, format=extension, dpi=dpi,
                            metadata={'Date': None} if extension == 'svg' else None)
                written.append(path)
    csv_path = out_dir / TABLE_CSV
    write_table_csv(run, csv_path)
    written.append(csv_path)
    return written
