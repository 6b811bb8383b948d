"""Compiles the kernels most tests run into the kernel cache (tests/conftest.py runs it before the xdist workers
start, its two parts at once):

    python tests/_warm_kernels.py batch     # the batch engine's tick and devices: C2, ideal and real damper
    python tests/_warm_kernels.py single    # the compiled single run's: C2, ideal and real damper
"""

import os
import sys

os.environ.setdefault("MUJOCO_GL", "disable")

from twin.engine.jobs import FrfJob  # noqa: E402


def main(part: str) -> None:
    jobs = [FrfJob(controller="C2", damping_gain=0.7, fmin=3.0, fmax=3.04, refined_peaks=0),
            FrfJob(controller="C2", damper="mr", damping_gain=0.7, fmin=3.0, fmax=3.04, refined_peaks=0)]
    if part == "batch":
        from twin.engine.batch import run_batch

        run_batch(jobs, nthread=1, progress=False)
    else:
        from twin.engine.factory import make_plant

        for job in jobs:
            plant = make_plant(job)
            plant.reset()
            plant.run(3.0, job.force_amplitude, 0.5)


if __name__ == "__main__":
    main(sys.argv[1])
