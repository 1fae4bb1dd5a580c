"""Running a campaign on Dask distributed, with results in Parquet (docs/campaigns.md).

`run_campaign` starts an embedded LocalCluster (one single-threaded worker process per core, or
`workers`) or joins an existing scheduler, hands every unit of work (one encounter under every
condition, campaign.fly_encounter) to the workers, and writes rows as they arrive:

- `DIR/parts/part-NNNNNN.parquet`: batches, each a complete Parquet file written to a temporary
  name and renamed, so an interruption never leaves a half-written batch;
- `DIR/results.parquet`: every row of the complete units, sorted by (unit, condition, arm),
  rebuilt from itself and the parts at the end (and when interrupted), after which the parts are
  removed; its content does not depend on arrival order;
- `DIR/spec.yaml` (the spec as given) and `DIR/campaign.json` (seed, config digest), which
  `--resume`, `campaign report` and `campaign export` read;
- `DIR/errors/<encounter>-c<condition>-<arm>.txt`: the traceback of every error row.

`--resume` skips the units whose rows are already in the parts. Workers keep numba's kernels
loaded: a worker process is started once, never per encounter.
"""

import contextlib
import fcntl
import json
import logging
import math
import os
from pathlib import Path
import signal
import sys
import threading
import time
from typing import TextIO

import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from .campaign import (
    ARMS,
    CampaignError,
    CampaignSpec,
    code_digest,
    config_digest,
    fly_encounter,
    spec_from_dict,
)

RESULTS = 'results.parquet'
PARTS = 'parts'
FLUSH_EVERY_S = 10.0  # a batch is written at least this often while rows arrive
FLUSH_ROWS = 500
STOP_CHECK_S = 0.5  # s between checks for Ctrl-C while waiting for rows

# The table's columns and types (docs/campaigns.md documents each).
SCHEMA = pa.schema([
    ('unit', pa.int64()), ('encounter', pa.string()), ('family', pa.string()),
    ('k', pa.int64()), ('n_aircraft', pa.int64()), ('cooperative', pa.int64()),
    ('condition', pa.int64()), ('latency', pa.float64()), ('jitter', pa.float64()),
    ('loss', pa.float64()), ('surveillance_noise', pa.float64()), ('wind', pa.float64()),
    ('turbulence', pa.string()), ('mismatch', pa.float64()), ('strategy', pa.string()),
    ('arm', pa.string()), ('safe_distance', pa.float64()), ('duration', pa.float64()),
    ('datalink_seed', pa.int64()), ('min_distance', pa.float64()),
    ('closest_pair', pa.string()), ('t_closest', pa.float64()), ('los', pa.bool_()),
    ('nmac', pa.bool_()), ('collision', pa.bool_()), ('activations', pa.int64()),
    ('maneuvered', pa.int64()), ('switches', pa.int64()), ('reversals', pa.int64()),
    ('error', pa.string()), ('wall_s', pa.float64()),
    ('agreement_checks', pa.int64()), ('disagreements', pa.int64()),
    ('liars_caught', pa.int64()),
    ('resolvable_min_distance', pa.float64()), ('resolvable_los', pa.bool_()),
])
TIMING_COLUMNS = ('wall_s',)
# Columns added after campaigns had been flown: a stored null there is "not recorded yet",
# which a resumed campaign does not count as a changed result.
LATER_COLUMNS = ('agreement_checks', 'disagreements', 'liars_caught', 'wind', 'turbulence',
                 'mismatch', 'resolvable_min_distance', 'resolvable_los')


def _worker_digest(config_dir=None):
    from . import paths
    return config_digest(config_dir or paths.config_dir()), code_digest()


