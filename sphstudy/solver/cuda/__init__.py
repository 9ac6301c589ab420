"""The CUDA engine (backend=cuda, numba-cuda): the device's cell list, pair sums, updates and shift as kernel
launches, compiled from the physics of sphstudy.solver that the numba engine compiles too."""
