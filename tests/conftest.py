"""Test set-up: backend=cuda runs in numba's CUDA simulator unless SPHSTUDY_GPU=1 asks for the real
device.  numba reads NUMBA_ENABLE_CUDASIM when it is first imported, so this must run before any test module
imports numba."""
import os

if os.environ.get("SPHSTUDY_GPU") != "1":
    os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "1")
