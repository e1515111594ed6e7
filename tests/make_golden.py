"""Write tests/data/golden_capability.npz: a PUMA map and two PUMA sweeps (mass errors; mass,
friction and DH errors), as this checkout computes them.  Run once before a change to the
dynamics core; tests/test_golden.py then holds the changed code to these numbers (1e-12 of
each field's largest magnitude).

Run:  python tests/make_golden.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motorcap.capability.maps import GridAxis, MapSpec, compute_map_chunk
from motorcap.montecarlo.sweep import SweepSpec, compute_sweep_chunk

OUT = Path(__file__).parent / "data" / "golden_capability.npz"
QG = tuple(float(x) for x in np.radians([0.0, 70.0, -145.0, 0.0, 45.0, 0.0]))  # the PUMA's qg
MAP = MapSpec("puma560", (GridAxis("j2", 0.5, 2.0, 23), GridAxis("j3", -3.0, -1.5, 17)), QG, chunk_size=10_000)
SWEEPS = {
    "puma": SweepSpec("puma560", QG, (0.0508, 0.1016, 0.2032, 0.4064), ((0.0508, 0.0127, 0.3),), 120, seed=3,
                      chunk_size=120),
    "puma_dh": SweepSpec("puma560", QG, (0.0508, 0.2032), ((0.0508, 0.0127, 0.3),), 40, seed=5, mass_sd=0.01,
                         friction_sd=0.05, dh_sd_m=1e-4, dh_sd_rad=1e-4, chunk_size=40),
}


def compute() -> dict[str, np.ndarray]:
    out = {f"map/{k}": v for k, v in compute_map_chunk(MAP, 0).items()}
    for name, spec in SWEEPS.items():
        out |= {f"{name}/{k}": v for k, v in compute_sweep_chunk(spec, 0).items()}
    return out


if __name__ == "__main__":
    arrays = compute()
    np.savez_compressed(OUT, **arrays)
    print(f"wrote {len(arrays)} arrays to {OUT}")