def prepare_folder(spec: CampaignSpec, out: str | Path, config_dir: str | Path,
                   resume: bool) -> set[int]:
    """Create or check the campaign folder; return the units already done (a set)."""
    out = Path(out)
    stored = out / 'spec.yaml'
    if stored.exists() and not resume:
        raise CampaignError([f'{out}: holds a campaign already; add --resume to finish it, or '
                             f'choose another --out'])
    if resume and stored.exists():
        previous = yaml.safe_load(stored.read_text())
        if previous != spec.document:
            raise CampaignError([f'{spec.source}: differs from the spec of the campaign in '
                                 f'{out} ({stored}); --resume needs the same spec'])
    out.mkdir(parents=True, exist_ok=True)
    stored.write_text(yaml.safe_dump(spec.document, sort_keys=False))
    (out / 'campaign.json').write_text(json.dumps({
        'name': spec.name, 'seed': spec.seed, 'spec_file': str(spec.source),
        'config_digest': config_digest(config_dir), 'code_digest': code_digest(),
        'units': spec.unit_count,
        'conditions': len(spec.conditions)}, indent=2) + '\n')
    return done_units(out, spec)


def done_units(out: str | Path, spec: CampaignSpec) -> set[int]:
    """Return the units whose every row is in the folder's parts."""
    table = read_parts(out)
    if table is None:
        return set()
    expected = len(spec.conditions) * len(ARMS)
    counts: dict[int, int] = {}
    for unit in table.column('unit').to_pylist():
        counts[unit] = counts.get(unit, 0) + 1
    return {unit for unit, n in counts.items() if n == expected}


def read_parts(out: str | Path) -> pa.Table | None:
    """Return every row written so far (the table, then newer batches), or None if none."""
    files = sorted((Path(out) / PARTS).glob('part-*.parquet'))
    if (Path(out) / RESULTS).is_file():
        files.insert(0, Path(out) / RESULTS)
    if not files:
        return None
    return pa.concat_tables([pq.read_table(f, schema=SCHEMA) for f in files])


