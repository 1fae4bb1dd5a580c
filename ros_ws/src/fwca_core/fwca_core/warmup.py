"""Load every compiled (numba) function before the first tick needs it.

numba loads a function's cached machine code at its first call: tens of milliseconds each. In
realtime mode an agent's first conflict would pay that inside a 0.1 s deadline; calling each
function once at start-up moves the cost to where nobody waits. `tools/fwca` runs `main` once
after any change to fwca_core's sources (having deleted numba's cached kernels, whose cache
checks only each kernel's own file, not the kernels compiled into it), so that the graph's
processes find every function in numba's cache: without the joint strategy's kernels there,
the eight agents of a fresh checkout compiled them all at once at their first decision, and on
a loaded machine the lockstep world gave up waiting (60 s).
"""

import numpy as np
from numpy.typing import NDArray

from . import dynamics as dyn
from .evaluation import _sample, common_grid, evaluate, MemberOptions, pad_matrix, worst_pads
from .flight import AutopilotCommand, command_row, trim
from .prediction import prediction_substeps
from .strategies.joint import (
    _descend,
    _first_intrusions,
    _gap_to,
    _intrusion,
    _links,
    _pair_pads,
    _touching,
    _upper_pairs,
)
from .wind import _run_filters


def warm_up(params: NDArray[np.float64], prediction_step: float | None = None) -> None:
    """Call each compiled function once with a trimmed aircraft of these airframe parameters.

    prediction_step: s, given: find the airframe's prediction substeps too (a few ms of test
    flights, which would otherwise fall in the first prediction's deadline).
    """
    if prediction_step is not None:
        prediction_substeps(params, prediction_step)
    state, command = trim(params, [0.0, 0.0, 1000.0], 0.0, 80.0)
    dyn.step_rk4(state[None].copy(), command[None], params[None], 0.1, 1)
    dyn.fly_positions(state[None].copy(), command[None], params[None], 0.1, 2,
                      np.empty((1, 2, 3)))
    dyn.outputs(state[None], command[None], params[None])
    command_row(AutopilotCommand(mode='maneuver', bank_increment=0.5, load_factor=None), state,
                params, speed=80.0)
    track = np.zeros((2, 3, 3))
    # on the (read-only, cached) grid evaluation and activation pass
    pad_matrix(track, 0.0, track, 0.0, common_grid([0.0], 0.1, 3), 0.425, 1.19, 0.1)
    evaluate([MemberOptions('A', ['x', 'y'], track, 0.0, 10.0),
              MemberOptions('B', ['x'], track[:1], 0.0, 10.0)], 0.425, 1.19, 0.1, 3)
    # the joint strategy's decision kernels, with the argument types its decisions pass
    _sample(track, 0, 0.1, 0.0, 0.1, np.empty(3))  # its liar check and extended range
    options = np.zeros((2, 2, 3, 3))
    pairs = np.array([[0, 1]], dtype=np.int64)
    # np.argwhere's pairs are Fortran-ordered (two rows: one row is both orders at once)
    for layout in (pairs, np.asfortranarray(np.repeat(pairs, 2, axis=0))):
        _pair_pads(options, np.array([2, 2], dtype=np.int64), np.zeros(2), layout, False,
                   0.425, 1.19, 0.1, 3)
    _first_intrusions(options, np.zeros(2), pairs, np.array([60.0]), 0.425, 1.19, 0.1, 3)
    thresholds = np.full((2, 2), 60.0)
    near, present = _links(options, np.array([2, 2], dtype=np.int64), np.zeros(2), thresholds,
                           20.0, 5.0, 0.425, 1.19, 0.1, 3)
    _upper_pairs(near | near.T)
    _touching(np.array([0, 1], dtype=np.int64), present)
    _gap_to(track[:1], 0.1, 0.0, 0.1, np.zeros(3))
    pads, pair_of = np.zeros((1, 2, 2)), np.array([[-1, 0], [-1, -1]], dtype=np.int64)
    near = ~np.eye(2, dtype=np.bool_)
    kinds, counts = np.zeros(2, dtype=np.int64), np.array([2, 2], dtype=np.int64)
    picks, clustered = np.zeros(2, dtype=np.int64), np.ones(2, dtype=np.bool_)
    _descend(pads, pair_of, thresholds, near, kinds, clustered, counts, np.array([1, 0]),
             picks, 0.5, 6)
    _intrusion(0, pads, pair_of, thresholds, near, kinds, clustered, counts, picks)
    worst_pads(track, 0.0, options, [2, 1], [0.0, 0.0], 0.425, 1.19, 0.1, 3)


def main() -> None:
    """Compile (or load) every numba function once, filling numba's on-disk cache."""
    from .airframe import airframe_path, load_airframe
    from .paths import config_dir
    warm_up(load_airframe(airframe_path(config_dir(), 'paper_uav')).vector)
    # The world's turbulence filters: into the cache only; no agent calls them, so warm_up (run
    # at every agent's start) leaves them out.
    _run_filters(np.zeros((1, 3, 2, 2)), np.zeros((1, 3, 2, 2)), np.zeros((1, 3, 2)),
                 np.zeros((1, 3, 2)), np.zeros((1, 3, 2, 2)), np.empty((1, 3, 2)))


if __name__ == '__main__':
    main()
