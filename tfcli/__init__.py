"""tfswing: residual-limb musculoskeletal models and prosthetic knee tuning for transfemoral
swing."""

import os

# IPOPT's linear solver (MUMPS) calls the OpenBLAS bundled with CasADi, which starts a thread
# per core. tfswing parallelises by processes (multi-start, sweep chains, samples, batch
# workers), so those threads only compete with them for the same cores: one TF02 sample solve
# on an otherwise idle 2-core machine took 24.5 s CPU for 13.9 s wall with the threads and
# 14.3 s CPU and wall with one (benchmarks/bench_recommend.py has the whole command). Read
# when CasADi loads its IPOPT plugin, so setting it here (before any solve) is early enough;
# a user's own setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"
