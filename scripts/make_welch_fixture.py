#!/usr/bin/env python3
"""Generate tests/fixtures/welch_scipy.json: scipy.signal.welch reference values.

Run once (needs numpy and scipy, e.g. in /work/main/.venv):
    .venv/bin/python scripts/make_welch_fixture.py
The Rust test tests/spectra_scipy.rs reads the JSON; it does not need Python.
The input record is stored in the fixture so both sides use identical samples.
"""
import json
import pathlib

import numpy as np
import scipy
from scipy import signal

FS = 12800.0
rng = np.random.default_rng(20240611)
n = 6000
t = np.arange(n) / FS
# Broadband noise + two tones + offset + slow trend, so that detrending,
# leakage and the one-sided fold all matter.
x = (
    0.7 * rng.standard_normal(n)
    + 1.5 * np.sin(2 * np.pi * 437.3 * t + 0.4)
    + 0.3 * np.cos(2 * np.pi * 3150.0 * t)
    + 0.25
    + 2.0 * t
)

cases = [
    dict(window="hann", nperseg=256, noverlap=128, detrend="constant"),
    dict(window="hann", nperseg=255, noverlap=127, detrend="constant"),
    dict(window="hamming", nperseg=200, noverlap=100, detrend="linear"),
    dict(window="blackman", nperseg=128, noverlap=96, detrend=False),
    dict(window="boxcar", nperseg=100, noverlap=0, detrend="constant"),
    dict(window="hann", nperseg=4096, noverlap=2048, detrend="constant"),
]
out = {
    "generator": "scripts/make_welch_fixture.py",
    "scipy_version": scipy.__version__,
    "numpy_version": np.__version__,
    "sample_rate_hz": FS,
    "samples": x.tolist(),
    "cases": [],
}
for c in cases:
    f, p = signal.welch(x, fs=FS, scaling="density", average="mean", **c)
    out["cases"].append({**c, "detrend": c["detrend"] or "none", "freq_hz": f.tolist(), "psd": p.tolist()})

path = pathlib.Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "welch_scipy.json"
path.write_text(json.dumps(out))
print(f"wrote {path} ({path.stat().st_size} bytes)")
