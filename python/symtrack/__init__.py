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
__all__ = [
    "SymtrackError",
    "SymtrackWarning",
    "predict",
    "modes",
    "wayside",
    "check",
    "replay",
    "read_bag",
]


class SymtrackError(ValueError):
    """A rejected parameter file, override, bag or request (the CLI's one-line message)."""


class SymtrackWarning(UserWarning):
    """Something was skipped or is worth knowing, as the command line warns: damaged bag
    parts, messages of unknown types, sensors judged in the vehicle frame."""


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
    except (ValueError, TypeError, OverflowError) as e:
        # ValueError: the library's one-line message; TypeError / OverflowError: an argument
        # of the wrong type or range for the compiled module (e.g. a string for a number).
        if isinstance(e, json.JSONDecodeError):
            raise
        raise SymtrackError(str(e)) from None


def _request(params, set, base_dir):
    """The (path, text, base_dir, overrides) tuple the compiled module takes."""
    path, text, overrides = _params(params, set)
    return (path, text, None if base_dir is None else os.fspath(base_dir), overrides)


def predict(params="config/paper.yaml", set=None, base_dir=None):
    """The vehicle-frame prediction, as ``symtrack predict --json`` (schema symtrack.predict/1).

    params: path of a parameter file, or a dict of the same structure.
    set: overrides as ``{"vehicle.speed_mps": 22.2}`` or ``["vehicle.speed_mps=22.2"]``
        (keys relative to ros__parameters, as ``--set``).
    base_dir: where relative table paths of a dict's parameters resolve (default: the
        working directory).
    """
    return _arrays(_call(_symtrack.predict_json, _request(params, set, base_dir)))


def modes(params="config/paper.yaml", set=None, base_dir=None):
    """The natural frequencies of a finite rail, constant vs frequency-dependent pad
    stiffness (Hz), as ``symtrack modes --json`` (schema symtrack.modes/1). Arguments as
    :func:`predict`; the generator as configured (``set={"track.generator.enabled": True}``)."""
    return _arrays(_call(_symtrack.modes_json, _request(params, set, base_dir)))


def wayside(params, sensor, set=None, base_dir=None):
    """The pass-by prediction of the fixed rail sensor ``sensor`` (a key of
    wayside.sensors) for the train of the consist: section, as ``symtrack predict --wayside
    SENSOR --json`` (schema symtrack.wayside/1). The prediction's ``warnings`` are in the
    result."""
    return _arrays(
        _call(_symtrack.wayside_json, _request(params, set, base_dir), str(sensor))
    )


def _seed(seed):
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= seed < 2**64:
        raise SymtrackError(f"--seed {seed}: must be an integer in [0, {2**64 - 1}]")
    return int(seed)


def check(
    params="config/paper.yaml",
    synthetic=None,
    record=None,
    passage_s=None,
    speed_mps=None,
    seed=1,
    duration_s=None,
    sample_rate_hz=None,
    noise_floor=None,
    hum_hz=None,
    hum_amplitude=None,
    pad_factor=None,
    mount_hz=None,
    mount_damping=None,
    set=None,
    base_dir=None,
):
    """One wayside passage compared band by band with the healthy configured model, as
    ``symtrack check --json`` (schema symtrack.check/1); the keywords are the command line's
    options.

    synthetic: a fault preset (``"healthy"``, ``"pad-softening"``, …) to synthesise the
        passage with (seed, duration_s, sample_rate_hz, hum_hz + hum_amplitude, pad_factor,
        mount_hz, mount_damping); or
    record: a CSV file of ``time_s,accel_mps2`` rows, with passage_s = (start, end) in s
        from the first sample (default: the whole record).
    speed_mps: vehicle speed (m/s), as ``--set vehicle.speed_mps=…``.
    noise_floor: sensor noise floor, (m/s²)²/Hz.
    Deviations are a result (``verdict``), not an error.
    """
    if (synthetic is None) == (record is None):
        raise SymtrackError(
            "check: give synthetic=PRESET or record=FILE.csv (one of them)"
        )
    if (hum_hz is None) != (hum_amplitude is None):
        raise SymtrackError("check: hum_hz and hum_amplitude go together")
    overrides = _params(params, set)[2]
    if speed_mps is not None:
        overrides.append(_override("vehicle.speed_mps", speed_mps))
    if passage_s is not None and not isinstance(passage_s, str):
        start, end = passage_s
        passage_s = f"{float(start)!r}:{float(end)!r}"
    doc = _call(
        _symtrack.check_json,
        _request(params, overrides, base_dir),
        synthetic=synthetic,
        record=None if record is None else os.fspath(record),
        passage_s=passage_s,
        seed=_seed(seed),
        duration_s=duration_s,
        sample_rate_hz=sample_rate_hz,
        noise_floor=noise_floor,
        hum=None if hum_hz is None else (hum_hz, hum_amplitude),
        pad_factor=pad_factor,
        mount_hz=mount_hz,
        mount_damping=mount_damping,
    )
    return _arrays(doc)


def replay(bags, params="config/paper.yaml", set=None, base_dir=None, sensors=None, tick_s=None, no_crc=False):
    """Recorded MCAP bags (a file, a folder of .mcap files, or a list of them; merged in
    log-time order) through the monitoring pipeline, as ``symtrack replay --report``
    (schema symtrack.replay/1): ``passages`` (one result per evaluated passage),
    ``summary``, ``config`` and ``damage``. The command line's warnings (damaged input,
    sensors judged in the vehicle frame) are issued as :class:`SymtrackWarning`.

    sensors: sensor ids to accept (default: node.sensors, else every sensor in the bags).
    tick_s: diagnostics period, s of log time (default node.pipeline.tick_s).
    no_crc: read chunks whose CRC does not match instead of skipping them.
    """
    if isinstance(bags, (str, os.PathLike)):
        bags = [bags]
    sensors = [] if sensors is None else ([sensors] if isinstance(sensors, str) else list(sensors))
    doc = _call(
        _symtrack.replay_json,
        [os.fspath(b) for b in bags],
        _request(params, set, base_dir),
        sensors=sensors,
        tick_s=tick_s,
        no_crc=bool(no_crc),
    )
    for w in doc["warnings"]:
        warnings.warn(w, SymtrackWarning, stacklevel=2)
    return _arrays(doc["report"])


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
