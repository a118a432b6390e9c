"""symtrack from Python: predictions of the random vertical vibration of a railway vehicle on
a smart track (rails carrying energy harvesters), and the bags its monitor writes.

    import symtrack
    r = symtrack.predict("config/paper.yaml", set={"vehicle.speed_mps": 22.2})
    f, rail = r["frequency_hz"], r["psd"]["rail_contact1_accel"]   # Hz, (m/s²)²/Hz, NumPy arrays

The library runs in-process (Rust, through the compiled module ``symtrack._symtrack``).
Every function returns the document the command line prints as JSON for the same request —
same keys, same units (SI; the ``units`` entry of a result names them), same numbers bit for
bit — with every array of numbers as a NumPy array (float64, or int64 when all are integers).
Bad parameters raise :class:`SymtrackError` with the command line's one-line message.
"""

import json
import numbers
import os
import warnings

import numpy as np

from . import _symtrack

__version__ = _symtrack.__version__
__all__ = ["SymtrackError", "SymtrackWarning", "predict", "read_bag"]


class SymtrackError(ValueError):
    """A rejected parameter file, override, bag or request (the CLI's one-line message)."""


class SymtrackWarning(UserWarning):
    """Something was skipped and reported: damaged bag parts, messages of unknown types."""


def _override(key, value):
    if isinstance(value, bool):
        value = "true" if value else "false"
    return f"{key}={value}"


def _params(params, set):
    """(path, text, overrides) for the compiled module."""
    if set is None:
        overrides = []
    elif isinstance(set, dict):
        overrides = [_override(k, v) for k, v in set.items()]
    else:
        overrides = [str(s) for s in set]
    if isinstance(params, dict):
        # JSON is YAML: the dict has the parameter file's structure
        # ({"symtrack": {"ros__parameters": {...}}}).
        return None, json.dumps(params), overrides
    return os.fspath(params), None, overrides


def _is_number(x):
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _arrays(v):
    """The JSON value with every non-empty list of numbers (or a rectangular list of such
    lists) as a NumPy array; other values unchanged."""
    if isinstance(v, dict):
        return {k: _arrays(x) for k, x in v.items()}
    if isinstance(v, list):
        if v and all(_is_number(x) for x in v):
            dtype = np.int64 if all(isinstance(x, int) for x in v) else np.float64
            return np.asarray(v, dtype=dtype)
        items = [_arrays(x) for x in v]
        if (
            items
            and all(isinstance(x, np.ndarray) and x.ndim == 1 for x in items)
            and len({x.shape for x in items}) == 1
            and len({x.dtype for x in items}) == 1
        ):
            return np.stack(items)
        return items
    return v


def _call(fn, *args, **kwargs):
    try:
        return json.loads(fn(*args, **kwargs))
    except ValueError as e:
        if isinstance(e, json.JSONDecodeError):
            raise
        raise SymtrackError(str(e)) from None


def predict(params="config/paper.yaml", set=None, base_dir=None):
    """The vehicle-frame prediction, as ``symtrack predict --json`` (schema symtrack.predict/1).

    params: path of a parameter file, or a dict of the same structure.
    set: overrides as ``{"vehicle.speed_mps": 22.2}`` or ``["vehicle.speed_mps=22.2"]``
        (keys relative to ros__parameters, as ``--set``).
    base_dir: where relative table paths of a dict's parameters resolve (default: the
        working directory).
    """
    path, text, overrides = _params(params, set)
    return _arrays(
        _call(
            _symtrack.predict_json,
            path=path,
            text=text,
            base_dir=None if base_dir is None else os.fspath(base_dir),
            overrides=overrides,
        )
    )


def read_bag(paths, topics=None):
    """Every message of an MCAP bag (a file, a folder of .mcap files, or a list of them) on
    ``topics`` (default: all), decoded, in log-time order: a list of dicts with ``topic``,
    ``type``, ``log_time_ns``, ``publish_time_ns`` and ``message`` (the fields of the .msg
    definition; NaN fields are None). Damaged parts the reader skipped and messages of unknown
    types are issued as :class:`SymtrackWarning`.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    topics = [] if topics is None else ([topics] if isinstance(topics, str) else list(topics))
    doc = _call(
        _symtrack.read_bag_json, [os.fspath(p) for p in paths], topics=topics
    )
    for w in doc["warnings"]:
        warnings.warn(w, SymtrackWarning, stacklevel=2)
    return [_arrays(m) for m in doc["messages"]]
