"""Scoring detected events against labelled time intervals of a recording.

Labels follow the ``labels.json`` of a folder of recordings: for each file
the intervals (s from the start of the file) of ``squeal``, ``flanging``,
``not_squeal`` (known to hold no squeal) and ``unscored`` (labels not sure).
Scores are shares of labelled time, measured on a 1 ms grid, with the
unscored time taken out of every labelled interval first:

- squeal found: squeal time covered by squeal events;
- false squeal: not-squeal time covered by squeal events;
- flanging found: flanging time covered by flanging events;
- squeal called flanging: squeal time covered by flanging events;
- flanging called squeal: flanging time covered by squeal events.

A share whose labelled time is empty is NaN (nothing to score).
"""
from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from squeal_ros.validation import ParameterError

__all__ = ['LABEL_KINDS', 'RecordingScore', 'load_labels', 'score_events']

#: Interval kinds of one file's labels.
LABEL_KINDS = ('squeal', 'flanging', 'not_squeal', 'unscored')
_GRID_S = 1e-3


def load_labels(path: str | os.PathLike) -> dict[str, dict[str, tuple[tuple[float, float], ...]]]:
    """Labels of a folder of recordings: ``{file name: {kind: ((start_s, end_s), ...)}}``.

    Raises:
        ParameterError: naming the file, kind and interval that is not a pair start < end.
    """
    data = json.loads(open(path, encoding='utf-8').read())
    if not isinstance(data, dict):
        raise ParameterError('labels', type(data).__name__, 'an object of file names')
    out: dict[str, dict[str, tuple[tuple[float, float], ...]]] = {}
    for name, entry in data.items():
        if not isinstance(entry, dict):
            raise ParameterError(f'labels[{name}]', type(entry).__name__, 'an object of interval lists')
        kinds: dict[str, tuple[tuple[float, float], ...]] = {}
        for kind in LABEL_KINDS:
            pairs = []
            for iv in entry.get(kind, []):
                ok = (isinstance(iv, (list, tuple)) and len(iv) == 2
                      and all(isinstance(v, (int, float)) and math.isfinite(v) for v in iv) and iv[0] < iv[1])
                if not ok:
                    raise ParameterError(f'labels[{name}].{kind}', iv, 'a pair [start_s, end_s] with start < end')
                pairs.append((float(iv[0]), float(iv[1])))
            kinds[kind] = tuple(pairs)
        out[name] = kinds
    return out


@dataclass(frozen=True)
class RecordingScore:
    """Scores of one recording (shares 0-1, NaN where nothing is labelled).

    Attributes:
        squeal_found, false_squeal, flanging_found, squeal_called_flanging,
            flanging_called_squeal: see the module text.
        n_squeal_events, n_flanging_events: event counts.
        median_squeal_s: median duration of the squeal events, s (NaN: none).
    """

    squeal_found: float
    false_squeal: float
    flanging_found: float
    squeal_called_flanging: float
    flanging_called_squeal: float
    n_squeal_events: int
    n_flanging_events: int
    median_squeal_s: float


def _mask(intervals: Iterable[Sequence[float]], n: int) -> NDArray[np.bool_]:
    m = np.zeros(n, bool)
    for a, b in intervals:
        i0 = max(0, int(round(float(a) / _GRID_S)))
        i1 = min(n, int(round(float(b) / _GRID_S)))
        if i1 > i0:
            m[i0:i1] = True
    return m


def _share(covered: NDArray[np.bool_], labelled: NDArray[np.bool_]) -> float:
    n = int(labelled.sum())
    return float((covered & labelled).sum() / n) if n else math.nan


def score_events(events: Iterable[Mapping[str, Any]], labels: Mapping[str, Sequence[Sequence[float]]],
                 duration_s: float) -> RecordingScore:
    """Score events (dicts with ``start_s``, ``end_s``, ``kind``, as Event.to_dict) against one file's labels.

    Args:
        events: the detector's events.
        labels: the file's intervals by kind (:data:`LABEL_KINDS`; missing kinds are empty).
        duration_s: length of the recording, s.
    """
    n = int(math.ceil(float(duration_s) / _GRID_S)) + 1
    evs = list(events)
    squeal_ev = [(e['start_s'], e['end_s']) for e in evs if e['kind'] == 'squeal']
    flang_ev = [(e['start_s'], e['end_s']) for e in evs if e['kind'] == 'flanging']
    unscored = _mask(labels.get('unscored', ()), n)
    lab = {k: _mask(labels.get(k, ()), n) & ~unscored for k in ('squeal', 'flanging', 'not_squeal')}
    sq, fl = _mask(squeal_ev, n), _mask(flang_ev, n)
    lengths = [b - a for a, b in squeal_ev]
    return RecordingScore(
        squeal_found=_share(sq, lab['squeal']), false_squeal=_share(sq, lab['not_squeal']),
        flanging_found=_share(fl, lab['flanging']), squeal_called_flanging=_share(fl, lab['squeal']),
        flanging_called_squeal=_share(sq, lab['flanging']), n_squeal_events=len(squeal_ev),
        n_flanging_events=len(flang_ev), median_squeal_s=float(np.median(lengths)) if lengths else math.nan)
