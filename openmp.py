"""The OpenMP wait policy of the kit's processes: idle OpenMP threads sleep, not spin.

Imported by the command line (``harlac.py``), the experiments and the benchmarks before
anything imports torch, since OpenMP reads ``OMP_WAIT_POLICY`` once, when torch loads it; a
value already in the environment is kept. Why: torch's OpenMP threads spin while they wait
for work, so an update on 2 threads with another job on the second core spins against that
job. Measured on the 2-core machine of RESULTS.md, a Team A HAPPO update of 8,192 samples:

| threads, with a training job on each core | spinning (OpenMP's default) | passive |
|---|---|---|
| 1 | 0.42 s | 0.42 s |
| 2 | 7.9 s | 0.44 s |

and with both cores free, 2 threads took 0.67-0.76 of one thread's time spinning, 0.71-0.87
passive (medians over two pauses of the other jobs; RESULTS.md, "Threads").
Passive waiting changes no number, only how idle threads wait.
"""

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
