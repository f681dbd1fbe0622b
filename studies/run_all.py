"""Regenerate every study figure and its data in studies/output/ (``--quick`` for a fast pass)."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

SCRIPTS = ["fig5_frequency_response.py", "fig6_phase_diagrams.py", "fig7_helix_and_axial_stiffness.py",
           "fig8_kappa_and_backlash.py", "fig9_dynamic_factors.py", "sweep_case_I.py", "hb_jumps_vs_sweeps.py",
           "cross_check_hb_shooting_sweep.py", "variants.py", "boundary_maps.py", "planetary_response.py", "calibration.py"]


def main() -> int:
    here = Path(__file__).resolve().parent
    quick = "--quick" in sys.argv[1:]
    failed = []
    for number, script in enumerate(SCRIPTS, 1):
        start = time.perf_counter()
        print(f"[{number}/{len(SCRIPTS)}] {script}", flush=True)
        command = [sys.executable, str(here / script)]
        if quick and (script.startswith("fig") or script in ("variants.py", "boundary_maps.py", "planetary_response.py", "calibration.py")):
            command.append("--quick")
        if subprocess.run(command).returncode != 0:
            failed.append(script)
        print(f"      {time.perf_counter() - start:.0f} s", flush=True)
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