@contextlib.contextmanager
def _stop_requests():
    """Turn Ctrl-C and SIGTERM into a stop request (an Event) for the duration of the block.

    The runner checks it between arrivals, so an interruption never lands inside a write, and
    one request is enough however Dask's threads see the signal. Only the main thread can set
    handlers; elsewhere the event is never set.
    """
    requested = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield requested
        return
    saved = {number: signal.signal(number, lambda *_: requested.set())
             for number in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield requested
    finally:
        for number, handler in saved.items():
            signal.signal(number, handler)


def consolidate(out: str | Path, spec: CampaignSpec) -> int:
    """Write DIR/results.parquet from the parts: complete units only, sorted; return rows."""
    table = read_parts(out)
    if table is None:
        table = SCHEMA.empty_table()
    done = done_units(out, spec)
    rows = [r for r in table.to_pylist() if r['unit'] in done]
    # Each unit's rows once (a resumed batch may repeat a unit cut short by an interruption).
    unique = {(r['unit'], r['condition'], r['arm']): r for r in rows}
    order = sorted(unique, key=lambda key: (key[0], key[1], ARMS.index(key[2])))
    result = pa.Table.from_pylist([unique[key] for key in order], schema=SCHEMA)
    temporary = Path(out) / f'.{RESULTS}.tmp'
    pq.write_table(result, temporary)
    temporary.replace(Path(out) / RESULTS)
    # The table now holds every batch: the batches go (a crash before this only duplicates
    # rows, which the next consolidation drops).
    for part in sorted((Path(out) / PARTS).glob('part-*.parquet')):
        part.unlink()
    return result.num_rows


class _Batches:
    """Rows waiting to be written, flushed as one part file at a time."""

    def __init__(self, out):
        self.folder = Path(out) / PARTS
        self.folder.mkdir(parents=True, exist_ok=True)
        self.errors = Path(out) / 'errors'
        existing = sorted(self.folder.glob('part-*.parquet'))
        self.next_index = int(existing[-1].stem.split('-')[1]) + 1 if existing else 0
        self.rows = []
        self.flushed_at = -math.inf  # the first rows are written at once

    def add(self, rows):
        for row in rows:
            trace = row.pop('traceback', None)
            if trace:
                self.errors.mkdir(exist_ok=True)
                (self.errors / f'{row["encounter"]}-c{row["condition"]}-{row["arm"]}.txt'
                 ).write_text(trace)
        self.rows.extend(rows)
        if len(self.rows) >= FLUSH_ROWS or time.monotonic() - self.flushed_at > FLUSH_EVERY_S:
            self.flush()

    def flush(self):
        self.flushed_at = time.monotonic()
        if not self.rows:
            return
        path = self.folder / f'part-{self.next_index:06d}.parquet'
        temporary = path.with_suffix('.tmp')
        pq.write_table(pa.Table.from_pylist(self.rows, schema=SCHEMA), temporary)
        temporary.replace(path)
        self.next_index += 1
        self.rows = []


class _Progress:
    """One status line: a bar, rate, ETA and the running count of lost separations per arm."""

    def __init__(self, total, already, stream=sys.stderr):
        self.total, self.done, self.already = total, already, already
        self.los = {arm: 0 for arm in ARMS}
        self.errors = 0
        self.started = time.monotonic()
        self.shown_at = 0.0
        self.stream = stream
        self.tty = stream.isatty()

    def add(self, rows):
        self.done += 1
        for row in rows:
            self.los[row['arm']] += bool(row['los'])
            self.errors += row['error'] is not None
        self.show()

    def line(self):
        elapsed = time.monotonic() - self.started
        fresh = self.done - self.already
        rate = fresh / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        eta = 'ETA --' if not math.isfinite(left) else \
            f'ETA {int(left // 3600)}:{int(left % 3600 // 60):02d}:{int(left % 60):02d}'
        width = 24
        filled = int(width * self.done / max(self.total, 1))
        return (f'[{"#" * filled}{"." * (width - filled)}] {self.done}/{self.total} encounters'
                f' {rate:.2f}/s {eta}; lost separation: avoidance {self.los["avoidance"]}, '
                f'baseline {self.los["baseline"]}' + (f'; errors {self.errors}'
                                                      if self.errors else ''))

    def show(self, final=False):
        now = time.monotonic()
        if not final and now - self.shown_at < (0.5 if self.tty else 15.0):
            return
        self.shown_at = now
        end = '\n' if final or not self.tty else '\r'
        print(self.line(), end=end, file=self.stream, flush=True)


# A worker or client starved of CPU by other work on the machine must not be taken for dead:
# Dask's default 30 s without traffic would drop it (and cancel every pending encounter).
DASK_TIMEOUTS = {'distributed.comm.timeouts.connect': '120s',
                 'distributed.comm.timeouts.tcp': '600s'}


def _client(workers, scheduler, progress_stream, out):
    import dask
    from dask.distributed import Client, LocalCluster
    dask.config.set(DASK_TIMEOUTS)
    if scheduler:
        wait = DASK_TIMEOUTS['distributed.comm.timeouts.connect']
        print(f'fwca: connecting to the Dask scheduler at {scheduler} (up to {wait})',
              file=progress_stream, flush=True)
        try:
            return Client(scheduler), None
        except (OSError, TimeoutError, ValueError) as error:
            first = (str(error).splitlines() or [''])[0][:300]
            raise CampaignError([f'--scheduler {scheduler}: no Dask scheduler answered '
                                 f'({type(error).__name__}: {first}); {out} keeps what it '
                                 f'held, and `--resume` goes on from it']) from None
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                           processes=True, dashboard_address=':0',
                           silence_logs=logging.ERROR)
    return Client(cluster), cluster


def run_campaign(spec: CampaignSpec, out: str | Path, config_dir: str | Path,
                 workers: int | None = None, scheduler: str | None = None,
                 resume: bool = False, progress_stream: TextIO = sys.stderr) -> int:
    """Fly a campaign into folder `out`; return the number of units flown now.

    Raise CampaignError before any worker starts when the folder or the workers cannot serve
    the spec. Ctrl-C or SIGTERM stops it: every arrived row is written, then KeyboardInterrupt
    is raised.
    """
    with folder_lock(out):
        return _run_locked(spec, out, config_dir, workers, scheduler, resume, progress_stream)


