"""Test set-up: backend=cuda runs in numba's CUDA simulator unless SPHSTUDY_GPU=1 asks for the real
device.  numba reads NUMBA_ENABLE_CUDASIM and NUMBA_NUM_THREADS when it is first imported, so this must run before
any test module imports numba.

Under pytest-xdist each worker takes one Numba thread unless NUMBA_NUM_THREADS says otherwise: ``-n 2`` already
fills two cores, and two workers of two threads each made the small cases' thousands of short parallel loops wait
on one another (the plane Poiseuille test: 33 s on one thread, 100 s on two beside one busy core)."""
import os

if os.environ.get("SPHSTUDY_GPU") != "1":
    os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "1")
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
