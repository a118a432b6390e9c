#!/usr/bin/env python3
"""Makes docs/python-example.png, the figure of README's Python example: the rail acceleration
PSD under wheel 1 with and without the generator, from the Python package (needs the package
— `pip install ./python` — and matplotlib).

    .venv/bin/python scripts/python_example.py [OUT.png]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import symtrack

repo = Path(__file__).resolve().parent.parent
out = Path(sys.argv[1]) if len(sys.argv) > 1 else repo / "docs" / "python-example.png"
plt.figure(figsize=(7, 4))
for g in (False, True):
    r = symtrack.predict(repo / "config" / "paper.yaml", set={"track.generator.enabled": g})
    plt.loglog(r["frequency_hz"], r["psd"]["rail_contact1_accel"], label=f"generator {'on' if g else 'off'}", lw=0.8)
plt.xlabel("frequency (Hz)")
plt.ylabel("rail acceleration PSD ((m/s²)²/Hz)")
plt.title(f"paper parameters, {r['speed_mps']} m/s")
plt.legend()
plt.grid(True, which="both", lw=0.3)
plt.tight_layout()
plt.savefig(out, dpi=110)
print(out)