@contextlib.contextmanager
def folder_lock(out: str | Path):
    """Hold DIR/.lock while flying: a second runner on the same folder stops (CampaignError).

    Two runners resuming one folder would fly the same units and write interleaved parts.
    The lock is the operating system's (fcntl), so it goes with the process that held it.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / '.lock', 'w') as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise CampaignError([f'{out}: another campaign run is flying into this folder '
                                 f'(it holds {out / ".lock"}); wait for it, or stop it']) from None
        yield


def _run_locked(spec, out, config_dir, workers, scheduler, resume, progress_stream):
    done = prepare_folder(spec, out, config_dir, resume)
    units = [u for u in range(spec.unit_count) if u not in done]
    progress = _Progress(spec.unit_count, len(done), progress_stream)
    batches = _Batches(out)
    if units:
        client, cluster = _client(workers, scheduler, progress_stream, out)
        finished = False
        try:
            with _stop_requests() as stop:
                _check_workers(client, config_dir)
                if done:
                    _check_same_results(client, spec, out, min(done))
                finished = _fly_all(client, spec, units, batches, progress, stop)
        finally:
            # Whatever stopped the flying (the end, a stop request, a lost scheduler), every
            # row that arrived goes into the table.
            batches.flush()
            consolidate(out, spec)
            client.close()
            if cluster is not None:
                cluster.close()
        if not finished:
            raise KeyboardInterrupt
    else:
        consolidate(out, spec)
    progress.show(final=True)
    return len(units)


def _check_workers(client, config_dir):
    expected = (config_digest(config_dir), code_digest())
    digests = client.run(_worker_digest)
    if not digests:
        raise CampaignError(['the Dask cluster has no workers'])
    wrong = sorted(worker for worker, digest in digests.items() if tuple(digest) != expected)
    if wrong:
        raise CampaignError([f'worker {w}: its config/ or fwca_core code differs from this '
                             f'one (digests {tuple(digests[w])}, here {expected}): run workers '
                             f'from a checkout of the same commit' for w in wrong])


def _check_same_results(client, spec, out, unit):
    """Fly one stored unit again: a resumed campaign must give the rows it gave before.

    This is what --resume relies on (not the code's bytes: a refactor that keeps every result
    may resume); a change that moves any result stops it before anything is added.
    """
    stored = [r for r in read_parts(out).to_pylist() if r['unit'] == unit]
    stored = {(r['condition'], r['arm']): r for r in stored}
    again = client.submit(fly_encounter, spec, unit, pure=False).result()
    for row in again:
        before = stored[(row['condition'], row['arm'])]
        changed = sorted(key for key in before if key not in TIMING_COLUMNS
                         and not (key in LATER_COLUMNS and before[key] is None)
                         and not _same(before[key], row[key]))
        if changed:
            raise CampaignError([f'{out}: encounter {row["encounter"]} (condition '
                                 f'{row["condition"]}, {row["arm"]}) now flies differently '
                                 f'({", ".join(changed)}): the code or config changed since '
                                 f'this campaign started; start a new campaign'])


def _same(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def _fly_all(client, spec, units, batches, progress, stop):
    """Hand every unit to the workers and keep the rows; return False when asked to stop.

    One as_completed iterator serves the whole campaign, polled without blocking so that a stop
    request is seen within STOP_CHECK_S. (Waiting on the set of pending futures again and again
    leaks client memory: each wait watches every future.)
    """
    from dask.distributed import as_completed
    shared = client.scatter(spec, broadcast=True)
    futures = [client.submit(fly_encounter, shared, unit, pure=False) for unit in units]
    arrivals = as_completed(futures)
    del futures
    while not arrivals.is_empty():
        if stop.is_set():
            client.cancel([f for f in arrivals.futures if not f.done()])
            return False
        batch = arrivals.next_batch(block=False)
        if not batch:
            time.sleep(STOP_CHECK_S)
            continue
        for future in batch:  # the table is sorted when it is written
            rows = future.result()
            batches.add(rows)
            progress.add(rows)
            future.release()
    return True


def load_folder_spec(out: str | Path, config_dir: str | Path) -> CampaignSpec:
    """Return the CampaignSpec stored in a campaign folder (for report and export)."""
    out = Path(out)
    stored = out / 'spec.yaml'
    if not stored.is_file():
        raise CampaignError([f'{out}: no campaign here (no spec.yaml)'])
    info = json.loads((out / 'campaign.json').read_text())
    document = yaml.safe_load(stored.read_text())
    # Scenario globs are relative to the original spec file.
    return spec_from_dict(document, Path(info['spec_file']), config_dir)
