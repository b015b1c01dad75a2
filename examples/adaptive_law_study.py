"""The evidence behind mrafsc's default adaptive law (docs/adaptive-law.md).

Runs the case-1 motion (the paper's shape at 0.43 of its speed about the home pose) on the
simulated PUMA 560 with 4000-count encoders, for each adaptive law and a few gains, and prints
RMS / max joint errors (deg), end-effector RMS error (mm) and chattering (V/s, fraction of the
command's power above 20 Hz). About a minute on one core:

    python examples/adaptive_law_study.py
"""

import numpy as np

from mrafsc.config import load_scenario
from mrafsc.experiments.runner import scenario_path

#: The controller the study varies: the library's default law with the gains the PUMA 560 cases
#: used before they carried the reproduction's headline (sign_fix, Phi = 0.1, no projection).
BASE = {"law": "saturated", "eta": [1000.0, 300.0, 300.0], "Phi": 0.3, "projection": True}

RUNS = [
    ("saturated (study default)", {}),
    ("saturated, eta 300 all joints", {"eta": 300.0}),
    ("saturated, eta 300, Phi 0.1", {"eta": 300.0, "Phi": 0.1}),
    ("saturated, eta 100", {"eta": 100.0}),
    ("saturated, paper's eta 0.01", {"eta": 0.01}),
    ("gradient (Eq. 26)", {"law": "gradient"}),
    ("deadzone", {"law": "deadzone"}),
    ("printed (Eq. 27 as printed)", {"law": "printed"}),
    ("saturated, no e-modification", {"e_modification": False}),
]


def main() -> None:
    print(
        f"{'law / gains':34s} {'RMS err (deg)':>22s} {'max err (deg)':>22s} {'EE RMS (mm)':>20s} "
        f"{'TV (V/s)':>18s} {'HF frac':>16s}"
    )
    for label, ctrl in RUNS:
        sc = load_scenario(scenario_path("case1"), overrides={"controller": {**BASE, **ctrl}})
        try:
            m = sc.run().metrics()
        except FloatingPointError:
            print(f"{label:34s} diverged")
            continue
        f = lambda v, d: np.array2string(np.asarray(v), precision=d, separator=" ")  # noqa: E731
        print(
            f"{label:34s} {f(m['rms_error_deg'], 3):>22s} {f(m['max_error_deg'], 3):>22s} "
            f"{f(m['ee_rms_error_mm'], 2):>20s} {f(m['chattering_tv'], 0):>18s} "
            f"{f(m['chattering_hf_fraction'], 2):>16s}",
            flush=True,
        )


if __name__ == "__main__":
    main()
